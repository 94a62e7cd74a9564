"""Inertial-frame alignment (i0, i0 without latitude): exact at rest, immune to sway and tilt steps where the
static coarse alignment fails, its predicted errors (bias map, Monte Carlo sigma), the latitude bound,
streaming = batch, refusals."""

import numpy as np
import pytest

from ins_testbed.align import ImuErrors, coarse_align, misalignment_to_euler_error
from ins_testbed.align.inertial import I0Aligner, InertialAlignment, i0_align, i0_align_nolat
from ins_testbed.align.strapdown import StrapdownB0, loci_basis, loci_i0, polar_axis_n
from ins_testbed.models.earth import OMEGA_IE, normal_gravity
from ins_testbed.models.units import ARCSEC, DEG_PER_H, MICRO_G

from .sway_support import STILL, D, Sway, add_errors, cached_record, lever_displacement_max, misalignment, sway_record

#: Navigation-grade white noise (the navigation preset): ARW 0.002 deg/sqrt(h), VRW 5 ug/sqrt(Hz).
ARW, VRW = np.deg2rad(0.002) / 60.0, 5.0 * MICRO_G


def euler_errors(dcm, truth):
    """(azimuth, pitch, roll) errors, rad, of an estimated DCM against the truth (first order)."""
    return misalignment_to_euler_error(truth, misalignment(dcm, truth))


def latitude_bound(d, lat, t, observation):
    """The module docstring's worst-case latitude error for a loci disturbance bounded by d (m/s or m)."""
    g = normal_gravity(lat)
    if observation == "velocity":
        return 23.1 * d / (g * OMEGA_IE * abs(np.sin(lat)) * t**2)
    return 210.0 * d / (g * OMEGA_IE * abs(np.sin(lat)) * t**3)


def loci_disturbance(rec, observation):
    """Largest deviation of the integrated loci from the exact C_i0^b0 g r(t), over the record."""
    st = StrapdownB0(rec.dt).update(rec.dtheta_b, rec.dvel_b)
    t = st.index * rec.dt
    y = st.v_b0 if observation == "velocity" else st.p_b0
    truth = normal_gravity(rec.lat) * loci_i0(loci_basis(t, observation), rec.lat) @ rec.dcm(0.0)
    return float(np.max(np.linalg.norm(y - truth, axis=-1)))


@pytest.mark.parametrize("observation", ["velocity", "position"])
@pytest.mark.parametrize(
    ("lat_deg", "euler_deg"), [(45.0, (30.0, 2.0, -1.5)), (-33.0, (200.0, -5.0, 12.0)), (70.0, (95.0, 30.0, 170.0))]
)
def test_still_ideal_imu_within_2_arcsec_and_latitude_within_its_bound(lat_deg, euler_deg, observation):
    lat = D(lat_deg)
    rec = sway_record(lat, 300.0, euler0=D(np.array(euler_deg)))
    truth = rec.dcm(rec.n * rec.dt)
    a = i0_align(rec.dtheta_b, rec.dvel_b, rec.dt, lat, observation=observation)
    b = i0_align_nolat(rec.dtheta_b, rec.dvel_b, rec.dt, observation=observation)
    bound = latitude_bound(loci_disturbance(rec, observation), lat, 300.0, observation)
    ea, eb = euler_errors(a.dcm, truth) / ARCSEC, euler_errors(b.dcm, truth) / ARCSEC
    print(
        f"\nstill {lat_deg:g} deg, {observation}: i0 {ea} arcsec; i0-nolat {eb} arcsec, "
        f"latitude {(b.latitude - lat) / ARCSEC:.2e} arcsec (bound {bound / ARCSEC:.2e})"
    )
    assert np.max(np.abs(ea)) < 2.0 and np.max(np.abs(eb)) < 2.0
    assert abs(b.latitude - lat) <= bound
    assert a.latitude == lat and a.method == "i0" and b.method == "i0-nolat"
    assert b.gravity == pytest.approx(normal_gravity(lat), rel=1e-9)
    assert np.allclose(b.polar_axis_b0, rec.dcm(0.0).T @ polar_axis_n(lat), atol=1e-9)
    assert np.allclose(a.dcm_b0_i0, rec.dcm(0.0), atol=1e-9)


