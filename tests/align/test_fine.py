"""Kalman fine alignment: convergence, the unobservable azimuth limit, Monte Carlo consistency of its
covariance, a rocking base started from i0, streaming = batch, refusals."""

import numpy as np
import pytest

from ins_testbed.align import ImuErrors, coarse_align, misalignment_to_euler_error
from ins_testbed.align.fine import DEFAULT_ERRORS, KalmanAlignment, KfAligner, kf_align
from ins_testbed.align.inertial import i0_align
from ins_testbed.align.strapdown import rotvec_to_dcm
from ins_testbed.models.earth import OMEGA_IE, normal_gravity
from ins_testbed.models.units import ARCSEC, DEG_PER_H, MICRO_G

from .sway_support import D, add_errors, cached_record, misalignment, sway_record

ARW, VRW = np.deg2rad(0.002) / 60.0, 5.0 * MICRO_G


def euler_errors(dcm, truth):
    return misalignment_to_euler_error(truth, misalignment(dcm, truth))


def perturbed(dcm, phi):
    """The DCM of an estimate with misalignment phi (PSINS: (I - [phi x]) dcm, exactly a rotation)."""
    return rotvec_to_dcm(-np.asarray(phi, dtype=float)) @ dcm


def test_still_ideal_converges_within_2_arcsec():
    """From a (0.05, -0.05, 0.5) deg start.  At 600 s the azimuth still errs 1.8 arcsec (its sigma is
    114): the gyrocompass transient, paced by the white noise the filter expects, plus the share of the
    start error that the unobservable east gyro bias absorbs for good, 0.5 deg * (58 arcsec / 1 deg)^2
    = 0.5 arcsec; the tilt is within 0.05 arcsec."""
    lat = D(45.0)
    rec = cached_record(45.0, 600.0)
    a = kf_align(rec.dtheta_b, rec.dvel_b, rec.dt, lat, perturbed(rec.dcm(0.0), D([0.05, -0.05, 0.5])))
    e = euler_errors(a.dcm, rec.dcm(a.duration)) / ARCSEC
    print(f"\nkf, still ideal IMU, 600 s: {e} arcsec (sigma {a.sigma['azimuth'] / ARCSEC:.1f} azimuth)")
    assert np.max(np.abs(e)) < 2.0
    assert np.max(np.abs(e[1:])) < 0.1  # the tilt (found 0.047 and 0.011 arcsec)
    assert isinstance(a, KalmanAlignment) and a.method == "kf" and a.latitude == lat
    assert a.duration == pytest.approx(600.0) and a.n_samples == rec.n and a.history.time.shape == (600,)
    assert np.allclose(a.velocity_n, 0.0, atol=1e-5)


def _unobservable_asymptote(lat, sigma_eps, sigma_nabla, phi0_sigma):
    """Covariance of (phi_E, phi_N, phi_U) at rest after infinite time, no white noise.

    The unobservable directions: phi with nabla_E = g phi_N, nabla_N = -g phi_E, eps = -w_ie x phi
    (biases in ENU; isotropic priors).  Their posterior is the information of the bias and phi priors.
    """
    w, g, s, c = OMEGA_IE, normal_gravity(lat), np.sin(lat), np.cos(lat)
    m_acc = np.array([[0.0, g, 0.0], [-g, 0.0, 0.0]])
    m_gyro = np.array([[0.0, w * s, -w * c], [-w * s, 0.0, 0.0], [w * c, 0.0, 0.0]])
    info = m_acc.T @ m_acc / sigma_nabla**2 + m_gyro.T @ m_gyro / sigma_eps**2 + np.diag(phi0_sigma**-2.0)
    return np.linalg.inv(info)


@pytest.mark.parametrize("lat_deg", [45.0, -20.0, 65.0])
def test_azimuth_sigma_approaches_the_unobservable_east_gyro_bias_limit(lat_deg):
    """sigma_azimuth -> sqrt((s_eps / (Omega cos lat))^2 + (s_nabla tan(lat) / g)^2), from above."""
    lat = D(lat_deg)
    rec = sway_record(lat, 1800.0, dt=0.05)  # the covariance does not depend on the data's content
    s_eps, s_nab = 0.01 * DEG_PER_H, 50.0 * MICRO_G
    g = normal_gravity(lat)
    limit = np.hypot(s_eps / (OMEGA_IE * np.cos(lat)), s_nab * np.tan(lat) / g)
    phi0 = D(np.array([1.0, 1.0, 20.0]))  # a start prior far wider than the limit
    exact = _unobservable_asymptote(lat, s_eps, s_nab, phi0)
    for arw, vrw in ((0.0, 0.0), (np.deg2rad(0.001) / 60.0, 5.0 * MICRO_G)):
        spec = ImuErrors(gyro_bias_sigma=s_eps, accel_bias_sigma=s_nab, arw=arw, vrw=vrw)
        a = kf_align(rec.dtheta_b, rec.dvel_b, rec.dt, lat, rec.dcm(0.0), errors=spec, phi_sigma=phi0, zupt_sigma=1e-5)
        h = a.history
        print(
            f"\n{lat_deg:g} deg, arw {arw:.2g}: sigma_azimuth at 60/600/1800 s "
            f"{h.sigma_azimuth[[59, 599, -1]] / ARCSEC} arcsec, limit {limit / ARCSEC:.2f}"
        )
        assert np.all(np.diff(h.sigma_azimuth[5:]) <= 1e-12 * h.sigma_azimuth[5:-1])  # it only ever falls
        assert h.sigma_azimuth[-1] >= 0.9995 * limit  # the start prior lifts a 1/4000 share of the limit
        assert h.sigma_azimuth[-1] <= (1.002 if arw == 0 else 1.02) * limit
        if arw == 0:  # without white noise the filter reaches the exact asymptote of its model
            assert np.allclose(np.sqrt(np.diag(a.phi_cov)), np.sqrt(np.diag(exact)), rtol=2e-3)
            assert np.sqrt(np.diag(a.phi_cov))[:2] == pytest.approx([s_nab / g] * 2, rel=0.01)


