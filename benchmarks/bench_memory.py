"""Peak memory of ``ins-testbed align`` and ``montecarlo`` against the simulated duration: flat, not growing with it.

Prints, from one run, a table of the peak resident set size (RSS, MB) of ``ins-testbed align --duration T``
for each alignment method (``coarse``, ``i0``, ``i0-nolat``, ``kf``, ``auto``) at a short and a long T, and
their ratio (target at most 1.10: the alignment keeps running sums and, for kf, 13 numbers a second, not
the record); with ``--rrd``, of the default ``auto`` with ``--rrd`` (the Rerun recording: the chunks go to
the file as they are simulated, 60 s columns at a time, the estimates are formed on the stream, and the
file is not rewritten on close); then of one ``montecarlo`` worker at the two durations (``--jobs 1``: the
runs in the process, which is then the worker), and of the default method over ``--hours`` (default 8: 28,800 s;
target under 200 MB), with ``--rrd`` also recorded over ``--rrd-hours`` (default ``--hours``; same target;
its file checked by ``rerun rrd verify``).  Each command runs in a child of its own small measuring
process, which reads the child's peak with ``getrusage(RUSAGE_CHILDREN).ru_maxrss`` once it has exited, so
each peak is that command's alone (its interpreter start included).  The physics timestep defaults to 5 ms
to keep the long runs short; the IMU output (200 Hz), and hence what an alignment keeps, is the same as at 1 ms.

    python benchmarks/bench_memory.py [--short 600] [--long 3600] [--hours 8] [--timestep 0.005]
                                      [--imu ideal] [--methods coarse i0 i0-nolat kf auto] [--rrd]
                                      [--mc-runs 2] [--rrd-hours H]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

#: The measuring process: runs its arguments as its only child, then prints that child's peak RSS (kB).
_MEASURE = """
import resource, subprocess, sys
out = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
sys.stderr.write(out.stderr[-2000:])
print("PEAK_RSS_KB", resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
sys.exit(out.returncode)
"""
#: The command itself: ``ins-testbed ARGV`` in a fresh interpreter.
_CLI = "import sys; from ins_testbed.cli import main; sys.exit(main(sys.argv[1:]))"
METHODS = ("coarse", "i0", "i0-nolat", "kf", "auto")
#: Target of the ratio of the long run's peak to the short run's.
RATIO_TARGET = 1.10
#: Target of the default method's peak over ``--hours``, MB.
HOURS_TARGET_MB = 200.0


def peak_rss_mb(argv: list) -> tuple[float, float]:
    """Peak RSS (MB) of ``ins-testbed ARGV`` in a fresh interpreter (``RUSAGE_CHILDREN`` of a measuring
    process whose only child it is), and its wall time, s."""
    t0 = time.perf_counter()
    cmd = [sys.executable, "-c", _MEASURE, sys.executable, "-c", _CLI, *argv]
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode:
        raise SystemExit(f"ins-testbed {' '.join(argv)} failed ({out.returncode}): {out.stderr.strip()[-500:]}")
    line = next(x for x in out.stdout.splitlines() if x.startswith("PEAK_RSS_KB"))
    return int(line.split()[1]) / 1024.0, time.perf_counter() - t0


def align_argv(duration_s: float, a, method: str = "auto", rrd: str | None = None) -> list:
    """``align`` of ``duration_s`` simulated s with the benchmark's IMU and timestep."""
    argv = ["align", "--json", "--imu", a.imu, "--duration", f"{duration_s:g}", "--timestep", f"{a.timestep:g}"]
    return [*argv, "--method", method, *(["--rrd", rrd] if rrd else [])]


def montecarlo_argv(duration_s: float, a, out_dir: str) -> list:
    """One ``montecarlo`` worker: ``--jobs 1`` (the runs in the process), ``--runs`` runs of ``duration_s``."""
    argv = ["montecarlo", "--json", "--jobs", "1", "--runs", str(a.mc_runs), "--imu", a.imu]
    return [*argv, "--duration", f"{duration_s:g}", "--timestep", f"{a.timestep:g}", "--out", out_dir]


def row(label: str, short: tuple, long_: tuple) -> str:
    """One table row: the two peaks (MB), their ratio and the two wall times (s)."""
    ratio = long_[0] / short[0]
    mark = "" if ratio <= RATIO_TARGET else " (over)"
    return f"| {label} | {short[0]:.1f} | {long_[0]:.1f} | {ratio:.3f}{mark} | {short[1]:.0f} + {long_[1]:.0f} |"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--short", type=float, default=600.0, help="short run, simulated s (default 600)")
    p.add_argument("--long", type=float, default=3600.0, help="long run, simulated s (default 3600)")
    p.add_argument("--hours", type=float, default=8.0, help="the default method's long run, h (default 8; 0: none)")
    p.add_argument("--timestep", type=float, default=5e-3, help="physics timestep, s (default 0.005)")
    p.add_argument("--imu", default="ideal", help="IMU preset (default ideal)")
    p.add_argument("--methods", nargs="*", default=list(METHODS), choices=METHODS, help="alignment methods")
    p.add_argument("--mc-runs", type=int, default=2, help="runs of the montecarlo worker (default 2; 0: none)")
    p.add_argument("--rrd", action="store_true", help="also align --rrd (the default auto) at both durations")
    p.add_argument("--rrd-hours", type=float, help="with --rrd: the recording's long run, h (default --hours; 0: none)")
    a = p.parse_args(argv)
    rrd_hours = (a.hours if a.rrd_hours is None else a.rrd_hours) if a.rrd else 0.0
    print(f"peak RSS, MB; --imu {a.imu} --timestep {a.timestep:g}; {os.cpu_count()} CPUs")
    print(f"| command | {a.short:g} s | {a.long:g} s | ratio | wall [s] |")
    print("|---|---:|---:|---:|---:|")
    for m in a.methods:
        print(row(f"align --method {m}", *(peak_rss_mb(align_argv(d, a, m)) for d in (a.short, a.long))), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        if a.rrd:
            runs = [peak_rss_mb(align_argv(d, a, rrd=os.path.join(tmp, f"r{d:g}.rrd"))) for d in (a.short, a.long)]
            print(row("align --method auto --rrd (Rerun recording)", *runs), flush=True)
        if a.mc_runs:
            runs = [peak_rss_mb(montecarlo_argv(d, a, os.path.join(tmp, f"mc{d:g}"))) for d in (a.short, a.long)]
            print(row(f"montecarlo --jobs 1 --runs {a.mc_runs} (one worker)", *runs), flush=True)
    print(f"ratio target: at most {RATIO_TARGET:.2f}")
    if a.hours > 0:
        print(hours_line("align (default auto)", a.hours, *peak_rss_mb(align_argv(a.hours * 3600.0, a))), flush=True)
    if rrd_hours > 0:
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "long.rrd")
            run = peak_rss_mb(align_argv(rrd_hours * 3600.0, a, rrd=path))
            rerun = os.path.join(os.path.dirname(sys.executable), "rerun")
            verified = subprocess.run([rerun, "rrd", "verify", path], capture_output=True)
            size = os.path.getsize(path) / 1e6
        line = hours_line("align (default auto) --rrd", rrd_hours, *run)
        print(f"{line}; the file {size:.0f} MB, rerun rrd verify exit {verified.returncode}")
    return 0


def hours_line(label: str, hours: float, peak: float, wall: float) -> str:
    """The long run's line: its peak RSS (MB) against :data:`HOURS_TARGET_MB` and its wall time (s)."""
    verdict = "under" if peak < HOURS_TARGET_MB else "OVER"
    return (
        f"{label} --duration {hours * 3600.0:g} ({hours:g} h): peak RSS {peak:.1f} MB, {verdict} the target of "
        f"{HOURS_TARGET_MB:g} MB ({wall:.0f} s wall)"
    )


if __name__ == "__main__":
    sys.exit(main())
