"""Benchmark: the AlignTiming environment, alone and vectorised, against a bare MuJoCo loop.

Prints, from one run (the policy always collects; simulated seconds are the agent's, ``decision_s`` per
step, so settling after a reset is not counted):

* a bare ``mj_step(model, data, nstep=k)`` loop on the environment's model at its timestep (2.5 ms), in
  simulated s per wall s;
* one environment (``gym.make``): steps/s, simulated s per wall s and the ratio to the bare loop
  (target >= 0.7), and the CPU ms per step of the calling thread alone (the environment's Python and
  numpy work; MuJoCo's rollouts run on a worker thread) beside the bare loop's CPU ms per step;
* the single env's look-ahead (its next block of simulation rolling out while the agent steps through
  this one): steps/s with it over steps/s without, paired per trial on the same day;
* one environment keeping 4 days (``keep_days=4``, ``rl train --days``): steps/s simulating whole days and
  replaying them, and the resident memory per day kept;
* a guide to what the machine's cores give together: bare MuJoCo in one process per core over one wall
  window, against one process alone, per trial;
* the vector environment (``vectorization_mode="vector_entry_point"``) at each ``--num-envs``: in this
  process (``vector``, MuJoCo rollouts on ``--nthread`` threads, default the cores) and in worker processes
  (``workers``: one per core, each stepping its share of the environments as one batch), beside
  gymnasium's ``sync`` and ``async`` vector envs of the same environment: total steps/s, simulated s per
  wall s, and the ratio to the single env (target: N = 8 on 2 cores >= 1.7).  Every vector env is warmed
  first (a reset and a step on other seeds, not counted): a fresh process's first reset imports
  ``scipy.stats`` for seconds, and the single env is measured warm too.

Each figure but the guide (printed per trial) is the best of ``--repeat`` trials; the bare loop is
measured between them, so a busy machine affects all alike.  Each vector trial also runs the single env
just before it and prints its ratio to that one (``paired``, mean +- SE of the trials, and each trial):
the host's speed drifts by tens of percent from minute to minute, and a ratio of neighbours cancels most
of it.  Beside the wall figures, the bare loop,
the single env and the in-process vector envs (``vector``, ``sync``) give simulated s per CPU s of this
process (all its threads): on a loaded machine that ratio is the work the env adds, whatever the load
(``workers`` and ``async`` run in other processes: no CPU figure).

    python benchmarks/bench_env.py [--steps 96] [--repeat 2] [--num-envs 1 2 8 32]
                                   [--modes vector workers sync async]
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
from ins_testbed.envs.align_timing.env import COLLECT
from ins_testbed.envs.align_timing.episode import SIM_BLOCK_S
from ins_testbed.envs.testbed.batch import default_threads
from ins_testbed.envs.testbed.experiment import Experiment, Simulation

ENV = "InsTestbed/AlignTiming-v1"
VEC = "InsTestbed/AlignTimingVec-v1"


def _paired(ratios: list[float], digits: int = 2) -> str:
    """Paired ratios as ``mean +- SE (each, ...)`` (no SE for one)."""
    spread = f" +- {np.std(ratios, ddof=1) / np.sqrt(len(ratios)):.{digits}f}" if len(ratios) > 1 else ""
    return f"{np.mean(ratios):.{digits}f}{spread} ({', '.join(f'{x:.{digits}f}' for x in ratios)})"


def _clock() -> tuple[float, float]:
    return time.perf_counter(), time.process_time()


def _rates(count: float, start: tuple[float, float]) -> tuple[float, float]:
    """``count`` per wall s and per CPU s of this process since ``start``."""
    wall, cpu = _clock()
    return count / (wall - start[0]), count / max(cpu - start[1], 1e-9)


def _bare_loop(timestep: float):
    """The environment's model, a data at its parked state and the run loop's chunk (physics steps): the
    environment's, :data:`SIM_BLOCK_S` (the commands' undisturbed runs step longer ones)."""
    v = Simulation.of(Experiment(timestep=timestep), chunk_s=SIM_BLOCK_S).vehicle
    d = mujoco.MjData(v.model)
    v.scene.initial_state(d)
    return v.model, d, v.steps_per_chunk


def bare_rate(timestep: float, seconds: float = 20.0) -> tuple[float, float]:
    """Simulated s per wall s and per CPU s of a bare mj_step loop on the environment's model, in the run
    loop's chunks."""
    m, d, k = _bare_loop(timestep)
    t = _clock()
    for _ in range(int(round(seconds / timestep)) // k):
        mujoco.mj_step(m, d, nstep=k)
    return _rates(seconds, t)


def _bare_for(timestep: float, wall_s: float, start, out) -> None:
    """In a child process: build the model, wait for the others (``start``, a barrier), then step a bare
    mj_step loop for ``wall_s`` s of wall time; put its simulated s per wall s on ``out``."""
    m, d, k = _bare_loop(timestep)
    start.wait()
    t0 = time.perf_counter()
    n = 0
    while time.perf_counter() - t0 < wall_s:
        mujoco.mj_step(m, d, nstep=k)
        n += k
    out.put(n * timestep / (time.perf_counter() - t0))


def _bare_processes(ctx, n: int, timestep: float, wall_s: float) -> float:
    """Total simulated s per wall s of ``n`` bare loops, one per process, running over the same wall window."""
    q, start = ctx.Queue(), ctx.Barrier(n)
    procs = [ctx.Process(target=_bare_for, args=(timestep, wall_s, start, q)) for _ in range(n)]
    for pr in procs:
        pr.start()
    try:
        got = [q.get(timeout=120.0 + wall_s) for _ in procs]
    finally:
        for pr in procs:
            pr.join(timeout=10.0)
            if pr.is_alive():
                pr.kill()
    return sum(got)


def parallel_guide(timestep: float, repeat: int, wall_s: float = 3.0) -> list[float]:
    """What the cores give for pure MuJoCo work: per trial, the total simulated s per wall s of one bare
    mj_step loop in each of ``default_threads()`` processes stepping over the same wall window (a barrier
    starts them together), over one such process alone just after; ``repeat`` trials, alternated.  A guide
    to what two cores give here (2.0 on two free ones), not a bound on a vector env, which may do less work
    per env."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    n = default_threads()
    return [
        _bare_processes(ctx, n, timestep, wall_s) / _bare_processes(ctx, 1, timestep, wall_s) for _ in range(repeat)
    ]


def single_rate(steps: int, seed: int, ahead: bool = True) -> tuple[float, float, float]:
    """Steps per wall s and per CPU s of one environment over ``steps`` steps from a reset (resets included),
    and the CPU ms per step of the calling thread alone (the work outside MuJoCo's rollouts, which run on a
    worker thread), steps only.  ``ahead=False``: without the look-ahead (each block rolled out when the
    agent reaches it, as before it)."""
    env = gym.make(ENV)
    env.unwrapped._roll_ahead = ahead
    t = _clock()
    env.reset(seed=seed)
    main = 0.0
    for _ in range(steps):
        t0 = time.thread_time()
        _, _, term, trunc, _ = env.step(COLLECT)
        main += time.thread_time() - t0
        if term or trunc:
            env.reset()
    rates = _rates(steps, t)
    env.close()
    return (*rates, 1e3 * main / steps)


def kept_days(days: int, seed: int) -> tuple[float, float, float]:
    """One environment with ``keep_days=days`` plays ``days`` whole days (always collect, to the step
    limit), then each again: steps per wall s of the first pass (simulated) and of the second (replayed),
    and the growth of this process's resident memory per day kept, MB."""
    import psutil

    env = gym.make(ENV, keep_days=days)
    env.reset(seed=seed - 1)  # imports and caches warm: not counted
    proc = psutil.Process()

    def play() -> float:
        t0, n = time.perf_counter(), 0
        for d in range(days):
            env.reset(seed=seed + d)
            done = False
            while not done:
                _, _, term, trunc, _ = env.step(COLLECT)
                n, done = n + 1, term or trunc
        return n / (time.perf_counter() - t0)

    rss0 = proc.memory_info().rss
    fresh = play()
    per_day = (proc.memory_info().rss - rss0) / days / 1e6
    replayed = play()
    env.close()
    return fresh, replayed, per_day


def vector_rate(mode: str, n: int, steps: int, seed: int, nthread: int) -> tuple[float, float]:
    """Total steps per wall s and per CPU s of this process of a vector env of ``n`` environments over
    ``steps`` vector steps."""
    if mode == "vector":
        envs = gym.make_vec(VEC, num_envs=n, vectorization_mode="vector_entry_point", nthread=nthread)
    elif mode == "workers":
        workers = min(n, default_threads())
        envs = gym.make_vec(VEC, num_envs=n, vectorization_mode="vector_entry_point", workers=workers)
    else:
        envs = gym.make_vec(ENV, num_envs=n, vectorization_mode=mode)
    actions = np.full(n, COLLECT)
    envs.reset(seed=seed + 10_000)  # warm: a process's first reset imports scipy.stats (seconds), not counted
    envs.step(actions)
    t = _clock()
    envs.reset(seed=seed)
    for _ in range(steps):
        envs.step(actions)
    rates = _rates(n * steps, t)
    envs.close()
    return rates


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=96, help="steps per environment per trial")
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--num-envs", type=int, nargs="+", default=[1, 2, 8, 32])
    modes = ["vector", "workers", "sync", "async"]
    p.add_argument("--modes", nargs="+", default=modes, choices=modes)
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
    b_cpu, s_cpu = max(c for _, c in bare), max(c for _, c, _ in single)
    s_main = min(m for _, _, m in single)
    b, s = b[0], s[0]
    print(f"machine: {default_threads()} cores; vector env rollouts on {nthread} threads; timestep {ts:g} s")
    print(f"bare mj_step loop        : {b:8.1f} simulated s / wall s, {b_cpu:8.1f} simulated s / CPU s")
    print(f"one env ({ENV}): {s:7.1f} steps/s, {s * dec:7.1f} simulated s / wall s, ratio to bare {s * dec / b:.3f}")
    print(f"  per CPU s: {s_cpu * dec:7.1f} simulated s / CPU s, ratio to bare {s_cpu * dec / b_cpu:.3f}")
    bare_ms = 1e3 * dec / b_cpu
    print(f"  calling thread (outside MuJoCo): {s_main:.2f} CPU ms per step; bare MuJoCo {bare_ms:.2f} CPU ms per step")
    pairs = [x[0] * dec / y[0] for x, y in zip(single, bare)]  # each trial's single env over the bare loop before it
    print(f"  ratio to bare paired per trial: {_paired(pairs, 3)}")
    print("  (target >= 0.7)")
    gain = []
    for r in range(a.repeat):  # paired on one day, the order alternated so that drift cancels
        order = (True, False) if r % 2 == 0 else (False, True)
        rates = {ahead: single_rate(a.steps, 500 + r, ahead=ahead)[0] for ahead in order}
        gain.append(rates[True] / rates[False])
    print(f"  the look-ahead (the next block rolling out while the agent steps), x steps/s: {_paired(gain)}")
    fresh, replayed, mb = kept_days(4, 300)
    print(
        f"  keep_days=4, 4 whole days then again: {fresh:.1f} steps/s simulated, {replayed:.1f} replayed "
        f"({replayed / fresh:.0f} x); {mb:.1f} MB resident per day kept"
    )
    head = ("mode", "N", "steps/s", "sim s/s", "x one env", "sim s/CPU s", "x one env", "paired x one env")
    print("{:8s} {:>4s} {:>9s} {:>9s} {:>10s} {:>12s} {:>10s}  {}".format(*head))
    for n in a.num_envs:
        for mode in a.modes:
            if mode == "async" and n > a.async_max:
                continue
            steps = max(4, a.steps // max(1, n // 2)) if n > 8 else a.steps
            trials, paired = [], []
            for r in range(a.repeat):
                alone = single_rate(a.steps, 400 + r)[0]  # the single env just before: the trial's own baseline
                trials.append(vector_rate(mode, n, steps, 200 + r, nthread))
                paired.append(trials[-1][0] / alone)
            rate, cpu = max(w for w, _ in trials), max(c for _, c in trials)
            in_process = mode in ("vector", "sync")
            per_cpu = f"{cpu * dec:12.1f} {cpu / s_cpu:10.2f}" if in_process else f"{'-':>12s} {'-':>10s}"
            print(f"{mode:8s} {n:4d} {rate:9.1f} {rate * dec:9.1f} {rate / s:10.2f} {per_cpu}  {_paired(paired)}")
    print("(target: vector N = 8 on 2 cores >= 1.7 x one env, wall; 'paired': each trial against the single env")
    print(" measured just before it, mean +- SE of the trials)")
    guide = parallel_guide(ts, a.repeat)
    print(
        f"guide: {default_threads()} bare mj_step processes over one wall window give "
        + ", ".join(f"{g:.2f}" for g in guide)
        + " x one alone (per trial; pure MuJoCo work, not a bound on the envs above)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
