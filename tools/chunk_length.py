"""Does the chunk length change the IMU output or the alignment?  The commands' 10 s chunks against 2 s.

:class:`ins_testbed.envs.testbed.sim.ParkedVehicle` steps MuJoCo one chunk of ``chunk_s`` s per rollout call;
the commands simulate in chunks of :data:`ins_testbed.envs.testbed.experiment.RUN_CHUNK_S` (10 s), the
gymnasium environment in 2 s ones.  Gravity is set once per chunk and the per-step corrections make the
readings those of gravity updated every step (:mod:`ins_testbed.envs.testbed.run_loop`), so the chunk
length should change the output only by rounding, amplified where the dynamics are sensitive.  This script
runs the same experiments (ideal IMU) at both chunk lengths and prints, per scenario, the largest
difference of one output increment (delta-angle, rad; delta-velocity, m/s) and of their means over the
window, beside the navigation IMU's white-noise 1-sigma per increment, and the alignment's errors
(latitude, azimuth, pitch, roll) at both.

Usage: ``python tools/chunk_length.py [--scenarios calm busy rocking] [--duration 60] [--method auto]
[--chunks 2 10]``
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from ins_testbed.envs.testbed.experiment import Experiment, Simulation, align_simulation
from ins_testbed.models.imu import resolve_imu
from ins_testbed.models.units import MICRO_G


def run(exp: Experiment, chunk_s: float):
    """The alignment result and the record of ``exp`` simulated in chunks of ``chunk_s`` s."""
    return align_simulation(Simulation.of(exp, chunk_s=chunk_s))


def noise_per_increment(dt_out: float) -> tuple[float, float]:
    """The navigation IMU's white-noise 1-sigma of one increment over ``dt_out`` s: rad and m/s."""
    spec = resolve_imu("navigation")
    arw = math.radians(spec.gyro.arw_deg_rth) / 60.0  # rad/sqrt(s)
    vrw = spec.accel.vrw_ug_rthz * MICRO_G  # (m/s^2)/sqrt(Hz)
    return arw * math.sqrt(dt_out), vrw * math.sqrt(dt_out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["calm", "busy", "rocking"])
    ap.add_argument("--duration", type=float, default=60.0, help="alignment window after 10 s settling, s")
    ap.add_argument("--method", default="auto")
    ap.add_argument("--chunks", type=float, nargs=2, default=[2.0, 10.0], help="the two chunk lengths, s")
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args(argv)
    c0, c1 = a.chunks
    for name in a.scenarios:
        exp = Experiment(scenario=name, duration=a.duration, seed=a.seed, method=a.method)
        (r0, rec0), (r1, rec1) = run(exp, c0), run(exp, c1)
        s_th, s_dv = noise_per_increment(rec0.dt_out)
        d_th, d_dv = rec1.dtheta - rec0.dtheta, rec1.dvel - rec0.dvel
        print(
            f"{name}: chunks {c1:g} s vs {c0:g} s, ideal IMU, {len(rec0)} increments: largest difference "
            f"{np.abs(d_th).max():.2e} rad, {np.abs(d_dv).max():.2e} m/s (navigation IMU's noise 1-sigma "
            f"{s_th:.1e} rad, {s_dv:.1e} m/s); of the window's means {np.abs(d_th.mean(axis=0)).max():.1e} rad, "
            f"{np.abs(d_dv.mean(axis=0)).max():.1e} m/s"
        )
        for key in ("latitude_arcsec", "azimuth_arcsec", "pitch_arcsec", "roll_arcsec"):
            e0, e1 = r0["error"][key], r1["error"][key]
            print(f"  error {key}: {e0:.6f} / {e1:.6f} (difference {e1 - e0:.2e}), method {r1['method']['ran']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
