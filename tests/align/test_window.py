"""The growing window: each point is a coarse alignment on its prefix; chunked running sums are the
whole record's; the window sums' means are the plain means."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ins_testbed import align
from ins_testbed.align.window import WindowSums, WindowTracker, growing_window_estimates
from ins_testbed.models import frames
from ins_testbed.models.earth import OMEGA_IE

DT = 0.005


def _parked(n: int, seed: int = 7):
    """A parked IMU at 47 deg latitude: f_b, w_b (n, 3), t (n,), the constant truth dcm_nb (n, 3, 3)."""
    rng = np.random.default_rng(seed)
    lat = math.radians(47.0)
    dcm_ns = frames.dcm_from_euler(1.1, 0.03, -0.02)
    w_n = OMEGA_IE * np.array([0.0, math.cos(lat), math.sin(lat)])
    w = dcm_ns.T @ w_n + 2e-6 * rng.standard_normal((n, 3))
    f = dcm_ns.T @ np.array([0.0, 0.0, 9.81]) + 1e-3 * rng.standard_normal((n, 3))
    return f, w, np.arange(1, n + 1) * DT, np.tile(dcm_ns, (n, 1, 1)), lat


def test_growing_window_matches_coarse_align_on_prefixes():
    """Each growing-window point equals align.coarse_align on that prefix (the independent, per-window path)."""
    n = 1000
    f, w, t, dcm_nb, lat = _parked(n)
    errors = align.ImuErrors(arw=2e-6 * math.sqrt(DT), vrw=1e-3 * math.sqrt(DT), gyro_bias_sigma=1e-8)
    est = growing_window_estimates(f, w, t, dcm_nb, dt_s=DT, n_points=40, errors=errors, lat_true_rad=lat)
    assert len(est.t) == 40 and est.t[-1] == pytest.approx(n * DT)
    for i in (0, 17, 39):
        k = int(round(est.t[i] / DT))
        ref = align.coarse_align(f[:k], w[:k], errors=errors, averaging_time=k * DT)
        assert est.estimate["latitude"][i] == pytest.approx(ref.latitude, abs=1e-12)
        for q in ("azimuth", "pitch", "roll"):
            assert est.estimate[q][i] == pytest.approx(getattr(ref, q), abs=1e-12)
            assert est.sigma[q][i] == pytest.approx(ref.sigma[q], rel=1e-9)
        assert est.sigma["latitude"][i] == pytest.approx(ref.sigma["latitude"], rel=1e-9)
    # The error band shrinks as the window grows (white noise dominates here): 1/sqrt(T).
    s = est.sigma["azimuth"]
    assert s[-1] < s[0] * math.sqrt(est.t[0] / est.t[-1]) * 1.5
    # The truth is the (constant) attitude the record was made with, and the latitude given.
    az, pitch, roll = frames.euler_from_dcm(dcm_nb[0])
    np.testing.assert_allclose(est.truth["azimuth"], az, atol=1e-12)
    np.testing.assert_allclose(est.truth["pitch"], pitch, atol=1e-12)
    np.testing.assert_allclose(est.truth["roll"], roll, atol=1e-12)
    np.testing.assert_array_equal(est.truth["latitude"], lat)


def test_tracker_fed_in_chunks_gives_the_whole_record_estimates():
    """Fed chunk by chunk (ragged chunks, one of a single sample), the tracker's window ends and
    estimates are those of the whole record at once: the running sums carry across chunks.  A chunk
    after the window is full is ignored."""
    n = 997
    f, w, t, dcm_nb, lat = _parked(n, seed=3)
    whole = growing_window_estimates(f, w, t, dcm_nb, dt_s=DT, n_points=50, lat_true_rad=lat)
    tracker = WindowTracker(n, DT, 50, lat_true_rad=lat)
    cuts = [0, 1, 13, 200, 201, 640, n]
    parts = [tracker.update(f[a:b], w[a:b], t[a:b], dcm_nb[a:b]) for a, b in zip(cuts[:-1], cuts[1:])]
    assert tracker.complete and tracker.update(f[:5], w[:5], t[:5]) is None  # beyond the window: ignored
    got = [p for p in parts if p is not None]
    np.testing.assert_array_equal(np.concatenate([p.t for p in got]), whole.t)
    for q in ("latitude", "azimuth", "roll", "pitch"):
        np.testing.assert_allclose(np.concatenate([p.estimate[q] for p in got]), whole.estimate[q], atol=1e-12)
        np.testing.assert_allclose(np.concatenate([p.truth[q] for p in got]), whole.truth[q], atol=1e-12)


def test_tracker_without_truth_attitude_reports_nan():
    f, w, t, _, lat = _parked(100)
    est = growing_window_estimates(f, w, t, dt_s=DT, n_points=5, lat_true_rad=lat)
    assert np.all(np.isnan(est.truth["azimuth"])) and np.all(np.isfinite(est.estimate["azimuth"]))


def test_window_sums_of_stretches_are_the_means_of_all_samples():
    f, w, _, dcm_nb, _ = _parked(300, seed=11)
    sums = WindowSums()
    for a, b in ((0, 50), (120, 121), (200, 300)):
        sums.add(f[a:b], w[a:b], dcm_nb[a:b])
    keep = np.r_[0:50, 120:121, 200:300]
    assert sums.n == keep.size
    np.testing.assert_allclose(sums.f_mean_b, f[keep].mean(axis=0), rtol=1e-13)
    np.testing.assert_allclose(sums.w_mean_b, w[keep].mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(frames.mean_dcm(sums.dcm_sum_nb), dcm_nb[0], atol=1e-12)
    sums.add(f[:2], w[:2])  # a stretch without the truth: the attitude sum is unknown from then on
    assert sums.dcm_sum_nb is None and sums.n == keep.size + 2


def test_window_sums_refuse_mismatched_stretches():
    with pytest.raises(ValueError, match=r"w_b \(4, 3\)"):
        WindowSums().add(np.zeros((5, 3)), np.zeros((4, 3)))
