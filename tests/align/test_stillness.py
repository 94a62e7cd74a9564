"""Stillness detectors: closed-form expectations and false-alarm rates at rest, vibration, streaming, scoring."""

import math
import subprocess
import sys

import numpy as np
import pytest

from ins_testbed.align.stillness import (
    DETECTORS,
    SIGMA_A_FLOOR,
    StillnessDetector,
    chi2_isf_approx,
    detect,
    detector_statistic,
    detector_statistics,
    noise_sigmas,
    score,
    threshold_for_false_alarm,
    window_samples,
)
from ins_testbed.models.earth import OMEGA_IE, earth_rate_n, normal_gravity
from ins_testbed.models.frames import dcm_from_euler

LAT = np.deg2rad(47.0)
G = float(normal_gravity(LAT))
SIGMA_A = 2e-3  # m/s^2 per sample
SIGMA_W = 5e-4  # rad/s per sample
DCM_NB = dcm_from_euler(np.deg2rad(30.0), np.deg2rad(10.0), np.deg2rad(-20.0))
F_REST = DCM_NB.T @ np.array([0.0, 0.0, G])  # specific force at rest, body frame, |F_REST| = g
W_EARTH = DCM_NB.T @ earth_rate_n(LAT)  # Earth rate, body frame

#: E[T] under the still hypothesis (white noise, no Earth rate), W T ~ chi2(dof): see align.stillness.
DOF = {"shoe": lambda W: 6 * W - 2, "mv": lambda W: 3 * (W - 1), "mag": lambda W: W, "are": lambda W: 3 * W}


def rest(n, rng, rate=(0.0, 0.0, 0.0), sigma_a=SIGMA_A, sigma_w=SIGMA_W):
    return (F_REST + sigma_a * rng.standard_normal((n, 3)), rate + sigma_w * rng.standard_normal((n, 3)))


def independent_windows(stat, W):
    """Statistics of non-overlapping windows (independent under white noise)."""
    return stat[W - 1 :: W]


@pytest.fixture(scope="module")
def still_record():
    """10-sample windows of white noise at rest, and the statistics of 40000 independent ones."""
    W, M = 10, 40_000
    f, w = rest(W * M, np.random.default_rng(5))
    stats = {
        name: independent_windows(detector_statistic(name, f, w, W, SIGMA_A, SIGMA_W, g=G), W) for name in DETECTORS
    }
    return W, f[: W * 2000], w[: W * 2000], stats


@pytest.mark.parametrize("name", DETECTORS)
def test_mean_statistic_at_rest_matches_chi_square_expectation(name, still_record):
    W, _, _, stats = still_record
    t = stats[name]
    expected = DOF[name](W) / W  # shoe 6 - 2/W, mv 3 (W-1)/W, mag 1, are 3
    sd_mean = math.sqrt(2.0 * DOF[name](W)) / W / math.sqrt(t.size)
    assert abs(t.mean() - expected) < 5.0 * sd_mean, (t.mean(), expected, sd_mean)
    # the variance is that of chi2(dof) / W as well (to 5 % at 40000 windows)
    assert abs(t.var() / (2.0 * DOF[name](W) / W**2) - 1.0) < 0.05


@pytest.mark.parametrize("name", DETECTORS)
@pytest.mark.parametrize("p", [0.05, 0.01])
def test_false_alarm_rate_at_chi_square_threshold(name, p, still_record):
    W, f, w, stats = still_record
    gamma = threshold_for_false_alarm(name, SIGMA_A, SIGMA_W, W, p)
    moving = stats[name] >= gamma
    sd = math.sqrt(p * (1.0 - p) / moving.size)
    assert abs(moving.mean() - p) < 4.5 * sd, (moving.mean(), p)
    # detect() is the same decision
    still = independent_windows(detect(name, f, w, W, SIGMA_A, SIGMA_W, gamma, g=G), W)
    np.testing.assert_array_equal(still, ~moving[: still.size])


