"""Every run reviewable in Rerun: the vehicle in 3D, the IMU stream, the estimates converging, the events.

:class:`RunRecorder` writes one ``.rrd`` file through its own :class:`rerun.RecordingStream` (never
the global one) with a default blueprint, on the timeline ``sim_time`` (simulated seconds from the
start of the run, settling included).  Data go in as whole columns with ``send_columns``: the
chunks a :class:`envs.sim.ParkedVehicle` streams are buffered for ``flush_every_s`` simulated seconds and
then sent as one column per entity, so an hour of 200 Hz data costs a few hundred calls.  The same
component can serve a gymnasium environment as its render mode (call :meth:`RunRecorder.log_chunk`
per step chunk and :meth:`RunRecorder.log_events` for the agent's decisions).

Entity tree (angles in the names' units; frames as in :mod:`models.frames`)::

    world                                  ENU frame of the site (x east, y north, z up) = the Earth body
    world/earth/ground                     Boxes3D, the ground slab (static)
    world/earth/truth_directions           Arrows3D, true north and up at the IMU (static)
    world/vehicle/chassis                  Transform3D over time: true chassis pose in ENU
    world/vehicle/chassis/body_lower|cabin Boxes3D (static, chassis frame)
    world/vehicle/chassis/wheel_fl|...     Transform3D (static hub offset) + Cylinders3D
    world/vehicle/chassis/imu              Transform3D (static): the IMU site's mounting
    world/vehicle/chassis/imu/axes         Arrows3D, the IMU frame's x, y, z axes (static)
    world/vehicle/chassis/imu/estimate     Arrows3D over time: estimated north and up, IMU frame
    imu/rate_rad_s, imu/specific_force_m_s2    Scalars (x, y, z) per output sample
    imu/dtheta_rad, imu/dvel_m_s               Scalars (x, y, z): the increments themselves
    imu/saturated                          Scalars 0/1
    truth/<extra>                          Scalars per sample from ``ImuRecord.extras``: ``energy_j``
                                           (disturbance kinetic energy, J), ``disturbed``, ``still`` (0/1)
    align/<q>/value_deg                    Scalars (estimate, truth), q in latitude, azimuth, roll, pitch
    align/<q>/error_arcsec                 Scalars (estimate - truth, +1 sigma, -1 sigma) predicted
    align/window/accepted                  Scalars 0/1: a stillness detector's decisions (--window DETECTOR)
    align/final                            AnyValues (static): final estimate, error, 1-sigma of every quantity
    detect/<name>/statistic                Scalars: a stillness detector's test statistic (``ins-testbed detect``;
                                           NaN until its window is full), name in shoe, mv, mag, are
    detect/<name>/threshold                Scalars: its threshold (constant over the run)
    detect/<name>/still                    Scalars 0/1: its decisions (statistic < threshold)
    detect/<name>/log10                    Scalars (log10 statistic, log10 threshold): what the blueprint plots,
                                           as Rerun 0.41's plots have no log-scale axis
    detect/<name>/score                    AnyValues (static): threshold, precision, recall, f1, latencies (s)
    events                                 TextLog: window start and end, disturbances (the truth flag's starts
                                           and ends, and the scenario's named events), interruptions
    meta/scenario                          TextDocument (static): the scenario as JSON
    /__properties/ins_testbed              recording property: scenario JSON, IMU, software versions

Wheel and suspension: the wheels are drawn at their static offset on the chassis (suspension at
its static ride height, q = 0); suspension travel is not in :class:`envs.sim.ImuRecord` and is not
drawn (it is sub-millimetre for a parked car).  The Earth's rotation relative to inertial space is
not drawn either: the scene is shown in the Earth-fixed ENU frame, in which the truth poses are given.

The scenario's named events (:meth:`envs.scenarios.Scenario.events`, e.g. ``door fl slam, 37.5 N s``)
are handed to :meth:`RunRecorder.schedule_events` before the run and written as the stream reaches
them, so an interrupted run's file holds only the events of the time it simulated.

Reading back uses the installed Rerun's own reader, :class:`rerun.chunk.RrdReader`
(:func:`load_recording`).
"""

from __future__ import annotations

import json
import math
import uuid
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

import ins_testbed
from ins_testbed.align.stillness import DETECTORS
from ins_testbed.align.window import coarse_align_batch, predicted_sigma_batch, window_ends
from ins_testbed.models import frames
from ins_testbed.models.units import ARCSEC_PER_RAD, wrap_pi

from .sim import ImuRecord

#: The timeline every temporal entity is logged on: simulated time, s (a Rerun duration).
TIMELINE = "sim_time"
#: Quantities estimated on the growing window, in the order the blueprint shows them.
WINDOW_QUANTITIES = ("latitude", "azimuth", "roll", "pitch")
#: Name of the recording property holding the static metadata.
PROPERTY = "ins_testbed"
IMU_ENTITY = "world/vehicle/chassis/imu"
CHASSIS_ENTITY = "world/vehicle/chassis"
EVENTS_ENTITY = "events"

_AXIS_COLORS = [[230, 60, 60], [60, 200, 60], [70, 110, 240]]
_TRUE_COLOR = [235, 235, 235]
_EST_COLOR = [255, 150, 20]
_SIGMA_COLOR = [150, 150, 150]
_THRESHOLD_COLOR = [230, 60, 60]
#: The per-detector score fields logged as ``detect/<name>/score`` (see :func:`envs.detect.score_detectors`).
DETECTOR_SCORE_KEYS = (
    "threshold",
    "precision",
    "recall",
    "f1",
    "false_still_fraction",
    "latency_mean_s",
    "latency_max_s",
    "n_transitions",
    "n_missed",
)
#: Arrow lengths, m: the IMU axes and the north/up directions.
_AXES_LEN_M = 0.6
_DIR_LEN_M = 1.5


