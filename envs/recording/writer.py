"""The writer of a run's recording: :class:`RunRecorder`, one ``.rrd`` file per run.

:class:`RunRecorder` writes through its own :class:`rerun.RecordingStream` (never the global one)
with the application id and default blueprint of its kind of recording (``align``, ``detect``,
``montecarlo``, ``align-timing``), on the timeline ``sim_time`` (simulated seconds from the start of
the run, settling included).  Data go in as whole columns with ``send_columns``: the chunks a
:class:`ins_testbed.envs.sim.ParkedVehicle` streams, the events and a gym agent's steps are buffered
for ``flush_every_s`` simulated seconds and then sent as one column per entity, so an hour of 200 Hz
data costs a few hundred calls; on close the file is compacted (Rerun's own chunk optimiser).

The same writer serves the gymnasium environment as its render mode: :meth:`RunRecorder.start_episode`,
:meth:`RunRecorder.log_chunk` per simulated chunk, :meth:`RunRecorder.log_agent_step` per step (the
action, reward terms and observation as scalars) and :meth:`RunRecorder.log_episode_end`.

The scenario's named events (:meth:`ins_testbed.envs.scenarios.Scenario.events`, e.g. ``door fl
slam, 37.5 N s``) are handed to :meth:`RunRecorder.schedule_events` before the run and written as
the stream reaches them, so an interrupted run's file holds only the events of the time it simulated.
"""

from __future__ import annotations

import json
import math
import os
import uuid
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

import ins_testbed
from ins_testbed.align.window import WindowEstimates, WindowTracker, growing_window_estimates
from ins_testbed.models import frames
from ins_testbed.models.units import ARCSEC_PER_RAD, DEG_PER_H, wrap_pi

