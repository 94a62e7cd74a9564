"""First-order error models against a direct perturbation of the estimator, and the predicted sigmas.

Every sign in align.errors is checked here against what coarse_align actually does with a small
bias added to ideal readings (estimate - truth), not against the book.
"""

import numpy as np
import pytest

from ins_testbed.align import (
    ANGLES,
    ImuErrors,
    attitude_error,
    coarse_align,
    error_jacobian,
    euler_error,
    latitude,
    latitude_error,
    misalignment_to_euler_error,
    predicted_sigma,
)
from ins_testbed.models.earth import OMEGA_IE, earth_rate_n, normal_gravity
from ins_testbed.models.frames import dcm_from_euler
from ins_testbed.models.units import DEG_PER_H

D = np.deg2rad
GYRO_STEP = 1e-9  # rad/s, 2e-4 deg/h: second-order terms ~ step / Omega = 1e-5 relative
ACCEL_STEP = 1e-6  # m/s^2

#: (latitude, azimuth, pitch, roll), deg: level and tilted, azimuths 0, 90, 200 deg, both hemispheres.
CASES = [
    (45.0, 0.0, 0.0, 0.0),
    (30.0, 90.0, 0.0, 0.0),
    (-35.0, 200.0, 0.0, 0.0),
    (60.0, 200.0, 12.0, -25.0),
    (10.0, 90.0, -40.0, 150.0),
    (-70.0, 0.0, 30.0, 60.0),
    (0.0, 317.0, -8.0, 5.0),
]


def rest_readings(lat, dcm_nb):
    f_n = np.array([0.0, 0.0, normal_gravity(lat)])
    return dcm_nb.T @ f_n, dcm_nb.T @ earth_rate_n(lat)


def wrap(a):
    return np.angle(np.exp(1j * np.asarray(a)))


def case(lat_deg, az_deg, pitch_deg, roll_deg):
    return D(lat_deg), dcm_from_euler(D(az_deg), D(pitch_deg), D(roll_deg))


def estimate_error(lat, dcm, eps_b, nabla_b):
    """(latitude, azimuth, pitch, roll) of coarse_align minus the truth, rad, and the computed DCM."""
    f_b, w_b = rest_readings(lat, dcm)
    a, truth = coarse_align(f_b + nabla_b, w_b + eps_b), coarse_align(f_b, w_b)
    return np.array(
        [a.latitude - lat, wrap(a.azimuth - truth.azimuth), a.pitch - truth.pitch, wrap(a.roll - truth.roll)]
    ), a.dcm


def numeric_jacobian(lat, dcm):
    steps = np.r_[np.full(3, GYRO_STEP), np.full(3, ACCEL_STEP)]
    cols = []
    for k, h in enumerate(steps):
        x = np.zeros(6)
        x[k] = h
        plus, _ = estimate_error(lat, dcm, x[:3], x[3:])
        minus, _ = estimate_error(lat, dcm, -x[:3], -x[3:])
        cols.append((plus - minus) / (2 * h))
    return np.array(cols).T


def assert_columns_close(model, numeric, rel=0.01):
    """Each column within ``rel``; a column that is zero (e.g. vertical accel bias, level) to round-off."""
    for k in range(model.shape[1]):
        block = numeric[:, :3] if k < 3 else numeric[:, 3:]  # same sensor, same unit
        atol = 1e-7 * np.linalg.norm(block)
        assert np.linalg.norm(model[:, k] - numeric[:, k]) <= rel * np.linalg.norm(numeric[:, k]) + atol, k


@pytest.mark.parametrize("c", CASES)
def test_latitude_error_matches_perturbed_latitude(c):
    lat, dcm = case(*c)
    f_b, w_b = rest_readings(lat, dcm)
    rng = np.random.default_rng(7)
    for _ in range(5):
        eps_n, nabla_n = GYRO_STEP * rng.standard_normal(3), ACCEL_STEP * rng.standard_normal(3)
        actual = latitude(f_b + dcm.T @ nabla_n, w_b + dcm.T @ eps_n) - lat
        assert latitude_error(lat, eps_n, nabla_n) == pytest.approx(actual, rel=0.01)


@pytest.mark.parametrize("c", CASES)
def test_attitude_error_is_the_misalignment_of_the_computed_dcm(c):
    """PSINS convention: computed dcm = (I - [phi x]) dcm_true, phi = (phi_E, phi_N, phi_U)."""
    lat, dcm = case(*c)
    rng = np.random.default_rng(11)
    for _ in range(5):
        eps_b, nabla_b = GYRO_STEP * rng.standard_normal(3), ACCEL_STEP * rng.standard_normal(3)
        _, dcm_est = estimate_error(lat, dcm, eps_b, nabla_b)
        skew = (dcm @ dcm_est.T - dcm_est @ dcm.T) / 2  # = [phi x] to first order
        phi_actual = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
        phi_model = attitude_error(lat, dcm @ eps_b, dcm @ nabla_b)
        assert np.linalg.norm(phi_model - phi_actual) <= 0.01 * np.linalg.norm(phi_actual)


