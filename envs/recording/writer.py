"""The writer of a run's recording: :class:`RunRecorder`, one ``.rrd`` file per run.

:class:`RunRecorder` writes through its own :class:`rerun.RecordingStream` (never the global one)
with the application id and default blueprint of its kind of recording (``align``, ``detect``,
``montecarlo``, ``align-timing``), on the timeline ``sim_time`` (simulated seconds from the start of
the run, settling included).  Data go in as whole columns with ``send_columns``: the chunks a
:class:`ins_testbed.envs.testbed.sim.ParkedVehicle` streams, the events and a gym agent's steps are buffered
for ``flush_every_s`` simulated seconds (60) and then sent as one column per entity, so an hour of 200 Hz
data costs a few hundred calls and each column is a chunk of the size Rerun's optimiser makes (12,000 rows,
0.4 to 0.7 MB); the default blueprint, laid out with what was written, goes in when the file is closed,
interrupted runs included.  The file is not rewritten on close (``compact`` asks for Rerun's chunk
optimiser, :mod:`.compaction`, which holds some 35 MB more while it reads and writes).  Rerun's file
sink keeps the footer's metadata of every chunk it writes (about 2 kB a chunk) until the file is closed:
with 60 s columns about 1.3 MB an hour.  The file is written under a hidden name of its own beside
``path`` (``.NAME.PID.RANDOM.part``) and renamed onto ``path`` when it is closed, interrupted runs
included: two runs writing one path leave the last one's whole file, never an interleaving of both.  Large
temporary arrays' freed pages go back to the system after each flush (:func:`.memory.release_free_memory`).

The same writer serves the gymnasium environment as its render mode: :meth:`RunRecorder.start_episode`,
:meth:`RunRecorder.log_chunk` per simulated chunk, :meth:`RunRecorder.log_agent_step` per step (the
action, reward terms and observation as scalars) and :meth:`RunRecorder.log_episode_end`.

The scenario's named events (:meth:`ins_testbed.envs.testbed.scenarios.Scenario.events`, e.g. ``door fl
slam, 37.5 N s``) are handed to :meth:`RunRecorder.schedule_events` before the run and written as
the stream reaches them, so an interrupted run's file holds only the events of the time it simulated.

This module holds the file and its life (open, buffer, flush, close and compact, the context manager), the
static metadata and the scene; the rest of :class:`RunRecorder` comes from one mixin per kind of content:
:mod:`.columns` (IMU output, truth, estimates, the final result), :mod:`.events` (events and state
lanes), :mod:`.detectors` (stillness detectors), :mod:`.window` (the alignment window streamed) and
:mod:`.episode` (a gym episode).  :mod:`.compaction` rewrites a closed file where ``compact`` asks for it.
"""

from __future__ import annotations

import json
import math
import os
import uuid
import warnings
from pathlib import Path

import mujoco
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ins_testbed.align.window import WindowTracker
from ins_testbed.envs.recording.blueprint import default_blueprint
from ins_testbed.envs.recording.columns import ColumnsMixin
from ins_testbed.envs.recording.compaction import compact_rrd
from ins_testbed.envs.recording.detectors import DetectorsMixin
from ins_testbed.envs.recording.documents import scenario_markdown
from ins_testbed.envs.recording.entities import APPLICATION_IDS, IMU_ENTITY, PROPERTY, SCENARIO_DOC
from ins_testbed.envs.recording.episode import EpisodeMixin, EpisodeState
from ins_testbed.envs.recording.estimates import EstimatesMixin
from ins_testbed.envs.recording.events import EventsMixin
from ins_testbed.envs.recording.geometry import log_scene_geometry
from ins_testbed.envs.recording.layout import PlotLayout
from ins_testbed.envs.recording.memory import release_free_memory
from ins_testbed.envs.recording.window import WindowMixin
from ins_testbed.envs.testbed.signals import Terminated
from ins_testbed.envs.testbed.sim import ImuRecord
from ins_testbed.metadata import version

