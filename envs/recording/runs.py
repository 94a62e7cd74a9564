"""Whole runs recorded: an alignment experiment written to a ``.rrd`` file as it simulates.

``ins-testbed align --rrd`` and ``ins-testbed montecarlo --rrd`` record through
:func:`record_experiment`; :func:`window_errors` is the error spec its growing-window 1-sigma uses;
:func:`log_tracks` writes the sway methods' running estimates (:mod:`.sway`).
"""

from __future__ import annotations

import numpy as np

from ins_testbed.align import StillnessDetector
from ins_testbed.envs.recording.blueprint import default_blueprint
from ins_testbed.envs.recording.sway import SWAY_METHODS, RunningEstimates
from ins_testbed.envs.recording.window import window_arrays
from ins_testbed.envs.recording.writer import RunRecorder
from ins_testbed.envs.testbed.detector_setup import detector_name, detector_setup
from ins_testbed.envs.testbed.error_spec import imu_errors
from ins_testbed.envs.testbed.experiment import Simulation, align_simulation
from ins_testbed.envs.testbed.sim import ImuRecord
from ins_testbed.models import frames


def window_errors(spec):
    """The error spec of each growing window for an IMU spec: ``errors(T, f_mean_b, w_mean_b)``, or None.

    The same :func:`ins_testbed.envs.testbed.error_spec.imu_errors` that ``align`` uses on the whole window,
    so the last point's 1-sigma is the reported one.
    """
    if spec is None:
        return None
    return lambda t_avg_s, f_mean_b, w_mean_b: imu_errors(spec, t_avg_s, f_mean_b, w_mean_b)


def record_experiment(
    exp,
    path,
    progress=None,
    n_points: int = 200,
    kind: str = "align",
    run: dict | None = None,
    active_tab: int | str = 0,
) -> tuple[dict, None]:
    """Run an :class:`~ins_testbed.envs.testbed.experiment.Experiment` and write its recording to ``path``
    (``align --rrd``).

    Writes the static metadata, the scene geometry, the whole simulated stream with its truth
    (settling included), the static method's growing-window estimates with their 1-sigma and truth
    (``align/coarse/<q>``), the window events, the scenario's named disturbance events and the final
    errors.  Interrupted (Ctrl-C) or failed, the file keeps what was simulated.  The run is the
    :class:`~ins_testbed.envs.testbed.experiment.Simulation` of ``exp``, the one ``align`` without ``--rrd``
    simulates.

    Nothing keeps the record: each chunk goes to the file as it is simulated (:meth:`RunRecorder.log_chunk`,
    sent every ``flush_every_s``) and to what the estimates need of it (:class:`_WindowFeed`), so the
    memory of a recorded run does not grow with its duration but by what the methods themselves keep
    (kf's 13 numbers and the truth at each 1 s update).

    With ``exp.window == "all"`` the growing window covers the whole stream.  With a stillness detector
    (``auto``, ``shoe``, ...) the detector runs on the stream as ``align`` runs it (the same decisions),
    logged as ``align/window/accepted`` (0/1); the samples it accepts are only counted at the end, so their
    growing-window estimates are kept at evenly spaced ends of the accepted samples so far
    (:class:`ins_testbed.align.window.OpenWindowTracker`, at most ``n_points`` of them) and written after the
    run at the times of those samples, the last being the whole window's estimate.

    With an ``exp.method`` other than ``coarse`` (and ``window == "all"``) the sway methods' running
    estimates are logged too (``align/i0/<q>``, ``align/i0-nolat/<q>``, ``align/kf/<q>``,
    :class:`.sway.RunningEstimates`).  The method that ran (``result["method"]["ran"]``) is the one the first
    tabs show, the one whose estimated north the 3D scene draws, and the one the final result names.

    ``kind``: ``align``, or ``montecarlo`` for one run of a Monte Carlo, whose ``run`` (:func:`study_run`) goes
    into the scenario (``study_run``): the run tab, the documents and ``review`` say which run it is.
    ``active_tab``: the tab the viewer opens on.  Returns what
    :func:`~ins_testbed.envs.testbed.experiment.run_experiment` returns with ``keep_record=False``: the result
    and None.
    """
    sim = Simulation.of(exp)
    spec = sim.vehicle.imu_spec
    streamed = exp.window == "all"
    sway = streamed and exp.method != "coarse"
    blueprint = default_blueprint(kind=kind, methods=SWAY_METHODS if sway else (), active_tab=active_tab)
    with RunRecorder(path, kind=kind, blueprint=blueprint) as recorder:
        _start(recorder, sim, n_points, run)
        feed = _WindowFeed(recorder, exp, spec, sim.vehicle.dt_out, sway)
        result, _ = align_simulation(sim, progress, feed, keep_record=False)
        feed.finish(result["method"]["ran"])
        recorder.log_final(result)
    return result, None


def _start(recorder: RunRecorder, sim: Simulation, n_points: int, run: dict | None) -> None:
    """What :func:`record_experiment` writes before the run: the method asked (unless ``auto``), the static
    metadata, the scene, the scenario's events and the growing window of the static method."""
    exp = sim.experiment
    if exp.method != "auto":
        recorder.set_method(exp.method)
    recorder.log_static(exp.describe() | ({"study_run": run} if run else {}), exp.imu)
    recorder.log_scene_geometry(sim.vehicle.model)
    recorder.schedule_events(sim.scenario.events())
    recorder.start_window(
        exp.settle,
        exp.duration,
        errors=window_errors(sim.vehicle.imu_spec),
        dcm_bs=exp.mount.dcm_bs,
        lat_true_rad=exp.site.lat_rad,
        n_points=n_points,
        estimates=exp.window == "all",
        north=exp.method == "coarse",
    )


