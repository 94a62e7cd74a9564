"""kf's results formed of its updates packed in rows (align/fine_results.py): the history at every update is the
filter stopped there, bit for bit, across the blocks the rows are packed in and those the history is formed
in; it grows by about 0.5 kB an update where the covariance and state of each update kept as arrays took
2.1 kB, and forming the history holds little more than the history itself."""

import dataclasses
import tracemalloc

import numpy as np
import pytest

from ins_testbed.align import fine_results
from ins_testbed.align.fine import KfAligner

from .sway_support import D, add_errors, cached_record
from .test_fine_blocks import SPEC


def _record():
    rec = cached_record(45.0, 300.0, rocking=True)
    return rec, *add_errors(rec, np.random.default_rng(3), arw=SPEC.arw, vrw=SPEC.vrw)


@pytest.mark.parametrize("result_block", [fine_results.RESULT_BLOCK, 11])
def test_history_at_each_update_is_the_filter_stopped_there(monkeypatch, result_block):
    """Packed 7 updates at a time (the ends and starts of blocks, the last updates not yet packed) and formed
    ``result_block`` at a time (11: blocks across the packed ones and the frames' pieces): the history at
    update i is, bit for bit, the result of a filter fed the first i + 1 updates' samples keeping its last
    update only."""
    monkeypatch.setattr(fine_results, "UPDATE_BLOCK", 7)
    monkeypatch.setattr(fine_results, "RESULT_BLOCK", result_block)
    rec, dth, dvl = _record()
    lat, start = D(45.02), rec.dcm(0.0)
    whole = KfAligner(rec.dt, lat, start, errors=SPEC, zupt_sigma=0.01)
    whole.update(dth, dvl)
    h = whole.estimate().history
    assert len(h.time) == 300
    for i in (0, 5, 6, 7, 13, 14, 150, 293, 294, 299):
        stopped = KfAligner(rec.dt, lat, start, errors=SPEC, zupt_sigma=0.01, history=False)
        n = (i + 1) * stopped.k
        stopped.update(dth[:n], dvl[:n])
        b = stopped.estimate()
        for f in dataclasses.fields(h):
            assert np.array_equal(getattr(h, f.name)[i], getattr(b.history, f.name)[0]), (i, f.name)
        assert (b.azimuth, b.pitch, b.roll) == (h.azimuth[i], h.pitch[i], h.roll[i])
        assert np.array_equal(b.phi_cov, h.phi_cov[i]) and np.array_equal(b.accel_bias_b, h.accel_bias_b[i])


def test_history_grows_by_half_a_kilobyte_an_update(monkeypatch):
    """The memory a filter keeps (tracemalloc: numpy's arrays included) grows by 296 bytes of packed row
    and 216 of attitude frames an update (511 measured), 1500 updates against 3000 (whole blocks of 100, none
    pending)."""
    monkeypatch.setattr(fine_results, "UPDATE_BLOCK", 100)
    rec, dth, dvl = _record()
    kept = []
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        kf = KfAligner(rec.dt, D(45.02), rec.dcm(0.0), errors=SPEC, zupt_sigma=0.01, update_s=0.1)
        for s, e in ((0, rec.n // 2), (rec.n // 2, rec.n)):
            kf.update(dth[s:e], dvl[s:e])
            kept.append((kf.n_updates, tracemalloc.get_traced_memory()[0] - before))
    finally:
        tracemalloc.stop()
    (m1, b1), (m2, b2) = kept
    assert (m1, m2) == (1500, 3000)
    per_update = (b2 - b1) / (m2 - m1)
    assert per_update < 600, per_update  # 511 measured


def test_forming_the_history_holds_little_more_than_it(monkeypatch):
    """The history of 3000 updates (0.27 kB each kept) formed 500 at a time: the peak while it is formed
    (tracemalloc) is under 0.6 kB an update over what was kept before (0.54 measured: the history and one
    block's temporaries; 1.29 kB formed at once)."""
    monkeypatch.setattr(fine_results, "RESULT_BLOCK", 500)
    rec, dth, dvl = _record()
    kf = KfAligner(rec.dt, D(45.02), rec.dcm(0.0), errors=SPEC, zupt_sigma=0.01, update_s=0.1)
    kf.update(dth, dvl)
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        tracemalloc.reset_peak()
        h = kf.estimate().history
        peak = tracemalloc.get_traced_memory()[1] - before
    finally:
        tracemalloc.stop()
    assert len(h.time) == 3000
    assert peak / 3000 < 600, peak / 3000