def default_blueprint(detectors: Sequence[str] = (), alignment: bool = True) -> rrb.Blueprint:
    """The layout a reviewer sees first: the 3D scene and events left; IMU and alignment plots right.

    Parameters
    ----------
    detectors : sequence of str
        Stillness detectors whose ``detect/<name>/...`` statistics the recording holds (``ins-testbed
        detect``): adds a first tab with one plot per detector (log10 of the statistic and of its
        threshold) and one of the stillness truth beside each detector's decisions.
    alignment : bool
        Include the alignment tabs (errors with their 1-sigma band, estimates against the truth).
    """
    scene = rrb.Spatial3DView(
        origin="world",
        name="scene (ENU)",
        eye_controls=rrb.EyeControls3D(position=[7.0, -9.0, 5.0], look_target=[0.0, 0.0, 0.6], eye_up=[0.0, 0.0, 1.0]),
    )
    errors = rrb.Vertical(
        *[
            rrb.TimeSeriesView(origin=f"align/{q}/error_arcsec", name=f"{q} error, arcsec (+-1 sigma)")
            for q in WINDOW_QUANTITIES
        ],
        name="alignment errors",
    )
    values = rrb.Vertical(
        *[
            rrb.TimeSeriesView(origin=f"align/{q}/value_deg", name=f"{q}, deg (estimate, truth)")
            for q in WINDOW_QUANTITIES
        ],
        name="estimates vs truth",
    )
    imu = rrb.Vertical(
        rrb.TimeSeriesView(origin="imu/rate_rad_s", name="angular rate, rad/s"),
        rrb.TimeSeriesView(origin="imu/specific_force_m_s2", name="specific force, m/s^2"),
        rrb.TimeSeriesView(origin="truth/energy_j", name="truth: disturbance kinetic energy, J"),
        rrb.TimeSeriesView(
            origin="/",
            contents=["truth/still", "truth/disturbed", "align/window/accepted"],
            name="still (truth), disturbed (truth), accepted (detector): 0/1",
        ),
        name="IMU",
    )
    tabs = [errors, values] if alignment else []
    if detectors:
        tabs.insert(
            0,
            rrb.Vertical(
                *[
                    rrb.TimeSeriesView(
                        origin=f"detect/{n}/log10", name=f"{n.upper()}: log10 statistic, log10 threshold"
                    )
                    for n in detectors
                ],
                rrb.TimeSeriesView(
                    origin="/",
                    contents=["truth/still", *[f"detect/{n}/still" for n in detectors]],
                    name="still: truth and each detector's decision, 0/1",
                ),
                name="stillness detectors",
            ),
        )
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(scene, rrb.TextLogView(origin=EVENTS_ENTITY, name="events"), row_shares=[3, 1]),
            rrb.Tabs(*tabs, imu, rrb.TextDocumentView(origin="meta", name="scenario"), active_tab=0),
            column_shares=[1, 1],
        ),
        collapse_panels=False,
    )


# ---------------------------------------------------------------------------- growing window
@dataclass
class WindowEstimates:
    """Growing-window estimates at a set of window ends.

    Attributes
    ----------
    t : (m,) float
        Sim time of each window end, s.
    estimate, truth, sigma : dict of (m,) float
        Keyed by :data:`WINDOW_QUANTITIES`, rad: the vehicle (chassis) angles and latitude estimated
        on the window, the truth averaged over the window (the chassis attitude; the site's
        latitude), and the predicted 1-sigma (zeros without an error spec, as in ``ins-testbed align``).
    dcm_ns : (m, 3, 3) float
        Estimated IMU-to-ENU DCMs (rows east, north, up in IMU coordinates).
    """

    t: np.ndarray
    estimate: dict
    truth: dict
    sigma: dict
    dcm_ns: np.ndarray


class WindowTracker:
    """Coarse alignment on a growing window, fed chunk by chunk (running sums, vectorised per chunk).

    Evaluates at the window ends of :func:`align.window.window_ends` for the expected window length,
    the last one being the whole window, so its estimate is the one ``ins-testbed align`` reports.

    Parameters
    ----------
    n_expected : int
        Samples in the whole window.
    n_points : int
        Number of window ends.
    errors : align.ImuErrors or callable, optional
        Error spec for the predicted 1-sigma, or ``errors(averaging_time_s, f_mean_b, w_mean_b) ->
        ImuErrors`` for a spec that depends on the window (e.g. :func:`envs.experiment.imu_errors`
        with scale-factor terms); called once per window end.
    dcm_bs : (3, 3) array, optional
        IMU-to-chassis DCM: the estimates are reported for the chassis (identity: the IMU frame).
    lat_true_rad : float
        True latitude, rad (NaN if unknown).
    """

    def __init__(self, n_expected: int, n_points: int = 200, errors=None, dcm_bs=None, lat_true_rad=math.nan):
        self.ends = window_ends(n_expected, n_points)
        self.n_expected = int(n_expected)
        self.errors = errors
        self.dcm_bs = np.eye(3) if dcm_bs is None else np.asarray(dcm_bs, dtype=float)
        self.lat_true_rad = float(lat_true_rad)
        self.n = 0
        self._f_sum = np.zeros(3)
        self._w_sum = np.zeros(3)
        self._dcm_sum = np.zeros((3, 3))
        self._raw: list[tuple] = []

    @property
    def complete(self) -> bool:
        return self.n >= self.n_expected

    def update(self, rec: ImuRecord) -> WindowEstimates | None:
        """Add a chunk of window samples; the estimates at the window ends it contains (or None)."""
        self.accumulate(rec)
        return self.drain()

    def accumulate(self, rec: ImuRecord) -> None:
        """Add a chunk of window samples, keeping the running sums at its window ends for :meth:`drain`.

        Samples beyond the expected window length are ignored.
        """
        k = min(len(rec), self.n_expected - self.n)
        if k <= 0:
            return
        f_sum = self._f_sum + np.cumsum(rec.specific_force[:k], axis=0)
        w_sum = self._w_sum + np.cumsum(rec.rate[:k], axis=0)
        dcm_sum = self._dcm_sum + np.cumsum(frames.quat_to_dcm(rec.q_nb[:k]), axis=0)
        counts = self.n + np.arange(1, k + 1)
        self._f_sum, self._w_sum, self._dcm_sum, self.n = f_sum[-1], w_sum[-1], dcm_sum[-1], int(counts[-1])
        idx = np.nonzero(np.isin(counts, self.ends))[0]
        if idx.size:
            self._raw.append((rec.t[idx], counts[idx], f_sum[idx], w_sum[idx], dcm_sum[idx], rec.dt_out))

    def drain(self) -> WindowEstimates | None:
        """The estimates at the window ends accumulated since the last call, in one batch (or None)."""
        if not self._raw:
            return None
        raw, self._raw = self._raw, []
        t, n, f_sum, w_sum, dcm_sum = (np.concatenate([r[i] for r in raw]) for i in range(5))
        f_mean, w_mean, t_avg = f_sum / n[:, None], w_sum / n[:, None], n * raw[0][5]
        fixed = None if callable(self.errors) else self.errors
        est = coarse_align_batch(f_mean, w_mean, fixed, t_avg)
        if callable(self.errors):
            # An error spec that depends on the window (its length and mean f, w): one per window end.
            sd = [
                predicted_sigma_batch(
                    est["dcm"][i], est["latitude"][i], self.errors(t_avg[i], f_mean[i], w_mean[i]), t_avg[i]
                )
                for i in range(t.size)
            ]
            est["sigma"] = {q: np.concatenate([d[q] for d in sd]) for q in WINDOW_QUANTITIES}
        az, pitch, roll = frames.euler_from_dcm(est["dcm"] @ self.dcm_bs.T)
        # Truth: the chassis attitude averaged over the window (the nearest rotation to the mean DCM),
        # which is what a static alignment estimates, as in envs.experiment.truth_attitude.
        az_t, pitch_t, roll_t = frames.euler_from_dcm(frames.mean_dcm(dcm_sum))
        sigma = est["sigma"] or {q: np.zeros(t.size) for q in WINDOW_QUANTITIES}
        return WindowEstimates(
            t=t,
            estimate={"latitude": est["latitude"], "azimuth": az, "roll": roll, "pitch": pitch},
            truth={"latitude": np.full(t.size, self.lat_true_rad), "azimuth": az_t, "roll": roll_t, "pitch": pitch_t},
            sigma={q: np.asarray(sigma[q]) for q in WINDOW_QUANTITIES},
            dcm_ns=est["dcm"],
        )


