"""Does the rollout's chunk boundary leave a step in the physics or in the IMU output?

:class:`ins_testbed.envs.testbed.sim.ParkedVehicle` steps MuJoCo one chunk of ``chunk_s`` s per rollout call.
At each chunk it re-sets ``opt.gravity`` to the gravity at the chunk's mid-time and gives the sprung
mass (chassis, seats, boot) the difference ``M (g(t) - g_mid)`` as a force, and every other massive
body (the four wheels) its own ``m (g(t) - g_mid)`` (:mod:`ins_testbed.envs.testbed.gravity_correction`:
one generalized force per step on a calm run), so the whole vehicle feels gravity turning smoothly; it
hands the solver's warm start across.  This script runs the parked vehicle, calm, with
an ideal IMU, over the same simulated time at several chunk lengths and in three variants:

* ``as is``: :class:`ParkedVehicle` unchanged;
* ``wheels uncorrected``: the same without the wheels' correction (a run loop that corrects the sprung
  mass alone: the wheels then feel a gravity step at every chunk boundary);
* ``no warm start``: the same as ``as is`` without ``initial_warmstart`` handed to the rollout.

It prints the largest disturbance kinetic energy (``energy_j``, J) and its median, the step of the IMU
output from a chunk's last sample to the next chunk's first against the steps elsewhere (rate, deg/h;
specific force, ug; median of |x[i] - x[i-1]| after removing the median step), the mean of the IMU
output's difference from the ``as is`` run (what an alignment averaging the run would see), and the
wall time of the run.

Usage: ``python tools/chunk_boundary.py [--settle 10] [--duration 30] [--chunks 0.5 2 10]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ins_testbed.envs.testbed import sim
from ins_testbed.models.units import DEG_PER_H, MICRO_G


class WheelsUncorrected(sim.ParkedVehicle):
    """:class:`ParkedVehicle` without the gravity correction on the massive bodies outside the sprung
    mass (the wheels): the wheels feel a gravity step at every chunk boundary."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._unsprung = self._unsprung[:0]


class NoWarmStart(sim.ParkedVehicle):
    """:class:`ParkedVehicle` whose rollout is given no ``initial_warmstart``."""

    def _begin(self, n_out):
        job = super()._begin(n_out)
        job.warmstart = None
        return job


VARIANTS = {"as is": sim.ParkedVehicle, "wheels uncorrected": WheelsUncorrected, "no warm start": NoWarmStart}


def run(cls, chunk_s: float, settle_s: float, duration_s: float, timestep: float):
    """The record of ``duration_s`` after ``settle_s``, its chunk-end mask and the wall time, s."""
    tb = cls(imu=None, chunk_s=chunk_s, timestep=timestep)
    t0 = time.perf_counter()
    rec = tb.run(duration_s, settle=settle_s)
    wall = time.perf_counter() - t0
    k = np.rint(rec.t / tb.dt_out).astype(np.int64)  # output index from t = 0
    return rec, k % tb.outputs_per_chunk == 0, wall


def _steps(x: np.ndarray) -> np.ndarray:
    """|x[i] - x[i-1]| for i >= 1 after removing the median step (the slow trend), (n - 1,)."""
    d = np.diff(x, axis=0)
    return np.linalg.norm(d - np.median(d, axis=0), axis=1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settle", type=float, default=10.0, help="settling before the measured time, s")
    ap.add_argument("--duration", type=float, default=30.0, help="measured time, s")
    ap.add_argument("--timestep", type=float, default=1e-3, help="physics timestep, s")
    ap.add_argument("--chunks", type=float, nargs="+", default=[0.5, 2.0, 10.0], help="chunk lengths, s")
    a = ap.parse_args(argv)
    print(f"parked vehicle, calm, ideal IMU, timestep {a.timestep:g} s, {a.duration:g} s after {a.settle:g} s settling")
    print(
        f"{'chunk s':>7s} {'variant':18s} {'E max [J]':>10s} {'E med [J]':>10s} {'w step end':>11s} "
        f"{'w step else':>11s} {'f step end':>11s} {'f step else':>11s} {'mean dw':>9s} {'mean df':>9s} "
        f"{'wall [s]':>8s}"
    )
    for c in a.chunks:
        runs = {name: run(cls, c, a.settle, a.duration, a.timestep) for name, cls in VARIANTS.items()}
        ref = runs["as is"][0]
        for name, (rec, ends, wall) in runs.items():
            w, f = rec.rate / DEG_PER_H, rec.specific_force / MICRO_G
            cross = ends[:-1]  # the step into sample i crosses a boundary when sample i - 1 ended a chunk
            sw, sf = _steps(w), _steps(f)
            mw = np.linalg.norm((w - ref.rate / DEG_PER_H).mean(axis=0))
            mf = np.linalg.norm((f - ref.specific_force / MICRO_G).mean(axis=0))
            print(
                f"{c:7g} {name:18s} {rec.extras['energy_j'].max():10.2e} "
                f"{np.median(rec.extras['energy_j']):10.2e} {np.median(sw[cross]):11.2e} "
                f"{np.median(sw[~cross]):11.2e} {np.median(sf[cross]):11.2e} {np.median(sf[~cross]):11.2e} "
                f"{mw:9.1e} {mf:9.1e} {wall:8.2f}"
            )
    print("w: rate, deg/h; f: specific force, ug; 'step end': from a chunk's last sample to the next chunk's first;")
    print("mean dw, df: |mean over the run of the difference from 'as is'|")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
