"""What a recording's close writes: the default blueprint, laid out with what was written, for a run closed
normally and for one interrupted (Ctrl-C), one blueprint in each file; and the large-allocation setting of
:mod:`ins_testbed.envs.recording.memory` that :class:`RunRecorder` makes."""

from __future__ import annotations

import platform

import pytest

from ins_testbed.envs.recording import RunRecorder
from ins_testbed.envs.recording.memory import map_large_allocations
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


def test_large_allocations_are_mapped():
    """On glibc the mmap threshold is fixed (once: asked again, it says the same); elsewhere nothing is set."""
    if platform.libc_ver()[0] != "glibc":
        assert map_large_allocations() is False
        return
    assert map_large_allocations() is True and map_large_allocations() is True