def growing_window_estimates(
    rec: ImuRecord, n_points: int = 200, errors=None, *, dcm_bs=None, lat_true_rad: float = math.nan
) -> WindowEstimates:
    """Coarse alignment on ``n_points`` growing prefixes of a whole record (see :class:`WindowTracker`).

    ``rec`` is the alignment window only (e.g. the record :func:`envs.experiment.run_experiment`
    returns); the last point is the estimate over the whole record.
    """
    out = WindowTracker(len(rec), n_points, errors, dcm_bs, lat_true_rad).update(rec)
    assert out is not None  # the last sample is always a window end
    return out


# ---------------------------------------------------------------------------- the recorder
class RunRecorder:
    """Writes one run to a ``.rrd`` file: static metadata and scene, IMU and truth columns, estimates, events.

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` file to write (overwritten).
    application_id : str
        Rerun application id (default ``ins-testbed``).
    blueprint : rerun.blueprint.Blueprint, optional
        Default layout (:func:`default_blueprint` if None).
    flush_every_s : float
        Simulated seconds of chunks buffered by :meth:`log_chunk` before they are sent, s (default
        20).  Larger means fewer, longer columns (faster); the buffer is always sent on
        :meth:`flush` and :meth:`close`, so an interrupted run loses nothing it simulated.

    Use as a context manager: leaving the block (normally, by an exception or Ctrl-C) sends what is
    buffered and closes the file with its footer, so it stays readable.
    """

    def __init__(
        self,
        path,
        *,
        application_id: str = "ins-testbed",
        blueprint: rrb.Blueprint | None = None,
        flush_every_s: float = 20.0,
    ):
        self.path = Path(path)
        if not math.isfinite(flush_every_s) or flush_every_s < 0:
            raise ValueError(f"flush interval {flush_every_s!r} s must be finite and >= 0")
        self.flush_every_s = float(flush_every_s)
        self._rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4(), send_properties=True)
        try:
            self._rec.save(str(self.path), default_blueprint=blueprint or default_blueprint())
        except RuntimeError as exc:  # Rerun reports I/O failures as RuntimeError
            raise OSError(f"cannot write the recording {self.path}: {exc}") from None
        self._closed = False
        self._pending: list[ImuRecord] = []
        self._pending_s = 0.0
        self._chassis_origin_n = np.zeros(3)
        self._imu_entity = IMU_ENTITY
        self._window: WindowTracker | None = None
        self._window_spec: tuple | None = None
        self._window_started = False
        self._disturbed_prev = False
        self._scheduled: list[tuple[float, str]] = []  # (sim time, text) of named events not yet reached
        self._scheduled_level = "WARN"
        self._last_t = 0.0
        self._series_logged: set[str] = set()

    # ------------------------------------------------------------------ context
    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            what = "interrupted (Ctrl-C)" if issubclass(exc_type, KeyboardInterrupt) else f"stopped by an error: {exc}"
            try:
                self._flush_pending()
                self.log_events([self._last_t], [f"run {what} at sim time {self._last_t:.3f} s"], level="WARN")
            finally:
                self.close()
        else:
            self.close()

    # ------------------------------------------------------------------ static
    def log_static(self, scenario: dict, imu_name: str) -> None:
        """Scenario (JSON-ready dict), IMU preset name and the software versions as static metadata.

        Stored as the recording property :data:`PROPERTY` (``scenario_json``, ``imu``, ``version``,
        ``rerun_version``) and shown as a text document at ``meta/scenario``.
        """
        text = json.dumps(scenario, indent=2, sort_keys=True, default=float)
        version = ins_testbed.version()
        self._rec.send_property(
            PROPERTY,
            rr.AnyValues(scenario_json=text, imu=str(imu_name), version=str(version), rerun_version=rr.__version__),
        )
        self._rec.log(
            "meta/scenario",
            rr.TextDocument(
                f"# ins-testbed {version}\n\nIMU: `{imu_name}`\n\n```json\n{text}\n```\n",
                media_type=rr.MediaType.MARKDOWN,
            ),
            static=True,
        )

    def log_scene_geometry(self, model: mujoco.MjModel, imu_site: str = "imu") -> None:
        """The compiled scene's geometry, static, in the entity tree of the module docstring.

        Bodies are entities (root bodies with a free joint under ``world/vehicle``, mocap roots such
        as the Earth under ``world``; their descendants nested with their static offsets), geoms are
        boxes, cylinders, spheres or capsules under their body (a geom named like its body sits on
        the body's entity).  Free-joint roots get their rest pose at sim time 0; their poses over
        time come from :meth:`log_record`.
        """
        paths = _body_paths(model)
        drawn = _bodies_drawn(model, imu_site)
        for b in range(1, model.nbody):
            if model.body_parentid[b] != 0 and b in drawn:
                self._rec.log(
                    paths[b],
                    rr.Transform3D(
                        translation=model.body_pos[b], quaternion=frames.quat_wxyz_to_xyzw(model.body_quat[b])
                    ),
                    static=True,
                )
        for b, q_adr in _free_roots(model):
            pose = model.qpos0[q_adr : q_adr + 7]
            if paths[b] == CHASSIS_ENTITY:
                self._chassis_origin_n = pose[:3].copy()
            self._rec.send_columns(
                paths[b],
                [rr.TimeColumn(TIMELINE, duration=[0.0])],
                rr.Transform3D.columns(translation=pose[None, :3], quaternion=frames.quat_wxyz_to_xyzw(pose[None, 3:])),
            )
        for g in range(model.ngeom):
            b = int(model.geom_bodyid[g])
            name = model.geom(g).name or f"geom_{g}"
            entity = paths[b] if name == model.body(b).name else f"{paths[b]}/{name}"
            arch = _geom_archetype(model, g)
            if arch is not None:
                self._rec.log(entity, arch, static=True)

        s = model.site(imu_site)
        b = int(s.bodyid[0])
        imu_entity = self._imu_entity = f"{paths[b]}/imu"
        self._rec.log(
            imu_entity, rr.Transform3D(translation=s.pos, quaternion=frames.quat_wxyz_to_xyzw(s.quat)), static=True
        )
        self._rec.log(
            f"{imu_entity}/axes",
            rr.Arrows3D(vectors=_AXES_LEN_M * np.eye(3), colors=_AXIS_COLORS, labels=["x", "y", "z"], radii=0.012),
            static=True,
        )
        self._rec.log(
            f"{imu_entity}/estimate",
            rr.Arrows3D.from_fields(colors=[_EST_COLOR, _EST_COLOR], labels=["north (est.)", "up (est.)"], radii=0.02),
            static=True,
        )
        # The IMU's rest position in the Earth (ENU) frame, for the true directions.
        d = mujoco.MjData(model)
        mujoco.mj_kinematics(model, d)
        ref = _earth_body(model)
        p_n = d.xmat[ref].reshape(3, 3).T @ (d.site_xpos[s.id] - d.xpos[ref])
        self._rec.log(
            f"{paths[ref]}/truth_directions",
            rr.Arrows3D(
                origins=[p_n, p_n],
                vectors=[[0.0, _DIR_LEN_M, 0.0], [0.0, 0.0, _DIR_LEN_M]],
                colors=[_TRUE_COLOR, _TRUE_COLOR],
                labels=["north (true)", "up (true)"],
                radii=0.015,
            ),
            static=True,
        )
        self._rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    # ------------------------------------------------------------------ columns
    def log_record(self, rec: ImuRecord) -> None:
        """IMU output and truth of a record as whole columns on ``sim_time`` (no buffering).

        Rates (rad/s), specific force (m/s^2), increments (rad, m/s), saturation (0/1), the chassis
        pose (``Transform3D`` columns: translation = rest origin + ``pos_n``, m; quaternion from
        ``q_nb`` through :func:`models.frames.quat_wxyz_to_xyzw`) and every ``extras`` array.
        """
        if len(rec) == 0:
            return
        idx = [rr.TimeColumn(TIMELINE, duration=rec.t)]
        send = self._rec.send_columns
        for entity, values, names in (
            ("imu/rate_rad_s", rec.rate, "xyz"),
            ("imu/specific_force_m_s2", rec.specific_force, "xyz"),
            ("imu/dtheta_rad", rec.dtheta, "xyz"),
            ("imu/dvel_m_s", rec.dvel, "xyz"),
            ("imu/saturated", rec.saturated.astype(float), None),
        ):
            self._series(entity, names)
            send(entity, idx, rr.Scalars.columns(scalars=values))
        send(
            CHASSIS_ENTITY,
            idx,
            rr.Transform3D.columns(
                translation=rec.pos_n + self._chassis_origin_n, quaternion=frames.quat_wxyz_to_xyzw(rec.q_nb)
            ),
        )
        for key, values in rec.extras.items():
            v = np.asarray(values)
            if v.dtype.kind in "biuf" and len(v) == len(rec):
                entity = f"truth/{key}"
                self._series(entity, None)
                send(entity, idx, rr.Scalars.columns(scalars=v.astype(float)))
        self._last_t = max(self._last_t, float(rec.t[-1]))

    def log_estimates(self, t, estimates: dict, truth: dict, sigma: dict | None = None, dcm_ns=None) -> None:
        """Growing-window estimates against the truth, whole columns.

        Parameters
        ----------
        t : (m,) float
            Sim time of each window end, s.
        estimates, truth : dict of (m,) float (truth may be scalars)
            Keyed by quantity (``latitude, azimuth, roll, pitch``), rad.
        sigma : dict of (m,) float, optional
            Predicted 1-sigma, rad (zeros if None).
        dcm_ns : (m, 3, 3) float, optional
            Estimated IMU-to-ENU DCMs: logged as the estimated north and up arrows in the IMU frame.

        Logged per quantity ``q``: ``align/q/value_deg`` = (estimate, truth) in deg (azimuth in
        [0, 360) for the truth and unwrapped next to it for the estimate) and
        ``align/q/error_arcsec`` = (estimate - truth, +sigma, -sigma) in arcsec.
        """
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        for q, est in estimates.items():
            est = np.broadcast_to(np.asarray(est, dtype=float), t.shape)
            tru = np.broadcast_to(np.asarray(truth[q], dtype=float), t.shape)
            err = wrap_pi(est - tru)
            sd = np.zeros_like(t) if sigma is None else np.broadcast_to(np.asarray(sigma[q], dtype=float), t.shape)
            tru_deg = np.degrees(tru) % 360.0 if q == "azimuth" else np.degrees(tru)
            self._series(f"align/{q}/value_deg", ["estimate", "truth"], [_EST_COLOR, _TRUE_COLOR])
            self._rec.send_columns(
                f"align/{q}/value_deg",
                idx,
                rr.Scalars.columns(scalars=np.stack([tru_deg + np.degrees(err), tru_deg], axis=1)),
            )
            self._series(
                f"align/{q}/error_arcsec",
                ["estimate - truth", "+1 sigma", "-1 sigma"],
                [_EST_COLOR, _SIGMA_COLOR, _SIGMA_COLOR],
            )
            e = err * ARCSEC_PER_RAD
            s = sd * ARCSEC_PER_RAD
            self._rec.send_columns(
                f"align/{q}/error_arcsec", idx, rr.Scalars.columns(scalars=np.stack([e, s, -s], axis=1))
            )
        if dcm_ns is not None:
            dcm = np.asarray(dcm_ns, dtype=float)
            vec = _DIR_LEN_M * dcm[:, 1:3, :].reshape(-1, 3)  # rows north, up of each DCM, IMU coordinates
            self._rec.send_columns(
                f"{self._imu_entity}/estimate", idx, rr.Arrows3D.columns(vectors=vec).partition(np.full(len(t), 2))
            )

    def log_events(self, times, texts, level: str = "INFO") -> None:
        """Text events at sim times ``times`` (s) on the ``events`` entity; ``level`` one or per event."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        texts = [str(x) for x in ([texts] if isinstance(texts, str) else texts)]
        if len(texts) != len(times):
            raise ValueError(f"{len(texts)} event texts for {len(times)} event times")
        if not texts:
            return
        levels = [level] * len(texts) if isinstance(level, str) else list(level)
        self._rec.send_columns(
            EVENTS_ENTITY, [rr.TimeColumn(TIMELINE, duration=times)], rr.TextLog.columns(text=texts, level=levels)
        )

    def log_accepted(self, t, accepted, method: str) -> None:
        """A stillness detector's decisions per sample (sim times ``t``, s; bool) as ``align/window/accepted``."""
        accepted = np.asarray(accepted, dtype=bool)
        self._series("align/window/accepted", [f"accepted by {method}"])
        self._rec.send_columns(
            "align/window/accepted",
            [rr.TimeColumn(TIMELINE, duration=np.asarray(t, float))],
            rr.Scalars.columns(scalars=accepted.astype(float)),
        )
        self.log_events(
            [float(np.asarray(t)[-1])], [f"window {method!r} accepted {int(accepted.sum())} of {accepted.size} samples"]
        )

    def log_detectors(self, t, scores: dict) -> None:
        """Stillness detectors' statistics, thresholds and decisions per sample, and their scores.

        Parameters
        ----------
        t : (n,) float
            Sim times of the scored samples, s.
        scores : dict
            :func:`envs.detect.score_detectors`'s result: per detector name ``statistic`` (n,),
            ``threshold``, ``still`` (n,) bool and the score fields of :data:`DETECTOR_SCORE_KEYS`.

        Logged per detector: ``detect/<name>/statistic``, ``/threshold``, ``/still`` (0/1) and
        ``/log10`` as whole columns, ``/score`` static, and one event with its score at the last time.
        """
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        send = self._rec.send_columns
        texts = []
        for name, s in scores.items():
            stat = np.asarray(s["statistic"], dtype=float)
            gamma = float(s["threshold"])
            if stat.shape != t.shape:
                raise ValueError(f"detector {name!r}: statistic of shape {stat.shape} for {t.size} sample times")
            base = f"detect/{name}"
            self._series(f"{base}/statistic", [f"{name} statistic"])
            send(f"{base}/statistic", idx, rr.Scalars.columns(scalars=stat))
            self._series(f"{base}/threshold", [f"{name} threshold"], [_THRESHOLD_COLOR])
            send(f"{base}/threshold", idx, rr.Scalars.columns(scalars=np.full(t.size, gamma)))
            self._series(f"{base}/still", [f"{name} declares still"])
            send(f"{base}/still", idx, rr.Scalars.columns(scalars=np.asarray(s["still"], dtype=bool).astype(float)))
            with np.errstate(divide="ignore", invalid="ignore"):
                # Non-positive or infinite values have no place on a log axis: gaps (NaN).
                log_stat = np.where(np.isfinite(stat) & (stat > 0), np.log10(stat), np.nan)
            log_gamma = math.log10(gamma) if math.isfinite(gamma) and gamma > 0 else math.nan
            self._series(f"{base}/log10", ["log10 statistic", "log10 threshold"], [_TRUE_COLOR, _THRESHOLD_COLOR])
            send(
                f"{base}/log10",
                idx,
                rr.Scalars.columns(scalars=np.stack([log_stat, np.full(t.size, log_gamma)], axis=1)),
            )
            values = {k: _plain(s[k]) for k in DETECTOR_SCORE_KEYS if k in s}
            self._rec.log(f"{base}/score", rr.AnyValues(**values), static=True)
            texts.append(
                f"detector {name}: threshold {gamma:.4g}, precision {_fmt(s.get('precision'), '.3f')}, "
                f"recall {_fmt(s.get('recall'), '.3f')}, "
                f"latency {_fmt(s.get('latency_mean_s'), '.2f')} s mean, "
                f"missed {s.get('n_missed', '?')}/{s.get('n_transitions', '?')}"
            )
        self.log_events(np.full(len(texts), t[-1]), texts)

    def log_final(self, result: dict, t_s: float | None = None) -> None:
        """Final result of ``ins-testbed align`` (its ``--json`` object): static ``align/final`` values, an event."""
        values = {}
        for part in ("estimate", "truth", "error", "predicted_sigma"):  # keys carry their units (_deg, _arcsec)
            for key, v in result.get(part, {}).items():
                values[f"{part}_{key}"] = float(v)
        for key, v in result.get("window", {}).items():
            values[f"window_{key}"] = v
        self._rec.log("align/final", rr.AnyValues(**values), static=True)
        err = result.get("error", {})
        text = "final errors: " + ", ".join(f'{k.removesuffix("_arcsec")} {v:+.3f}"' for k, v in err.items())
        self.log_events([self._last_t if t_s is None else t_s], [text])

    # ------------------------------------------------------------------ streaming
    def start_window(
        self,
        t_start_s: float,
        duration_s: float,
        *,
        errors=None,
        dcm_bs=None,
        lat_true_rad: float = math.nan,
        n_points: int = 200,
        estimates: bool = True,
    ) -> None:
        """Declare the alignment window: samples after ``t_start_s`` (s) for ``duration_s`` (s).

        :meth:`log_chunk` then logs the window's start and end events and, with ``estimates``, the
        growing-window estimates on all its samples (:class:`WindowTracker`; errors, mounting and
        truth latitude as there).  Both times are rounded to whole output intervals as
        :meth:`envs.sim.ParkedVehicle.stream` does.
        """
        self._window_spec = (
            float(t_start_s),
            float(duration_s),
            errors,
            dcm_bs,
            lat_true_rad,
            int(n_points),
            bool(estimates),
        )

    def schedule_events(self, events, level: str = "WARN") -> None:
        """A scenario's named events, logged by :meth:`log_chunk` as the stream reaches them.

        ``events`` are (start_s, end_s, text) tuples as :meth:`envs.scenarios.Scenario.events` gives
        them (sim times, s; an infinite or missing end lasts to the end of the run): each becomes
        ``"<text>: starts"`` at its start and ``"<text>: ends"`` at its end.
        """
        out = []
        for start, end, text in events:
            last = end is None or not math.isfinite(end)
            if start is not None and math.isfinite(start):
                out.append((float(start), f"{text}: starts" + (" (lasts to the end of the run)" if last else "")))
            if not last:
                out.append((float(end), f"{text}: ends"))
        self._scheduled = sorted(self._scheduled + out, key=lambda e: e[0])
        self._scheduled_level = level

    def log_chunk(self, chunk: ImuRecord) -> None:
        """Log one streamed chunk (buffered; see ``flush_every_s``), with its window estimates and events."""
        if len(chunk) == 0:
            return
        self._pending.append(chunk)
        self._pending_s += len(chunk) * chunk.dt_out
        self._last_t = max(self._last_t, float(chunk.t[-1]))
        if self._scheduled and self._scheduled[0][0] <= self._last_t + 1e-9:
            k = next((i for i, e in enumerate(self._scheduled) if e[0] > self._last_t + 1e-9), len(self._scheduled))
            due, self._scheduled = self._scheduled[:k], self._scheduled[k:]
            self.log_events([e[0] for e in due], [e[1] for e in due], level=self._scheduled_level)
        self._disturbance_events(chunk)
        if self._window_spec is not None:
            self._update_window(chunk)
        if self._pending_s >= self.flush_every_s:
            self._flush_pending()

    def _update_window(self, chunk: ImuRecord) -> None:
        t0, dur, errors, dcm_bs, lat, n_points, estimates = self._window_spec
        dt = chunk.dt_out
        t_start = round(t0 / dt) * dt
        if self._window is None:
            self._window = WindowTracker(max(1, int(round(dur / dt))), n_points, errors, dcm_bs, lat)
        in_window = chunk.t > t_start + 0.5 * dt
        if not in_window.any() or self._window.complete:
            return
        if not self._window_started:
            self._window_started = True
            self.log_events([t_start], [f"alignment window starts (settling ends) at {t_start:.3f} s"])
        part = chunk if in_window.all() else chunk.slice(in_window)
        last = min(len(part), self._window.n_expected - self._window.n) - 1
        self._window.accumulate(part)  # evaluated in one batch per flush
        if self._window.complete:
            t_end = float(part.t[last])
            self.log_events(
                [t_end],
                [
                    f"alignment window ends at {t_end:.3f} s: {self._window.n_expected} samples, "
                    f"{self._window.n_expected * dt:g} s averaged"
                ],
            )

    def _disturbance_events(self, chunk: ImuRecord) -> None:
        d = chunk.extras.get("disturbed")
        if d is None:
            return
        d = np.asarray(d, dtype=bool)
        change = np.nonzero(np.diff(np.concatenate([[self._disturbed_prev], d]).astype(np.int8)))[0]
        self._disturbed_prev = bool(d[-1])
        if change.size:
            self.log_events(
                chunk.t[change], [f"disturbed (truth) {'starts' if d[i] else 'ends'}" for i in change], level="WARN"
            )

    def _flush_pending(self) -> None:
        if self._pending:
            parts, self._pending, self._pending_s = self._pending, [], 0.0
            self.log_record(parts[0] if len(parts) == 1 else ImuRecord.concatenate(parts))
        est = self._window.drain() if self._window is not None else None
        if est is not None and self._window_spec[-1]:  # streamed estimates wanted
            self.log_estimates(est.t, est.estimate, est.truth, est.sigma, est.dcm_ns)

    def flush(self) -> None:
        """Send what :meth:`log_chunk` buffered and wait until it is written to the file."""
        if self._closed:
            return
        self._flush_pending()
        self._rec.flush()

    def close(self) -> None:
        """Flush and close the file (writing its footer); idempotent."""
        if self._closed:
            return
        try:
            self.flush()
        finally:
            self._closed = True
            self._rec.disconnect()

    # ------------------------------------------------------------------ helpers
    def _series(self, entity: str, names, colors=None) -> None:
        """Static series names (and colours) of a scalar entity, once."""
        if entity in self._series_logged:
            return
        self._series_logged.add(entity)
        if names is not None:
            self._rec.log(entity, rr.SeriesLines(names=list(names), colors=colors), static=True)