def test_attitude_error_book_signs_level_north():
    """Level, heading north: an accel bias along north tilts phi_E negative, along east phi_N positive."""
    lat = D(40.0)
    g = normal_gravity(lat)
    phi = attitude_error(lat, np.zeros(3), [0.0, 1e-4, 0.0])
    assert phi == pytest.approx([-1e-4 / g, 0.0, 0.0])
    phi = attitude_error(lat, [2e-9, 0.0, 0.0], [1e-4, 0.0, 0.0])
    assert phi == pytest.approx([0.0, 1e-4 / g, -2e-9 / (OMEGA_IE * np.cos(lat)) + 1e-4 / g * np.tan(lat)])


@pytest.mark.parametrize("c", CASES)
def test_error_jacobian_matches_finite_differences_of_coarse_align(c):
    lat, dcm = case(*c)
    assert_columns_close(error_jacobian(dcm, lat), numeric_jacobian(lat, dcm))


@pytest.mark.parametrize("c", CASES)
def test_euler_error_matches_perturbed_estimate(c):
    lat, dcm = case(*c)
    rng = np.random.default_rng(3)
    eps_b, nabla_b = GYRO_STEP * rng.standard_normal(3), ACCEL_STEP * rng.standard_normal(3)
    actual, _ = estimate_error(lat, dcm, eps_b, nabla_b)
    model = euler_error(dcm, lat, eps_b, nabla_b)
    assert list(model) == list(ANGLES)
    for i, name in enumerate(ANGLES):
        assert model[name] == pytest.approx(actual[i], rel=0.01, abs=1e-3 * np.max(np.abs(actual)))


def test_misalignment_to_euler_error_level_signs():
    """Level, heading north: phi_U raises the (clockwise) azimuth; -phi_E raises pitch; -phi_N raises roll."""
    dcm = dcm_from_euler(0.0, 0.0, 0.0)
    assert misalignment_to_euler_error(dcm, [0.0, 0.0, 1e-3]) == pytest.approx([1e-3, 0.0, 0.0])
    assert misalignment_to_euler_error(dcm, [-1e-3, 0.0, 0.0]) == pytest.approx([0.0, 1e-3, 0.0])
    assert misalignment_to_euler_error(dcm, [0.0, -1e-3, 0.0]) == pytest.approx([0.0, 0.0, 1e-3])


def test_bias_error_of_alignment_predicts_the_known_bias_effect():
    lat, dcm = case(*CASES[3])
    eps_b, nabla_b = np.array([2e-9, -1e-9, 3e-9]), np.array([-2e-6, 1e-6, 4e-6])
    actual, _ = estimate_error(lat, dcm, eps_b, nabla_b)
    f_b, w_b = rest_readings(lat, dcm)
    a = coarse_align(f_b + nabla_b, w_b + eps_b, errors=ImuErrors(gyro_bias=eps_b, accel_bias=nabla_b))
    for i, name in enumerate(ANGLES):
        assert a.bias_error[name] == pytest.approx(actual[i], rel=0.01, abs=1e-3 * np.max(np.abs(actual)))


@pytest.mark.parametrize("c", CASES)
def test_predicted_sigma_equals_numeric_propagation(c):
    lat, dcm = case(*c)
    spec = ImuErrors(
        gyro_bias_sigma=[0.003 * DEG_PER_H, 0.01 * DEG_PER_H, 0.001 * DEG_PER_H],
        accel_bias_sigma=[5e-5, 1e-4, 2e-5],
        arw=1e-6,
        vrw=[1e-4, 2e-4, 3e-4],
    )
    t = 120.0
    jac = numeric_jacobian(lat, dcm)
    cov = np.diag(
        np.r_[
            np.square(spec.gyro_bias_sigma) + np.square(spec.arw) / t,
            np.square(spec.accel_bias_sigma) + np.square(spec.vrw) / t,
        ]
    )
    expect = np.sqrt(np.diag(jac @ cov @ jac.T))
    sigma = predicted_sigma(dcm, lat, spec, t)
    assert set(sigma) == {"latitude", "azimuth", "roll", "pitch"}
    for i, name in enumerate(ANGLES):
        assert sigma[name] == pytest.approx(expect[i], rel=0.01)


