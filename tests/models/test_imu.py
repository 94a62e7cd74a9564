"""Tests of models.imu: the IMU error model, its presets and its streaming behaviour.

Every statistical tolerance below is at least 4 standard deviations of the estimator it bounds
(the sigma is given beside each assertion), so the tests do not depend on the seed.
"""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from ins_testbed.models.imu import (
    AccelSpec,
    Ar1Filter,
    GyroSpec,
    ImuModel,
    ImuSpec,
    IncrementQuantizer,
    gauss_markov_avar,
    list_presets,
    load_imu,
)
from ins_testbed.models.units import ARCSEC, DEG_PER_H, FLICKER_FLOOR, G_N, MICRO_G
from tests.helpers.imu_static import static_record

FULL = ImuSpec(
    "full",
    "every term on",
    "test",
    GyroSpec(
        bias_deg_h=1.0,
        bias_instability_deg_h=1.0,
        bias_corr_time_s=100.0,
        arw_deg_rth=0.1,
        rrw_deg_h_rth=0.1,
        scale_ppm=100.0,
        misalign_arcsec=10.0,
        g_sens_deg_h_per_g=1.0,
        range_deg_s=1000.0,
        quant_rad=0.0,
    ),
    AccelSpec(
        bias_ug=100.0,
        bias_instability_ug=10.0,
        bias_corr_time_s=100.0,
        vrw_ug_rthz=50.0,
        rrw_ug_rts=1.0,
        scale_ppm=100.0,
        misalign_arcsec=10.0,
        range_g=10.0,
        quant_m_s=0.0,
    ),
)


def _inputs(n, seed=5):
    rng = np.random.default_rng(seed)
    return 0.1 * rng.standard_normal((n, 3)), rng.standard_normal((n, 3)) + [0.0, 0.0, 9.8]


# ------------------------------------------------------------------------------ streaming
def test_chunked_corrupt_equals_one_shot():
    n = 100_000  # spans several internal chunks of ImuModel.max_chunk samples
    w, f = _inputs(n)
    w1, f1, s1 = ImuModel(FULL, 1e-3, 42).corrupt(w, f)
    m2 = ImuModel(FULL, 1e-3, 42)
    cuts = [0, 1, 8, 1000, 1001, 40_000, 77_777, n]
    parts = [m2.corrupt(w[a:b], f[a:b]) for a, b in zip(cuts[:-1], cuts[1:])]
    w2, f2, s2 = (np.concatenate([p[i] for p in parts]) for i in range(3))
    # equal to rounding of the carried state: within 1e-15 of the signal's scale
    assert np.max(np.abs(w2 - w1)) <= 1e-15 * np.max(np.abs(w1))
    assert np.max(np.abs(f2 - f1)) <= 1e-15 * np.max(np.abs(f1))
    assert np.array_equal(s1, s2)
    assert m2.n_steps == n


def test_same_seed_same_record_other_seed_other_record():
    w, f = _inputs(5000)
    a = ImuModel(FULL, 1e-3, 7).corrupt(w, f)
    b = ImuModel(FULL, 1e-3, 7).corrupt(w, f)
    c = ImuModel(FULL, 1e-3, 8).corrupt(w, f)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.allclose(a[0], c[0])
    g = np.random.default_rng(3)
    d = ImuModel(FULL, 1e-3, np.random.default_rng(3)).corrupt(w, f)
    e = ImuModel(FULL, 1e-3, g).corrupt(w, f)
    assert np.array_equal(d[0], e[0])


def test_ar1_filter_matches_the_recursion_in_chunks():
    rng = np.random.default_rng(1)
    a = np.array([0.0, 1e-5, 0.3, 0.77, 0.78, 0.9, 0.999, 0.9999999, 1.0])
    n = 20_000
    u = rng.standard_normal((n, a.size))
    x0 = rng.standard_normal(a.size)
    ref, p = np.empty_like(u), x0.copy()
    for k in range(n):
        p = a * p + u[k]
        ref[k] = p
    filt = Ar1Filter(a)
    scale = np.abs(ref).max(axis=0)
    assert np.all(np.abs(filt(u, x0) - ref) <= 1e-13 * scale)
    parts, state = [], x0
    for idx in np.split(np.arange(n), [1, 7, 5000, 5001, 13_000]):
        xc = filt(u[idx], state)
        state = xc[-1]
        parts.append(xc)
    assert np.all(np.abs(np.concatenate(parts) - ref) <= 1e-13 * scale)


