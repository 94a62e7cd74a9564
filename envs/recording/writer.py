"""The writer of a run's recording: :class:`RunRecorder`, one ``.rrd`` file per run.

:class:`RunRecorder` writes through its own :class:`rerun.RecordingStream` (never the global one)
with a default blueprint, on the timeline ``sim_time`` (simulated seconds from the start of the run,
settling included).  Data go in as whole columns with ``send_columns``: the chunks a
:class:`ins_testbed.envs.sim.ParkedVehicle` streams are buffered for ``flush_every_s`` simulated
seconds and then sent as one column per entity, so an hour of 200 Hz data costs a few hundred
calls.  The same writer serves a gymnasium environment as its render mode (call
:meth:`RunRecorder.log_chunk` per step chunk and :meth:`RunRecorder.log_events` for the agent's
decisions).

The scenario's named events (:meth:`ins_testbed.envs.scenarios.Scenario.events`, e.g. ``door fl
slam, 37.5 N s``) are handed to :meth:`RunRecorder.schedule_events` before the run and written as
the stream reaches them, so an interrupted run's file holds only the events of the time it simulated.
"""

from __future__ import annotations

import json
import math
import uuid
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

import ins_testbed
from ins_testbed.align.window import WindowEstimates, WindowTracker, growing_window_estimates
from ins_testbed.models import frames
from ins_testbed.models.units import ARCSEC_PER_RAD, wrap_pi