@pytest.mark.slow
def test_covariance_agrees_with_monte_carlo():
    """White noise, random turn-on biases and a random start: the spread of the attitude errors over 150
    seeds matches the filter's own sigma within 20 % (std error of a spread: 5.8 %), at 60 s and at 300 s."""
    lat = D(45.0)
    rec = sway_record(lat, 300.0, dt=0.02)
    spec = ImuErrors(
        arw=np.deg2rad(0.01) / 60, vrw=20 * MICRO_G, gyro_bias_sigma=0.05 * DEG_PER_H, accel_bias_sigma=100 * MICRO_G
    )
    phi0 = D(np.array([0.05, 0.05, 0.5]))
    rng = np.random.default_rng(21)
    errs, sig = [], []
    for _ in range(150):
        eps, nab = np.array(spec.gyro_bias_sigma) * rng.standard_normal(3), 100 * MICRO_G * rng.standard_normal(3)
        dth, dvl = add_errors(rec, rng, arw=spec.arw, vrw=spec.vrw, gyro_bias=eps, accel_bias=nab)
        start = perturbed(rec.dcm(0.0), phi0 * rng.standard_normal(3))
        # the IMU is exactly still: a tiny zero-velocity sigma keeps the filter's model the truth
        a = kf_align(dth, dvl, rec.dt, lat, start, errors=spec, phi_sigma=phi0, zupt_sigma=1e-6)
        k = [59, 299]
        errs.append([misalignment(perturbed_dcm, rec.dcm(0.0)) for perturbed_dcm in _history_dcm(a, k)])
        sig.append([np.sqrt(np.diag(a.history.phi_cov[i])) for i in k])
    spread, sigma = np.std(np.array(errs), axis=0), np.mean(np.array(sig), axis=0)
    for i, t in enumerate((60, 300)):
        print(f"\n{t} s: spread {spread[i] / ARCSEC}, filter sigma {sigma[i] / ARCSEC} arcsec (phi_E, phi_N, phi_U)")
    assert np.all(np.abs(spread / sigma - 1.0) < 0.2)


def _history_dcm(a: KalmanAlignment, k):
    from ins_testbed.models.frames import dcm_from_euler

    h = a.history
    return [dcm_from_euler(h.azimuth[i], h.pitch[i], h.roll[i]) for i in k]


def test_rocking_base_from_an_i0_start():
    """i0 on the first 60 s, the filter on the next 240 s, zero-velocity sigma = the lever-arm speed.

    On an ideal IMU the unmodelled lever-arm velocity (1 cm/s, swinging) is all the filter's error: tilt
    within 2 arcsec, azimuth within a quarter of the still base's sigma (the i0 start errs 75 arcsec
    after the 0.3 deg step at 40 s, against its 405 arcsec sigma; the filter brings it to 21).  With
    white noise: within 3 sigma of the still base.  Coarse alignment fails by degrees."""
    lat = D(45.0)
    rock, still = cached_record(45.0, 300.0, rocking=True), cached_record(45.0, 300.0)
    n0 = 12000
    zupt = rock.lever_speed_max()
    spec = ImuErrors(arw=ARW, vrw=VRW, gyro_bias_sigma=0.003 * DEG_PER_H, accel_bias_sigma=25 * MICRO_G)

    def run(rec, dth, dvl):
        start = i0_align(dth[:n0], dvl[:n0], rec.dt, lat, errors=spec)
        return kf_align(dth[n0:], dvl[n0:], rec.dt, lat, start, errors=spec, zupt_sigma=zupt)

    a = run(rock, rock.dtheta_b, rock.dvel_b)
    truth = rock.dcm(n0 * rock.dt + a.duration)
    e_ideal = euler_errors(a.dcm, truth) / ARCSEC
    still_sigma = run(still, still.dtheta_b, still.dvel_b).sigma
    dth, dvl = add_errors(rock, np.random.default_rng(3), arw=ARW, vrw=VRW)
    b = run(rock, dth, dvl)
    e_noise = euler_errors(b.dcm, truth)
    c = coarse_align(dvl / rock.dt, dth / rock.dt)
    e_coarse = euler_errors(c.dcm, truth)
    sig = np.array([still_sigma[k] for k in ("azimuth", "pitch", "roll")])
    print(f"\nrocking, zupt sigma {zupt * 1e3:.1f} mm/s: kf ideal {e_ideal} arcsec")
    print(
        f"still-base kf 1-sigma {sig / ARCSEC} arcsec; rocking with white noise: kf {e_noise / ARCSEC}, "
        f"coarse {e_coarse / ARCSEC} arcsec"
    )
    assert np.max(np.abs(e_ideal[1:])) < 2.0 and abs(e_ideal[0]) < 0.25 * sig[0] / ARCSEC
    assert np.all(np.abs(e_noise) < 3 * sig)
    assert abs(e_coarse[0]) > 20 * sig[0]