def test_rocking_base_with_tilt_steps_coarse_fails_i0_does_not():
    """0.5-2 Hz rocking, tilt steps of 0.05-0.3 deg (one about the vertical), IMU 0.8 m from the pivot."""
    lat = D(45.0)
    rec = cached_record(45.0, 300.0, rocking=True)
    t_end = rec.n * rec.dt
    truth = rec.dcm(t_end)
    c = coarse_align(rec.dvel_b / rec.dt, rec.dtheta_b / rec.dt)
    ec = euler_errors(c.dcm, truth)
    print(f"\nrocking, coarse: azimuth {np.rad2deg(ec[0]):.2f} deg, latitude {np.rad2deg(c.latitude - lat):.2f} deg")
    assert abs(ec[0]) > D(1.0) and abs(c.latitude - lat) > D(0.5)
    d_p = lever_displacement_max(rec)
    for observation in ("velocity", "position"):
        a = i0_align(rec.dtheta_b, rec.dvel_b, rec.dt, lat, observation=observation)
        b = i0_align_nolat(rec.dtheta_b, rec.dvel_b, rec.dt, observation=observation)
        ea, eb = euler_errors(a.dcm, truth) / ARCSEC, euler_errors(b.dcm, truth) / ARCSEC
        print(
            f"rocking, {observation}: i0 {ea} arcsec; i0-nolat {eb} arcsec, "
            f"latitude {(b.latitude - lat) / ARCSEC:.2f} arcsec"
        )
        assert np.max(np.abs(ea)) < 2.0 and np.max(np.abs(eb)) < 2.0
    # the position loci see the tilt steps' lasting lever-arm displacement: the latitude within its bound
    bound = latitude_bound(d_p, lat, t_end, "position")
    print(f"lever displacement {d_p * 1e3:.2f} mm: latitude bound {bound / ARCSEC:.2f} arcsec")
    assert abs(b.latitude - lat) <= bound


def test_rocking_with_white_noise_stays_within_the_still_bound():
    """With navigation-grade white noise, i0 on the rocking base errs within 3 sigma of the still-base prediction."""
    lat = D(45.0)
    spec = ImuErrors(arw=ARW, vrw=VRW)
    still, rock = cached_record(45.0, 300.0), cached_record(45.0, 300.0, rocking=True)
    t_end = rock.n * rock.dt
    sig_still = i0_align(still.dtheta_b, still.dvel_b, still.dt, lat, errors=spec).sigma
    sig_still_nl = i0_align_nolat(still.dtheta_b, still.dvel_b, still.dt, errors=spec).sigma
    dth, dvl = add_errors(rock, np.random.default_rng(11), arw=ARW, vrw=VRW)
    a = i0_align(dth, dvl, rock.dt, lat)
    b = i0_align_nolat(dth, dvl, rock.dt)
    c = coarse_align(dvl / rock.dt, dth / rock.dt)
    truth = rock.dcm(t_end)
    ea, eb, ec = (euler_errors(x.dcm, truth) for x in (a, b, c))
    sig = np.array([sig_still[k] for k in ("azimuth", "pitch", "roll")])
    sig_nl = np.array([sig_still_nl[k] for k in ("azimuth", "pitch", "roll")])
    print(f"\nstill-base 1-sigma (arcsec): {sig / ARCSEC}, latitude {sig_still_nl['latitude'] / ARCSEC:.1f}")
    print(f"rocking i0      : {ea / ARCSEC}")
    print(f"rocking i0-nolat: {eb / ARCSEC}, latitude {(b.latitude - lat) / ARCSEC:.1f}")
    print(f"rocking coarse  : {ec / ARCSEC}, latitude {(c.latitude - lat) / ARCSEC:.1f}")
    assert np.all(np.abs(ea) < 3 * sig) and np.all(np.abs(eb) < 3 * sig_nl)
    assert abs(b.latitude - lat) < 3 * sig_still_nl["latitude"]
    assert abs(ec[0]) > 20 * sig[0] and abs(c.latitude - lat) > 20 * sig_still_nl["latitude"]