def _plain(v):
    """A score value as AnyValues takes it: a Python int or float."""
    return int(v) if isinstance(v, (bool, int, np.bool_, np.integer)) else float(v)


def _fmt(v, spec: str) -> str:
    """``format(v, spec)``, or ``n/a`` (as wide as the spec asks) for None and NaN."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        width = spec.split(".")[0]
        return format("n/a", f">{width}") if width.isdigit() else "n/a"
    return format(v, spec)


def _body_paths(model: mujoco.MjModel) -> dict[int, str]:
    paths = {0: "world"}
    for b in range(1, model.nbody):
        parent = int(model.body_parentid[b])
        name = model.body(b).name or f"body_{b}"
        if parent == 0:
            paths[b] = f"world/{name}" if model.body_mocapid[b] >= 0 else f"world/vehicle/{name}"
        else:
            paths[b] = f"{paths[parent]}/{name}"
    return paths


def _bodies_drawn(model: mujoco.MjModel, imu_site: str) -> set[int]:
    """Bodies with a geom or the IMU site in their subtree (the others, e.g. empty seats, are left out)."""
    marked = {int(b) for b in model.geom_bodyid} | {int(model.site(imu_site).bodyid[0])}
    out = set()
    for b in marked:
        while b > 0 and b not in out:
            out.add(b)
            b = int(model.body_parentid[b])
    return out


def _free_roots(model: mujoco.MjModel):
    """(body id, qpos address) of root bodies moved by a free joint."""
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE and model.body_parentid[model.jnt_bodyid[j]] == 0:
            yield int(model.jnt_bodyid[j]), int(model.jnt_qposadr[j])


def _earth_body(model: mujoco.MjModel) -> int:
    """Id of the body named ``earth`` (the ENU frame), or 0 (the world) without one."""
    for b in range(model.nbody):
        if model.body(b).name == "earth":
            return b
    return 0


def _geom_archetype(model: mujoco.MjModel, g: int):
    """A Rerun archetype for geom ``g`` in its body's frame (None for unsupported types)."""
    size = model.geom_size[g]
    color = np.clip(np.round(model.geom_rgba[g] * 255), 0, 255).astype(np.uint8)
    pose = dict(
        centers=[model.geom_pos[g]],
        quaternions=[frames.quat_wxyz_to_xyzw(model.geom_quat[g])],
        colors=[color],
        fill_mode=rr.components.FillMode.Solid,
    )
    t = model.geom_type[g]
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], **pose)
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:  # MuJoCo and Rerun cylinders both lie along local z
        return rr.Cylinders3D(lengths=[2.0 * size[1]], radii=[size[0]], **pose)
    if t == mujoco.mjtGeom.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], **pose)
    if t == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], **pose)
    if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
        # Rerun capsules start at the origin and run along +z: shift by half the length.
        centre = model.geom_pos[g] - frames.quat_to_dcm(model.geom_quat[g])[:, 2] * size[1]
        return rr.Capsules3D(
            lengths=[2.0 * size[1]],
            radii=[size[0]],
            translations=[centre],
            quaternions=pose["quaternions"],
            colors=[color],
        )
    return None


