"""Whole runs recorded: an alignment experiment written to a ``.rrd`` file as it simulates.

``ins-testbed align --rrd`` and ``ins-testbed montecarlo --rrd`` record through
:func:`record_experiment`; :func:`window_errors` is the error spec its growing-window 1-sigma uses.
"""

from __future__ import annotations

from ..experiment import Simulation, align_simulation, imu_errors, stillness_mask
from ..sim import ImuRecord
from .writer import RunRecorder


def window_errors(spec):
    """The error spec of each growing window for an IMU spec: ``errors(T, f_mean_b, w_mean_b)``, or None.

    The same :func:`ins_testbed.envs.experiment.imu_errors` that ``align`` uses on the whole window,
    so the last point's 1-sigma is the reported one.
    """
    if spec is None:
        return None
    return lambda t_avg_s, f_mean_b, w_mean_b: imu_errors(spec, t_avg_s, f_mean_b, w_mean_b)


def record_experiment(exp, path, progress=None, n_points: int = 200, kind: str = "align") -> tuple[dict, ImuRecord]:
    """Run an :class:`ins_testbed.envs.experiment.Experiment` and write its recording to ``path`` (``align --rrd``).

    Writes the static metadata, the scene geometry, the whole simulated stream with its truth
    (settling included), the growing-window estimates with their 1-sigma and truth, the window
    events, the scenario's named disturbance events and the final errors.  Interrupted (Ctrl-C) or
    failed, the file keeps what was simulated.  The run is the
    :class:`~ins_testbed.envs.experiment.Simulation` of ``exp``, the one ``align`` without ``--rrd``
    simulates.

    With ``exp.window == "all"`` the growing-window estimates stream with the run.  With a stillness
    detector (``auto``, ``shoe``, ...) the samples it accepts are only known at the end: the
    estimates are then computed on the accepted samples after the run (their times are those of
    the accepted samples), and the detector's decisions are logged as ``align/window/accepted`` (0/1).

    ``kind`` is the kind of recording (``align``, or ``montecarlo`` for one run of a Monte Carlo):
    its application id and blueprint.

    Returns what :func:`ins_testbed.envs.experiment.run_experiment` returns.
    """
    sim = Simulation.of(exp)
    spec = sim.vehicle.imu_spec
    errors = window_errors(spec)
    streamed = exp.window == "all"
    with RunRecorder(path, kind=kind) as recorder:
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
            recorder.log_window_estimates(rec.slice(mask))
        recorder.log_final(result)
    return result, rec
