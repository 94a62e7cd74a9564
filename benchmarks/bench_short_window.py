"""Benchmark: every alignment method on short windows, no latitude given, against the white-noise bound.

For each of ``--runs`` seeded simulations of the testbed's ``rocking`` and ``settling`` presets (navigation IMU,
45 deg, run i set up as run i of ``ins-testbed compare``, 10 ms physics and a 100 Hz IMU as in
``bench_compare.py``), every method of :data:`ins_testbed.align.methods.METHODS` aligns the first 60, 120 and
300 s of the window as ``ins-testbed align --method M`` does (:func:`ins_testbed.align.align_increments`,
no latitude prior, from the window's first sample).  Prints per scenario, window and method the median
absolute heading and latitude errors over the runs (arcsec; heading against the attitude at the window's
end, ``coarse``'s against the window's mean attitude), the median of the limit of
:func:`ins_testbed.align.bound.alignment_bound` (white noise and bias floor, a 1-sigma) and their ratio, and
the RMS of each method's errors over the RMS of its own predicted 1-sigma (its honesty: 1 is right).  Each
ratio to the bound carries the standard error of its median (``+-``, :data:`BOOTSTRAP` bootstrap resamples of
the runs, seeded: the same each time).

    python benchmarks/bench_short_window.py [--runs 20] [--seed-start 2000] [--windows 60,120,300]
        [--scenarios rocking,settling] [--methods auto,coarse,i0,i0-nolat,kf,smooth]
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from ins_testbed import align
from ins_testbed.align.bound import alignment_bound
from ins_testbed.envs.testbed.error_spec import imu_errors
from ins_testbed.envs.testbed.experiment import Simulation
from ins_testbed.models import frames
from ins_testbed.models.units import ARCSEC_PER_RAD, wrap_pi
from ins_testbed.studies.compare import Comparison

SCENARIOS = ("rocking", "settling")
#: Bootstrap resamples of the runs for the standard error of a median.
BOOTSTRAP = 400


def median_se(x: np.ndarray) -> np.ndarray:
    """Bootstrap standard error (seeded) of the median of ``|x|`` over the runs (axis 0), per column."""
    a = np.abs(x)
    idx = np.random.default_rng(0).integers(0, a.shape[0], (BOOTSTRAP, a.shape[0]))
    return np.nanmedian(a[idx], axis=1).std(axis=0)


def run_errors(rec, exp, spec, window_s: float, methods=None) -> dict:
    """``{method: (heading error, latitude error, their predicted 1-sigmas)}`` (rad, NaN where none) of every
    method (``methods``, default all) on the first ``window_s`` s, and ``"bound"``: the limit's (azimuth, latitude)
    1-sigma there."""
    dt = rec.dt_out
    n = int(round(window_s / dt))
    f_mean, w_mean = rec.specific_force[:n].mean(axis=0), rec.rate[:n].mean(axis=0)
    errors = imu_errors(spec, window_s, f_mean, w_mean)
    coarse = align.coarse_align(f_mean, w_mean, errors=errors, averaging_time=window_s)
    dcm_nb = frames.quat_to_dcm(rec.q_nb[:n])
    out = {}
    for method in methods or align.ALIGNMENT_METHODS:
        try:
            r = align.align_increments(method, rec.dtheta[:n], rec.dvel[:n], dt, coarse, errors)
        except ValueError:
            out[method] = (math.nan,) * 4
            continue
        if r.epoch == "window mean":
            true = frames.mean_dcm(dcm_nb.sum(axis=0))
        else:
            true = dcm_nb[int(round(r.epoch_s / dt)) - 1]
        az = frames.euler_from_dcm(r.estimate.dcm @ exp.mount.dcm_bs.T)[0] - frames.euler_from_dcm(true)[0]
        sigma = r.sigma or {}
        s_az, s_lat = (float(sigma.get(q, math.nan)) for q in ("azimuth", "latitude"))
        out[method] = (float(wrap_pi(az)), float(r.estimate.latitude - exp.site.lat_rad), s_az, s_lat)
    b = alignment_bound(exp.site.lat_rad, errors, window_s, dcm_nb[-1]).total
    out["bound"] = (b["azimuth"], b["latitude"], math.nan, math.nan)
    return out


def table(scenario: str, runs: int, seed_start: int, windows, methods=align.ALIGNMENT_METHODS) -> list[str]:
    """The lines of one scenario's table."""
    study = Comparison(
        scenario=scenario,
        imu="navigation",
        runs=runs,
        seed_start=seed_start,
        duration=max(windows),
        timestep=1e-2,
        imu_rate_hz=100.0,
    )
    per = {w: [] for w in windows}
    for i in study.run_indices:
        exp = study.monte_carlo().experiment(i)
        sim = Simulation.of(exp)
        rec = sim.run()
        for w in windows:
            per[w].append(run_errors(rec, exp, sim.vehicle.imu_spec, float(w), methods))
    lines = []
    for w in windows:
        bound = np.median([r["bound"][:2] for r in per[w]], axis=0) * ARCSEC_PER_RAD
        lines.append(f'{scenario} {w:g} s: bound heading {bound[0]:.0f}", latitude {bound[1]:.0f}"')
        for m in methods:
            a = np.array([r[m] for r in per[w]])
            med = np.nanmedian(np.abs(a[:, :2]), axis=0) * ARCSEC_PER_RAD
            se = median_se(a[:, :2]) * ARCSEC_PER_RAD / bound
            with np.errstate(invalid="ignore"):  # RMS over the predicted 1-sigma's RMS, NaN without one
                honest = np.sqrt(np.mean(a[:, :2] ** 2, axis=0) / np.mean(a[:, 2:] ** 2, axis=0))
            lines.append(
                f'  {m:9s} heading {med[0]:9.0f}" ({med[0] / bound[0]:6.2f} +- {se[0]:4.2f} x)  '
                f'latitude {med[1]:9.0f}" ({med[1] / bound[1]:6.2f} +- {se[1]:4.2f} x)  '
                f"RMS / 1-sigma {honest[0]:5.2f} {honest[1]:5.2f}"
            )
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=20)
    p.add_argument("--seed-start", type=int, default=2000)
    p.add_argument("--windows", default="60,120,300", help="window lengths, s, comma-separated")
    p.add_argument("--scenarios", default=",".join(SCENARIOS), help="testbed presets, comma-separated")
    p.add_argument("--methods", default=",".join(align.ALIGNMENT_METHODS), help="methods, comma-separated")
    a = p.parse_args(argv)
    windows = [float(x) for x in a.windows.split(",")]
    methods = tuple(a.methods.split(","))
    bad = sorted(set(methods) - set(align.ALIGNMENT_METHODS))
    if bad:
        p.error(f"--methods {','.join(bad)}: not a method (one of {', '.join(align.ALIGNMENT_METHODS)})")
    print(
        f"median |error| over {a.runs} runs (seeds {a.seed_start}..{a.seed_start + a.runs - 1}), navigation IMU, "
        "no latitude given, from the first sample; ratio to the bound's median"
    )
    for scenario in a.scenarios.split(","):
        for line in table(scenario, a.runs, a.seed_start, windows, methods):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