# ------------------------------------------------------------------------------ white noise
WHITE = ImuSpec("white", "white noise only", "test", GyroSpec(arw_deg_rth=0.05), AccelSpec(vrw_ug_rthz=100.0))


@pytest.mark.parametrize("dt", [1e-3, 5e-3])
def test_white_noise_density_and_increments_do_not_depend_on_dt(dt):
    arw = 0.05 * DEG_PER_H * 60.0  # rad/sqrt(s)
    vrw = 100.0 * MICRO_G  # m/s/sqrt(s)
    n = int(round(200.0 / dt))
    z = np.zeros((n, 3))
    w, f, _ = ImuModel(WHITE, dt, 11).corrupt(z, z)
    # per-step sigma * sqrt(dt) is the density; 3 n samples: sigma of the std estimate <= 0.2 %
    assert np.std(w) * math.sqrt(dt) == pytest.approx(arw, rel=0.01)
    assert np.std(f) * math.sqrt(dt) == pytest.approx(vrw, rel=0.01)
    # increments over T = 0.1 s: ARW sqrt(T); 6000 increments: sigma of the std estimate 0.9 %
    T = 0.1
    m = int(round(T / dt))
    dth = (w * dt).reshape(-1, m, 3).sum(axis=1)
    dv = (f * dt).reshape(-1, m, 3).sum(axis=1)
    assert np.std(dth) == pytest.approx(arw * math.sqrt(T), rel=0.04)
    assert np.std(dv) == pytest.approx(vrw * math.sqrt(T), rel=0.04)


# ------------------------------------------------------------------------------ deterministic terms
def test_scale_misalignment_and_g_sensitivity_applied_exactly():
    spec = ImuSpec(
        "sm",
        "scale, misalignment, g-sensitivity",
        "test",
        GyroSpec(scale_ppm=1000.0, misalign_arcsec=100.0, g_sens_deg_h_per_g=10.0),
        AccelSpec(scale_ppm=500.0, misalign_arcsec=50.0),
    )
    model = ImuModel(spec, 1e-3, 3)
    w, f = _inputs(1000)
    wm, fm, sat = model.corrupt(w, f)
    g_sens = 10.0 * DEG_PER_H / G_N  # (rad/s) / (m/s^2)
    np.testing.assert_allclose(wm, w @ model.gyro_matrix.T + g_sens * f, rtol=0, atol=1e-16)
    np.testing.assert_allclose(fm, f @ model.accel_matrix.T, rtol=0, atol=1e-14)
    assert not sat.any()
    # g-sensitivity alone: 1 g along z reads 10 deg/h on the z gyro
    wz, _, _ = model.corrupt(np.zeros((1, 3)), np.array([[0.0, 0.0, G_N]]))
    expect = model.gyro_matrix @ np.zeros(3) + np.array([0.0, 0.0, 10.0 * DEG_PER_H])
    np.testing.assert_allclose(wz[0], expect, rtol=1e-12, atol=0)
    # structure: I + diagonal scale + zero-diagonal misalignment, not skew (non-orthogonal)
    mats = np.array([ImuModel(spec, 1e-3, s).gyro_matrix for s in range(400)])
    d = np.diagonal(mats, axis1=1, axis2=2) - 1.0
    off = mats[:, ~np.eye(3, dtype=bool)]
    # 1200 and 2400 draws: sigma of the std estimate 2.0 % and 1.4 %
    assert np.std(d) == pytest.approx(1000e-6, rel=0.1)
    assert np.std(off) == pytest.approx(100.0 * ARCSEC, rel=0.07)
    m01, m10 = mats[:, 0, 1], mats[:, 1, 0]
    assert abs(np.corrcoef(m01, m10)[0, 1]) < 0.2  # independent, so not a rotation (sigma 0.05)


def test_turn_on_bias_is_constant_and_has_the_datasheet_sigma():
    spec = ImuSpec("b", "bias only", "test", GyroSpec(bias_deg_h=2.0), AccelSpec(bias_ug=300.0))
    z = np.zeros((50, 3))
    biases = []
    for s in range(400):
        wm, fm, _ = ImuModel(spec, 1e-3, s).corrupt(z, z)
        assert np.all(wm == wm[0]) and np.all(fm == fm[0])
        biases.append(np.concatenate([wm[0] / (2.0 * DEG_PER_H), fm[0] / (300.0 * MICRO_G)]))
    b = np.array(biases)
    assert np.std(b[:, :3]) == pytest.approx(1.0, rel=0.1)  # 1200 draws, sigma 2 %
    assert np.std(b[:, 3:]) == pytest.approx(1.0, rel=0.1)