# ---------------------------------------------------------------------------- runs
def record_run(chunks: Iterable[ImuRecord], recorder: RunRecorder) -> list[ImuRecord]:
    """Log every chunk of a stream as it arrives; returns the chunks.

    Whatever ends the stream (its end, an error, Ctrl-C), what was simulated so far is sent to the
    file (:meth:`RunRecorder.flush`) before the exception propagates.
    """
    kept = []
    try:
        for chunk in chunks:
            recorder.log_chunk(chunk)
            kept.append(chunk)
    finally:
        recorder.flush()
    return kept


def window_errors(spec):
    """The error spec of each growing window for an IMU spec: ``errors(T, f_mean_b, w_mean_b)``, or None.

    The same :func:`envs.experiment.imu_errors` that ``align`` uses on the whole window, so the last
    point's 1-sigma is the reported one.
    """
    if spec is None:
        return None
    from .experiment import imu_errors

    return lambda t_avg_s, f_mean_b, w_mean_b: imu_errors(spec, t_avg_s, f_mean_b, w_mean_b)


def record_experiment(exp, path, progress=None, n_points: int = 200) -> tuple[dict, ImuRecord]:
    """Run an :class:`ins_testbed.envs.experiment.Experiment` and write its recording to ``path`` (``align --rrd``).

    Writes the static metadata, the scene geometry, the whole simulated stream with its truth
    (settling included), the growing-window estimates with their 1-sigma and truth, the window
    events, the scenario's named disturbance events and the final errors.  Interrupted (Ctrl-C) or
    failed, the file keeps what was simulated.  The run is the :class:`~ins_testbed.envs.experiment.Simulation`
    of ``exp``, the one ``align`` without ``--rrd`` simulates.

    With ``exp.window == "all"`` the growing-window estimates stream with the run.  With a stillness
    detector (``auto``, ``shoe``, ...) the samples it accepts are only known at the end: the
    estimates are then computed on the accepted samples after the run (their times are those of
    the accepted samples), and the detector's decisions are logged as ``align/window/accepted`` (0/1).

    Returns what :func:`ins_testbed.envs.experiment.run_experiment` returns.
    """
    from .experiment import Simulation, align_simulation, stillness_mask

    sim = Simulation.of(exp)
    spec = sim.vehicle.imu_spec
    errors = window_errors(spec)
    streamed = exp.window == "all"
    with RunRecorder(path) as recorder:
        recorder.log_static(exp.describe(), exp.imu)
        recorder.log_scene_geometry(sim.vehicle.model)
        recorder.schedule_events(sim.scenario.events())
        recorder.start_window(
            exp.settle,
            exp.duration,
            errors=errors,
            dcm_bs=exp.mount.dcm_bs,
            lat_true_rad=exp.site.lat_rad,
            n_points=n_points,
            estimates=streamed,
        )
        result, rec = align_simulation(sim, progress, recorder.log_chunk)
        if not streamed:
            mask = stillness_mask(rec, exp.window, spec)
            recorder.log_accepted(rec.t, mask, exp.window)
            est = growing_window_estimates(
                rec.slice(mask), n_points, errors, dcm_bs=exp.mount.dcm_bs, lat_true_rad=exp.site.lat_rad
            )
            recorder.log_estimates(est.t, est.estimate, est.truth, est.sigma, est.dcm_ns)
        recorder.log_final(result)
    return result, rec