from ..detect import SCORE_KEYS
from ..report.review import format_or_na
from ..signals import Terminated
from ..sim import ImuRecord
from .blueprint import default_blueprint
from .documents import episode_markdown, result_markdown, scenario_markdown
from .entities import (
    ACTION_STATES,
    APPLICATION_IDS,
    AXIS_COLORS,
    CHASSIS_ENTITY,
    DIR_LEN_M,
    ENERGY_FLOOR_J,
    EST_COLOR,
    EVENTS_ENTITY,
    FLAG_STATES,
    FORCE_ENTITY,
    IMU_ENTITY,
    METHOD_COLORS,
    PROPERTY,
    RATE_ENTITY,
    RESULT_DOC,
    SCENARIO_DOC,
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
    kind : str, optional
        The kind of recording: ``align``, ``detect``, ``montecarlo`` or ``align-timing`` (a gym
        episode).  It sets the application id (``ins-testbed-<kind>``: the viewer keeps one active
        blueprint per application id) and the default blueprint.  None: the kind of ``blueprint``
        (one of :func:`default_blueprint`'s), else ``align``.
    application_id : str, optional
        Rerun application id, overriding the kind's.
    blueprint : rerun.blueprint.Blueprint, optional
        Default layout (:func:`default_blueprint` of the kind if None).
    flush_every_s : float
        Simulated seconds of chunks buffered by :meth:`log_chunk` before they are sent, s (default
        20).  Larger means fewer, longer columns (faster); the buffer is always sent on
        :meth:`flush` and :meth:`close`, so an interrupted run loses nothing it simulated.
    include_increments : bool
        Also write the IMU's raw increments (``imu/dtheta_rad``, ``imu/dvel_m_s``) and its
        saturation flag per sample (``imu/saturated``), which no view shows (default False:
        saturation is an event either way).
    compact : bool
        On a normal close, rewrite the file with Rerun's chunk optimiser (fewer, larger chunks;
        default True).  An interrupted run's file is left as written.

    Use as a context manager: leaving the block (normally, by an exception or Ctrl-C) sends what is
    buffered and closes the file with its footer, so it stays readable.
    """

    def __init__(
        self,
        path,
        *,
        kind: str | None = None,
        application_id: str | None = None,
        blueprint: rrb.Blueprint | None = None,
        flush_every_s: float = 20.0,
        include_increments: bool = False,
        compact: bool = True,
    ):
        self.path = Path(path)
        if not math.isfinite(flush_every_s) or flush_every_s < 0:
            raise ValueError(f"flush interval {flush_every_s!r} s must be finite and >= 0")
        self.kind = kind or getattr(blueprint, "kind", None) or "align"
        if self.kind not in APPLICATION_IDS:
            raise ValueError(f"recording kind {self.kind!r} is not one of {', '.join(APPLICATION_IDS)}")
        self.application_id = application_id or APPLICATION_IDS[self.kind]
        self.flush_every_s = float(flush_every_s)
        self.include_increments = bool(include_increments)
        self.compact = bool(compact)
        self._blueprint = blueprint or default_blueprint(kind=self.kind)
        self._rec = rr.RecordingStream(self.application_id, recording_id=uuid.uuid4(), send_properties=True)
        try:
            self._rec.save(str(self.path), default_blueprint=self._blueprint)
        except RuntimeError as exc:  # Rerun reports I/O failures as RuntimeError
            raise OSError(f"cannot write the recording {self.path}: {exc}") from None
        self._closed = False
        self._pending: list[ImuRecord] = []
        self._pending_s = 0.0
        self._events: list[tuple[float, str, str]] = []  # (sim time, text, level) not yet sent
        self._chassis_origin_n = np.zeros(3)
        self._imu_entity = IMU_ENTITY
        self._marker_s = np.zeros(3)  # where the estimated north starts, IMU frame, m
        self._window: WindowTracker | None = None
        self._window_spec: tuple | None = None
        self._window_started = False
        self._flags_prev: dict[str, bool] = {}  # last value of each flag whose changes are events
        self._states_prev: dict[str, int] = {}  # last state of each state lane
        self._scheduled: list[tuple[float, str]] = []  # (sim time, text) of named events not yet reached
        self._scheduled_level = "WARN"
        self._static: tuple[dict, str] | None = None  # (scenario, IMU name) for the scenario document
        self._scenario_events: list = []
        self._last_t = 0.0
        self._series_logged: set[str] = set()
        self._episode: _Episode | None = None

    # ------------------------------------------------------------------ context
    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            if issubclass(exc_type, Terminated):
                what = "terminated (SIGTERM)"
            elif issubclass(exc_type, KeyboardInterrupt):
                what = "interrupted (Ctrl-C)"
            else:
                what = f"stopped by an error: {exc}"
            try:
                self._flush_pending()
                self.log_events([self._last_t], [f"run {what} at sim time {self._last_t:.3f} s"], level="WARN")
            finally:
                self.close(compact=False)
        else:
            self.close()

    # ------------------------------------------------------------------ static
    def log_static(self, scenario: dict, imu_name: str) -> None:
        """Scenario (JSON-ready dict), IMU preset name and the software versions as static metadata.

        Stored as the recording property :data:`PROPERTY` (``scenario_json``, ``imu``, ``version``,
        ``rerun_version``, ``kind``) and shown as a Markdown document at ``meta/scenario`` (the run,
        the IMU's figures, the scenario's events handed to :meth:`schedule_events`, the JSON).
        """
        text = json.dumps(scenario, indent=2, sort_keys=True, default=float)
        self._rec.send_property(
            PROPERTY,
            rr.AnyValues(
                scenario_json=text,
                imu=str(imu_name),
                version=str(ins_testbed.version()),
                rerun_version=rr.__version__,
                kind=self.kind,
            ),
        )
        self._static = (json.loads(text), str(imu_name))
        self._log_scenario_doc()

    def _log_scenario_doc(self) -> None:
        if self._static is not None:
            doc = scenario_markdown(*self._static, self._scenario_events, str(ins_testbed.version()), self.kind)
            self._rec.log(SCENARIO_DOC, rr.TextDocument(doc, media_type=rr.MediaType.MARKDOWN), static=True)

    def log_scene_geometry(self, model: mujoco.MjModel, imu_site: str = "imu") -> None:
        """The compiled scene's geometry, static (:func:`ins_testbed.envs.recording.geometry.log_scene_geometry`).

        Free-joint roots get their rest pose at sim time 0; their poses over time come from
        :meth:`log_record`, as offsets from the chassis's rest position.
        """
        origin_n, self._imu_entity, self._marker_s = log_scene_geometry(self._rec, model, imu_site)
        if origin_n is not None:
            self._chassis_origin_n = origin_n

    # ------------------------------------------------------------------ columns
    def log_record(self, rec: ImuRecord) -> None:
        """IMU output and truth of a record as whole columns on ``sim_time`` (no buffering).

        Rates (deg/h) and specific force (m/s^2), x, y, z in fixed colours; the chassis pose
        (``Transform3D`` columns: translation = rest origin + ``pos_n``, m; quaternion from ``q_nb``
        through :func:`ins_testbed.models.frames.quat_wxyz_to_xyzw`); every numeric ``extras`` array
        as ``truth/<key>`` (the 0/1 flags also as state lanes, ``energy_j`` also as its log10);
        saturation starts and ends as events; with ``include_increments`` the increments (rad, m/s)
        and the saturation flag (0/1) per sample.
        """
        if len(rec) == 0:
            return
        t = np.asarray(rec.t, dtype=float)
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        send = self._rec.send_columns
        columns = [(RATE_ENTITY, rec.rate / DEG_PER_H), (FORCE_ENTITY, rec.specific_force)]
        if self.include_increments:
            columns += [
                ("imu/dtheta_rad", rec.dtheta),
                ("imu/dvel_m_s", rec.dvel),
                ("imu/saturated", rec.saturated.astype(float)),
            ]
        for entity, values in columns:
            xyz = values.ndim == 2
            self._series(entity, ["x", "y", "z"] if xyz else None, AXIS_COLORS if xyz else None)
            send(entity, idx, rr.Scalars.columns(scalars=values))
        self._flag_events("saturated", t, rec.saturated, "IMU saturated (an axis beyond its range)", "WARN")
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
                if key in FLAG_STATES:
                    self._flag_states(entity, t, v.astype(bool))
                if key == "energy_j":
                    self._series("truth/log10_energy_j", [f"log10 energy / J (floor {ENERGY_FLOOR_J:g} J)"])
                    log_e = np.log10(np.maximum(v.astype(float), ENERGY_FLOOR_J))
                    send("truth/log10_energy_j", idx, rr.Scalars.columns(scalars=log_e))
        self._last_t = max(self._last_t, float(t[-1]))

    def log_estimates(
        self, t, estimates: dict, truth: dict, sigma: dict | None = None, dcm_ns=None, prefix: str = "align"
    ) -> None:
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
            Estimated IMU-to-ENU DCMs: logged as the estimated north arrow in the IMU frame.

        prefix : str
            Entity path above the quantities: ``align`` (the static method's growing window), or
            ``align/<method>`` for another alignment method's (:func:`ins_testbed.envs.recording.runs`).

        Logged per quantity ``q``: ``align/q/value_deg`` = (estimate, truth) in deg (azimuth in
        [0, 360) for the truth and unwrapped next to it for the estimate) and
        ``align/q/error_arcsec`` = (estimate - truth, +sigma, -sigma) in arcsec (the band's two
        lines share one legend entry, ``+-1 sigma``).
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
            self._series(f"{prefix}/{q}/value_deg", ["estimate", "truth"], [EST_COLOR, TRUE_COLOR])
            self._rec.send_columns(
                f"{prefix}/{q}/value_deg",
                idx,
                rr.Scalars.columns(scalars=np.stack([tru_deg + np.degrees(err), tru_deg], axis=1)),
            )
            # The same name twice: the viewer's legend shows the band once.
            method = prefix.partition("/")[2]  # "" for the static method's own align/<q>
            est_color, sigma_color = METHOD_COLORS.get(method, (EST_COLOR, SIGMA_COLOR))
            label = f"{method}: " if method else ""
            self._series(
                f"{prefix}/{q}/error_arcsec",
                [f"{label}estimate - truth", f"{label}+-1 sigma", f"{label}+-1 sigma"],
                [est_color, sigma_color, sigma_color],
            )
            e = err * ARCSEC_PER_RAD
            s = sd * ARCSEC_PER_RAD
            self._rec.send_columns(
                f"{prefix}/{q}/error_arcsec", idx, rr.Scalars.columns(scalars=np.stack([e, s, -s], axis=1))
            )
        if dcm_ns is not None:
            dcm = np.asarray(dcm_ns, dtype=float)
            vec = DIR_LEN_M * dcm[:, 1, :]  # the north row of each DCM: north in IMU coordinates
            entity = f"{self._imu_entity}/estimate"
            if entity not in self._series_logged:  # its style, once, when there are estimates to draw
                self._series_logged.add(entity)
                style = rr.Arrows3D.from_fields(origins=[self._marker_s], colors=[EST_COLOR], radii=0.04)
                self._rec.log(entity, style, static=True)
            self._rec.send_columns(
                f"{self._imu_entity}/estimate", idx, rr.Arrows3D.columns(vectors=vec).partition(np.ones(len(t), int))
            )

    def log_events(self, times, texts, level: str = "INFO") -> None:
        """Text events at sim times ``times`` (s) on the ``events`` entity; ``level`` one or per event.

        Buffered and sent as one column with the next flush (and on close).
        """
        times = np.atleast_1d(np.asarray(times, dtype=float))
        texts = [str(x) for x in ([texts] if isinstance(texts, str) else texts)]
        if len(texts) != len(times):
            raise ValueError(f"{len(texts)} event texts for {len(times)} event times")
        levels = [level] * len(texts) if isinstance(level, str) else list(level)
        self._events += [(float(a), b, str(c)) for a, b, c in zip(times, texts, levels)]

    def _send_events(self) -> None:
        if self._events:
            ev, self._events = self._events, []
            self._rec.send_columns(
                EVENTS_ENTITY,
                [rr.TimeColumn(TIMELINE, duration=[e[0] for e in ev])],
                rr.TextLog.columns(text=[e[1] for e in ev], level=[e[2] for e in ev]),
            )

    def log_accepted(self, t, accepted, method: str) -> None:
        """A stillness detector's decisions per sample (sim times ``t``, s; bool) as ``align/window/accepted``
        (0/1, and a state lane)."""
        accepted = np.asarray(accepted, dtype=bool)
        t = np.asarray(t, float)
        self._series("align/window/accepted", [f"accepted by {method}"])
        self._rec.send_columns(
            "align/window/accepted",
            [rr.TimeColumn(TIMELINE, duration=t)],
            rr.Scalars.columns(scalars=accepted.astype(float)),
        )
        self._flag_states("align/window/accepted", t, accepted)
        self.log_events(
            [float(t[-1])], [f"window {method!r} accepted {int(accepted.sum())} of {accepted.size} samples"]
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

        Logged per detector: ``detect/<name>/statistic``, ``/threshold``, ``/still`` (0/1, and a
        state lane) and ``/log10`` as whole columns, ``/score`` static, and one event with its score
        at the last time.
        """
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        texts = [self._log_detector(name, s, idx, t) for name, s in scores.items()]
        self.log_events(np.full(len(texts), t[-1]), texts)

    def _log_detector(self, name: str, s: dict, idx: list, t: np.ndarray) -> str:
        """One detector's columns and static score (see :meth:`log_detectors`); the text of its event."""
        stat = np.asarray(s["statistic"], dtype=float)
        gamma = float(s["threshold"])
        if stat.shape != t.shape:
            raise ValueError(f"detector {name!r}: statistic of shape {stat.shape} for {t.size} sample times")
        base, send, n = f"detect/{name}", self._rec.send_columns, t.size
        self._series(f"{base}/statistic", [f"{name} statistic"])
        send(f"{base}/statistic", idx, rr.Scalars.columns(scalars=stat))
        self._series(f"{base}/threshold", [f"{name} threshold"], [THRESHOLD_COLOR])
        send(f"{base}/threshold", idx, rr.Scalars.columns(scalars=np.full(n, gamma)))
        still = np.asarray(s["still"], dtype=bool)
        self._series(f"{base}/still", [f"{name} declares still"])
        send(f"{base}/still", idx, rr.Scalars.columns(scalars=still.astype(float)))
        self._flag_states(f"{base}/still", t, still)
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
        """Final result of ``ins-testbed align`` (its ``--json`` object): static ``align/final`` values,
        the ``meta/result`` document and an event."""
        values = {}
        for part in ("estimate", "truth", "error", "predicted_sigma"):  # keys carry their units (_deg, _arcsec)
            for key, v in result.get(part, {}).items():
                values[f"{part}_{key}"] = float(v)
        for key, v in result.get("window", {}).items():
            values[f"window_{key}"] = v
        self._rec.log("align/final", rr.AnyValues(**values), static=True)
        doc = result_markdown(values)
        self._rec.log(RESULT_DOC, rr.TextDocument(doc, media_type=rr.MediaType.MARKDOWN), static=True)
        err = result.get("error", {})
        text = "final errors: " + ", ".join(f'{k.removesuffix("_arcsec")} {v:+.3f}"' for k, v in err.items())
        self.log_events([self._last_t if t_s is None else t_s], [text])

    # ------------------------------------------------------------------ a gym episode
    def start_episode(
        self,
        scenario: dict,
        imu_name: str,
        model: mujoco.MjModel | None = None,
        events=(),
        *,
        decision_s: float,
        env: Mapping | None = None,
        action_names: Sequence[str] = tuple(a for a, _ in ACTION_STATES),
    ) -> None:
        """Start recording a gym episode (``kind="align-timing"``): its metadata, scene and events.

        Parameters
        ----------
        scenario : dict
            The episode's run (:meth:`ins_testbed.envs.experiment.Experiment.describe`), JSON-ready.
        imu_name : str
            IMU preset or file.
        model : mujoco.MjModel, optional
            The compiled scene, for the 3D view.
        events : sequence of (start_s, end_s, text)
            The scenario's named events (:meth:`ins_testbed.envs.scenarios.Scenario.events`), logged
            as the stream reaches them (WARN, as ``align --rrd`` logs them).
        decision_s : float
            Seconds of data each step is about, s: an action's state lane covers the stretch before
            its decision.
        env : mapping, optional
            The environment's settings (``decision_s``, ``max_time_s``, ...), JSON-ready.
        action_names : sequence of str
            Name of each action index (default skip, collect, finish).
        """
        if not (math.isfinite(decision_s) and decision_s > 0):
            raise ValueError(f"decision_s {decision_s!r} must be finite and > 0")
        settings = {"decision_s": float(decision_s), **dict(env or {})}
        self.log_static({**scenario, "command": "align-timing", "env": settings}, imu_name)
        if model is not None:
            self.log_scene_geometry(model)
        self.schedule_events(events)
        self._episode = _Episode(float(decision_s), tuple(str(a) for a in action_names))
        colors = {a: c for a, c in ACTION_STATES}
        self._rec.log(
            "agent/action",
            rr.StateConfiguration(
                values=list(self._episode.action_names),
                labels=list(self._episode.action_names),
                colors=[colors.get(a, SIGMA_COLOR) for a in self._episode.action_names],
            ),
            static=True,
        )
        self._series("agent/action", ["action (" + ", ".join(f"{i} {a}" for i, a in enumerate(action_names)) + ")"])

    def log_agent_step(
        self,
        t_s: float,
        action: int,
        reward_terms: Mapping[str, float],
        obs,
        obs_names: Sequence[str],
        *,
        collected_s: float | None = None,
    ) -> None:
        """One step of the gym agent, buffered and sent as columns with the IMU stream.

        Parameters
        ----------
        t_s : float
            Sim time of the decision, s: the end of the stretch of data the agent acted on.
        action : int
            The action taken (an index into :meth:`start_episode`'s ``action_names``).
        reward_terms : mapping of str to float
            The step's reward by term (the same names every step); their sum is the step's reward.
        obs : (k,) array
            The observation the agent acted on.
        obs_names : sequence of str
            Name of each observation feature (``agent/observation/<name>``).
        collected_s : float, optional
            Averaging time collected so far, s.

        Logged: ``agent/action`` (the index, and a state lane over the stretch the action is
        about), ``agent/reward`` (each term, then ``total``), ``agent/return`` (the running sum),
        ``agent/collected_s`` and ``agent/observation/<name>``.
        """
        ep = self._episode
        if ep is None:
            raise RuntimeError("call start_episode() before log_agent_step()")
        obs = np.asarray(obs, dtype=float).ravel()
        if obs.size != len(obs_names):
            raise ValueError(f"{obs.size} observation values for {len(obs_names)} names")
        terms = tuple(str(k) for k in reward_terms)
        if ep.terms is None:
            ep.terms, ep.obs_names = terms, tuple(str(n) for n in obs_names)
        elif terms != ep.terms or tuple(obs_names) != ep.obs_names:
            raise ValueError(f"reward terms {terms} and observation names must be those of the first step {ep.terms}")
        if not 0 <= int(action) < len(ep.action_names):
            raise ValueError(f"action {action!r} is not an index of {ep.action_names}")
        reward = [float(v) for v in reward_terms.values()]
        ep.ret += sum(reward)
        ep.rows.append((float(t_s), int(action), [*reward, sum(reward)], ep.ret, collected_s, obs))
        self._last_t = max(self._last_t, float(t_s))

    def log_episode_end(self, result: Mapping) -> None:
        """The episode's outcome: static ``agent/result`` values, the ``meta/result`` document, an event.

        ``result`` holds plain values (numbers, strings, booleans), e.g. ``azimuth_error_arcsec``,
        ``terminated``, ``truncated``; ``steps``, ``return`` and ``t_s`` (the last step's time) are
        added when missing.
        """
        ep = self._episode
        values = {"steps": len(ep.rows) + ep.sent if ep else 0, "return": ep.ret if ep else 0.0}
        values["t_s"] = self._last_t
        values.update(
            {str(k): _plain(v) if isinstance(v, (bool, int, float, np.generic)) else str(v) for k, v in result.items()}
        )
        self._flush_agent()
        self._rec.log("agent/result", rr.AnyValues(**values), static=True)
        doc = episode_markdown({"steps": values["steps"], "return": values["return"], "result": values})
        self._rec.log(RESULT_DOC, rr.TextDocument(doc, media_type=rr.MediaType.MARKDOWN), static=True)
        err = values.get("azimuth_error_arcsec")
        self.log_events(
            [values["t_s"]],
            [
                f"episode ends after {values['steps']} steps: return {values['return']:+.4g}, azimuth error "
                f'{format_or_na(err, "+.3f")}"'
            ],
        )

    def _flush_agent(self) -> None:
        ep = self._episode
        if ep is None or not ep.rows:
            return
        rows, ep.rows = ep.rows, []
        ep.sent += len(rows)
        t = np.array([r[0] for r in rows])
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        send = self._rec.send_columns
        actions = np.array([r[1] for r in rows])
        send("agent/action", idx, rr.Scalars.columns(scalars=actions.astype(float)))
        self._states("agent/action", t - ep.decision_s, actions, ep.action_names)
        colors = [_TERM_COLORS[i % len(_TERM_COLORS)] for i in range(len(ep.terms))]
        self._series("agent/reward", [*ep.terms, "total"], [*colors, TRUE_COLOR])
        send("agent/reward", idx, rr.Scalars.columns(scalars=np.array([r[2] for r in rows])))
        self._series("agent/return", ["return"])
        send("agent/return", idx, rr.Scalars.columns(scalars=np.array([r[3] for r in rows])))
        collected = np.array([math.nan if r[4] is None else float(r[4]) for r in rows])
        if np.isfinite(collected).any():
            self._series("agent/collected_s", ["collected, s"])
            send("agent/collected_s", idx, rr.Scalars.columns(scalars=collected))
        obs = np.stack([r[5] for r in rows])
        for k, name in enumerate(ep.obs_names):
            self._series(f"agent/observation/{name}", [name])
            send(f"agent/observation/{name}", idx, rr.Scalars.columns(scalars=obs[:, k]))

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
        """A scenario's named events, logged by :meth:`log_chunk` as the stream reaches them, and
        listed in the scenario document.

        ``events`` are (start_s, end_s, text) tuples as :meth:`ins_testbed.envs.scenarios.Scenario.events` gives
        them (sim times, s; an infinite or missing end lasts to the end of the run): each becomes
        ``"<text>: starts"`` at its start and ``"<text>: ends"`` at its end.
        """
        events = list(events)
        out = []
        for start, end, text in events:
            last = end is None or not math.isfinite(end)
            if start is not None and math.isfinite(start):
                out.append((float(start), f"{text}: starts" + (" (lasts to the end of the run)" if last else "")))
            if not last:
                out.append((float(end), f"{text}: ends"))
        self._scheduled = sorted(self._scheduled + out, key=lambda e: e[0])
        self._scheduled_level = level
        if events:
            self._scenario_events += events
            self._log_scenario_doc()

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
        d = chunk.extras.get("disturbed")
        if d is not None:
            self._flag_events("disturbed", chunk.t, d, "disturbed (truth)", "WARN")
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

    def _flag_events(self, key: str, t, flag, what: str, level: str) -> None:
        """Events where a per-sample flag (bool, at sim times ``t``) changes: ``<what> starts|ends``."""
        f = np.asarray(flag, dtype=bool)
        change = np.nonzero(np.diff(np.concatenate([[self._flags_prev.get(key, False)], f]).astype(np.int8)))[0]
        self._flags_prev[key] = bool(f[-1])
        if change.size:
            self.log_events(np.asarray(t)[change], [f"{what} {'starts' if f[i] else 'ends'}" for i in change], level)

    def _flag_states(self, entity: str, t, flag) -> None:
        """A 0/1 flag's state lane: the labels of :data:`FLAG_STATES` (by the entity's last name)."""
        (on, on_color), (off, off_color) = FLAG_STATES[entity.rsplit("/", 1)[-1]]
        if entity not in self._states_prev:
            self._rec.log(
                entity,
                rr.StateConfiguration(values=[on, off], labels=[on, off], colors=[on_color, off_color]),
                static=True,
            )
        self._states(entity, t, np.where(np.asarray(flag, dtype=bool), 0, 1), (on, off))

    def _states(self, entity: str, t, codes, labels: Sequence[str]) -> None:
        """``StateChange`` rows where ``codes`` (indices into ``labels``) change, continuing the lane."""
        codes = np.asarray(codes, dtype=int)
        if codes.size == 0:
            return
        prev = self._states_prev.get(entity, -1)
        change = np.flatnonzero(np.diff(np.concatenate([[prev], codes])) != 0)
        self._states_prev[entity] = int(codes[-1])
        if change.size:
            self._rec.send_columns(
                entity,
                [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=float)[change])],
                rr.StateChange.columns(state=[labels[c] for c in codes[change]]),
            )

    def _flush_pending(self) -> None:
        if self._pending:
            parts, self._pending, self._pending_s = self._pending, [], 0.0
            self.log_record(parts[0] if len(parts) == 1 else ImuRecord.concatenate(parts))
        est = self._window.drain() if self._window is not None else None
        if est is not None and self._window_spec[-1]:  # streamed estimates wanted
            self._log_window_estimates(est)
        self._flush_agent()
        self._send_events()

    def flush(self) -> None:
        """Send what is buffered (chunks, events, agent steps) and wait until it is written to the file."""
        if self._closed:
            return
        self._flush_pending()
        self._rec.flush()

    def close(self, compact: bool | None = None) -> None:
        """Flush and close the file (writing its footer), then compact it (``compact``, default the
        recorder's); idempotent."""
        if self._closed:
            return
        try:
            self.flush()
        finally:
            self._closed = True
            self._rec.disconnect()
        if self.compact if compact is None else compact:
            try:
                compact_rrd(self.path, self._blueprint)
            except (OSError, RuntimeError, ValueError) as exc:  # the file as written stays, complete
                warnings.warn(f"recording {self.path} left as written (not compacted): {exc}", stacklevel=2)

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


