"""Every alignment method on the same seeded simulations: the study behind ``ins-testbed compare``.

One simulation per run, and all of :data:`~ins_testbed.studies.compare_run.METHODS` on its increments
(:func:`~ins_testbed.studies.compare_run.compare_record`), so the methods' errors differ by the method alone.
Run ``i`` is set up exactly as run ``i`` of ``ins-testbed montecarlo --seed 0`` with the same options
(:meth:`ins_testbed.studies.montecarlo.MonteCarlo.experiment`: latitude, azimuth, slope and IMU seed from
``numpy.random.default_rng([0, i])``), so ``coarse`` here is that Monte Carlo's alignment, and the runs
``seed_start .. seed_start + runs - 1`` of any study are the same runs whatever ``runs``, ``seed_start`` or
the number of worker processes (held-out seeds are another ``seed_start``).

Statistics per method and quantity (:func:`compare_statistics`): the RMS of the errors with its standard
error, the 95th percentile of their size, the RMS over runs of the method's own predicted 1-sigma, and the
limit of a still-base alignment on the same runs (:func:`~ins_testbed.studies.compare_run.bound_record`: the
white noise's Cramer-Rao bound and the floor of the constant errors, :mod:`ins_testbed.align.bound`) with the
method's efficiency, bound^2 / MSE.
``coarse``'s 1-sigma is the white-noise and bias model of a still vehicle (:func:`ins_testbed.align.predicted_sigma`),
blind to any sway: it is the still-vehicle bound the sway methods are held to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ins_testbed.envs.testbed.experiment import Simulation
from ins_testbed.models.units import ARCSEC_PER_RAD
from ins_testbed.studies.compare_run import (
    COMPARE_QUANTITIES,
    LATITUDE_GIVEN,
    METHODS,
    bound_record,
    compare_record,
    curve_times,
)
from ins_testbed.studies.executors import LocalProcesses, collect, in_order
from ins_testbed.studies.montecarlo import MonteCarlo


@dataclass(frozen=True)
class Comparison:
    """A comparison study: ``runs`` seeded simulations, every method on each.

    Attributes
    ----------
    scenario, imu : str
        Disturbance scenario and IMU (preset, TOML file or ``ideal``).
    runs : int
        Number of runs.
    seed_start : int
        Index of the first run (runs ``seed_start .. seed_start + runs - 1``; see the module docstring).
    duration, settle, timestep, imu_rate_hz : float
        Window, settling time before it, physics timestep (s) and IMU rate (Hz).
    lat_range_deg, azimuth_range_deg : (float, float)
        Uniform ranges of latitude and vehicle azimuth, deg.
    max_slope_deg : float
        Ground slope pitch and roll each uniform in +-this, deg.
    zupt_sigma : float or None
        ``kf``'s 1-sigma of the IMU's velocity about zero, m/s (None: each run's sway's lever-arm speed, as
        ``ins-testbed align --method kf`` takes it: :mod:`ins_testbed.align.zupt`).
    vehicle : str
        The vehicle parked (as :class:`~ins_testbed.envs.testbed.experiment.Experiment`'s ``vehicle``).
    """

    scenario: str = "calm"
    imu: str = "navigation"
    runs: int = 20
    seed_start: int = 0
    duration: float = 300.0
    settle: float = 10.0
    timestep: float = 2.5e-3
    imu_rate_hz: float = 200.0
    lat_range_deg: tuple = (45.0, 45.0)
    azimuth_range_deg: tuple = (0.0, 360.0)
    max_slope_deg: float = 5.0
    zupt_sigma: float | None = None
    vehicle: str = "sedan"

    def __post_init__(self):
        if self.seed_start < 0:
            raise ValueError(f"seed start {self.seed_start!r} must be >= 0")
        if self.zupt_sigma is not None and not (math.isfinite(self.zupt_sigma) and self.zupt_sigma > 0):
            raise ValueError(f"zupt sigma {self.zupt_sigma!r} m/s must be finite and > 0")
        self.monte_carlo()  # checks the ranges, runs, slope

    def monte_carlo(self) -> MonteCarlo:
        """The Monte Carlo whose runs these are (seed 0, window ``all``)."""
        return MonteCarlo(
            imu=self.imu,
            runs=self.runs,
            duration=self.duration,
            settle=self.settle,
            timestep=self.timestep,
            imu_rate_hz=self.imu_rate_hz,
            lat_range_deg=tuple(self.lat_range_deg),
            azimuth_range_deg=tuple(self.azimuth_range_deg),
            max_slope_deg=self.max_slope_deg,
            seed=0,
            scenario=self.scenario,
            window="all",
            vehicle=self.vehicle,
        )

    @property
    def run_indices(self) -> range:
        return range(self.seed_start, self.seed_start + self.runs)

    @property
    def times_s(self) -> np.ndarray:
        """Averaging times of the error curves, s."""
        return curve_times(self.duration)


def _arcsec(values: dict) -> dict:
    """``{quantity_arcsec: value or list}`` of a dict of radians (scalars or arrays)."""
    out = {}
    for q, v in values.items():
        a = np.asarray(v, dtype=float) * ARCSEC_PER_RAD
        out[f"{q}_arcsec"] = a.tolist() if a.ndim else float(a)
    return out


def _compare_one(study: Comparison, i: int) -> dict:
    """Simulate run ``i`` of a study and compare the methods on it: its JSON-ready result (arcsec)."""
    exp = study.monte_carlo().experiment(i)
    sim = Simulation.of(exp)
    rec = sim.run()
    methods = compare_record(rec, exp, sim.vehicle.imu_spec, study.times_s, study.zupt_sigma)
    return _as_result(i, exp, methods, bound_record(rec, exp, sim.vehicle.imu_spec, study.times_s))


def _as_result(i: int, exp, methods: dict, bound: dict) -> dict:
    """Run ``i``'s JSON-ready result (arcsec) from :func:`compare_record`'s ``methods`` and
    :func:`~ins_testbed.studies.compare_run.bound_record`'s ``bound`` (rad)."""
    out = {"run": i, "scenario": exp.describe(), "methods": {}}
    out["bound"] = {"final": _arcsec(bound["final"]), "curve": _arcsec(bound["curve"])}
    for name, r in methods.items():
        m = {
            "error": _arcsec(r["error"]),
            "predicted_sigma": _arcsec(r["sigma"]),
            "curve_error": _arcsec(r["curve_error"]),
            "curve_sigma": _arcsec(r["curve_sigma"]),
        }
        for key in ("note", "kf_start_s", "hemisphere_z", "sigma_note", "curve_sigma_note"):
            if key in r:
                m[key] = r[key]
        out["methods"][name] = m
    return out


def run_comparison(
    study: Comparison, jobs: int = 1, progress=None, executor=None, outcomes: dict | None = None
) -> list[dict]:
    """Every run's result, in run order (bit-identical for any ``jobs`` or executor; 0: one worker per core).

    ``progress``, if given, is called with 1 after each finished run.  ``executor`` is where the runs execute
    (:mod:`ins_testbed.studies.executors`: local processes or Ray; default ``LocalProcesses(jobs)``);
    ``outcomes``, if given, is filled ``{position: result or RunFailure}`` as runs finish (kept by a caller that
    is interrupted).  Raises :class:`~ins_testbed.studies.runs.RunsFailed` if a run failed.
    """
    executor = executor if executor is not None else LocalProcesses(jobs)
    mc = study.monte_carlo()
    mc.experiment(study.seed_start)  # refuses a bad IMU, scenario before any worker starts
    runs = list(study.run_indices)
    outcomes = {} if outcomes is None else outcomes
    collect(executor, _compare_one, study, runs, outcomes, progress, offset=study.seed_start)
    return in_order(outcomes, len(runs), lambda i: mc.experiment(i).seed)


def error_stats(e: np.ndarray, s: np.ndarray, b: np.ndarray, sigma_notes=None) -> dict:
    """RMS (with its standard error), 95th percentile of |e|, mean, predicted 1-sigma RMS of errors ``e``
    and sigmas ``s`` (arcsec) over the runs where the error is a number; None where no run has one.  ``rms_se`` is
    None for one run (no spread to estimate), with ``rms_se_note`` saying so.  ``bound``: the RMS over the same
    runs of their bounds ``b`` (arcsec), and ``efficiency`` the bound's mean square over the errors' (bound^2 /
    MSE: 1 for an efficient method), None with ``efficiency_note`` where the bound or the RMS is 0.
    ``predicted_sigma`` is over the runs that gave a 1-sigma; where some withheld it (``sigma_notes``, a note or
    None per run: the method said it cannot predict), ``sigma_runs`` counts the others and
    ``predicted_sigma_note`` says why (None if none gave one)."""
    ok = np.isfinite(e)
    given = np.isfinite(s[ok])
    n = int(ok.sum())
    out = {"runs": n, "rms": None, "rms_se": None, "p95": None, "mean": None, "predicted_sigma": None}
    out.update(bound=None, efficiency=None)
    if n == 0:
        return out
    e, s, b = e[ok], s[ok], b[ok]
    bound_ms = float(np.mean(b * b))
    if math.isfinite(bound_ms):
        out["bound"] = math.sqrt(bound_ms)
        if bound_ms > 0 and np.any(e != 0):
            out["efficiency"] = bound_ms / float(np.mean(e * e))
        else:
            out["efficiency_note"] = "the bound is 0 (an IMU without noise or bias)" if bound_ms == 0 else "no error"
    rms = float(np.sqrt(np.mean(e * e)))
    # delta method: se(mean e^2) / (2 rms); undefined for one run, which has no spread to estimate
    se = (float(np.std(e * e, ddof=1) / math.sqrt(n) / (2 * rms)) if rms > 0 else 0.0) if n > 1 else None
    if se is None:
        out["rms_se_note"] = "needs at least 2 runs"
    out.update(rms=rms, rms_se=se, p95=float(np.percentile(np.abs(e), 95)), mean=float(e.mean()))
    out["predicted_sigma"] = float(np.sqrt(np.mean(s[given] ** 2))) if given.any() else None
    notes = np.asarray([None] * len(ok) if sigma_notes is None else sigma_notes, dtype=object)[ok]
    withheld = [note for note, g in zip(notes, given) if note and not g]
    if withheld:
        out["sigma_runs"] = int(given.sum())
        out["predicted_sigma_note"] = f"no 1-sigma in {len(withheld)} of {n} runs: {withheld[0]}"
    return out


def _nan_rms(a: np.ndarray) -> np.ndarray:
    """RMS over axis 0 of the finite entries, NaN where a column has none."""
    ok = np.isfinite(a)
    n = ok.sum(axis=0)
    total = np.where(ok, a * a, 0.0).sum(axis=0)
    return np.sqrt(np.divide(total, n, out=np.full(total.shape, np.nan), where=n > 0))


def compare_statistics(results: list[dict]) -> dict:
    """``{method: {quantity: stats}}`` (arcsec) of the final errors, and the error curves' RMS.

    Each ``stats`` is that of :func:`error_stats`; ``note`` says why a quantity has none (the latitude given,
    or the method refused every run).  ``curves``: ``{method: {quantity: {"rms", "predicted_sigma"}}}``,
    lists over the curve times (NaN where no run has a number); ``bound``: ``{quantity: list}``, the RMS over the
    runs of their bound at each curve time.
    """
    out, curves = {}, {}
    for m in METHODS:
        rows = [r["methods"][m] for r in results]
        out[m], curves[m] = {}, {}
        for q in COMPARE_QUANTITIES:
            key = f"{q}_arcsec"
            e = np.array([np.nan if r["error"][key] is None else r["error"][key] for r in rows], dtype=float)
            s = np.array([np.nan if r["predicted_sigma"][key] is None else r["predicted_sigma"][key] for r in rows])
            b = np.array([r["bound"]["final"][key] for r in results], dtype=float)
            st = error_stats(e, s.astype(float), b, [r.get("sigma_note") for r in rows])
            if q == "latitude" and m in LATITUDE_GIVEN:
                st["note"] = "latitude given (the true one): not estimated"
            elif st["runs"] == 0:
                st["note"] = "the method refused every run"
            out[m][q] = st
            ce = np.array([r["curve_error"][key] for r in rows], dtype=float)
            cs = np.array([r["curve_sigma"][key] for r in rows], dtype=float)
            curves[m][q] = {"rms": _nan_rms(ce).tolist(), "predicted_sigma": _nan_rms(cs).tolist()}
    bound = {}
    for q in COMPARE_QUANTITIES:
        bound[q] = _nan_rms(np.array([r["bound"]["curve"][f"{q}_arcsec"] for r in results], dtype=float)).tolist()
    return {"final": out, "curves": curves, "bound": bound}


def still_bound_ratios(final: dict, quantity: str = "azimuth") -> dict:
    """Each method's RMS error over the still-vehicle bound, with its standard error: ``{method: (ratio, se)}``.

    ``final`` is the ``"final"`` part of :func:`compare_statistics`; the bound is each method's ``bound`` there
    (the RMS over its runs of the limit of a still-base alignment,
    :func:`~ins_testbed.studies.compare_run.bound_record`: on a still base the coarse method's own 1-sigma, which
    it withholds under sway), and the standard error is that of the RMS alone (the bound is a prediction, not an
    estimate).
    """
    out = {}
    for m, per in final.items():
        s = per[quantity]
        bound = s.get("bound")
        ok = s["rms"] is not None and bound
        se = math.nan if s["rms_se"] is None else s["rms_se"]
        out[m] = (s["rms"] / bound, se / bound) if ok else (math.nan, math.nan)
    return out


#: Window ends of each method's errors in a recording of one run (:func:`record_compare_run`).
RECORD_POINTS = 30


def record_times(duration_s: float, dt_s: float, n_points: int = RECORD_POINTS) -> np.ndarray:
    """Window ends of a run's recording, s from the window's start: ``n_points`` evenly spaced, in whole
    samples of ``dt_s``, the last the whole window (the compared result)."""
    n = int(round(duration_s / dt_s))
    ends = np.unique(np.linspace(0, n, n_points + 1).round().astype(int)[1:])
    return ends * dt_s


def record_compare_run(study: Comparison, k: int, path, progress=None, n_points: int = RECORD_POINTS) -> dict:
    """Simulate run ``k`` of a comparison and write its Rerun recording to ``path`` (``compare --rrd PATH
    --rrd-run K``): the run as ``align --rrd`` records it (scene, IMU stream, truth, events) and every method
    of :data:`METHODS` on it, compared as ``compare`` compares them (:func:`compare_record` at ``n_points``
    window ends, :func:`record_times`; the last is the run's result).

    Each method's errors against the truth with its predicted 1-sigma go to ``align/<method>/<q>``
    (:meth:`ins_testbed.envs.recording.RunRecorder.log_errors`; a latitude given is left out), one colour per
    method in every panel; the "methods" tab opens first.  The recording (kind ``compare``) says which run of
    the study it is.  Returns the run's result as :func:`run_comparison` gives it (arcsec), to the bit.

    Raises ValueError for a ``k`` that is not a run of the study, before anything is simulated or written.
    """
    # Rerun only here, when recording: the worker processes of a comparison fork without its threads
    from ins_testbed.envs.recording import RunRecorder, default_blueprint
    from ins_testbed.envs.recording.runs import study_run

    run = study_run("comparison", k, study.runs, study.seed_start, zupt_sigma=study.zupt_sigma)
    exp = study.monte_carlo().experiment(k)
    sim = Simulation.of(exp)
    blueprint = default_blueprint(kind="compare", methods=METHODS[1:])
    with RunRecorder(path, kind="compare", blueprint=blueprint) as recorder:
        recorder.log_static(exp.describe() | {"study_run": run}, exp.imu)
        recorder.log_scene_geometry(sim.vehicle.model)
        recorder.schedule_events(sim.scenario.events())
        recorder.start_window(exp.settle, exp.duration, estimates=False, north=False)
        rec = sim.run(progress, on_chunk=recorder.log_chunk)
        spec = sim.vehicle.imu_spec
        times = record_times(exp.duration, rec.dt_out, n_points)
        methods = compare_record(rec, exp, spec, times, study.zupt_sigma)
        t = rec.t[np.clip(np.round(times / rec.dt_out).astype(int) - 1, 0, len(rec) - 1)]  # sim time, s
        for name, r in methods.items():
            recorder.log_errors(t, r["curve_error"], r["curve_sigma"], prefix=f"align/{name}")
        _log_compare_final(recorder, methods)
    final = compare_record(rec, exp, spec, study.times_s, study.zupt_sigma)
    return _as_result(k, exp, final, bound_record(rec, exp, spec, study.times_s))


def _log_compare_final(recorder, methods: dict) -> None:
    """The run's compared result: static ``align/final`` (``<method>_error_<q>_arcsec``,
    ``<method>_sigma_<q>_arcsec``, a method's ``<method>_note``), the ``meta/result`` table and its events."""
    from ins_testbed.envs.recording.text import compare_final_table, final_event_lines

    values, lines = {}, []
    for name, r in methods.items():
        error = _arcsec(r["error"])
        values |= {f"{name}_error_{k}": v for k, v in error.items()}
        values |= {f"{name}_sigma_{k}": v for k, v in _arcsec(r["sigma"]).items()}
        if "note" in r:
            values[f"{name}_note"] = str(r["note"])
        lines += final_event_lines(name, {k: v for k, v in error.items() if math.isfinite(v)})
    recorder.log_values("align/final", values)
    table = compare_final_table(values)
    recorder.log_document("meta/result", "# Result: every method\n\n```\n" + "\n".join(table) + "\n```\n")
    recorder.log_events([recorder.last_time_s] * len(lines), lines)