# ---------------------------------------------------------------------------- reading back
@dataclass
class Recording:
    """A ``.rrd`` file read back with :class:`rerun.chunk.RrdReader`: record batches by entity path."""

    path: Path
    batches: dict = field(default_factory=dict)  # entity path -> list of (is_static, pyarrow.RecordBatch)

    @property
    def entity_paths(self) -> list[str]:
        return sorted(self.batches)

    def has(self, entity: str, component: str | None = None) -> bool:
        entity = _abs(entity)
        if component is None:
            return entity in self.batches
        return any(component in rb.schema.names for _, rb in self.batches.get(entity, ()))

    def static(self, entity: str, component: str):
        """The last static value of a component (a Python object; a batch of one is unwrapped)."""
        vals = [
            rb.column(component).to_pylist()[-1]
            for s, rb in self.batches.get(_abs(entity), ())
            if s and component in rb.schema.names
        ]
        if not vals:
            raise KeyError(f"{self.path}: no static {component} on {entity}")
        v = vals[-1]
        return v[0] if isinstance(v, list) and len(v) == 1 else v

    def temporal(self, entity: str, component: str, timeline: str = TIMELINE) -> tuple[np.ndarray, list]:
        """Times (s) and values of a component over ``timeline``, sorted by time.

        Values are numpy arrays for numeric components (one row per time, flattened per row),
        Python lists otherwise.
        """
        ts, vals, rbs = [], [], []
        for s, rb in self.batches.get(_abs(entity), ()):
            if s or component not in rb.schema.names or timeline not in rb.schema.names:
                continue
            ts.append(_times_s(rb, timeline))
            vals.append(_values(rb.column(component)))
            rbs.append(rb)
        if not ts:
            raise KeyError(f"{self.path}: no {component} on {entity} over {timeline}")
        t = np.concatenate(ts)
        order = np.argsort(t, kind="stable")
        if np.any(np.diff(t[order]) == 0) and all(_ROW_ID in rb.schema.names for rb in rbs):
            # Rows at the same time keep the order they were logged in (row ids grow with it).
            row = [r for rb in rbs for r in rb.column(_ROW_ID).to_pylist()]
            order = np.array(sorted(range(len(t)), key=lambda i: (t[i], row[i])), dtype=int)
        if all(isinstance(v, np.ndarray) for v in vals) and len({v.shape[1] for v in vals}) == 1:
            return t[order], np.concatenate(vals)[order]
        flat = [x for v in vals for x in (v.tolist() if isinstance(v, np.ndarray) else v)]
        return t[order], [flat[i] for i in order]

    def times(self, entity: str, timeline: str = TIMELINE) -> np.ndarray:
        """Sorted times (s) of every temporal row of an entity, without decoding its components."""
        ts = [
            _times_s(rb, timeline)
            for s, rb in self.batches.get(_abs(entity), ())
            if not s and timeline in rb.schema.names
        ]
        if not ts:
            raise KeyError(f"{self.path}: no rows on {entity} over {timeline}")
        return np.sort(np.concatenate(ts))