@pytest.mark.parametrize("c", CASES)
def test_white_gyro_noise_azimuth_bound(c):
    """ARW N alone: azimuth sigma = N / (Omega cos(lat) sqrt(T)) at any attitude; latitude N / (Omega sqrt(T))."""
    lat, dcm = case(*c)
    n_arw, t = 0.002 * DEG_PER_H * 60.0, 300.0  # 0.002 deg/sqrt(h) in rad/sqrt(s)
    sigma = predicted_sigma(dcm, lat, ImuErrors(arw=n_arw), t)
    assert sigma["azimuth"] == pytest.approx(n_arw / (OMEGA_IE * np.cos(lat) * np.sqrt(t)), rel=1e-12)
    assert sigma["latitude"] == pytest.approx(n_arw / (OMEGA_IE * np.sqrt(t)), rel=1e-12)
    assert sigma["pitch"] == 0.0 and sigma["roll"] == 0.0  # gyros do not level


def test_predicted_sigma_matches_monte_carlo_of_sampled_records():
    """Draw turn-on biases and white noise per sample (100 Hz), align each record, compare spreads.

    500 runs: the sample standard deviation is within 3.2 % (1-sigma) of the truth; 15 % is a 4.7-sigma bound.
    """
    lat, dcm = case(*CASES[3])
    f_b, w_b = rest_readings(lat, dcm)
    spec = ImuErrors(
        gyro_bias_sigma=[0.02 * DEG_PER_H, 0.005 * DEG_PER_H, 0.01 * DEG_PER_H],
        accel_bias_sigma=[1e-4, 3e-4, 5e-5],
        arw=0.01 * DEG_PER_H * 60.0,
        vrw=5e-4,
    )
    rate_hz, t, runs = 100.0, 10.0, 500
    n = int(rate_hz * t)
    rng = np.random.default_rng(2024)
    est = np.empty((runs, 4))
    for r in range(runs):
        gyro = (
            w_b
            + np.asarray(spec.gyro_bias_sigma) * rng.standard_normal(3)
            + np.asarray(spec.arw) * np.sqrt(rate_hz) * rng.standard_normal((n, 3))
        )
        accel = (
            f_b
            + np.asarray(spec.accel_bias_sigma) * rng.standard_normal(3)
            + np.asarray(spec.vrw) * np.sqrt(rate_hz) * rng.standard_normal((n, 3))
        )
        a = coarse_align(accel, gyro)
        est[r] = a.latitude, a.azimuth, a.pitch, a.roll
    spread = np.std(
        np.column_stack([est[:, 0], wrap(est[:, 1] - est[0, 1]), est[:, 2], wrap(est[:, 3] - est[0, 3])]),
        axis=0,
        ddof=1,
    )
    sigma = predicted_sigma(dcm, lat, spec, t)
    for i, name in enumerate(ANGLES):
        assert spread[i] == pytest.approx(sigma[name], rel=0.15), name


def test_anisotropic_bias_spec_is_resolved_through_the_attitude():
    """A bias spread only on the body x gyro gives azimuth sigma only when x points east."""
    lat = D(45.0)
    spec = ImuErrors(gyro_bias_sigma=[1e-9, 0.0, 0.0])
    north = predicted_sigma(dcm_from_euler(0.0, 0.0, 0.0), lat, spec)
    east = predicted_sigma(dcm_from_euler(D(90.0), 0.0, 0.0), lat, spec)
    assert north["azimuth"] == pytest.approx(0.0, abs=1e-20)
    assert east["azimuth"] == pytest.approx(1e-9 / (OMEGA_IE * np.cos(lat)), rel=1e-12)


def test_imu_errors_spec_validation():
    spec = ImuErrors(arw=2e-6, gyro_bias=[1e-9, -2e-9, 0.0])
    assert spec.arw == (2e-6, 2e-6, 2e-6) and spec.gyro_bias == (1e-9, -2e-9, 0.0)
    assert spec == ImuErrors(arw=[2e-6] * 3, gyro_bias=(1e-9, -2e-9, 0.0))
    with pytest.raises(ValueError, match=r"ImuErrors.vrw = \[-1.0, -1.0, -1.0\] must be finite and >= 0"):
        ImuErrors(vrw=-1.0)
    with pytest.raises(ValueError, match=r"ImuErrors.accel_bias must be a scalar or have shape \(3,\)"):
        ImuErrors(accel_bias=[1.0, 2.0])
    with pytest.raises(ValueError, match="ImuErrors.gyro_bias_sigma"):
        ImuErrors(gyro_bias_sigma=np.nan)
    with pytest.raises(ValueError, match="errors must be an ImuErrors"):
        predicted_sigma(np.eye(3), 0.5, {"arw": 1e-6}, 10.0)


def test_error_models_refuse_the_pole_and_bad_latitude():
    with pytest.raises(ValueError, match="heading error undefined near the pole"):
        attitude_error(D(89.95), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="latitude 95 deg is outside"):
        latitude_error(D(95.0), np.zeros(3), np.zeros(3))
