"""What a recording's close writes: the default blueprint, laid out with what was written, for a run closed
normally and for one interrupted (Ctrl-C), one blueprint in each file; and the freed heap pages that
:mod:`ins_testbed.envs.recording.memory` gives back to the system after each of :class:`RunRecorder`'s flushes."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from ins_testbed.envs.recording import RunRecorder
from ins_testbed.envs.recording.memory import release_free_memory
from ins_testbed.envs.testbed.sim import ParkedVehicle
from ins_testbed.report.reader import load_recording

from .recording_support import event_texts, read_blueprint


def _run(path, stop_after: int | None = None) -> None:
    """Three seconds of the parked vehicle in 0.5 s chunks, recorded with a named event; interrupted (Ctrl-C)
    after ``stop_after`` chunks where given."""
    tb = ParkedVehicle(chunk_s=0.5)
    with RunRecorder(path) as r:
        r.log_static({"command": "align", "site": {"lat_deg": 50.0}}, "navigation")
        r.log_scene_geometry(tb.model)
        r.schedule_events([(0.75, 0.8, "door fl slam, 37.5 N s")])
        for k, chunk in enumerate(tb.stream(3.0)):
            if k == stop_after:
                raise KeyboardInterrupt
            r.log_chunk(chunk)


def _layout(path) -> dict:
    """A recording's default blueprint as tab name -> its views (class, name, origin), ids aside (random)."""
    bp = read_blueprint(path)
    return {name: [(v.cls, v.name, v.origin) for v in bp.views_in(tab)] for name, tab in bp.tabs().items()}


def test_the_blueprint_goes_in_on_close_interrupted_or_not(tmp_path, verify_rrd):
    from rerun.chunk import RrdReader

    whole, stopped = tmp_path / "whole.rrd", tmp_path / "stopped.rrd"
    _run(whole)
    with pytest.raises(KeyboardInterrupt):
        _run(stopped, stop_after=4)
    verify_rrd(stopped)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["stopped.rrd", "whole.rrd"]  # no part file left
    for path in (whole, stopped):
        assert len(RrdReader(path).blueprints()) == 1
    layout = _layout(whole)
    assert "IMU" in layout and len(layout["IMU"]) >= 2
    assert _layout(stopped) == layout
    rec = load_recording(stopped)
    assert rec.times("imu/specific_force_m_s2")[-1] == pytest.approx(2.0)
    assert any("interrupted" in s for s in event_texts(rec)[1])


def _rss_bytes() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def test_freed_heap_pages_go_back_to_the_system():
    """On glibc, 20 MB of freed 100 kB blocks held between live ones (heap holes: resident until reused) leave
    the resident set when the memory is released; elsewhere nothing is done."""
    if platform.libc_ver()[0] != "glibc":
        assert release_free_memory() is False
        return
    blocks = [b"\x01" * 100_000 for _ in range(400)]  # under the mmap threshold: from the heap, pages touched
    del blocks[::2]  # every other block freed: holes between the live ones, which glibc does not trim itself
    before = _rss_bytes()
    assert release_free_memory() is True
    assert before - _rss_bytes() > 10e6  # most of the 20 MB of holes
    assert len(blocks) == 200


def test_a_fixed_mmap_threshold_unmaps_large_blocks_when_freed():
    """In a process of its own (the setting lasts the process: ``align --rrd`` makes it, the library never):
    with the threshold fixed, 200 kB blocks are mapped on their own, so freeing half of 40 MB of them drops the
    resident set at once; with glibc's own threshold, raised by the first freed mapping, they stay."""
    code = (
        "import os, sys\n"
        "from ins_testbed.envs.recording.memory import map_large_allocations\n"
        "fixed = sys.argv[1] == '1' and map_large_allocations()\n"
        "rss = lambda: int(open('/proc/self/statm').read().split()[1]) * os.sysconf('SC_PAGE_SIZE')\n"
        "first = b'\\x01' * 300_000; del first  # a mapped block freed: glibc's own threshold rises past it\n"
        "blocks = [b'\\x01' * 200_000 for _ in range(200)]\n"
        "before = rss(); del blocks[::2]\n"
        "print(fixed, (before - rss()) / 1e6)\n"
    )
    if platform.libc_ver()[0] != "glibc":
        pytest.skip("glibc's allocator only")
    out = {}
    for arg in ("1", "0"):
        done = subprocess.run([sys.executable, "-c", code, arg], capture_output=True, text=True, check=True)
        fixed, drop = done.stdout.split()
        out[arg] = (fixed, float(drop))
    assert out["1"][0] == "True" and out["1"][1] > 15  # most of the 20 MB freed left at once
    assert out["0"][1] < 5  # heap holes: resident until reused or trimmed