from ..detect import SCORE_KEYS
from ..report.review import format_or_na
from ..sim import ImuRecord
from .blueprint import default_blueprint
from .entities import (
    CHASSIS_ENTITY,
    DIR_LEN_M,
    EST_COLOR,
    EVENTS_ENTITY,
    IMU_ENTITY,
    PROPERTY,
    SIGMA_COLOR,
    THRESHOLD_COLOR,
    TIMELINE,
    TRUE_COLOR,
)
from .geometry import log_scene_geometry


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
        """The compiled scene's geometry, static (:func:`ins_testbed.envs.recording.geometry.log_scene_geometry`).

        Free-joint roots get their rest pose at sim time 0; their poses over time come from
        :meth:`log_record`, as offsets from the chassis's rest position.
        """
        origin_n, self._imu_entity = log_scene_geometry(self._rec, model, imu_site)
        if origin_n is not None:
            self._chassis_origin_n = origin_n

    # ------------------------------------------------------------------ columns
    def log_record(self, rec: ImuRecord) -> None:
        """IMU output and truth of a record as whole columns on ``sim_time`` (no buffering).

        Rates (rad/s), specific force (m/s^2), increments (rad, m/s), saturation (0/1), the chassis
        pose (``Transform3D`` columns: translation = rest origin + ``pos_n``, m; quaternion from
        ``q_nb`` through :func:`ins_testbed.models.frames.quat_wxyz_to_xyzw`) and every ``extras`` array.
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
            self._series(f"align/{q}/value_deg", ["estimate", "truth"], [EST_COLOR, TRUE_COLOR])
            self._rec.send_columns(
                f"align/{q}/value_deg",
                idx,
                rr.Scalars.columns(scalars=np.stack([tru_deg + np.degrees(err), tru_deg], axis=1)),
            )
            self._series(
                f"align/{q}/error_arcsec",
                ["estimate - truth", "+1 sigma", "-1 sigma"],
                [EST_COLOR, SIGMA_COLOR, SIGMA_COLOR],
            )
            e = err * ARCSEC_PER_RAD
            s = sd * ARCSEC_PER_RAD
            self._rec.send_columns(
                f"align/{q}/error_arcsec", idx, rr.Scalars.columns(scalars=np.stack([e, s, -s], axis=1))
            )
        if dcm_ns is not None:
            dcm = np.asarray(dcm_ns, dtype=float)
            vec = DIR_LEN_M * dcm[:, 1:3, :].reshape(-1, 3)  # rows north, up of each DCM, IMU coordinates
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
            :func:`ins_testbed.envs.detect.score_detectors`'s result: per detector name ``statistic`` (n,),
            ``threshold``, ``still`` (n,) bool and the score fields of :data:`ins_testbed.envs.detect.SCORE_KEYS`.

        Logged per detector: ``detect/<name>/statistic``, ``/threshold``, ``/still`` (0/1) and
        ``/log10`` as whole columns, ``/score`` static, and one event with its score at the last time.
        """
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        texts = [self._log_detector(name, s, idx, t.shape) for name, s in scores.items()]
        self.log_events(np.full(len(texts), t[-1]), texts)

    def _log_detector(self, name: str, s: dict, idx: list, shape: tuple) -> str:
        """One detector's columns and static score (see :meth:`log_detectors`); the text of its event."""
        stat = np.asarray(s["statistic"], dtype=float)
        gamma = float(s["threshold"])
        if stat.shape != shape:
            raise ValueError(f"detector {name!r}: statistic of shape {stat.shape} for {shape[0]} sample times")
        base, send, n = f"detect/{name}", self._rec.send_columns, shape[0]
        self._series(f"{base}/statistic", [f"{name} statistic"])
        send(f"{base}/statistic", idx, rr.Scalars.columns(scalars=stat))
        self._series(f"{base}/threshold", [f"{name} threshold"], [THRESHOLD_COLOR])
        send(f"{base}/threshold", idx, rr.Scalars.columns(scalars=np.full(n, gamma)))
        self._series(f"{base}/still", [f"{name} declares still"])
        send(f"{base}/still", idx, rr.Scalars.columns(scalars=np.asarray(s["still"], dtype=bool).astype(float)))
        with np.errstate(divide="ignore", invalid="ignore"):
            # Non-positive or infinite values have no place on a log axis: gaps (NaN).
            log_stat = np.where(np.isfinite(stat) & (stat > 0), np.log10(stat), np.nan)
        log_gamma = math.log10(gamma) if math.isfinite(gamma) and gamma > 0 else math.nan
        self._series(f"{base}/log10", ["log10 statistic", "log10 threshold"], [TRUE_COLOR, THRESHOLD_COLOR])
        send(f"{base}/log10", idx, rr.Scalars.columns(scalars=np.stack([log_stat, np.full(n, log_gamma)], axis=1)))
        values = {k: _plain(s[k]) for k in SCORE_KEYS if k in s}
        self._rec.log(f"{base}/score", rr.AnyValues(**values), static=True)
        return (
            f"detector {name}: threshold {gamma:.4g}, precision {format_or_na(s.get('precision'), '.3f')}, "
            f"recall {format_or_na(s.get('recall'), '.3f')}, "
            f"latency {format_or_na(s.get('latency_mean_s'), '.2f')} s mean, "
            f"missed {s.get('n_missed', '?')}/{s.get('n_transitions', '?')}"
        )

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
        growing-window estimates on all its samples (:class:`ins_testbed.align.window.WindowTracker`;
        errors, mounting and truth latitude as there); without, :meth:`log_window_estimates` logs
        them on the samples given after the run.  Both times are rounded to whole output intervals as
        :meth:`ins_testbed.envs.sim.ParkedVehicle.stream` does.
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

    def log_window_estimates(self, rec: ImuRecord) -> None:
        """Growing-window estimates on a whole record (e.g. the samples a stillness detector accepted),
        with the error spec, mounting, truth latitude and window ends of :meth:`start_window`.

        The estimates are logged at the times of the record's samples (see :meth:`log_estimates`).
        """
        if self._window_spec is None:
            raise RuntimeError("call start_window() before log_window_estimates()")
        _, _, errors, dcm_bs, lat, n_points, _ = self._window_spec
        f_b, w_b, t, dcm_nb = _window_arrays(rec, len(rec))
        est = growing_window_estimates(
            f_b, w_b, t, dcm_nb, dt_s=rec.dt_out, n_points=n_points, errors=errors, dcm_bs=dcm_bs, lat_true_rad=lat
        )
        self._log_window_estimates(est)

    def schedule_events(self, events, level: str = "WARN") -> None:
        """A scenario's named events, logged by :meth:`log_chunk` as the stream reaches them.

        ``events`` are (start_s, end_s, text) tuples as :meth:`ins_testbed.envs.scenarios.Scenario.events` gives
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
            self._window = WindowTracker(max(1, int(round(dur / dt))), dt, n_points, errors, dcm_bs, lat)
        in_window = chunk.t > t_start + 0.5 * dt
        if not in_window.any() or self._window.complete:
            return
        if not self._window_started:
            self._window_started = True
            self.log_events([t_start], [f"alignment window starts (settling ends) at {t_start:.3f} s"])
        part = chunk if in_window.all() else chunk.slice(in_window)
        last = min(len(part), self._window.remaining) - 1
        self._window.accumulate(*_window_arrays(part, self._window.remaining))  # evaluated in one batch per flush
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
            self._log_window_estimates(est)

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
    def _log_window_estimates(self, est: WindowEstimates) -> None:
        self.log_estimates(est.t, est.estimate, est.truth, est.sigma, est.dcm_ns)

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


def _window_arrays(rec: ImuRecord, k: int) -> tuple:
    """The first ``k`` samples of a record as :mod:`ins_testbed.align.window` takes them: ``f_b`` (k, 3)
    m/s^2 and ``w_b`` (k, 3) rad/s in the IMU frame, ``t`` (k,) s, and the truth chassis-to-ENU
    ``dcm_nb`` (k, 3, 3)."""
    return rec.specific_force[:k], rec.rate[:k], rec.t[:k], frames.quat_to_dcm(rec.q_nb[:k])