class _WindowFeed:
    """``record_experiment``'s ``on_chunk``: every chunk to the recorder, and the alignment window's samples
    to the sway methods' running estimates (``sway``) or to a stillness detector's window, so that the
    record itself is never kept.

    The window is the samples after ``settle`` (rounded to whole output intervals, as
    :class:`ParkedVehicle` streams it) up to ``exp.window_samples``; a detector's decisions are buffered
    for :data:`ACCEPTED_BLOCK` samples before they are sent.
    """

    #: Decisions of a detector window sent together (samples: 20 s at 200 Hz).
    ACCEPTED_BLOCK = 4000

    def __init__(self, recorder: RunRecorder, exp, spec, dt_out: float, sway: bool):
        self.recorder, self.exp, self.spec, self.dt = recorder, exp, spec, float(dt_out)
        self.t_start = round(exp.settle / self.dt) * self.dt
        self.n, self.accepted, self.t_last = 0, 0, self.t_start
        self.sway = RunningEstimates(spec, self.dt, exp.window_samples) if sway else None
        self.detector = self.open = None
        self._decisions: list = []  # (t, accepted) not yet sent
        if exp.window != "all":
            name = detector_name(exp.window)
            self.detector = StillnessDetector(name, *detector_setup(name, spec, self.dt))
            self.open = recorder.accepted_window(self.dt)

    def __call__(self, chunk: ImuRecord) -> None:
        self.recorder.log_chunk(chunk)
        in_window = chunk.t > self.t_start + 0.5 * self.dt
        k = min(int(in_window.sum()), self.exp.window_samples - self.n)
        if k <= 0:
            return
        part = chunk if k == len(chunk) else chunk.slice(np.flatnonzero(in_window)[:k])
        self.n += k
        self.t_last = float(part.t[-1])
        if self.sway is not None:
            self.sway.add(part)
        if self.detector is not None:
            keep = self.detector.update(part.specific_force, part.rate)[1]
            self.accepted += int(keep.sum())
            self._decisions.append((part.t, keep))
            if sum(len(d[0]) for d in self._decisions) >= self.ACCEPTED_BLOCK:
                self._send_decisions()
            if keep.any():
                self.open.accumulate(*window_arrays(part.slice(keep), int(keep.sum())))

    def _send_decisions(self) -> None:
        if self._decisions:
            parts, self._decisions = self._decisions, []
            t, keep = (np.concatenate([p[i] for p in parts]) for i in range(2))
            self.recorder.log_accepted(t, keep, self.exp.window, event=False)

    def finish(self, ran: str) -> None:
        """After the run: the sway methods' running estimates, a detector window's last decisions, its event
        and its growing-window estimates, and the static method's estimates written
        (:meth:`RunRecorder.finish_window`)."""
        recorder = self.recorder
        recorder.set_method(ran)
        if self.sway is not None:
            # the stream written out before and after the tracks are formed (kf's history: 0.3 kB an update
            # while its track is formed, 8 MB at 8 h): the file writer's queue is empty at their peak
            recorder.flush()
            log_tracks(recorder, self.sway.tracks(), self.exp, ran)
            recorder.flush()
        if self.detector is not None:
            self._send_decisions()
            if self.n:
                recorder.log_accepted_event(self.t_last, self.exp.window, self.accepted, self.n)
            recorder.log_accepted_window(self.open)
        recorder.finish_window(north=ran == "coarse")


def study_run(study: str, index: int, runs: int, first: int = 0, **more) -> dict:
    """Which run of a study a recording is: ``study`` (``Monte Carlo``, ``comparison``), the run's ``index``,
    the study's ``runs`` and its ``first`` run's index (runs ``first .. first + runs - 1``), and ``more``
    settings (e.g. the base ``seed``), JSON-ready."""
    if not first <= index < first + runs:
        raise ValueError(f"run {index} is not a run of this {study} (allowed: {first} to {first + runs - 1})")
    return {"study": str(study), "index": int(index), "runs": int(runs), "first": int(first), **more}


#: Quantities of a running estimate.
_QUANTITIES = ("latitude", "azimuth", "roll", "pitch")


def log_tracks(recorder: RunRecorder, tracks: dict, exp, ran: str | None = None) -> None:
    """The sway methods converging over the window: their tracks (``{method: Track}`` with their truth, of
    :class:`.sway.RunningEstimates` fed as the run streams, or :func:`.sway.running_estimates` of a whole
    record) as ``align/<method>/<q>`` for i0, i0-nolat and kf (``value_deg``, the error with its +-1 sigma
    band, its log10), q in latitude, azimuth, roll, pitch, beside the static method's ``align/coarse/<q>``;
    the one that ran (``ran``) also draws the estimated north.  Each against the truth at its epoch (the
    chassis attitude at the window end so far)."""
    for method in SWAY_METHODS:
        if method in tracks:
            _log_track(recorder, method, tracks[method], exp.mount.dcm_bs, exp.site.lat_rad, method == ran)


def _log_track(recorder: RunRecorder, method: str, track, dcm_bs, lat_true: float, north: bool):
    """One method's running estimates against the truth at their window ends."""
    est = frames.euler_from_dcm(track.dcm_ns @ dcm_bs.T)
    tru = frames.euler_from_dcm(frames.quat_to_dcm(track.q_nb))
    estimates = {"latitude": track.latitude, "azimuth": est[0], "pitch": est[1], "roll": est[2]}
    truth = {"latitude": lat_true, "azimuth": tru[0], "pitch": tru[1], "roll": tru[2]}
    recorder.log_estimates(
        track.t,
        {q: estimates[q] for q in _QUANTITIES},
        truth,
        track.sigma,
        track.dcm_ns if north else None,
        prefix=f"align/{method}",
    )
