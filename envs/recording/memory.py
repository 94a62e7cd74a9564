"""A long recording's freed memory given back to the system: :func:`release_free_memory`.

glibc's allocator serves a block below its mmap threshold from the heap (the threshold starts at 128 kB and
rises to the size of each mapped block freed, up to 32 MB), so a run's larger temporary arrays (a flush's
columns, the chunks Rerun encodes, kf's track formed at the end) come from the heap after the first few, and
the holes they leave when freed stay resident until reused: the resident size of an 8 h recording rose with
its duration and by tens of MB at its end.  :func:`release_free_memory` (``malloc_trim(0)``) hands every
free page of the heap back to the system; :class:`ins_testbed.envs.recording.RunRecorder` calls it after
each flush (once a minute of simulated data) and around the tracks formed at the run's end.  The
allocator itself is left as it is: fixing the threshold instead (``mallopt(M_MMAP_THRESHOLD)``) maps and
unmaps every large block on its own, and its page faults made a swaying run's simulation about 1.5 times
slower for the rest of the process (``python tools/mmap_threshold.py``); :func:`map_large_allocations`
does that, for a process that records one long run and ends (``ins-testbed align --rrd`` calls it).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools


@functools.cache
def _glibc(name: str, argtypes: tuple):
    """glibc's function ``name`` (returning int, taking ``argtypes``), or None where the C library is not glibc
    (musl, macOS, Windows)."""
    try:
        fn = getattr(ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6"), name)
    except (OSError, AttributeError):
        return None
    fn.argtypes, fn.restype = list(argtypes), ctypes.c_int
    return fn


def release_free_memory() -> bool:
    """Give the allocator's free heap pages back to the system (glibc ``malloc_trim(0)``, some ms for a
    heap of 100 MB); False where the C library is not glibc (nothing done)."""
    trim = _glibc("malloc_trim", (ctypes.c_size_t,))
    if trim is None:
        return False
    trim(0)
    return True


#: ``M_MMAP_THRESHOLD`` of glibc's ``mallopt``.
_M_MMAP_THRESHOLD = -3
#: Blocks of at least this many bytes are mapped on their own (glibc's initial threshold).
MMAP_THRESHOLD_BYTES = 128 * 2**10


@functools.cache
def map_large_allocations() -> bool:
    """Fix glibc's mmap threshold at :data:`MMAP_THRESHOLD_BYTES` for the rest of this process (once): every
    block of 128 kB and more is then mapped on its own and unmapped when freed, never a heap hole.  For a
    process that records one long run and ends (``ins-testbed align --rrd``): an 8 h recording peaks some
    10 MB lower, but each large temporary is faulted in again every time (a swaying run's simulation about
    1.5 times the CPU, ``python tools/mmap_threshold.py``), so the library never sets it itself.  True
    where it was set, False where the C library is not glibc (nothing changed)."""
    mallopt = _glibc("mallopt", (ctypes.c_int, ctypes.c_int))
    return mallopt is not None and bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES))