__all__ = ["RunRecorder", "compact_rrd"]


class RunRecorder(ColumnsMixin, EstimatesMixin, EventsMixin, DetectorsMixin, WindowMixin, EpisodeMixin):
    """Writes one run to a ``.rrd`` file: static metadata and scene, IMU and truth columns, estimates, events.

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` file to write (overwritten).
    kind : str, optional
        The kind of recording: ``align``, ``detect``, ``montecarlo``, ``align-timing`` (a gym
        episode) or ``align-log`` (a recorded log, :mod:`.log_run`).  It sets the application id
        (``ins-testbed-<kind>``: the viewer keeps one active blueprint per application id) and the
        default blueprint.  None: the kind of ``blueprint``
        (one of :func:`default_blueprint`'s), else ``align``.
    application_id : str, optional
        Rerun application id, overriding the kind's.
    blueprint : rerun.blueprint.Blueprint, optional
        Default layout (:func:`default_blueprint` of the kind if None), written when the file is closed.
        One of :func:`default_blueprint`'s is made again then with the units and y ranges of what was
        written (:attr:`layout`) and the method that ran (:meth:`set_method`); another is written as given.
    flush_every_s : float
        Simulated seconds of chunks buffered by :meth:`log_chunk` before they are sent, s (default
        60).  Larger means fewer, longer columns (fewer chunks: less of the footer's metadata kept while
        the file is written) but more samples held; the buffer is always sent on :meth:`flush` and
        :meth:`close`, so an interrupted run loses nothing it simulated.
    include_increments : bool
        Also write the IMU's raw increments (``imu/dtheta_rad``, ``imu/dvel_m_s``) and its
        saturation flag per sample (``imu/saturated``), which no view shows (default False:
        saturation is an event either way).
    compact : bool
        On a normal close, rewrite the file with Rerun's chunk optimiser (:func:`.compaction.compact_rrd`:
        fewer, larger chunks where the columns sent are short; default False: the 60 s columns are
        already of its size, and it holds up to some 35 MB while it reads and writes).  An interrupted
        run's file is left as written.

    Use as a context manager: leaving the block (normally, by an exception or Ctrl-C) sends what is
    buffered and the blueprint and closes the file with its footer, so it stays readable.
    """

    def __init__(
        self,
        path,
        *,
        kind: str | None = None,
        application_id: str | None = None,
        blueprint: rrb.Blueprint | None = None,
        flush_every_s: float = 60.0,
        include_increments: bool = False,
        compact: bool = False,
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
        self._part = self.path.with_name(f".{self.path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.part")
        try:
            self._rec.save(str(self._part))  # the blueprint is sent on close, laid out with what was written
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
        self._episode: EpisodeState | None = None
        self.layout = PlotLayout()  # what the blueprint made on close plots
        self._estimates_seen: dict = {}  # (method, q) -> (errors, sigmas) so far, arcsec: their y range
        self._imu_units: tuple | None = None  # (rate entity, deg/h per unit, sign of the g on z)
        self._energy_lohi = (float("inf"), float("-inf"))  # log10 energy seen, J
        self._imu_lohi: dict = {}  # entity -> (lowest, highest) value written: its y range
        self._coarse_parts: list = []  # the growing window's estimates not yet written (see window.py)
        self._coarse_north = True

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

    @property
    def stream(self) -> rr.RecordingStream:
        """The recorder's own :class:`rerun.RecordingStream` (never the global one), for content its methods do
        not write; what goes through it is in the file, in the order sent."""
        return self._rec

    @property
    def last_time_s(self) -> float:
        """The latest sim time written so far, s (the end of the run once it is simulated)."""
        return self._last_t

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
                version=str(version()),
                rerun_version=rr.__version__,
                kind=self.kind,
            ),
        )
        self._static = (json.loads(text), str(imu_name))
        self._log_scenario_doc()

    def _log_scenario_doc(self, until_s: float | None = None) -> None:
        if self._static is not None:
            doc = scenario_markdown(*self._static, self._scenario_events, str(version()), self.kind, until_s)
            self._rec.log(SCENARIO_DOC, rr.TextDocument(doc, media_type=rr.MediaType.MARKDOWN), static=True)

    def set_method(self, method: str) -> None:
        """Name the alignment method that ran: the first tabs of the blueprint written on close show its
        estimates (``align/<method>/<q>``)."""
        self.layout.method = str(method)

    def log_document(self, entity: str, markdown: str) -> None:
        """A static Markdown document at ``entity`` (e.g. ``meta/result``), shown by the run tab."""
        self._rec.log(entity, rr.TextDocument(markdown, media_type=rr.MediaType.MARKDOWN), static=True)

    def log_values(self, entity: str, values: dict) -> None:
        """Static named values at ``entity`` (``AnyValues``: numbers and strings, units in the names), e.g.
        ``align/final``."""
        self._rec.log(entity, rr.AnyValues(**values), static=True)

    def log_scene_geometry(self, model: mujoco.MjModel, imu_site: str = "imu") -> None:
        """The compiled scene's geometry, static (:func:`ins_testbed.envs.recording.geometry.log_scene_geometry`).

        Free-joint roots get their rest pose at sim time 0; their poses over time come from
        :meth:`log_record`, as offsets from the chassis's rest position.
        """
        origin_n, self._imu_entity, self._marker_s = log_scene_geometry(self._rec, model, imu_site)
        if origin_n is not None:
            self._chassis_origin_n = origin_n

    def log_chunk(self, chunk: ImuRecord) -> None:
        """Log one streamed chunk (buffered; see ``flush_every_s``), with its window estimates and events."""
        if len(chunk) == 0:
            return
        self._pending.append(chunk)
        self._pending_s += len(chunk) * chunk.dt_out
        self._last_t = max(self._last_t, float(chunk.t[-1]))
        self._log_due_events()
        d = chunk.extras.get("disturbed")
        if d is not None:
            self._flag_events("disturbed", chunk.t, d, "disturbed (truth)", "WARN")
        if self._window_spec is not None:
            self._update_window(chunk)
        if self._pending_s >= self.flush_every_s:
            self._flush_pending()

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
        release_free_memory()  # the columns just sent and encoded: their pages back to the system

    def close(self, compact: bool | None = None) -> None:
        """Flush, write the default blueprint and close the file (writing its footer), then compact it
        (``compact``, default the recorder's); idempotent."""
        if self._closed:
            return
        try:
            self._flush_pending()
            self.finish_window()
            if self._scheduled:  # events the run did not reach: the scenario document lists those it did
                self._log_scenario_doc(until_s=self._last_t)
            remade = getattr(self._blueprint, "remade", None)
            if remade is not None:  # one of default_blueprint's: laid out again with the units written
                self._blueprint = remade(self.layout)
            self._rec.send_blueprint(self._blueprint, make_active=False, make_default=True)
            self.flush()
        finally:
            self._closed = True
            self._rec.disconnect()
        if self.compact if compact is None else compact:
            try:
                compact_rrd(self._part, self._blueprint)
            except (OSError, RuntimeError, ValueError) as exc:  # the file as written stays, complete
                warnings.warn(f"recording {self.path} left as written (not compacted): {exc}", stacklevel=2)
        os.replace(self._part, self.path)  # whole, and the last writer's

    # ------------------------------------------------------------------ helpers
    def _series(self, entity: str, names, colors=None) -> None:
        """Static series names (and colours) of a scalar entity, once."""
        if entity in self._series_logged:
            return
        self._series_logged.add(entity)
        if names is not None:
            self._rec.log(entity, rr.SeriesLines(names=list(names), colors=colors), static=True)
