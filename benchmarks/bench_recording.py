"""Benchmark: what writing a Rerun recording adds to a run's wall time.

Prints, from one run: the wall time of simulating ``--sim-seconds`` of the default scene at 200 Hz
(``ParkedVehicle.stream``, chunks discarded) and of the same simulation logged by
:class:`ins_testbed.envs.recording.RunRecorder` (static metadata and scene, every IMU sample with its truth
pose and stillness truth, the growing-window estimates with their 1-sigma, the events, and the
file closed with its footer; then, timed apart, the compaction ``RunRecorder(compact=True)`` does on close),
and their ratio; CPU time of the process (all threads, Rerun's
encoder included) is printed beside it, as it is less sensitive to a busy machine.  Target: ratio <= 1.20 for an hour
(``--sim-seconds 3600``, the default).  With ``--repeat`` > 1 the two are interleaved and the best
of each is taken, so that a busy machine affects both alike.

    python benchmarks/bench_recording.py [--sim-seconds 3600] [--imu navigation] [--repeat 1]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from ins_testbed.envs.recording import RunRecorder, default_blueprint, window_errors
from ins_testbed.envs.recording.compaction import compact_rrd
from ins_testbed.envs.testbed.experiment import Experiment, Simulation
from ins_testbed.envs.testbed.sim import ParkedVehicle


def bench_plain(tb: ParkedVehicle, seconds: float) -> tuple[float, float]:
    tb.reset()
    t, c = time.perf_counter(), time.process_time()
    for _ in tb.stream(seconds):
        pass
    return time.perf_counter() - t, time.process_time() - c


def bench_recorded(tb: ParkedVehicle, seconds: float, exp: Experiment, path: Path) -> tuple[float, float]:
    tb.reset()
    t, c = time.perf_counter(), time.process_time()
    with RunRecorder(path, compact=False) as rec:
        rec.log_static(exp.describe(), exp.imu)
        rec.log_scene_geometry(tb.model)
        rec.start_window(
            0.0, seconds, errors=window_errors(tb.imu_spec), dcm_bs=exp.mount.dcm_bs, lat_true_rad=exp.site.lat_rad
        )
        for chunk in tb.stream(seconds):
            rec.log_chunk(chunk)
    return time.perf_counter() - t, time.process_time() - c


def bench_compaction(path: Path) -> tuple[float, float, int, int]:
    """Wall and CPU time of compacting a closed recording, and its chunk counts before and after."""
    from rerun.chunk import RrdReader

    before = len(RrdReader(path).stream().to_chunks())
    t, c = time.perf_counter(), time.process_time()
    compact_rrd(path, default_blueprint())
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    return wall, cpu, before, len(RrdReader(path).stream().to_chunks())


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sim-seconds", type=float, default=3600.0, help="simulated seconds per run (default 3600)")
    p.add_argument("--imu", default="navigation", help="IMU preset (default navigation)")
    p.add_argument("--repeat", type=int, default=1, help="interleaved trials, best of each (default 1)")
    a = p.parse_args(argv)
    exp = Experiment(imu=a.imu, duration=a.sim_seconds, settle=0.0)
    tb = Simulation.of(exp).vehicle
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.rrd"
        bench_recorded(tb, 2.0, exp, path)  # warm-up (imports, first file)
        plain, recorded = [], []
        for _ in range(max(1, a.repeat)):
            plain.append(bench_plain(tb, a.sim_seconds))
            recorded.append(bench_recorded(tb, a.sim_seconds, exp, path))
        size_mb = path.stat().st_size / 1e6
        c_s, c_cpu, chunks_before, chunks_after = bench_compaction(path)
    (p_s, p_cpu), (r_s, r_cpu) = min(plain), min(recorded)
    n = round(a.sim_seconds / tb.dt_out)
    print(
        f"{a.sim_seconds:g} simulated s, {n} IMU samples at {1 / tb.dt_out:g} Hz, IMU {a.imu}, "
        f"chunk {tb.outputs_per_chunk * tb.dt_out:g} s"
    )
    print(f"simulation only      : {p_s:8.2f} s wall, {p_cpu:8.2f} s CPU (all threads)")
    print(f"simulation + .rrd    : {r_s:8.2f} s wall, {r_cpu:8.2f} s CPU  ({size_mb:.1f} MB file)")
    print(f"compaction on close  : {c_s:8.2f} s wall, {c_cpu:8.2f} s CPU  ({chunks_before} -> {chunks_after} chunks)")
    print(f"ratio recorded/plain : {r_s / p_s:.3f} wall  (target <= 1.20), {r_cpu / p_cpu:.3f} CPU")
    print(f"  with compaction    : {(r_s + c_s) / p_s:.3f} wall, {(r_cpu + c_cpu) / p_cpu:.3f} CPU")
    return 0


if __name__ == "__main__":
    sys.exit(main())