def test_streaming_equals_batch_for_any_chunking():
    rec = cached_record(45.0, 300.0, rocking=True)
    lat, start = D(45.0), perturbed(rec.dcm(0.0), D([0.05, 0.02, 0.3]))
    whole = kf_align(rec.dtheta_b, rec.dvel_b, rec.dt, lat, start, zupt_sigma=0.01)
    rng = np.random.default_rng(6)
    for sizes in ([1, 199, 1, 200, 201, 5000], list(rng.integers(0, 3000, 50))):
        k = KfAligner(rec.dt, lat, start, zupt_sigma=0.01)
        s = 0
        for m in [*sizes, rec.n]:
            e = min(rec.n, s + int(m))
            k.update(rec.dtheta_b[s:e], rec.dvel_b[s:e])
            s = e
        a = k.estimate()
        assert (a.azimuth, a.pitch, a.roll, a.sigma) == (whole.azimuth, whole.pitch, whole.roll, whole.sigma)
        for f in ("time", "azimuth", "sigma_azimuth", "phi_cov", "gyro_bias_b", "state_sigma"):
            assert np.array_equal(getattr(a.history, f), getattr(whole.history, f)), f


def test_default_spec_is_the_navigation_preset():
    assert DEFAULT_ERRORS.arw[0] == pytest.approx(np.deg2rad(0.002) / 60)
    assert DEFAULT_ERRORS.gyro_bias_sigma[0] == pytest.approx(0.003 * DEG_PER_H)
    assert DEFAULT_ERRORS.accel_bias_sigma[0] == pytest.approx(25 * MICRO_G)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"latitude": D(90.5)}, r"latitude 90.5 deg is outside \[-90, 90\] deg"),
        ({"latitude": D(-89.95)}, r"azimuth undefined near the pole: latitude -89.95 deg"),
        ({"start": np.eye(3) * 2}, r"start DCM is not a rotation \(\|C C\^T - I\| = 3"),
        ({"start": np.diag([1.0, 1.0, -1.0])}, r"start DCM is not a rotation .*det = -1"),
        ({"start": np.ones(3)}, r"start must be a body-to-ENU DCM of shape \(3, 3\)"),
        ({"zupt_sigma": 0.0}, r"zupt_sigma = 0.0 m/s must be finite and > 0"),
        ({"update_s": 0.001}, r"update_s = 0.001 s must be >= dt = 0.005 s"),
        ({"phi_sigma": [0.01, 0.01]}, r"phi_sigma must have shape \(3,\), got shape \(2,\)"),
        ({"phi_sigma": [0.01, -0.01, 0.1]}, r"phi_sigma = \[0.01, -0.01, 0.1\] rad must be finite and > 0"),
        ({"errors": "navigation"}, r"errors must be an ImuErrors or None, got str"),
        ({"gravity": np.nan}, r"gravity = nan m/s\^2 must be finite and > 0"),
    ],
)
def test_bad_options_name_the_value(kwargs, match):
    args = {"dt": 0.005, "latitude": D(45.0), "start": np.eye(3)} | kwargs
    with pytest.raises(ValueError, match=match):
        KfAligner(args.pop("dt"), args.pop("latitude"), args.pop("start"), **args)


def test_estimate_before_the_first_update_and_bad_increments_are_refused():
    k = KfAligner(0.005, D(45.0), np.eye(3))
    k.update(np.zeros((150, 3)), np.zeros((150, 3)))
    with pytest.raises(ValueError, match=r"needs at least one update: 200 samples \(update_s = 1 s\); got 150"):
        k.estimate()
    with pytest.raises(ValueError, match=r"dtheta_b sample 2 = \[.*inf.*\] rad is not finite"):
        k.update(np.array([[0, 0, 0], [0, 0, 0], [np.inf, 0, 0]]), np.zeros((3, 3)))
    assert k.n_samples == 150  # a refused chunk leaves the filter as it was
