"""Benchmark: a whole ``ins-testbed align`` run, process start included, against a bare MuJoCo loop.

Prints, from one run, per repetition: the CPU seconds per simulated second of a bare
``mj_step(model, data, nstep=k)`` loop on the compiled model that ``align`` builds (the same site, IMU
mount and physics timestep: the scene of :func:`ins_testbed.models.scene.build_scene`, in 2 s calls like
the run loop's chunks, no Python work between them) over the same simulated time (settling included),
then of ``ins-testbed align --duration T`` run as a child process (start, imports, simulation, IMU model,
alignment and output: ``getrusage(RUSAGE_CHILDREN)``, all its threads), then of the bare loop again; and
the ratio bare / command, the bare loop's figure the mean of the two that bracket the command (the host's
speed drifts from minute to minute, and neighbours share most of it).  The median ratio of ``--repeat``
repetitions is the result.  Target: at least 0.85.  Wall seconds are printed beside it.

The command runs with its bytecode cached, as an installed package has it (``pip install`` compiles it,
and a source checkout caches it on first import): ``PYTHONDONTWRITEBYTECODE`` is dropped from the child's
environment and ``PYTHONPYCACHEPREFIX`` points at a temporary folder that one short warm-up run fills, so
no ``__pycache__`` lands in the tree.  Where the environment forbids caching, every start would compile the
library's hundred-odd modules again (about 0.1 s of CPU); ``--no-bytecode-cache`` measures that case.

The fixed cost is printed beside each repetition: the CPU seconds of ``align --duration 1 --settle 0`` (the
process start, imports, the model's compilation, 1 simulated s and the output), run between the bare loop
before and the command, and the ratio of the rest (bare over the command's CPU less that start): what the
run loop, the IMU model and the method cost per simulated second, apart from the start.  Last, the ratio of
the rollouts alone (:func:`rollouts_alone`, run between the command and the bare loop after): the bare
loop's scene stepped in ``align``'s chunks with its per-step controls and only MuJoCo's calls timed, the
most the command could reach with no start and no Python.

    python benchmarks/bench_end_to_end.py [--duration 600] [--repeat 3] [--no-bytecode-cache] [ALIGN OPTIONS...]

Options it does not know go to ``align`` (e.g. ``--method coarse``, ``--imu tactical-fog``,
``--timestep 0.0025``); the bare loop uses the site, mount and timestep they give.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco

from ins_testbed.cli import build_parser
from ins_testbed.models.scene import ImuMount, Site, build_scene

#: Target of the ratio (bare-loop CPU s per simulated s over the command's).
TARGET = 0.85
#: Simulated seconds per ``mj_step`` call of the bare loop (the run loop's default chunk).
CALL_S = 2.0
#: Options of the start-cost run, before the user's (``align --duration 1``: no settling).
START_ARGS = ["--settle", "0"]


def _cpu(who: int) -> float:
    """User plus system CPU seconds of ``who`` (``RUSAGE_SELF`` or ``RUSAGE_CHILDREN``) so far."""
    r = resource.getrusage(who)
    return r.ru_utime + r.ru_stime


def align_args(duration: float, extra: list[str]) -> argparse.Namespace:
    """The options of ``ins-testbed align --duration DURATION EXTRA`` as the command parses them."""
    return build_parser().parse_args(["align", "--duration", f"{duration:g}", *extra])


def bare_loop(a: argparse.Namespace) -> tuple[float, float]:
    """CPU and wall seconds of ``mj_step`` over ``settle + duration`` simulated s (a: the align options), on
    a freshly compiled scene of the same site, mount and timestep."""
    scene = build_scene(*_scene_args(a), a.vehicle)
    m = scene.model
    d = mujoco.MjData(m)
    scene.initial_state(d)
    steps = int(round((a.settle + a.duration) / m.opt.timestep))
    k = max(1, int(round(CALL_S / m.opt.timestep)))
    c, t = _cpu(resource.RUSAGE_SELF), time.perf_counter()
    for _ in range(steps // k):
        mujoco.mj_step(m, d, nstep=k)
    if steps % k:
        mujoco.mj_step(m, d, nstep=steps % k)
    return _cpu(resource.RUSAGE_SELF) - c, time.perf_counter() - t


def _scene_args(a: argparse.Namespace) -> tuple[Site, ImuMount, float]:
    """The site, IMU mount and physics timestep (s) of the align options ``a``."""
    site = Site(a.lat, a.lon, a.azimuth, a.slope_pitch, a.slope_roll)
    return site, ImuMount(tuple(a.lever_arm), tuple(a.mount)), a.timestep


def rollouts_alone(a: argparse.Namespace) -> float:
    """CPU seconds of MuJoCo's rollouts alone in the run loop over ``settle + duration`` simulated s (a: the
    align options): the vehicle of the bare loop's scene (no disturbance), stepped chunk by chunk as ``align``
    steps it (chunks of :data:`~ins_testbed.envs.testbed.experiment.RUN_CHUNK_S`), with its per-step controls
    (the Earth's turn, the gravity corrections); only the rollout calls are timed (thread CPU), none of the
    Python around them.  Bare over this is the ratio the command would reach with no start and no Python at
    all: the cost of the controls and the rollout itself."""
    from ins_testbed.envs.testbed.experiment import RUN_CHUNK_S
    from ins_testbed.envs.testbed.sim import ParkedVehicle

    site, mount, timestep = _scene_args(a)
    v = ParkedVehicle(site, mount, None, timestep, a.imu_rate, vehicle=a.vehicle, chunk_s=RUN_CHUNK_S)
    left, cpu = int(round((a.settle + a.duration) / v.dt_out)), 0.0
    while left > 0:
        job = v._begin(v._next_outputs(left))
        c = time.thread_time()
        v._roll(job)
        cpu += time.thread_time() - c
        v._end(job)
        left -= job.n_out
    return cpu


def command() -> list[str]:
    """The ``ins-testbed`` console script beside this interpreter, or the same entry point through it."""
    script = Path(sys.executable).with_name("ins-testbed")
    if script.exists():
        return [str(script)]
    return [sys.executable, "-c", "import sys; from ins_testbed.cli import main; sys.exit(main())"]


def child_env(pycache: str | None) -> dict[str, str]:
    """The command's environment: this one, with bytecode cached under ``pycache`` (None: as it is)."""
    env = dict(os.environ)
    if pycache is not None:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = pycache
    return env


def whole_command(duration: float, extra: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """CPU (all the child's threads) and wall seconds of ``ins-testbed align --duration DURATION EXTRA``
    (``env``: the child's environment, default this one)."""
    argv = [*command(), "align", "--duration", f"{duration:g}", *extra]
    c, t = _cpu(resource.RUSAGE_CHILDREN), time.perf_counter()
    done = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    wall, cpu = time.perf_counter() - t, _cpu(resource.RUSAGE_CHILDREN) - c
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({done.returncode}): {done.stderr.strip()}")
    return cpu, wall


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=600.0, help="align --duration, s (default 600)")
    p.add_argument("--repeat", type=int, default=3, help="bracketed repetitions (default 3)")
    p.add_argument(
        "--no-bytecode-cache",
        action="store_true",
        help="run the command with the environment as it is (where it sets PYTHONDONTWRITEBYTECODE, every "
        "start compiles the library again)",
    )
    a, extra = p.parse_known_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-pycache-") as pycache:
        return _measure(a, extra, child_env(None if a.no_bytecode_cache else pycache))


def _measure(a: argparse.Namespace, extra: list[str], env: dict[str, str]) -> int:
    """The bracketed repetitions of ``main`` (``env``: the command's environment)."""
    opts = align_args(a.duration, extra)
    sim_s = opts.settle + opts.duration
    bare_loop(align_args(CALL_S, START_ARGS + extra))  # warm-up: MuJoCo's code and the model in cache
    first = whole_command(1.0, START_ARGS + extra, env)  # warm-up: fills the bytecode cache
    words = " ".join(["ins-testbed align --duration", f"{a.duration:g}", *extra])
    cache = "no bytecode cache" if "PYTHONPYCACHEPREFIX" not in env else "bytecode cached"
    print(f"{words}: {sim_s:g} simulated s at a {opts.timestep:g} s timestep ({cache})")
    print(f"  warm-up: align --duration 1 --settle 0 took {first[0]:.2f} s CPU, {first[1]:.2f} s wall")
    ratios, walls, starts, rests, ceilings = [], [], [], [], []
    for r in range(a.repeat):
        before = bare_loop(opts)
        start = whole_command(1.0, START_ARGS + extra, env)
        cmd = whole_command(a.duration, extra, env)
        alone = rollouts_alone(opts)
        after = bare_loop(opts)
        bare_cpu, bare_wall = (before[0] + after[0]) / 2, (before[1] + after[1]) / 2
        ratios.append(bare_cpu / cmd[0])
        walls.append(bare_wall / cmd[1])
        starts.append(start[0])
        rests.append(bare_cpu / (cmd[0] - start[0]))
        ceilings.append(bare_cpu / alone)
        ms = [1e3 * x / sim_s for x in (before[0], after[0], cmd[0], alone)]  # CPU ms per simulated s
        print(
            f"  {r + 1}: bare mj_step {ms[0]:.3f} / {ms[1]:.3f} ms CPU per simulated s (before / after), "
            f"command {ms[2]:.3f} ms CPU per simulated s ({cmd[0]:.2f} s CPU, {cmd[1]:.2f} s wall): "
            f"ratio {ratios[-1]:.3f} (wall {walls[-1]:.3f}); start {start[0]:.2f} s CPU, "
            f"ratio without it {rests[-1]:.3f}; rollouts alone {ms[3]:.3f} ms: ratio {ceilings[-1]:.3f}"
        )
    ratio = statistics.median(ratios)
    print(
        f"median ratio {ratio:.3f} of {len(ratios)} (target >= {TARGET}; per CPU s, process start included), "
        f"wall {statistics.median(walls):.3f}"
    )
    print(
        f"fixed cost (align --duration 1 --settle 0): median {statistics.median(starts):.2f} s CPU; "
        f"ratio without it: median {statistics.median(rests):.3f}"
    )
    print(f"rollouts alone (no start, no Python between chunks): median ratio {statistics.median(ceilings):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