def compact_rrd(path, blueprint: rrb.Blueprint | None = None) -> None:
    """Rewrite a closed recording through Rerun's chunk optimiser: the same rows in fewer, larger chunks.

    The application and recording ids stay; ``blueprint`` is written as the default blueprint (Rerun's
    reader gives a file's recording store, not its blueprint).  Atomic: a new file, then renamed over
    ``path``.
    """
    from rerun.chunk import OptimizationProfile, RrdReader

    path = Path(path)
    reader = RrdReader(path)
    (entry,) = reader.recordings()
    store = reader.stream().collect(optimize=OptimizationProfile.OBJECT_STORE)
    tmp = path.with_name(path.name + ".compacting")
    out = rr.RecordingStream(entry.application_id, recording_id=entry.recording_id, send_properties=False)
    try:
        try:
            out.save(str(tmp), default_blueprint=blueprint)
            out.send_chunks(store)
            out.flush()
        finally:
            out.disconnect()
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


#: Colours of a gym episode's reward terms (their total is drawn in the truth's white).
_TERM_COLORS = [EST_COLOR, [70, 130, 230], [60, 180, 75], [200, 90, 200], THRESHOLD_COLOR]


class _Episode:
    """What :class:`RunRecorder` keeps of a gym episode: settings, names, the running return and the
    steps not yet sent (t_s, action, reward terms and total, return, collected s, observation)."""

    def __init__(self, decision_s: float, action_names: tuple[str, ...]):
        self.decision_s, self.action_names = decision_s, action_names
        self.terms: tuple[str, ...] | None = None
        self.obs_names: tuple[str, ...] = ()
        self.ret = 0.0
        self.rows: list[tuple] = []
        self.sent = 0


def _plain(v):
    """A score value as AnyValues takes it: a Python int or float."""
    return int(v) if isinstance(v, (bool, int, np.bool_, np.integer)) else float(v)


def _window_arrays(rec: ImuRecord, k: int) -> tuple:
    """The first ``k`` samples of a record as :mod:`ins_testbed.align.window` takes them: ``f_b`` (k, 3)
    m/s^2 and ``w_b`` (k, 3) rad/s in the IMU frame, ``t`` (k,) s, and the truth chassis-to-ENU
    ``dcm_nb`` (k, 3, 3)."""
    return rec.specific_force[:k], rec.rate[:k], rec.t[:k], frames.quat_to_dcm(rec.q_nb[:k])