def test_saturation_flagged_and_clipped():
    spec = ImuSpec("r", "range", "test", GyroSpec(range_deg_s=100.0), AccelSpec(range_g=2.0))
    model = ImuModel(spec, 1e-3, 0)
    w = np.zeros((5, 3))
    f = np.zeros((5, 3))
    w[1, 0] = np.deg2rad(150.0)
    w[2, 2] = -np.deg2rad(101.0)
    f[3, 1] = -3.0 * G_N
    w[4, 1] = np.deg2rad(99.0)
    wm, fm, sat = model.corrupt(w, f)
    assert sat.tolist() == [False, True, True, True, False]
    assert wm[1, 0] == pytest.approx(np.deg2rad(100.0)) and wm[2, 2] == pytest.approx(-np.deg2rad(100.0))
    assert fm[3, 1] == pytest.approx(-2.0 * G_N)
    assert wm[4, 1] == pytest.approx(np.deg2rad(99.0))


# ------------------------------------------------------------------------------ quantisation
def test_quantiser_residual_carry_keeps_the_running_sum_within_half_an_lsb():
    rng = np.random.default_rng(2)
    lsb = 1e-6
    inc = 3.3e-7 + 2e-7 * rng.standard_normal((200_000, 3))  # mostly sub-LSB increments
    q = IncrementQuantizer(lsb)
    counts, quant = [], []
    for idx in np.array_split(np.arange(len(inc)), 13):
        c, v = q(inc[idx])
        counts.append(c)
        quant.append(v)
    counts, quant = np.concatenate(counts), np.concatenate(quant)
    assert counts.dtype == np.int64
    np.testing.assert_array_equal(quant, counts * lsb)
    err = np.cumsum(quant, axis=0) - np.cumsum(inc, axis=0)
    assert np.max(np.abs(err)) <= 0.5 * lsb * (1 + 1e-6)
    # without the carry, rounding each increment alone loses the sub-LSB part entirely
    assert np.abs(np.rint(inc / lsb).sum(axis=0) * lsb - inc.sum(axis=0)).max() > 100 * lsb
    with pytest.raises(ValueError, match="LSB"):
        IncrementQuantizer(0.0)


def test_static_record_quantises_increments_with_the_spec_lsb():
    rec = static_record("navigation", 2.0, 1e-3, 100.0, seed=1)
    lsb_g, lsb_a = 2.0**-33, 2.0**-27 * 0.3048
    np.testing.assert_allclose(rec.dtheta_b / lsb_g, np.rint(rec.dtheta_b / lsb_g), atol=1e-6)
    np.testing.assert_allclose(rec.dv_b / lsb_a, np.rint(rec.dv_b / lsb_a), atol=1e-6)
    assert rec.dtheta_b.shape == (200, 3) and not rec.saturated.any()
    # at rest the mean rate is the Earth rate plus the errors of a navigation-grade gyro:
    # over 2 s its angle random walk dominates (0.002 deg/rt-h / sqrt(2 s) = 0.085 deg/h)
    e = load_imu("navigation").errors_for_alignment()
    sigma = math.hypot(e["arw"] / math.sqrt(2.0), e["gyro_bias_sigma"])
    assert np.all(np.abs(rec.w_b.mean(axis=0) - rec.w_true_b) < 5 * sigma)
    with pytest.raises(ValueError, match="divide"):
        static_record("ideal", 1.0, 1e-3, 300.0)


# ------------------------------------------------------------------------------ bias instability
def test_flicker_model_floor_is_flat_at_0664_b():
    si = ImuSpec("f", "flicker", "test", GyroSpec(bias_instability_deg_h=1.0, bias_corr_time_s=1000.0)).gyro.to_si()
    taus = np.logspace(np.log10(1.6), np.log10(190.0), 40)  # 1.6e-3 .. 0.19 of bias_corr_time_s
    adev = si.adev(taus) / DEG_PER_H
    assert adev.max() == pytest.approx(FLICKER_FLOOR, rel=1e-3)
    assert np.all(np.abs(adev / FLICKER_FLOOR - 1) < 0.02)
    wide = si.adev(np.logspace(np.log10(0.7), np.log10(440.0), 40)) / DEG_PER_H
    assert np.all(np.abs(wide / FLICKER_FLOOR - 1) < 0.05)
    # beyond the longest correlation time the floor falls off like a Gauss-Markov process
    assert si.adev(1e5) / si.adev(1e4) == pytest.approx(10**-0.5, rel=0.1)