@pytest.mark.parametrize("observation", ["velocity", "position"])
def test_bias_error_prediction_matches_the_estimator(observation):
    """The first-order map of constant biases into the estimate agrees with the nonlinear estimator."""
    lat = D(45.0)
    rec = cached_record(45.0, 300.0)
    eps = np.array([0.01, -0.02, 0.015]) * DEG_PER_H
    nab = np.array([30.0, -20.0, 40.0]) * MICRO_G
    spec = ImuErrors(gyro_bias=eps, accel_bias=nab)
    dth, dvl = add_errors(rec, None, gyro_bias=eps, accel_bias=nab)
    truth = rec.dcm(rec.n * rec.dt)
    for fn, kw in ((i0_align, {"latitude": lat}), (i0_align_nolat, {})):
        a = fn(dth, dvl, rec.dt, errors=spec, observation=observation, **kw)
        actual = np.r_[euler_errors(a.dcm, truth), a.latitude - lat]
        pred = np.array([a.bias_error[k] for k in ("azimuth", "pitch", "roll", "latitude")])
        print(f"\n{a.method} {observation}: actual {actual / ARCSEC} predicted {pred / ARCSEC} arcsec")
        assert np.allclose(actual, pred, rtol=0.03, atol=0.05 * ARCSEC)


def _monte_carlo(rec, lat, arw, vrw, seeds, rng):
    """Errors (azimuth, pitch, roll, latitude) of i0 and i0-nolat over noise realisations."""
    truth = rec.dcm(rec.n * rec.dt)
    errs = {"i0": [], "i0-nolat": []}
    for _ in range(seeds):
        dth, dvl = add_errors(rec, rng, arw=arw, vrw=vrw)
        for a in (i0_align(dth, dvl, rec.dt, lat), i0_align_nolat(dth, dvl, rec.dt)):
            errs[a.method].append(np.r_[euler_errors(a.dcm, truth), a.latitude - lat])
    return {k: np.array(v) for k, v in errs.items()}


@pytest.mark.slow
def test_predicted_sigma_agrees_with_monte_carlo():
    """White noise: the spread over 120 seeds matches the predicted 1-sigma within 20 % (std error 6.5 %)."""
    lat = D(45.0)
    rec = sway_record(lat, 300.0, dt=0.02)
    spec = ImuErrors(arw=ARW, vrw=VRW)
    errs = _monte_carlo(rec, lat, ARW, VRW, 120, np.random.default_rng(5))
    for fn, kw in ((i0_align, {"latitude": lat}), (i0_align_nolat, {})):
        s = fn(rec.dtheta_b, rec.dvel_b, rec.dt, errors=spec, **kw)
        pred = np.array([s.sigma[k] for k in ("azimuth", "pitch", "roll", "latitude")])
        spread = np.std(errs[s.method], axis=0)
        ratio = spread[:3] / pred[:3] if s.method == "i0" else spread / pred
        print(f"\n{s.method}: spread {spread / ARCSEC}, predicted {pred / ARCSEC} arcsec, ratio {ratio}")
        assert np.all(np.abs(ratio - 1.0) < 0.2)