_ROW_ID = "rerun.controls.RowId"


def _times_s(rb, timeline: str) -> np.ndarray:
    """A duration timeline column as float seconds."""
    return rb.column(timeline).cast("int64").to_numpy(zero_copy_only=False) * 1e-9


def _values(col):
    """An Arrow component column as an (n, k) float array when numeric with k values per row, else a list."""
    import pyarrow as pa
    import pyarrow.compute as pc

    n, flat = len(col), col
    if n and (pa.types.is_list(col.type) or pa.types.is_large_list(col.type)):
        lengths = pc.list_value_length(col)
        if pc.min(lengths).as_py() != pc.max(lengths).as_py():
            return col.to_pylist()  # ragged rows: keep them as lists
    while pa.types.is_list(flat.type) or pa.types.is_large_list(flat.type) or pa.types.is_fixed_size_list(flat.type):
        flat = flat.flatten()
    if (
        n
        and col.null_count == 0
        and (pa.types.is_floating(flat.type) or pa.types.is_integer(flat.type))
        and len(flat) % n == 0
    ):
        return flat.to_numpy(zero_copy_only=False).astype(float).reshape(n, -1)
    return [v[0] if isinstance(v, list) and len(v) == 1 else v for v in col.to_pylist()]


def _abs(entity: str) -> str:
    return entity if entity.startswith("/") else "/" + entity


def load_recording(path, entities: Sequence[str] | None = None) -> Recording:
    """Read a ``.rrd`` file with Rerun's reader (``rerun.chunk.RrdReader``), optionally only some entities.

    Parameters
    ----------
    path : str or Path
        The recording.
    entities : sequence of str, optional
        Rerun entity-path filter expressions (e.g. ``"/align/**"``); everything if None.

    Raises
    ------
    ValueError
        The file does not exist or is not a readable Rerun recording.
    """
    from rerun.chunk import RrdReader

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"recording {str(p)!r} does not exist or is not a file")
    try:
        with warnings.catch_warnings():
            # A file without a footer (a writer killed hard) is still read by a whole-file scan.
            warnings.filterwarnings("ignore", message=".*no footer.*")
            stream = RrdReader(p).stream()
            if entities is not None:
                stream = stream.filter(content=list(entities))
            chunks = stream.to_chunks()
    except (RuntimeError, ValueError, OSError) as exc:
        raise ValueError(f"{str(p)!r} is not a readable Rerun recording (.rrd): {exc}") from None
    out = Recording(p)
    for c in chunks:
        out.batches.setdefault(c.entity_path, []).append((c.is_static, c.to_record_batch()))
    return out


# ---------------------------------------------------------------------------- summary
#: Entities :func:`summarize` reads (the IMU columns themselves are not decoded, only their times).
_SUMMARY_ENTITIES = (
    "/__properties/**",
    "/events",
    "/align/final",
    "/imu/rate_rad_s",
    *(f"/detect/{n}/score" for n in DETECTORS),
)