def test_gauss_markov_allan_variance_limits():
    # tau << tc: like a rate random walk of K^2 = 2 var / tc, K^2 tau / 3;
    # tau >> tc: like white noise of N^2 = 2 var tc, N^2 / tau
    assert gauss_markov_avar(1e-4, 2.0, 1.0) == pytest.approx(2.0 * 2.0 * 1e-4 / 3.0, rel=1e-3)
    assert gauss_markov_avar(1e4, 2.0, 1.0) == pytest.approx(2.0 * 2.0 / 1e4, rel=1e-3)
    r = np.array([9.9e-3, 1.01e-2])  # continuous across the series / closed-form switch
    v = gauss_markov_avar(r, 1.0, 1.0)
    series = 2.0 / 3.0 * r - r**2 / 2.0 + 7.0 / 30.0 * r**3  # AVAR / var to O(r^4)
    np.testing.assert_allclose(v, series, rtol=1e-6)


def test_bias_instability_spread_matches_errors_for_alignment():
    spec = ImuSpec(
        "bi",
        "bias instability only",
        "test",
        GyroSpec(bias_instability_deg_h=5.0, bias_corr_time_s=1.0),
        AccelSpec(bias_instability_ug=50.0, bias_corr_time_s=1.0),
    )
    dt = 1e-2
    z = np.zeros((200_000, 3))
    w, f, _ = ImuModel(spec, dt, 4).corrupt(z, z)  # 2000 s = 2000 longest correlation times
    # a step reports the mean over the step: its spread is that of the bias averaged over dt;
    # the slowest term dominates: ~1000 independent values per axis, 3 axes: sigma about 2 %
    e = spec.errors_for_alignment(dt)
    assert np.std(w) == pytest.approx(e["gyro_bias_sigma"], rel=0.08)
    assert np.std(f) == pytest.approx(e["accel_bias_sigma"], rel=0.08)
    # averaged over 10 s: 200 windows per axis, 600 in all: sigma of the std estimate 2.9 %
    e = spec.errors_for_alignment(10.0)
    assert np.std(w.reshape(-1, 1000, 3).mean(axis=1)) == pytest.approx(e["gyro_bias_sigma"], rel=0.12)
    assert np.std(f.reshape(-1, 1000, 3).mean(axis=1)) == pytest.approx(e["accel_bias_sigma"], rel=0.12)


def test_errors_for_alignment_in_si_units():
    e = FULL.errors_for_alignment()
    assert set(e) == {"gyro_bias_sigma", "accel_bias_sigma", "arw", "vrw"}
    assert e["arw"] == pytest.approx(np.deg2rad(0.1) / 60.0)
    assert e["vrw"] == pytest.approx(50e-6 * 9.80665)
    assert e["gyro_bias_sigma"] > 1.0 * DEG_PER_H  # turn-on bias plus bias instability
    # No averaging time: the turn-on bias and the whole stationary spread of the bias instability, against
    # a Monte Carlo of the error model itself: the first reading of 1000 IMUs with only those two terms
    # (3000 samples: the standard error of their spread is 1.3 %; found 0.993 with 3000 IMUs).
    g, a = FULL.gyro, FULL.accel
    biased = ImuSpec(
        "b",
        "bias only",
        "test",
        GyroSpec(
            bias_deg_h=g.bias_deg_h,
            bias_instability_deg_h=g.bias_instability_deg_h,
            bias_corr_time_s=g.bias_corr_time_s,
        ),
        AccelSpec(bias_ug=a.bias_ug, bias_instability_ug=a.bias_instability_ug, bias_corr_time_s=a.bias_corr_time_s),
    )
    assert biased.errors_for_alignment()["gyro_bias_sigma"] == e["gyro_bias_sigma"]
    first = [
        ImuModel(biased, 1e-3, s).corrupt(np.zeros((1, 3)), np.array([[0.0, 0.0, G_N]]))[0][0] for s in range(1000)
    ]
    assert np.std(first) == pytest.approx(e["gyro_bias_sigma"], rel=0.05)
    assert e["gyro_bias_sigma"] > 1.2 * g.bias_deg_h * DEG_PER_H  # the bias instability's share is in it
    tiny, short, long_ = (FULL.errors_for_alignment(t) for t in (1e-9, 10.0, 1e6))
    assert tiny["gyro_bias_sigma"] == pytest.approx(e["gyro_bias_sigma"], rel=1e-6)
    assert short["gyro_bias_sigma"] < e["gyro_bias_sigma"]  # the fast terms average out
    assert long_["accel_bias_sigma"] > e["accel_bias_sigma"]  # the rate random walk grows
    assert ImuModel(FULL, 1e-3, 0).errors_for_alignment() == e
    zero = ImuSpec.ideal().errors_for_alignment()
    assert all(v == 0.0 for v in zero.values())
    bias_only = ImuSpec("b", "b", "t", GyroSpec(bias_deg_h=2.0), AccelSpec(bias_ug=30.0))
    e = bias_only.errors_for_alignment()
    assert e["gyro_bias_sigma"] == pytest.approx(2.0 * DEG_PER_H)
    assert e["accel_bias_sigma"] == pytest.approx(30.0 * MICRO_G)


