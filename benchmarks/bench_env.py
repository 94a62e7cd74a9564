"""Benchmark: the AlignTiming environment, alone and vectorised, against a bare MuJoCo loop.

Prints, from one run (the policy always collects; simulated seconds are the agent's, ``decision_s`` per
step, so settling after a reset is not counted):

* a bare ``mj_step(model, data, nstep=k)`` loop on the environment's model at its timestep (2.5 ms), in
  simulated s per wall s;
* one environment (``gym.make``): steps/s, simulated s per wall s and the ratio to the bare loop
  (target >= 0.7);
* the vector environment (``vectorization_mode="vector_entry_point"``, MuJoCo rollouts on ``--nthread``
  threads, default the cores) at each ``--num-envs``, beside gymnasium's ``sync`` and ``async`` vector envs
  of the same environment: total steps/s, simulated s per wall s, and the ratio to the single env (target:
  N = 8 on 2 cores >= 1.7).

Each figure is the best of ``--repeat`` trials; the bare loop is measured between them, so a busy machine
affects all alike.

    python benchmarks/bench_env.py [--steps 96] [--repeat 2] [--num-envs 1 2 8 32] [--modes vector sync async]
                                   [--async-max 8] [--nthread N]
"""

from __future__ import annotations

import argparse
import sys
import time

import gymnasium as gym
import mujoco
import numpy as np

import ins_testbed
from ins_testbed.envs.align_timing import COLLECT
from ins_testbed.envs.batch import default_threads
from ins_testbed.envs.experiment import Experiment, Simulation

ENV = "InsTestbed/AlignTiming-v1"
VEC = "InsTestbed/AlignTimingVec-v1"


def bare_rate(timestep: float, seconds: float = 20.0) -> float:
    """Simulated s per wall s of a bare mj_step loop on the environment's model, in the run loop's chunks."""
    v = Simulation.of(Experiment(timestep=timestep)).vehicle
    d = mujoco.MjData(v.model)
    v.scene.initial_state(d)
    k = v.steps_per_chunk
    t = time.perf_counter()
    for _ in range(int(round(seconds / timestep)) // k):
        mujoco.mj_step(v.model, d, nstep=k)
    return seconds / (time.perf_counter() - t)


def single_rate(steps: int, seed: int) -> float:
    """Steps per wall s of one environment over ``steps`` steps from a reset (resets included)."""
    env = gym.make(ENV)
    t = time.perf_counter()
    env.reset(seed=seed)
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(COLLECT)
        if term or trunc:
            env.reset()
    rate = steps / (time.perf_counter() - t)
    env.close()
    return rate


def vector_rate(mode: str, n: int, steps: int, seed: int, nthread: int) -> float:
    """Total steps per wall s of a vector env of ``n`` environments over ``steps`` vector steps."""
    if mode == "vector":
        envs = gym.make_vec(VEC, num_envs=n, vectorization_mode="vector_entry_point", nthread=nthread)
    else:
        envs = gym.make_vec(ENV, num_envs=n, vectorization_mode=mode)
    actions = np.full(n, COLLECT)
    t = time.perf_counter()
    envs.reset(seed=seed)
    for _ in range(steps):
        envs.step(actions)
    rate = n * steps / (time.perf_counter() - t)
    envs.close()
    return rate


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=96, help="steps per environment per trial")
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--num-envs", type=int, nargs="+", default=[1, 2, 8, 32])
    p.add_argument("--modes", nargs="+", default=["vector", "sync", "async"], choices=["vector", "sync", "async"])
    p.add_argument("--async-max", type=int, default=8, help="largest N run with async (a process each)")
    p.add_argument("--nthread", type=int, default=None, help="rollout threads of the vector env (default: cores)")
    a = p.parse_args(argv)
    ins_testbed.register_envs()
    nthread = default_threads() if a.nthread is None else a.nthread
    spec = gym.make(ENV).unwrapped
    dec, ts = spec.decision_s, spec.timestep
    single_rate(4, 0)  # imports and caches warm
    bare, single = [], []
    for r in range(a.repeat):
        bare.append(bare_rate(ts))
        single.append(single_rate(a.steps, 100 + r))
    b, s = max(bare), max(single)
    print(f"machine: {default_threads()} cores; vector env rollouts on {nthread} threads; timestep {ts:g} s")
    print(f"bare mj_step loop        : {b:8.1f} simulated s / wall s")
    print(f"one env ({ENV}): {s:7.1f} steps/s, {s * dec:7.1f} simulated s / wall s, ratio to bare {s * dec / b:.3f}")
    print("  (target >= 0.7)")
    print(f"{'mode':8s} {'N':>4s} {'steps/s':>9s} {'sim s/s':>9s} {'x one env':>10s}")
    for n in a.num_envs:
        for mode in a.modes:
            if mode == "async" and n > a.async_max:
                continue
            steps = max(4, a.steps // max(1, n // 2)) if n > 8 else a.steps
            rate = max(vector_rate(mode, n, steps, 200 + r, nthread) for r in range(a.repeat))
            print(f"{mode:8s} {n:4d} {rate:9.1f} {rate * dec:9.1f} {rate / s:10.2f}")
    print("(target: vector N = 8 on 2 cores >= 1.7 x one env)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