@pytest.mark.parametrize("name", ["are", "shoe"])
def test_earth_rate_makes_the_rate_statistics_non_central(name):
    # a navigation-grade gyro: its noise is far below the floor, so sigma_w is the Earth rate
    dt, W = 0.01, 10
    sigma_a, sigma_w = noise_sigmas(SIGMA_A * math.sqrt(dt), 1e-9, dt)
    assert sigma_w == OMEGA_IE
    rng = np.random.default_rng(7)
    f, w = rest(W * 40_000, rng, rate=W_EARTH, sigma_a=sigma_a, sigma_w=sigma_w)
    t = independent_windows(detector_statistic(name, f, w, W, sigma_a, sigma_w, g=G), W)
    # noise of sigma_w plus a constant rate of sigma_w: E[T] gains |w_rest|^2 / sigma_w^2 = 1
    expected = DOF[name](W) / W + 1.0
    assert abs(t.mean() - expected) < 5.0 * math.sqrt(2.0 * (DOF[name](W) + 2 * W)) / W / math.sqrt(t.size)
    p = 0.05
    fa = np.mean(t >= threshold_for_false_alarm(name, sigma_a, sigma_w, W, p, rate_rad_s=OMEGA_IE))
    assert abs(fa - p) < 4.5 * math.sqrt(p * (1 - p) / t.size)
    # the central threshold ignores the Earth rate and raises far more false alarms
    assert np.mean(t >= threshold_for_false_alarm(name, sigma_a, sigma_w, W, p)) > 2.0 * p


def test_wilson_hilferty_and_sankaran_agree_with_scipy():
    stats = pytest.importorskip("scipy.stats")
    worst = 0.0
    for dof in (10, 27, 58, 300, 1198):
        for p in (1e-3, 1e-2, 0.05, 0.2):
            for nc in (0.0, 1.0, 10.0, 100.0, 3.0 * dof):
                exact = stats.ncx2.isf(p, dof, nc) if nc else stats.chi2.isf(p, dof)
                err = abs(chi2_isf_approx(p, dof, nc) / exact - 1.0)
                assert err < (0.007 if dof < 27 else 0.002 if dof < 300 else 1e-4), (dof, p, nc, err)
                worst = max(worst, err)
    assert worst > 1e-3  # an approximation, yet within the stated bounds
    # and threshold_for_false_alarm's two methods on one detector
    a = threshold_for_false_alarm("are", SIGMA_A, SIGMA_W, 50, 0.01, method="scipy")
    b = threshold_for_false_alarm("are", SIGMA_A, SIGMA_W, 50, 0.01, method="wilson-hilferty")
    assert a == pytest.approx(stats.chi2.isf(0.01, 150) / 50, rel=1e-12)
    assert b == pytest.approx(a, rel=2e-3)


def test_vibration_is_detected_as_moving_by_all_four():
    fs, W, hz = 100.0, 20, 15.0  # 20 samples at 100 Hz hold exactly 3 periods of 15 Hz
    n_still, n_vib = 200, 200
    rng = np.random.default_rng(11)
    f, w = rest(2 * n_still + n_vib, rng)
    t = np.arange(n_vib) / fs
    u = F_REST / G
    v = u + np.cross(u, [1.0, 0.0, 0.0]) / np.linalg.norm(np.cross(u, [1.0, 0.0, 0.0]))
    v /= np.linalg.norm(v)  # 45 deg from the vertical: u . v = cos 45 deg
    amp_a, amp_w = 10.0 * SIGMA_A, 10.0 * SIGMA_W
    vib = slice(n_still, n_still + n_vib)
    f[vib] += amp_a * np.sin(2 * np.pi * hz * t + 0.3)[:, None] * v
    w[vib] += amp_w * np.sin(2 * np.pi * hz * t + 1.1)[:, None] * np.array([0.0, 0.6, 0.8])
    # E[T] over whole periods: a sinusoid of amplitude A adds A^2 / 2 of variance along its axis
    add_a, add_w = amp_a**2 / (2 * SIGMA_A**2), amp_w**2 / (2 * SIGMA_W**2)  # 50 each
    expected = {
        "shoe": 6 - 2 / W + add_a + add_w,
        "mv": 3 * (W - 1) / W + add_a,
        "mag": 1 + add_a * float(u @ v) ** 2,
        "are": 3 + add_w,
    }
    inside = np.arange(n_still + W - 1, n_still + n_vib)  # windows wholly in the vibration
    quiet = np.r_[np.arange(W - 1, n_still), np.arange(n_still + n_vib + W - 1, f.shape[0])]
    p = 0.01
    for name in DETECTORS:
        stat = detector_statistic(name, f, w, W, SIGMA_A, SIGMA_W, g=G)
        gamma = threshold_for_false_alarm(name, SIGMA_A, SIGMA_W, W, p)
        assert np.all(stat[inside] >= gamma), name
        assert np.mean(stat[quiet] < gamma) > 1 - 5 * p, name
        assert stat[inside].mean() == pytest.approx(expected[name], rel=0.1), name


