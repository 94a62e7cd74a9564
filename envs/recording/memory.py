"""A long recording's memory given back to the system: :func:`map_large_allocations`.

glibc's allocator serves a block of at least its mmap threshold (128 kB at the start) from a mapping of
its own, unmapped when it is freed; but it raises the threshold to the size of each such block freed (up
to 32 MB), so that after the first few a run's temporary arrays (a flush's columns, the converted
chunks Rerun encodes, kf's track formed at the end) come from the heap, whose freed holes are kept and
fragment: the resident size of an 8 h recording then rose with its duration and by tens of MB at its end.
Fixing the threshold (``mallopt(M_MMAP_THRESHOLD)``, which also stops its adjustment) keeps every block
of 128 kB and more mapped and unmapped on its own, as the first ones were.

The setting is the process's, for the rest of its life (a gym environment recording with
``render_mode="rerun"`` makes it for its training too), and it costs time: each such block's pages are faulted
in again every time it is allocated.  A 300 s ``rocking`` simulation took 450k minor page faults instead of 8k
and about 1.5 times the CPU time, 7.1-7.2 s against 4.7-4.9 (``python tools/mmap_threshold.py``,
docs/performance.md).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

#: ``M_MMAP_THRESHOLD`` of glibc's ``mallopt``.
_M_MMAP_THRESHOLD = -3
#: Blocks of at least this many bytes are mapped on their own (glibc's initial threshold).
MMAP_THRESHOLD_BYTES = 128 * 2**10


@functools.cache
def map_large_allocations() -> bool:
    """Fix glibc's mmap threshold at :data:`MMAP_THRESHOLD_BYTES` for this process (once); True where it
    was set, False where the C library is not glibc (nothing changed)."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (musl, macOS, Windows): left as it is
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES))