def test_hemisphere_margin_flags_a_latitude_sign_left_to_chance():
    """The sign of the latitude lives in the t^3 term: on a short noisy window |lat| is good, its sign is not."""
    lat = D(45.0)
    for duration, scale, seeds in ((300.0, 1.0, 0), (120.0, 5.0, 40)):
        rec = sway_record(lat, duration, dt=0.02)
        spec = ImuErrors(arw=scale * ARW, vrw=scale * VRW)
        s = i0_align_nolat(rec.dtheta_b, rec.dvel_b, rec.dt, errors=spec)
        assert i0_align(rec.dtheta_b, rec.dvel_b, rec.dt, lat, errors=spec).hemisphere_z is None
        if not seeds:
            print(f"\n{duration:g} s, navigation-grade noise: hemisphere z = {s.hemisphere_z:.2f}")
            assert s.hemisphere_z > 3.0
            continue
        errs = _monte_carlo(rec, lat, scale * ARW, scale * VRW, seeds, np.random.default_rng(9))["i0-nolat"]
        flipped = np.abs(errs[:, 3]) > lat
        spread_abs = np.std(np.where(flipped, -2 * lat - errs[:, 3], errs[:, 3]))
        sig = s.sigma["latitude"] / ARCSEC
        print(
            f"{duration:g} s, {scale:g} x noise: z = {s.hemisphere_z:.2f}, wrong hemisphere in "
            f"{flipped.mean():.0%}; |lat| spread {spread_abs / ARCSEC:.0f} (sigma {sig:.0f}) arcsec"
        )
        assert s.hemisphere_z < 1.0 and 0.1 < flipped.mean() < 0.6
        assert abs(spread_abs / s.sigma["latitude"] - 1.0) < 0.35  # |lat| itself is as predicted


def test_white_noise_sigma_against_the_efficient_bounds():
    """The predicted azimuth and latitude 1-sigma lie above the Cramer-Rao bounds of the module docstring."""
    lat, t = D(45.0), 300.0
    rec = cached_record(45.0, t)
    s = i0_align_nolat(rec.dtheta_b, rec.dvel_b, rec.dt, errors=ImuErrors(arw=ARW)).sigma
    az_bound = ARW / (OMEGA_IE * np.cos(lat) * np.sqrt(t))
    lat_bound = ARW / (OMEGA_IE * np.sin(lat) * np.sqrt(t))
    print(
        f"\nARW only: azimuth {s['azimuth'] / ARCSEC:.1f} (bound {az_bound / ARCSEC:.1f}), "
        f"latitude {s['latitude'] / ARCSEC:.1f} (bound {lat_bound / ARCSEC:.1f}) arcsec"
    )
    assert az_bound < s["azimuth"] < 1.5 * az_bound
    assert lat_bound < s["latitude"] < 1.5 * lat_bound


def _same(a: InertialAlignment, b: InertialAlignment) -> bool:
    return (
        (a.latitude, a.azimuth, a.pitch, a.roll, a.gravity, a.duration, a.n_samples)
        == (b.latitude, b.azimuth, b.pitch, b.roll, b.gravity, b.duration, b.n_samples)
        and np.array_equal(a.dcm, b.dcm)
        and np.array_equal(a.phi_cov, b.phi_cov)
        and a.sigma == b.sigma
    )


