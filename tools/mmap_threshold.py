"""What a fixed glibc mmap threshold would cost the simulation (why the recorder trims the heap instead).

Fixing the threshold (``mallopt(M_MMAP_THRESHOLD)``) would keep a long recording's large temporary arrays out
of the heap, but for the whole process and for good: every block of at least that size is then mapped when
allocated and unmapped when freed, so its pages are faulted in (and zeroed) again each time.
:class:`ins_testbed.envs.recording.RunRecorder` leaves the allocator as it is and hands the heap's free pages
back after each flush (:mod:`ins_testbed.envs.recording.memory`).  This script simulates 300 s of ``rocking``
and of ``calm`` (navigation IMU) in a fresh process with the threshold left to glibc (``0``) or fixed at
``BYTES``, and prints the CPU time and the minor page faults of each (the faults do not depend on how busy
the machine is; the CPU time does).

Usage: ``python tools/mmap_threshold.py 0`` and ``python tools/mmap_threshold.py 131072`` (Linux, glibc).
"""

from __future__ import annotations

import ctypes
import resource
import sys
import time

#: ``M_MMAP_THRESHOLD`` of glibc's ``mallopt``.
M_MMAP_THRESHOLD = -3


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    threshold = int(argv[0]) if argv else 0
    if threshold and ctypes.CDLL("libc.so.6").mallopt(M_MMAP_THRESHOLD, threshold) != 1:
        print(f"mallopt refused {threshold}", file=sys.stderr)
        return 2
    from ins_testbed.envs.testbed.experiment import Experiment, Simulation

    out = []
    for scenario in ("rocking", "calm"):
        sim = Simulation.of(Experiment(imu="navigation", scenario=scenario, duration=300.0, settle=0.0, seed=1))
        faults, cpu = resource.getrusage(resource.RUSAGE_SELF).ru_minflt, time.process_time()
        sim.run()
        cpu, faults = time.process_time() - cpu, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults
        out.append(f"{scenario} {cpu:.2f} s CPU, {faults / 1e3:.0f}k minor faults")
    print(f"threshold {threshold or 'glibc default (dynamic)'}: " + "; ".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