def summarize(path) -> dict:
    """The facts ``ins-testbed review`` prints, read back from a recording.

    Returns
    -------
    dict
        ``path``, ``version``, ``rerun_version``, ``imu``, ``scenario`` (dict or None), ``samples``
        and ``t_first_s``/``t_last_s`` (s) of the IMU stream, ``final`` (the ``align/final``
        values, possibly empty), ``detectors`` (``{name: detect/<name>/score values}``, possibly
        empty) and ``events`` (list of (t_s, level, text)).

    Raises
    ------
    ValueError
        Not a readable Rerun recording, or one without ins-testbed content.
    """
    r = load_recording(path, _SUMMARY_ENTITIES)
    prop = "/__properties/" + PROPERTY
    if not r.has(prop) and not r.has("/imu/rate_rad_s"):
        raise ValueError(
            f"{str(r.path)!r} is a Rerun recording but not one written by ins-testbed "
            f"(no {prop} property and no /imu/rate_rad_s)"
        )
    out = {
        "path": str(r.path),
        "version": None,
        "rerun_version": None,
        "imu": None,
        "scenario": None,
        "samples": 0,
        "t_first_s": math.nan,
        "t_last_s": math.nan,
        "final": {},
        "detectors": {},
        "events": [],
    }
    if r.has(prop):
        out["version"] = r.static(prop, "version")
        out["rerun_version"] = r.static(prop, "rerun_version") if r.has(prop, "rerun_version") else None
        out["imu"] = r.static(prop, "imu")
        out["scenario"] = json.loads(r.static(prop, "scenario_json"))
    if r.has("/imu/rate_rad_s"):
        t = r.times("/imu/rate_rad_s")
        out.update(samples=int(t.size), t_first_s=float(t[0]), t_last_s=float(t[-1]))
    if r.has("/align/final"):
        rb = [b for s, b in r.batches["/align/final"] if s][-1]
        out["final"] = {
            name: r.static("/align/final", name)
            for name in rb.schema.names
            if ":" not in name and not name.startswith("rerun.")
        }
    for n in DETECTORS:
        entity = f"/detect/{n}/score"
        if r.has(entity):
            rb = [b for st, b in r.batches[entity] if st][-1]
            out["detectors"][n] = {
                k: r.static(entity, k) for k in rb.schema.names if ":" not in k and not k.startswith("rerun.")
            }
    if r.has(EVENTS_ENTITY, "TextLog:text"):
        t, text = r.temporal(EVENTS_ENTITY, "TextLog:text")
        _, level = (
            r.temporal(EVENTS_ENTITY, "TextLog:level")
            if r.has(EVENTS_ENTITY, "TextLog:level")
            else (t, ["INFO"] * len(text))
        )
        out["events"] = [(float(a), str(b), str(c)) for a, b, c in zip(t, level, text)]
    return out


def format_summary(s: dict) -> str:
    """Human-readable text of :func:`summarize`."""
    lines = [f"recording {s['path']}: ins-testbed {s['version'] or '?'} (Rerun {s['rerun_version'] or '?'})"]
    sc = s["scenario"]
    if sc and sc.get("command") == "detect":
        site = sc.get("site", {})
        lines.append(
            f"detect run: scenario {sc.get('scenario', '?')}, lat {site.get('lat_deg', float('nan')):g} deg, vehicle "
            f"azimuth {site.get('azimuth_deg', float('nan')):g} deg; IMU {s['imu']}; "
            f"{sc.get('duration', float('nan')):g} s scored after {sc.get('settle', float('nan')):g} s settling, "
            f"seed {sc.get('seed', '?')}; detector window {sc.get('window_s', float('nan')):g} s, false-alarm p "
            f"{sc.get('false_alarm_p', float('nan')):g}"
        )
    elif sc:
        site = sc.get("site", {})
        lines.append(
            f"scenario: lat {site.get('lat_deg', float('nan')):g} deg, lon {site.get('lon_deg', float('nan')):g} deg, "
            f"vehicle azimuth {site.get('azimuth_deg', float('nan')):g} deg, slope "
            f"{site.get('slope_pitch_deg', 0):g}/{site.get('slope_roll_deg', 0):g} deg; IMU {s['imu']}; "
            f"{sc.get('duration', float('nan')):g} s averaged after {sc.get('settle', float('nan')):g} s settling, "
            f"seed {sc.get('seed', '?')}; disturbances {sc.get('scenario', 'calm')}, window {sc.get('window', 'all')}"
        )
    if s["samples"]:
        dt = (s["t_last_s"] - s["t_first_s"]) / max(1, s["samples"] - 1)
        lines.append(
            f"IMU stream: {s['samples']} samples, sim time {s['t_first_s']:.3f} .. {s['t_last_s']:.3f} s"
            + (f" ({1 / dt:g} Hz)" if s["samples"] > 1 and dt > 0 else "")
        )
    else:
        lines.append("IMU stream: no samples")
    fin = s["final"]
    if "window_samples" in fin:
        frac = 100 * fin.get("window_accepted_fraction", 1.0)
        lines.append(
            f"aligned on {fin['window_samples']:g} samples ({frac:.1f}% accepted by window "
            f"{fin.get('window_method', '?')})"
        )
    if fin:
        lines += [
            "",
            f"{'':10s} {'truth [deg]':>15s} {'estimate [deg]':>15s} {'error [arcsec]':>15s} {'1-sigma [arcsec]':>17s}",
        ]
        for q in ("latitude", "longitude", "azimuth", "roll", "pitch"):
            if f"error_{q}_arcsec" in fin:
                g = lambda key: fin.get(key, math.nan)  # noqa: E731
                lines.append(
                    f"{q:10s} {g(f'truth_{q}_deg'):15.7f} {g(f'estimate_{q}_deg'):15.7f} "
                    f"{g(f'error_{q}_arcsec'):15.4f} {g(f'predicted_sigma_{q}_arcsec'):17.4f}"
                )
    elif not (sc and sc.get("command") == "detect"):
        lines.append("final errors: none recorded (the run did not finish)")
    det = s.get("detectors") or {}
    if det:
        lines += [
            "",
            f"{'detector':9s} {'threshold':>10s} {'precision':>10s} {'recall':>8s} {'f1':>7s} "
            f"{'latency mean [s]':>17s} {'missed':>7s}",
        ]
        for n, d in det.items():
            lines.append(
                f"{n:9s} {_fmt(d.get('threshold'), '10.3g')} {_fmt(d.get('precision'), '10.3f')} "
                f"{_fmt(d.get('recall'), '8.3f')} {_fmt(d.get('f1'), '7.3f')} "
                f"{_fmt(d.get('latency_mean_s'), '17.2f')} {d.get('n_missed', '?')!s:>4s}/"
                f"{d.get('n_transitions', '?')}"
            )
    elif sc and sc.get("command") == "detect":
        lines.append("detector scores: none recorded (the run did not finish)")
    lines.append("")
    lines.append(f"events ({len(s['events'])}):")
    lines += [f"  {t:10.3f} s  {level:5s} {text}" for t, level, text in s["events"]]
    return "\n".join(lines)
