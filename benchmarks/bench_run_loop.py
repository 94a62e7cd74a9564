"""Benchmark: the testbed's run loop against a bare MuJoCo loop on the same compiled model.

Prints, from one run: simulated seconds per wall second of ``ParkedVehicle.stream`` on the default scene
(IMU increments, truth and the per-step Earth and gravity controls included), the same for a bare
``mj_step(model, data, nstep=k)`` loop with no Python work between calls, and their ratio.
Target: ratio >= 0.9 at a 1 ms timestep.  Best of ``--repeat`` interleaved trials, so that a busy
machine affects both loops alike.

    python benchmarks/bench_run_loop.py [--sim-seconds 60] [--repeat 3] [--timestep 0.001]
"""

from __future__ import annotations

import argparse
import sys
import time

import mujoco

from ins_testbed.envs.experiment import Experiment, Simulation
from ins_testbed.envs.sim import ParkedVehicle


def bench_testbed(tb: ParkedVehicle, seconds: float) -> float:
    tb.reset()
    t = time.perf_counter()
    for _ in tb.stream(seconds):
        pass
    return seconds / (time.perf_counter() - t)


def bench_bare(tb: ParkedVehicle, seconds: float) -> float:
    m = tb.model
    d = mujoco.MjData(m)
    tb.scene.initial_state(d)
    nstep = int(round(seconds / m.opt.timestep))
    k = tb.steps_per_chunk
    t = time.perf_counter()
    for _ in range(nstep // k):
        mujoco.mj_step(m, d, nstep=k)
    return seconds / (time.perf_counter() - t)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sim-seconds", type=float, default=60.0)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--timestep", type=float, default=1e-3)
    a = p.parse_args(argv)
    tb = Simulation.of(Experiment(timestep=a.timestep, duration=a.sim_seconds)).vehicle
    bench_bare(tb, 2.0)  # warm-up
    ours, bare = [], []
    for _ in range(a.repeat):
        ours.append(bench_testbed(tb, a.sim_seconds))
        bare.append(bench_bare(tb, a.sim_seconds))
    o, b = max(ours), max(bare)
    print(f"timestep {a.timestep:g} s, chunk {tb.steps_per_chunk} steps, IMU {1 / tb.dt_out:g} Hz")
    print(f"testbed run loop : {o:8.1f} simulated s / wall s")
    print(f"bare mj_step loop: {b:8.1f} simulated s / wall s")
    print(f"ratio testbed/bare: {o / b:.3f}  (target >= 0.9)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