# ------------------------------------------------------------------------------ presets and files
def test_presets_load_and_sit_in_their_grade():
    names = list_presets()
    assert names[0] == "ideal"
    assert {"navigation", "tactical-fog", "tactical-mems", "consumer-mems"} <= set(names)
    specs = {n: load_imu(n) for n in names}
    for _name, s in specs.items():
        assert s.source.strip()
        ImuModel(s, 1e-3, 0)
    g = {n: specs[n].gyro for n in names}
    assert g["navigation"].bias_deg_h <= 0.005 and g["navigation"].arw_deg_rth <= 0.003
    assert specs["navigation"].accel.bias_ug <= 50
    assert 0.05 <= g["tactical-fog"].bias_instability_deg_h <= 1.0
    assert 1.0 <= g["tactical-mems"].bias_deg_h <= 10.0
    assert g["consumer-mems"].bias_deg_h >= 100.0
    ideal = specs["ideal"]
    w, f = _inputs(100)
    wm, fm, sat = ImuModel(ideal, 1e-3, 0).corrupt(w, f)
    assert np.array_equal(wm, w) and np.array_equal(fm, f) and not sat.any()


def _toml_text(gyro_overrides=None, accel_overrides=None, top_extra=""):
    gyro = {f: getattr(FULL.gyro, f) for f in GyroSpec.__dataclass_fields__}
    accel = {f: getattr(FULL.accel, f) for f in AccelSpec.__dataclass_fields__}
    gyro.update(gyro_overrides or {})
    accel.update(accel_overrides or {})
    lines = ['name = "user"', 'description = "a user IMU"', 'source = "my datasheet"', top_extra, "[gyro]"]
    lines += [f"{k} = {v}" for k, v in gyro.items() if v is not None]
    lines += ["[accel]"] + [f"{k} = {v}" for k, v in accel.items() if v is not None]
    return "\n".join(lines) + "\n"


def test_user_toml_file_loads(tmp_path):
    p = tmp_path / "mine.toml"
    p.write_text(_toml_text())
    s = load_imu(str(p))
    assert s.name == "user" and s.gyro == FULL.gyro and s.accel == FULL.accel


@pytest.mark.parametrize(
    "gyro, accel, top, field",
    [
        ({"arw_deg_rth": None}, None, "", "gyro.arw_deg_rth"),  # missing
        ({"arw_deg_rht": 0.1}, None, "", "gyro.arw_deg_rht"),  # unknown (misspelt)
        (None, {"bias_ug": -5.0}, "", "accel.bias_ug"),  # negative
        (None, {"vrw_ug_rthz": "nan"}, "", "accel.vrw_ug_rthz"),  # NaN
        ({"scale_ppm": "inf"}, None, "", "gyro.scale_ppm"),  # infinite
        ({"range_deg_s": '"fast"'}, None, "", "gyro.range_deg_s"),  # wrong type
        ({"quant_rad": "true"}, None, "", "gyro.quant_rad"),  # bool is not a number
        ({"bias_instability_deg_h": 1.0, "bias_corr_time_s": 0.0}, None, "", "gyro.bias_corr_time_s"),
        (None, None, "colour = 1", "colour"),  # unknown top-level field
    ],
)
def test_bad_files_are_refused_naming_field_and_file(tmp_path, gyro, accel, top, field):
    p = tmp_path / "bad.toml"
    p.write_text(_toml_text(gyro, accel, top))
    with pytest.raises(ValueError) as exc:
        load_imu(str(p))
    msg = str(exc.value)
    assert field in msg and str(p) in msg


