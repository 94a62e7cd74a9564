"""Monte Carlo of the alignment in the MuJoCo scene, against the error models of :mod:`align`.

Each run ``i`` draws its latitude, azimuth and ground slope, and the seed of its IMU errors, from
``numpy.random.default_rng([seed, i])`` alone, so a run's result does not depend on which worker ran
it or how many there were: results are bit-identical for any ``--jobs``.
"""

from __future__ import annotations

import csv
import math
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from ins_testbed.models.scene import MAX_SLOPE_DEG, Site
from ins_testbed.models.units import ARCSEC_PER_RAD, wrap_pi

from .experiment import QUANTITIES, Experiment, run_experiment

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


def _run_one(args):
    mc, i = args
    result, _ = run_experiment(mc.experiment(i))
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
    jobs = (os.cpu_count() or 1) if jobs == 0 else int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs {jobs!r} must be >= 1 (or 0 for one per core)")
    tasks = [(mc, i) for i in range(mc.runs)]
    results: list = [None] * mc.runs
    if jobs == 1:
        for t in tasks:
            i, r = _run_one(t)
            results[i] = r
            if progress:
                progress(1)
        return results
    with ProcessPoolExecutor(max_workers=min(jobs, mc.runs), mp_context=_mp_context()) as pool:
        for i, r in pool.map(_run_one, tasks, chunksize=max(1, mc.runs // (8 * jobs))):
            results[i] = r
            if progress:
                progress(1)
    return results


def statistics(results: list[dict]) -> dict:
    """``{quantity_arcsec: {mean, std, predicted_sigma, normalized_std}}``.

    ``mean`` and ``std`` are the sample mean and standard deviation of each error; ``predicted_sigma``
    the RMS over runs of the error model's 1-sigma (runs differ in latitude and attitude, so their
    predictions differ); ``normalized_std`` the standard deviation of each run's error divided by its
    own predicted 1-sigma: 1 when the model is right, whatever the mix of latitudes (the pooled
    ``std`` is dominated by the few runs with the largest sigma, e.g. longitude near the poles).
    """
    out = {}
    for q in QUANTITIES:
        key = f"{q}_arcsec"
        e = np.array([r["error"][key] for r in results])
        s = np.array([r["predicted_sigma"][key] for r in results])
        n = len(e)
        z = e / s if np.all(s > 0) else np.full(n, np.nan)
        out[key] = {
            "mean": float(e.mean()),
            "std": float(e.std(ddof=1)) if n > 1 else 0.0,
            "predicted_sigma": float(np.sqrt(np.mean(s**2))),
            "normalized_std": float(z.std(ddof=1)) if n > 1 else float("nan"),
        }
    return out


def write_runs_csv(results: list[dict], path: Path) -> None:
    fields = ["run", "lat_deg", "azimuth_deg", "slope_pitch_deg", "slope_roll_deg", "seed"]
    fields += [f"error_{q}_arcsec" for q in QUANTITIES] + [f"sigma_{q}_arcsec" for q in QUANTITIES]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(fields)
        for i, r in enumerate(results):
            s = r["scenario"]
            w.writerow(
                [
                    i,
                    s["site"]["lat_deg"],
                    s["site"]["azimuth_deg"],
                    s["site"]["slope_pitch_deg"],
                    s["site"]["slope_roll_deg"],
                    s["seed"],
                ]
                + [r["error"][f"{q}_arcsec"] for q in QUANTITIES]
                + [r["predicted_sigma"][f"{q}_arcsec"] for q in QUANTITIES]
            )


def plot_errors(results: list[dict], stats: dict, path: Path, title: str) -> None:
    """Histogram of each error with the error model's predicted normal density over it."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(14, 3.4), constrained_layout=True)
    axes = fig.subplots(1, len(QUANTITIES))
    for ax, q in zip(axes, QUANTITIES):
        key = f"{q}_arcsec"
        e = np.array([r["error"][key] for r in results])
        st = stats[key]
        ax.hist(e, bins=max(10, int(np.sqrt(len(e)))), density=True, color="tab:blue", alpha=0.6, label="Monte Carlo")
        s = st["predicted_sigma"]
        if s > 0:
            x = np.linspace(min(e.min(), -4 * s), max(e.max(), 4 * s), 300)
            ax.plot(
                x, np.exp(-0.5 * ((x - st["mean"]) / s) ** 2) / (s * math.sqrt(2 * math.pi)), "r-", label="error model"
            )
        ax.set_title(f"{q}\nstd {st['std']:.3g}, model {s:.3g}", fontsize=9)
        ax.set_xlabel(f"{q} error [arcsec]")
    axes[0].set_ylabel("density [1/arcsec]")
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)


# --------------------------------------------------------------------------------------------------
# Grade comparison: accuracy against averaging time for every preset
# --------------------------------------------------------------------------------------------------
def _grade_one(args):
    """Errors of latitude and azimuth for growing averaging windows of one long run."""
    from ins_testbed import align
    from ins_testbed.models import frames

    from .experiment import Simulation, truth_attitude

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
    from ins_testbed import align
    from ins_testbed.models.imu import resolve_imu

    from .experiment import imu_errors

    out = {}
    jobs = (os.cpu_count() or 1) if jobs == 0 else int(jobs)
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
        tasks = [(mc, i, tuple(times)) for i in range(runs)]
        errs = np.full((runs, len(times), 2), np.nan)
        if jobs == 1:
            it = map(_grade_one, tasks)
            pool = None
        else:
            pool = ProcessPoolExecutor(max_workers=min(jobs, runs), mp_context=_mp_context())
            it = pool.map(_grade_one, tasks)
        try:
            for i, e in it:
                errs[i] = e
                if progress:
                    progress(1)
        finally:
            if pool is not None:
                pool.shutdown()
        lat_rms = np.sqrt(np.nanmean(errs[..., 0] ** 2, axis=0)) * ARCSEC_PER_RAD
        az_rms = np.sqrt(np.nanmean(errs[..., 1] ** 2, axis=0)) * ARCSEC_PER_RAD
        spec = resolve_imu(name)
        lat_sig, az_sig = [], []
        for t in times:
            if spec is None:
                lat_sig.append(0.0), az_sig.append(0.0)
                continue
            errors = imu_errors(spec, duration_s=t)
            dcm = np.eye(3)
            s = align.predicted_sigma(dcm, math.radians(lat_deg), errors, t)
            lat_sig.append(float(s["latitude"]) * ARCSEC_PER_RAD)
            az_sig.append(float(s["azimuth"]) * ARCSEC_PER_RAD)
        final = lat_rms[-1]
        verdict = (
            "better than 1 arcmin"
            if final < 60
            else "better than 1 deg"
            if final < 3600
            else "worse than 1 deg"
            if final < 20 * 3600
            else "not at all"
        )
        out[name] = {
            "times_s": list(times),
            "lat_rms": lat_rms.tolist(),
            "az_rms": az_rms.tolist(),
            "lat_sigma": lat_sig,
            "az_sigma": az_sig,
            "verdict": verdict,
        }
    return out


def plot_grades(grades: dict, path: Path, lat_deg: float) -> None:
    """Latitude and azimuth accuracy against averaging time, one line per IMU grade (log-log)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 4.5), constrained_layout=True)
    ax_lat, ax_az = fig.subplots(1, 2)
    for (name, g), color in zip(grades.items(), ("tab:green", "tab:blue", "tab:orange", "tab:red", "tab:purple")):
        t = g["times_s"]
        ax_lat.loglog(t, np.array(g["lat_rms"]) / 60, "o-", color=color, label=f"{name} (simulated)")
        ax_az.loglog(t, np.array(g["az_rms"]) / 60, "o-", color=color, label=f"{name} (simulated)")
        if any(g["lat_sigma"]):
            # A first-order model past 180 deg only says "far beyond linear": not drawn.
            for ax, key in ((ax_lat, "lat_sigma"), (ax_az, "az_sigma")):
                sig = np.array(g[key], dtype=float)
                ax.loglog(t, np.where(sig < 180 * 3600, sig, np.nan) / 60, "--", color=color, alpha=0.7)
    for ax, what in ((ax_lat, "latitude"), (ax_az, "azimuth")):
        ax.axhline(1.0, color="k", lw=0.8, ls=":")
        ax.axhline(60.0, color="k", lw=0.8, ls=":")
        ax.text(min(grades[next(iter(grades))]["times_s"]), 1.1, "1 arcmin", fontsize=8)
        ax.text(min(grades[next(iter(grades))]["times_s"]), 66, "1 deg", fontsize=8)
        ax.set_xlabel("averaging time [s]")
        ax.set_ylabel(f"RMS {what} error [arcmin]")
        ax.grid(True, which="both", alpha=0.3)
    ax_lat.set_title(f"Latitude by formula (4) at {lat_deg:g} deg (dashed: error model)")
    ax_az.set_title("Azimuth by analytic gyrocompassing (dashed: error model)")
    ax_lat.legend(fontsize=8)
    fig.savefig(path, dpi=110)
