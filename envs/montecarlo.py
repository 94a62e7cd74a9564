"""Monte Carlo of the alignment in the MuJoCo scene, against the error models of :mod:`align`.

Each run ``i`` draws its latitude, azimuth and ground slope, and the seed of its IMU errors, from
``numpy.random.default_rng([seed, i])`` alone, so a run's result does not depend on which worker ran
it or how many there were: results are bit-identical for any ``--jobs``.  An interruption (Ctrl-C,
SIGTERM, an error) ends the worker processes at once, without waiting for the runs in flight.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing import get_context

import numpy as np

from ins_testbed import align
from ins_testbed.models import frames
from ins_testbed.models.imu import resolve_imu
from ins_testbed.models.scene import MAX_SLOPE_DEG, Site
from ins_testbed.models.units import ARCSEC_PER_RAD, wrap_pi

from .experiment import QUANTITIES, Experiment, Simulation, imu_errors, run_experiment, truth_attitude
from .signals import worker_signals

#: Averaging times of the grade comparison, s.
GRADE_TIMES_S = (10.0, 30.0, 60.0, 120.0, 300.0, 600.0)


@dataclass(frozen=True)
class MonteCarlo:
    """A Monte Carlo study: ``runs`` alignments of one IMU at random places, headings and slopes.

    Attributes
    ----------
    imu : str
        IMU preset or TOML file.
    runs : int
        Number of runs.
    duration, settle, timestep, imu_rate_hz : float
        As in :class:`ins_testbed.envs.experiment.Experiment` (a 2.5 ms timestep keeps 200 runs short; the IMU
        error statistics do not depend on it).
    lat_range_deg, azimuth_range_deg : (float, float)
        Uniform ranges of latitude and vehicle azimuth, deg.
    max_slope_deg : float
        Ground slope pitch and roll are each uniform in +-this, deg (combined tilt capped at the
        hold's rating).
    seed : int
        Base seed.
    scenario, window : str
        Disturbance scenario and alignment window (see ``ins-testbed align``).
    """

    imu: str = "navigation"
    runs: int = 100
    duration: float = 60.0
    settle: float = 10.0
    timestep: float = 2.5e-3
    imu_rate_hz: float = 200.0
    lat_range_deg: tuple = (-70.0, 70.0)
    azimuth_range_deg: tuple = (0.0, 360.0)
    max_slope_deg: float = 5.0
    seed: int = 0
    scenario: str = "calm"
    window: str = "all"

    def __post_init__(self):
        if self.runs < 1:
            raise ValueError(f"runs {self.runs!r} must be >= 1")
        lo, hi = self.lat_range_deg
        if not (-90.0 <= lo <= hi <= 90.0):
            raise ValueError(f"latitude range {self.lat_range_deg} must lie within [-90, 90] deg, low <= high")
        if max(abs(lo), abs(hi)) > 89.0:
            raise ValueError(
                f"latitude range {self.lat_range_deg} reaches the pole, where azimuth is undefined "
                "(keep |lat| <= 89 deg)"
            )
        a0, a1 = self.azimuth_range_deg
        if not (math.isfinite(a0) and math.isfinite(a1) and a0 <= a1):
            raise ValueError(f"azimuth range {self.azimuth_range_deg} must be finite, low <= high")
        if not 0.0 <= self.max_slope_deg <= MAX_SLOPE_DEG / math.sqrt(2):
            raise ValueError(
                f"max slope {self.max_slope_deg!r} deg must be in [0, {MAX_SLOPE_DEG / math.sqrt(2):.2f}] deg "
                f"(pitch and roll both at it stay within the hold's {MAX_SLOPE_DEG:g} deg)"
            )

    def experiment(self, i: int) -> Experiment:
        """The experiment of run ``i`` (deterministic in ``seed`` and ``i``)."""
        rng = np.random.default_rng([self.seed, i])
        lat = rng.uniform(*self.lat_range_deg)
        az = rng.uniform(*self.azimuth_range_deg)
        sp, sr = rng.uniform(-self.max_slope_deg, self.max_slope_deg, 2)
        return Experiment(
            site=Site(lat, 30.0, az, sp, sr),
            imu=self.imu,
            duration=self.duration,
            settle=self.settle,
            timestep=self.timestep,
            imu_rate_hz=self.imu_rate_hz,
            seed=int(rng.integers(2**31)),
            scenario=self.scenario,
            window=self.window,
        )


def _mp_context():
    # fork: workers inherit the imported modules (no re-import per worker, and scripts need no
    # __main__ guard); nothing MuJoCo-owned exists in the parent when the pool starts.
    import multiprocessing

    return get_context("fork") if "fork" in multiprocessing.get_all_start_methods() else get_context("spawn")


def _worker_count(jobs: int) -> int:
    """Worker processes for ``jobs`` (0: one per core), refusing a negative count."""
    jobs = (os.cpu_count() or 1) if jobs == 0 else int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs {jobs!r} must be >= 1 (or 0 for one per core)")
    return jobs


@contextmanager
def _map_runs(fn, tasks: list, jobs: int, chunksize: int = 1):
    """A context giving ``fn`` over ``tasks``, results in task order: in this process for one job, else on a
    pool of ``min(jobs, len(tasks))`` worker processes.

    Leaving the context by an exception (Ctrl-C, SIGTERM, an error in a run) ends the workers at once;
    a pool's own ``shutdown`` would wait for the runs in flight, minutes or hours.
    """
    if jobs == 1:
        yield map(fn, tasks)
        return
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=_mp_context(), initializer=worker_signals)
    try:
        yield pool.map(fn, tasks, chunksize=chunksize)
    except BaseException:
        _end_workers(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _end_workers(pool: ProcessPoolExecutor) -> None:
    """Cancel the pool's pending runs and terminate its worker processes, waiting until they have ended.

    ``ProcessPoolExecutor.terminate_workers`` does this from Python 3.14; before, the same steps on the
    pool's process table.
    """
    terminate = getattr(pool, "terminate_workers", None)
    procs = list((getattr(pool, "_processes", None) or {}).values())
    if terminate is not None:
        terminate()
    else:
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            if proc.is_alive():
                proc.terminate()
    for proc in procs:
        proc.join()


def _run_one(args):
    mc, i = args
    result, _ = run_experiment(mc.experiment(i), keep_record=False)
    return i, result


def run_monte_carlo(mc: MonteCarlo, jobs: int = 1, progress=None) -> list[dict]:
    """All runs' ``ins-testbed align --json`` objects, in run order.

    Parameters
    ----------
    jobs : int
        Worker processes (0: one per core).
    progress : callable, optional
        Called with 1 after each finished run.
    """
    jobs = _worker_count(jobs)
    tasks = [(mc, i) for i in range(mc.runs)]
    results: list = [None] * mc.runs
    with _map_runs(_run_one, tasks, jobs, chunksize=max(1, mc.runs // (8 * jobs))) as done:
        for i, r in done:
            results[i] = r
            if progress:
                progress(1)
    return results


def statistics(results: list[dict]) -> dict:
    """``{quantity_arcsec: {mean, std, predicted_sigma, normalized_std[, normalized_std_note]}}``.

    ``mean`` and ``std`` are the sample mean and standard deviation of each error (``std`` 0 for one
    run); ``predicted_sigma`` the RMS over runs of the error model's 1-sigma (runs differ in latitude
    and attitude, so their predictions differ); ``normalized_std`` the standard deviation of each
    run's error divided by its own predicted 1-sigma: 1 when the model is right, whatever the mix of
    latitudes (the pooled ``std`` is dominated by the few runs with the largest sigma, e.g. longitude
    near the poles).  Where it is undefined (one run; a run predicted 0, an ideal IMU) it is None and
    ``normalized_std_note`` says why: JSON has no NaN.
    """
    out = {}
    for q in QUANTITIES:
        key = f"{q}_arcsec"
        e = np.array([r["error"][key] for r in results])
        s = np.array([r["predicted_sigma"][key] for r in results])
        n = len(e)
        out[key] = {
            "mean": float(e.mean()),
            "std": float(e.std(ddof=1)) if n > 1 else 0.0,
            "predicted_sigma": float(np.sqrt(np.mean(s**2))),
            "normalized_std": None,
        }
        if n < 2:
            out[key]["normalized_std_note"] = "needs at least 2 runs"
        elif not np.all(s > 0):
            out[key]["normalized_std_note"] = "a run's predicted 1-sigma is 0 (an ideal IMU): no error to divide by"
        else:
            out[key]["normalized_std"] = float((e / s).std(ddof=1))
    return out


# --------------------------------------------------------------------------------------------------
# Grade comparison: accuracy against averaging time for every preset
# --------------------------------------------------------------------------------------------------
def _grade_one(args):
    """Errors of latitude and azimuth for growing averaging windows of one long run."""
    mc, i, times = args
    exp = mc.experiment(i)  # its duration is the longest of the times
    rec = Simulation.of(exp).run()
    az_t = truth_attitude(rec)[0]
    out = []
    for t in times:
        n = int(round(t / rec.dt_out))
        f, w = rec.specific_force[:n].mean(axis=0), rec.rate[:n].mean(axis=0)
        lat = float(align.latitude(f, w))
        try:
            est = align.coarse_align(f, w)
            az = float(frames.euler_from_dcm(est.dcm @ exp.mount.dcm_bs.T)[0])
            d_az = float(wrap_pi(az - az_t))
        except ValueError:  # a bias larger than the Earth rate can put the estimate past the pole
            d_az = math.nan
        out.append((lat - exp.site.lat_rad, d_az))
    return i, out


def _grade_errors(mc: MonteCarlo, times, jobs: int, progress=None) -> np.ndarray:
    """Latitude and azimuth errors (rad) of every run of ``mc`` at each averaging time, shape
    (runs, len(times), 2); NaN where the azimuth is undefined."""
    errs = np.full((mc.runs, len(times), 2), np.nan)
    with _map_runs(_grade_one, [(mc, i, tuple(times)) for i in range(mc.runs)], jobs) as done:
        for i, e in done:
            errs[i] = e
            if progress:
                progress(1)
    return errs


def _grade_sigmas(imu: str, lat_deg: float, times) -> tuple[list[float], list[float]]:
    """The error model's 1-sigma of latitude and azimuth (arcsec) at each averaging time (0 for the ideal IMU)."""
    spec = resolve_imu(imu)
    lat_sig, az_sig = [], []
    for t in times:
        if spec is None:
            lat_sig.append(0.0)
            az_sig.append(0.0)
            continue
        s = align.predicted_sigma(np.eye(3), math.radians(lat_deg), imu_errors(spec, duration_s=t), t)
        lat_sig.append(float(s["latitude"]) * ARCSEC_PER_RAD)
        az_sig.append(float(s["azimuth"]) * ARCSEC_PER_RAD)
    return lat_sig, az_sig