def direct(name, f, w, W, sigma_a, sigma_w, g, dtype=float):
    """The paper's formulas, window by window (g None: mean |f| of samples 0..k), in ``dtype``."""
    f, w, sigma_a, sigma_w = (np.asarray(x, dtype) for x in (f, w, sigma_a, sigma_w))
    out = np.full(len(f), np.nan, dtype)
    for k in range(W - 1, len(f)):
        a, r = f[k - W + 1 : k + 1], w[k - W + 1 : k + 1]
        ab = a.mean(axis=0)
        gk = np.sqrt(np.sum(f[: k + 1] ** 2, axis=1)).mean() if g is None else dtype(g)
        out[k] = {
            "shoe": lambda: np.mean(
                np.sum((a - gk * ab / np.sqrt(np.sum(ab**2))) ** 2, 1) / sigma_a**2 + np.sum(r**2, 1) / sigma_w**2
            ),
            "mv": lambda: np.sum((a - ab) ** 2) / (sigma_a**2 * W),
            "mag": lambda: np.sum((np.sqrt(np.sum(a**2, axis=1)) - gk) ** 2) / (sigma_a**2 * W),
            "are": lambda: np.sum(r**2) / (sigma_w**2 * W),
        }[name]()
    return out


def mixed_record(n, rng):
    """Rest with bursts of strong motion and a tilt step: the kind of record a detector scores."""
    f, w = rest(n, rng)
    f[n // 4 : n // 2] += 3.0 * np.sin(0.9 * np.arange(n // 2 - n // 4))[:, None] * np.array([0.2, 1.0, -0.4])
    w[n // 4 : n // 2] += 0.2 * rng.standard_normal((n // 2 - n // 4, 3))
    f[3 * n // 4 :] = DCM_NB.T @ np.array([0.05, 0.0, G]) + SIGMA_A * rng.standard_normal((n - 3 * n // 4, 3))
    return f, w


@pytest.mark.parametrize("g", [G, None])
@pytest.mark.parametrize("name", DETECTORS)
def test_statistic_equals_the_papers_formulas_window_by_window(name, g):
    f, w = mixed_record(700, np.random.default_rng(2))
    got = detector_statistic(name, f, w, 23, SIGMA_A, SIGMA_W, g=g)
    ref = direct(name, f, w, 23, SIGMA_A, SIGMA_W, g)
    assert np.all(np.isnan(got[:22])) and np.all(np.isfinite(got[22:]))
    np.testing.assert_allclose(got[22:], ref[22:], rtol=1e-9)


def test_quiet_window_after_violent_motion_keeps_full_precision():
    # 10^4 samples of +-50 m/s^2 and 5 rad/s, then rest with a per-sample noise of 1e-6 m/s^2 and
    # 1e-8 rad/s: a running cumulative sum would lose every digit of the quiet windows here
    rng = np.random.default_rng(3)
    n_m, n_q, W = 10_000, 400, 20
    sa, sw = 1e-6, 1e-8
    f_q, w_q = rest(n_q, rng, sigma_a=sa, sigma_w=sw)
    f = np.concatenate([F_REST + 50.0 * rng.standard_normal((n_m, 3)), f_q])
    w = np.concatenate([5.0 * rng.standard_normal((n_m, 3)), w_q])
    quiet = np.arange(n_m + W - 1, n_m + n_q)
    # reference in extended precision where the platform has it: the float64 inputs themselves carry
    # 1e-15 g of rounding, 1e-9 of a 1e-6 deviation, which a float64 two-pass reference adds again
    wide = np.finfo(np.longdouble).eps < 1e-18
    for name in DETECTORS:
        got = detector_statistic(name, f, w, W, sa, sw, g=G)[quiet]
        ref = direct(name, f[n_m:], w[n_m:], W, sa, sw, G, np.longdouble)[quiet - n_m].astype(float)
        # |f| in float64 rounds by 1e-15 g, 1e-9 of the quiet spread: mag and shoe cannot do better
        rtol = (5e-9 if name in ("mag", "shoe") else 1e-12) if wide else 1e-6
        np.testing.assert_allclose(got, ref, rtol=rtol, err_msg=name)
        assert 0.5 < np.mean(got) < 7.0, name  # the statistics of rest, not of rounding noise


@pytest.mark.parametrize("gravity", [{"g": G}, {}, {"lat_rad": LAT}])
@pytest.mark.parametrize("name", DETECTORS)
def test_streaming_in_random_chunks_is_bit_identical_to_batch(name, gravity):
    rng = np.random.default_rng(hash((name, tuple(gravity))) % 2**32)
    f, w = mixed_record(2_000, rng)
    W, gamma = 37, 4.0
    stat = detector_statistic(name, f, w, W, SIGMA_A, SIGMA_W, **gravity)
    still = detect(name, f, w, W, SIGMA_A, SIGMA_W, gamma, **gravity)
    for _ in range(3):
        det = StillnessDetector(name, W, SIGMA_A, SIGMA_W, gamma, **gravity)
        cuts = np.sort(rng.integers(0, f.shape[0] + 1, size=rng.integers(5, 120)))
        outs = [det.update(a, b) for a, b in zip(np.split(f, cuts), np.split(w, cuts))]  # empty chunks too
        assert det.n_seen == f.shape[0]
        np.testing.assert_array_equal(np.concatenate([o[0] for o in outs]), stat)
        np.testing.assert_array_equal(np.concatenate([o[1] for o in outs]), still)
    det.reset()
    np.testing.assert_array_equal(
        np.concatenate([det.update(f[i : i + 1], w[i : i + 1])[0] for i in range(300)]), stat[:300]
    )


@pytest.mark.parametrize("gravity", [{"g": G}, {}, {"lat_rad": LAT}])
def test_statistics_sharing_their_sums_are_bit_identical_to_each_alone(gravity):
    f, w = mixed_record(1_000, np.random.default_rng(11))
    for names in (DETECTORS, ("are", "shoe"), ("mv",), ()):
        got = detector_statistics(f, w, 37, SIGMA_A, SIGMA_W, names=names, **gravity)
        assert tuple(got) == names
        for name in names:
            np.testing.assert_array_equal(got[name], detector_statistic(name, f, w, 37, SIGMA_A, SIGMA_W, **gravity))
    short = detector_statistics(f[:20], w[:20], 37, SIGMA_A, SIGMA_W, **gravity)
    assert all(s.shape == (20,) and np.all(np.isnan(s)) for s in short.values())
    with pytest.raises(ValueError, match="window"):
        detector_statistics(f, w, 1, SIGMA_A, SIGMA_W, names=("are", "mv"))


@pytest.mark.parametrize("gravity", [{"g": G}, {}, {"lat_rad": LAT}])
def test_a_batch_of_records_is_bit_identical_to_each_record_alone(gravity):
    # records of violent and quiet motion side by side, one NaN-free batch of B = 5
    rng = np.random.default_rng(12)
    recs = [mixed_record(149, rng) for _ in range(5)]
    recs[2] = rest(149, rng)
    f, w = np.stack([r[0] for r in recs]), np.stack([r[1] for r in recs])
    got = detector_statistics(f, w, 50, SIGMA_A, SIGMA_W, **gravity)
    for name in DETECTORS:
        assert got[name].shape == (5, 149)
        for b, (fb, wb) in enumerate(recs):
            alone = detector_statistic(name, fb, wb, 50, SIGMA_A, SIGMA_W, **gravity)
            np.testing.assert_array_equal(got[name][b], alone)
    short = detector_statistics(f[:, :20], w[:, :20], 50, SIGMA_A, SIGMA_W, **gravity)
    assert all(s.shape == (5, 20) and np.all(np.isnan(s)) for s in short.values())
    f[3, 17, 1] = np.nan
    with pytest.raises(ValueError, match=r"f_b sample \(3, 17\)"):
        detector_statistics(f, w, 50, SIGMA_A, SIGMA_W)
    with pytest.raises(ValueError, match=r"\(n, 3\) with"):
        detector_statistic("are", f, w, 50, SIGMA_A, SIGMA_W)  # one record only


def test_gravity_options():
    f, w = mixed_record(300, np.random.default_rng(4))
    a = detector_statistic("mag", f, w, 10, SIGMA_A, SIGMA_W, lat_rad=LAT)
    np.testing.assert_array_equal(a, detector_statistic("mag", f, w, 10, SIGMA_A, SIGMA_W, G))
    # a gravity error of one sigma_a adds 1 to MAG
    b = detector_statistic("mag", f[:70], w[:70], 10, SIGMA_A, SIGMA_W, G + SIGMA_A)
    assert np.nanmean(b - a[:70]) == pytest.approx(1.0, abs=0.15)
    with pytest.raises(ValueError, match="not both"):
        detector_statistic("mag", f, w, 10, SIGMA_A, SIGMA_W, G, lat_rad=LAT)
    with pytest.raises(ValueError, match="latitude"):
        detector_statistic("mag", f, w, 10, SIGMA_A, SIGMA_W, lat_rad=2.0)


def test_fewer_samples_than_the_window_give_nan_and_moving():
    f, w = rest(5, np.random.default_rng(0))
    assert np.all(np.isnan(detector_statistic("are", f, w, 6, SIGMA_A, SIGMA_W)))
    assert not np.any(detect("are", f, w, 6, SIGMA_A, SIGMA_W, 100.0))


def test_noise_sigmas_and_window_samples():
    dt = 0.005
    vrw, arw = 1e-4, 2e-5  # m/s/sqrt(s), rad/sqrt(s)
    assert noise_sigmas(vrw, arw, dt) == (pytest.approx(vrw / math.sqrt(dt)), pytest.approx(arw / math.sqrt(dt)))
    assert noise_sigmas(0.0, 0.0, dt) == (SIGMA_A_FLOOR, OMEGA_IE)  # an ideal IMU gets the floors
    assert noise_sigmas(0.0, 0.0, dt, floor_a=0.3, floor_w=0.2) == (0.3, 0.2)
    with pytest.raises(ValueError, match="divide by zero"):
        noise_sigmas(0.0, arw, dt, floor_a=0.0)
    with pytest.raises(ValueError, match="arw_rad_rts = -1"):
        noise_sigmas(vrw, -1.0, dt)
    with pytest.raises(ValueError, match="dt = 0"):
        noise_sigmas(vrw, arw, 0.0)
    assert window_samples(0.5, 0.01) == 50
    assert window_samples(0.104, 0.01) == 10
    with pytest.raises(ValueError, match="half a sample"):
        window_samples(0.004, 0.01)


def test_score_on_a_hand_made_label_sequence():
    dt = 0.1
    true = np.array([1, 1, 0, 0, 0, 1, 1, 1, 1, 0, 0, 1, 1, 1, 0, 1], bool)
    pred = np.array([0, 1, 0, 0, 1, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 1], bool)
    s = score(pred, true, dt)
    # TP = {1, 7, 8, 15}, FP = {4, 9}, FN = {0, 5, 6, 11, 12, 13}; 6 moving samples
    assert s["precision"] == pytest.approx(4 / 6)
    assert s["recall"] == pytest.approx(4 / 10)
    assert s["f1"] == pytest.approx(0.5)
    assert s["false_still_fraction"] == pytest.approx(2 / 6)
    # moving -> still at 5 (first still declared at 7), 11 (none in 11..13), 15 (at once)
    assert s["n_transitions"] == 3 and s["n_missed"] == 1
    np.testing.assert_allclose(s["latencies_s"], [0.2, np.nan, 0.0])
    assert s["latency_mean_s"] == pytest.approx(0.1)
    assert s["latency_max_s"] == pytest.approx(0.2)
    # a record that is still throughout has no transitions; a detector that never says still, no precision
    s = score(np.zeros(5, bool), np.ones(5, bool), dt)
    assert s["n_transitions"] == 0 and math.isnan(s["latency_mean_s"]) and math.isnan(s["precision"])
    assert s["recall"] == 0.0 and math.isnan(s["false_still_fraction"])


def test_bad_inputs_are_refused_with_the_value_named():
    f, w = rest(50, np.random.default_rng(0))
    args = (f, w, 10, SIGMA_A, SIGMA_W)
    with pytest.raises(ValueError, match="'zupt'.*shoe, mv, mag, are"):
        detector_statistic("zupt", *args)
    for bad in (0, -3, 2.5, True, "ten", float("nan")):
        with pytest.raises(ValueError, match="window"):
            detector_statistic("are", f, w, bad, SIGMA_A, SIGMA_W)
    with pytest.raises(ValueError, match="'mv'"):
        detector_statistic("mv", f, w, 1, SIGMA_A, SIGMA_W)
    for bad in (0.0, -1e-3, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="sigma_a"):
            detector_statistic("mv", f, w, 10, bad, SIGMA_W)
        with pytest.raises(ValueError, match="sigma_w"):
            StillnessDetector("are", 10, SIGMA_A, bad, 3.0)
        with pytest.raises(ValueError, match="threshold"):
            detect("are", *args, bad)
    f_bad = f.copy()
    f_bad[17, 1] = np.nan
    with pytest.raises(ValueError, match="f_b sample 17"):
        detector_statistic("shoe", f_bad, w, 10, SIGMA_A, SIGMA_W)
    det = StillnessDetector("shoe", 10, SIGMA_A, SIGMA_W, 3.0)
    with pytest.raises(ValueError, match="w_b sample 3"):
        det.update(f[:5], np.where(np.arange(5)[:, None] == 3, np.inf, w[:5]))
    assert det.n_seen == 0
    with pytest.raises(ValueError, match="pair sample by sample"):
        detector_statistic("are", f, w[:-1], 10, SIGMA_A, SIGMA_W)
    with pytest.raises(ValueError, match="shape"):
        detector_statistic("are", f[:, :2], w[:, :2], 10, SIGMA_A, SIGMA_W)
    for p in (0.0, 1.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="probability p"):
            threshold_for_false_alarm("are", SIGMA_A, SIGMA_W, 10, p)
    with pytest.raises(ValueError, match="rate_rad_s"):
        threshold_for_false_alarm("are", SIGMA_A, SIGMA_W, 10, 0.01, rate_rad_s=-1.0)
    with pytest.raises(ValueError, match="same length"):
        score(np.ones(3, bool), np.ones(4, bool), 0.01)
    with pytest.raises(ValueError, match="booleans"):
        score(np.array([0.0, 0.5]), np.ones(2, bool), 0.01)


def test_stillness_module_does_not_import_mujoco():
    code = "import sys, align.stillness; assert 'mujoco' not in sys.modules, 'mujoco imported'"
    subprocess.run([sys.executable, "-c", code], check=True)
