"""kf run later from what it keeps of each block (align/fine_blocks.py): the same numbers as kf fed the
increments, a store of 13 numbers a block whatever the sample rate, no limit on the window's length."""

from types import SimpleNamespace

import numpy as np
import pytest

from ins_testbed.align import ImuErrors, WindowAligner, coarse_align, kf_align
from ins_testbed.align.fine import DEFAULT_PHI_SIGMA, KfAligner
from ins_testbed.align.fine_blocks import BlockStore, KfBlocks
from ins_testbed.align.zupt import sway_zupt_sigma
from ins_testbed.models.units import DEG_PER_H, MICRO_G

from .sway_support import D, add_errors, cached_record

SPEC = ImuErrors(
    arw=np.deg2rad(0.002) / 60.0, vrw=5.0 * MICRO_G, gyro_bias_sigma=0.003 * DEG_PER_H, accel_bias_sigma=25 * MICRO_G
)
HISTORY = ("time", "azimuth", "pitch", "roll", "sigma_azimuth", "phi_cov", "gyro_bias_b", "state_sigma")


def _chunks(n, rng):
    """Chunk bounds of a record of n samples: odd sizes, some empty."""
    sizes = [1, 199, 0, 1, 201, *rng.integers(0, 3000, 60)]
    edges = np.minimum(np.cumsum([0, *sizes]), n)
    return [*zip(edges[:-1], edges[1:]), (edges[-1], n)]


def _same(a, b, history=True):
    assert (a.azimuth, a.pitch, a.roll, a.sigma, a.duration) == (b.azimuth, b.pitch, b.roll, b.sigma, b.duration)
    assert np.array_equal(a.dcm, b.dcm) and np.array_equal(a.phi_cov, b.phi_cov)
    assert np.array_equal(a.gyro_bias_b, b.gyro_bias_b) and np.array_equal(a.velocity_n, b.velocity_n)
    for f in HISTORY if history else ():
        assert np.array_equal(getattr(a.history, f), getattr(b.history, f)), f


def test_kf_run_later_on_the_kept_blocks_equals_kf_fed_the_increments():
    rec = cached_record(45.0, 300.0, rocking=True)
    dth, dvl = add_errors(rec, np.random.default_rng(2), arw=SPEC.arw, vrw=SPEC.vrw)
    lat, start = D(45.02), rec.dcm(0.0)
    whole = kf_align(dth, dvl, rec.dt, lat, start, errors=SPEC, zupt_sigma=0.01)
    blocks, store = KfBlocks(rec.dt, 200), BlockStore(200)
    for s, e in _chunks(rec.n, np.random.default_rng(5)):
        store.append(blocks.update(dth[s:e], dvl[s:e]))
    assert len(store) == 300 and blocks.n == rec.n
    later = KfAligner(rec.dt, lat, start, errors=SPEC, zupt_sigma=0.01)
    later.feed(store.blocks(0, 123))  # in two parts, as they come
    later.feed(store.blocks(123))
    _same(later.estimate(), whole)
    last = KfAligner(rec.dt, lat, start, errors=SPEC, zupt_sigma=0.01, history=False)
    last.feed(store.blocks())
    a = last.estimate()
    _same(a, whole, history=False)
    assert a.history.time.tolist() == [300.0] and last.n_updates == 300 and last.n_samples == rec.n
    with pytest.raises(ValueError, match=r"blocks ending at sample 400 do not follow the filter's last update"):
        KfAligner(rec.dt, lat, start).feed(store.blocks(1))
    with pytest.raises(ValueError, match=r"blocks ending at sample 200 do not follow the store's \(next 60200\)"):
        store.append(store.blocks(0, 2))


def test_window_kf_equals_kf_on_the_window_from_i0_nolat():
    """``--method kf`` on a window is kf_align on its increments from the whole window's i0-nolat."""
    rec = cached_record(45.0, 300.0, rocking=True)
    dth, dvl = add_errors(rec, np.random.default_rng(3), arw=SPEC.arw, vrw=SPEC.vrw)
    c = coarse_align(dvl.mean(axis=0) / rec.dt, dth.mean(axis=0) / rec.dt, errors=SPEC, averaging_time=300.0)
    a = WindowAligner("kf", rec.dt, SPEC, samples=rec.n)
    for s, e in _chunks(rec.n, np.random.default_rng(4)):
        a.update(dth[s:e], dvl[s:e])
    r = a.estimate(c)
    nl = WindowAligner("i0-nolat", rec.dt, SPEC, samples=rec.n)
    nl.update(dth, dvl)
    start = nl.estimate(c).estimate
    zupt = sway_zupt_sigma(a.sway_rate_rms())  # the rule --method kf takes (align/zupt.py)
    # the start's prior: the default plus i0-nolat's own covariance, with its covariance with the biases
    prior = SimpleNamespace(
        dcm=start.dcm_b0_i0,
        phi_cov=np.diag(np.square(DEFAULT_PHI_SIGMA)) + start.start_cov[:, :3],
        phi_bias_cov=start.start_cov[:, 3:],
    )
    whole = kf_align(dth, dvl, rec.dt, start.latitude, prior, errors=SPEC, zupt_sigma=zupt)
    assert r.method == "kf" and zupt > 1e-3
    _same(r.estimate, whole)


def test_the_kept_store_grows_with_the_seconds_not_the_samples():
    """The same 60 s at 200 Hz and at 2000 Hz (10 times the samples, each increment split in ten) keep the
    same store; 10 times the seconds keep 10 times its blocks, at most 2 x 104 bytes a second."""
    rec = cached_record(45.0, 60.0)
    sizes = {}
    for rate in (1, 10):
        a = WindowAligner("auto", rec.dt / rate, SPEC)
        th, dv = np.repeat(rec.dtheta_b / rate, rate, axis=0), np.repeat(rec.dvel_b / rate, rate, axis=0)
        for s in range(0, th.shape[0], 1000 * rate):  # 10 times the chunks too
            a.update(th[s : s + 1000 * rate], dv[s : s + 1000 * rate])
        assert a.n_samples == rec.n * rate and not hasattr(a, "_parts")
        sizes[rate] = (len(a.kf_store), a.kf_store.nbytes)
    assert sizes[1] == sizes[10] and sizes[1][0] == 60
    a = WindowAligner("kf", rec.dt, SPEC)
    for _ in range(10):  # 600 s
        a.update(rec.dtheta_b, rec.dvel_b)
    assert len(a.kf_store) == 600 and a.kf_store.nbytes <= 2 * 104 * 600
    assert WindowAligner("coarse", rec.dt).kf_store is None and WindowAligner("i0", rec.dt).kf_store is None


def test_kf_takes_a_window_of_any_length():
    WindowAligner("kf", 0.005, samples=5_760_000)  # 8 h at 200 Hz: no limit on the window's length
    with pytest.raises(ValueError, match=r"samples per block k = 0 must be a whole number >= 1"):
        KfBlocks(0.005, 0)