def _grade_verdict(lat_rms_arcsec: float) -> str:
    """What a latitude RMS error (arcsec) makes of a grade: see :func:`grade_comparison`."""
    if lat_rms_arcsec < 60:
        return "better than 1 arcmin"
    if lat_rms_arcsec < 3600:
        return "better than 1 deg"
    if lat_rms_arcsec < 20 * 3600:
        return "worse than 1 deg"
    return "not at all"


def grade_comparison(
    presets,
    runs: int,
    lat_deg: float = 50.0,
    times=GRADE_TIMES_S,
    jobs: int = 1,
    timestep: float = 5e-3,
    seed: int = 0,
    progress=None,
) -> dict:
    """RMS latitude and azimuth errors (arcsec) against averaging time for each IMU preset, from
    ``runs`` simulated runs at ``lat_deg`` (random azimuth), beside the error model's prediction.

    Returns ``{preset: {"times_s", "lat_rms", "az_rms", "lat_sigma", "az_sigma", "verdict"}}`` where
    the verdict reads the latitude RMS at the longest time: ``"better than 1 arcmin"``, ``"better
    than 1 deg"``, ``"worse than 1 deg"`` or ``"not at all"`` (RMS beyond 20 deg, where the
    estimate carries no information about the place).
    """
    jobs = _worker_count(jobs)
    out = {}
    for name in presets:
        mc = MonteCarlo(
            imu=name,
            runs=runs,
            duration=max(times),
            timestep=timestep,
            seed=seed,
            lat_range_deg=(lat_deg, lat_deg),
            max_slope_deg=0.0,
        )
        errs = _grade_errors(mc, times, jobs, progress)
        lat_rms = np.sqrt(np.nanmean(errs[..., 0] ** 2, axis=0)) * ARCSEC_PER_RAD
        az_rms = np.sqrt(np.nanmean(errs[..., 1] ** 2, axis=0)) * ARCSEC_PER_RAD
        lat_sig, az_sig = _grade_sigmas(name, lat_deg, times)
        out[name] = {
            "times_s": list(times),
            "lat_rms": lat_rms.tolist(),
            "az_rms": az_rms.tolist(),
            "lat_sigma": lat_sig,
            "az_sigma": az_sig,
            "verdict": _grade_verdict(lat_rms[-1]),
        }
    return out