def test_bad_names_and_files(tmp_path):
    with pytest.raises(ValueError, match="unknown IMU 'hg9999'.*navigation"):
        load_imu("hg9999")
    with pytest.raises(ValueError, match="does not exist"):
        load_imu(str(tmp_path / "nope.toml"))
    p = tmp_path / "broken.toml"
    p.write_text("name = \n")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_imu(str(p))
    p.write_text('name = "x"\ndescription = "y"\nsource = "z"\n[gyro]\n')
    with pytest.raises(ValueError, match=r"missing table \[accel\]"):
        load_imu(str(p))
    with pytest.raises(ValueError, match="gyro.arw_deg_rth"):
        GyroSpec(arw_deg_rth=-1.0)  # specs built in code are checked too
    with pytest.raises(ValueError, match="accel.bias_corr_time_s"):
        AccelSpec(bias_instability_ug=5.0)
    with pytest.raises(ValueError, match="dt"):
        ImuModel("ideal", 0.0)
    with pytest.raises(ValueError, match="shape"):
        ImuModel("ideal", 1e-3).corrupt(np.zeros((4, 2)), np.zeros((4, 2)))


def test_si_figures_are_converted_once_and_the_flicker_terms_are_read_only():
    """The SI figures and the flicker terms of a frozen spec are computed once and shared (the
    alignment's error model asks for them at every step), so no caller may change them."""
    spec = load_imu("navigation")
    assert spec.to_si()[0] is spec.to_si()[0] and spec.accel.to_si() is spec.to_si()[1]
    tcs, var = spec.gyro.to_si().flicker_terms()
    assert tcs.size and var > 0 and not tcs.flags.writeable
    with pytest.raises(ValueError):
        tcs[0] = 1.0
    # also in a worker process, which gets the spec (and what it cached) pickled
    for protocol in range(2, pickle.HIGHEST_PROTOCOL + 1):
        there = pickle.loads(pickle.dumps(spec, protocol=protocol)).gyro.to_si().flicker_terms()[0]
        assert np.array_equal(there, tcs) and not there.flags.writeable, protocol


@pytest.mark.parametrize("dt", [1e-3, 2.5e-3, 5e-3])
def test_a_bias_instability_that_underflows_is_none_not_nan(dt):
    """1e-300 deg/h is inside the allowed range; its variance underflows to 0, and the Gauss-Markov bank's
    output coupling was 0 / 0: NaN readings at some timesteps (5 ms).  Now it is the IMU without the term."""
    g = FULL.gyro
    spec = ImuSpec("tiny", "tiny bias instability", "test", GyroSpec(arw_deg_rth=g.arw_deg_rth, bias_deg_h=1.0))
    tiny = ImuSpec(
        "tiny",
        "tiny bias instability",
        "test",
        GyroSpec(arw_deg_rth=g.arw_deg_rth, bias_deg_h=1.0, bias_instability_deg_h=1e-300, bias_corr_time_s=100.0),
    )
    w, f = np.zeros((400, 3)), np.tile([0.0, 0.0, G_N], (400, 1))
    a = ImuModel(tiny, dt, 5).corrupt(w, f)
    b = ImuModel(spec, dt, 5).corrupt(w, f)
    assert np.all(np.isfinite(a[0])) and np.all(np.isfinite(a[1]))
    np.testing.assert_allclose(a[0], b[0], rtol=0, atol=1e-18)


@pytest.mark.parametrize("spo", [1, 2, 5, 8, 50, 1000])
def test_interval_sums_are_numpys_sums_bit_for_bit(spo):
    """The increments add each interval's steps in row order, the bits of numpy's ``sum(axis=1)``, on strided
    columns (the run loop's sensor rows) and contiguous arrays alike."""
    from ins_testbed.models.imu.error_model import _interval_sums

    rng = np.random.default_rng(spo)
    rows = rng.standard_normal((spo * 40, 9)) * 10.0 ** rng.integers(-8, 3, size=(spo * 40, 1))
    for x in (rows[:, 3:6], np.ascontiguousarray(rows[:, :3])):
        assert np.array_equal(_interval_sums(x, 40, spo), x.reshape(40, spo, 3).sum(axis=1))