@pytest.mark.parametrize("latitude", [D(45.0), None], ids=["i0", "i0-nolat"])
def test_streaming_equals_batch_for_any_chunking(latitude):
    rec = cached_record(45.0, 300.0, rocking=True)
    spec = ImuErrors(arw=ARW, vrw=VRW, gyro_bias_sigma=0.003 * DEG_PER_H)
    rng = np.random.default_rng(8)
    for sizes in ([1, 1, 255, 257, 30000], list(rng.integers(0, 5000, 40))):
        stream = I0Aligner(rec.dt, latitude, errors=spec)
        s = 0
        for m in sizes:
            e = min(rec.n, s + int(m))
            stream.update(rec.dtheta_b[s:e], rec.dvel_b[s:e])
            s = e
            if s >= 2000 and s % 7 == 0:  # an estimate in the middle equals the batch on the prefix
                mid = I0Aligner(rec.dt, latitude, errors=spec)
                mid.update(rec.dtheta_b[:s], rec.dvel_b[:s])
                assert _same(stream.estimate(), mid.estimate())
        stream.update(rec.dtheta_b[s:], rec.dvel_b[s:])
        fn = i0_align_nolat if latitude is None else (lambda *a, **k: i0_align(*a, latitude, **k))
        assert _same(stream.estimate(), fn(rec.dtheta_b, rec.dvel_b, rec.dt, errors=spec))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"latitude": D(95.0)}, r"latitude 95 deg is outside \[-90, 90\] deg"),
        ({"latitude": D(89.95)}, r"azimuth undefined near the pole: latitude 89.95 deg"),
        ({"latitude": "north"}, r"latitude = 'north' must be a number of radians"),
        ({"observation": "attitude"}, r"observation = 'attitude' must be one of velocity, position"),
        ({"epoch_s": 0.001}, r"epoch_s = 0.001 s must be finite and >= dt = 0.005 s"),
        ({"errors": {"arw": 1e-6}}, r"errors must be an ImuErrors or None, got dict"),
        ({"omega": -1.0}, r"omega = -1.0 rad/s must be finite and > 0"),
    ],
)
def test_bad_options_name_the_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        I0Aligner(0.005, **kwargs)


def test_too_short_a_record_and_bad_increments_are_refused():
    rec = cached_record(45.0, 300.0)
    with pytest.raises(ValueError, match=r"needs at least 3 loci epochs of epoch_s = 1 s; got 2 \(1.5 s of data\)"):
        i0_align(rec.dtheta_b[:300], rec.dvel_b[:300], rec.dt, D(45.0))
    with pytest.raises(ValueError, match=r"i0_align needs a latitude prior"):
        i0_align(rec.dtheta_b, rec.dvel_b, rec.dt, None)
    bad = rec.dvel_b.copy()
    bad[123, 1] = np.nan
    with pytest.raises(ValueError, match=r"dvel_b sample 123 = \[.*nan.*\] m/s is not finite"):
        i0_align_nolat(rec.dtheta_b, bad, rec.dt)


@pytest.mark.parametrize("freq_hz,aliased", [(1.01, True), (2.02, True), (0.7, False), (None, False)])
def test_the_1_sigma_counts_the_sway_that_the_epochs_alias(freq_hz, aliased):
    """A sway near a whole number of hertz, sampled by the 1 s epochs, swings the velocity loci slowly: on an
    exact record (no sensor error, an error spec of zeros) i0's azimuth errs hundreds of arcsec, and its 1-sigma,
    all sway term, is that error to 5 %; a sway between the grid's aliases (0.7 Hz) errs about an arcsec and so
    does the term; a still base has neither."""
    lat = D(45.0)
    sway = STILL
    if freq_hz is not None:
        sway = Sway(rocking=((0, D(0.03), freq_hz, 0.4), (1, D(0.02), freq_hz, 1.0)), lever_arm_b=(0.3, -0.2, 0.7))
    rec = sway_record(lat, 60.0, dt=0.005, sway=sway)
    a = i0_align(rec.dtheta_b, rec.dvel_b, rec.dt, lat, errors=ImuErrors())
    err, sigma = abs(float(misalignment(a.dcm, rec.dcm(60.0))[2])), a.sigma["azimuth"]
    print(f"\nsway {freq_hz} Hz: i0 azimuth error {err / ARCSEC:.4g}, 1-sigma {sigma / ARCSEC:.4g} arcsec")
    if aliased:
        assert err > 300 * ARCSEC and sigma == pytest.approx(err, rel=0.05)
    elif freq_hz is not None:
        assert err < 3 * ARCSEC and sigma < 3 * ARCSEC
    else:
        assert err < 1e-3 * ARCSEC and sigma < 1e-3 * ARCSEC
    assert a.sigma["latitude"] == 0.0
