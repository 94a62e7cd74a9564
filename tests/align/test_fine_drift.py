"""Kalman fine alignment with a drifting (Gauss-Markov) bias: the filter carries the drift in its states.

A drifting accelerometer bias moves the velocity as a tilt that grows with an azimuth error does; a filter
that holds it for a constant of its stationary spread takes that motion for azimuth information (on the
testbed's navigation IMU its azimuth 1-sigma was half its RMS error a minute after its start).  With the
drift's Gauss-Markov states (:mod:`align.fine_model`) the spread of its errors over seeded static streams
matches the covariance it reports.
"""

import dataclasses
import math

import numpy as np
import pytest

from ins_testbed.align import ImuErrors
from ins_testbed.align.fine import kf_align
from ins_testbed.align.fine_model import BASE_STATES, BlockModel
from ins_testbed.align.strapdown import rotvec_to_dcm
from ins_testbed.models.earth import earth_rate_n
from ins_testbed.models.units import MICRO_G

from .static_support import D, static_stream
from .sway_support import misalignment

LAT, T, DT, SEEDS = D(45.0), 120.0, 0.02, 60
ARW, VRW = np.deg2rad(0.002) / 60.0, 5.0 * MICRO_G
#: A 10 ug accelerometer bias drifting with a 30 s correlation time (navigation-grade white noise).
GM = (10.0 * MICRO_G, 30.0)
#: Start misalignment prior (phi_E, phi_N, phi_U), rad, from which each seed's start error is drawn.
PHI0 = D(np.array([0.05, 0.05, 0.5]))


def _azimuth_runs(errors: ImuErrors):
    """Azimuth misalignment phi_U at the end of SEEDS static streams with the drifting accelerometer bias, and
    the filter's 1-sigma of it, rad, with ``errors`` as the filter's spec."""
    err, sig = [], []
    for seed in range(SEEDS):
        rng = np.random.default_rng(seed)
        th, dv, c = static_stream(LAT, T, rng, dt=DT, arw=ARW, vrw=VRW, accel_gm_sigma=GM[0], accel_gm_tau=GM[1])
        start = rotvec_to_dcm(-PHI0 * rng.standard_normal(3)) @ c
        a = kf_align(th, dv, DT, LAT, start, errors=errors, phi_sigma=PHI0, zupt_sigma=1e-6)
        err.append(misalignment(a.dcm, c)[2])
        sig.append(math.sqrt(a.phi_cov[2, 2]))
    return np.array(err), np.array(sig)


@pytest.mark.slow
def test_drifting_accelerometer_bias_is_in_kfs_sigma():
    """120 s static streams at 45 deg: the filter with the drift's states reports a 1-sigma that matches its
    RMS azimuth error (0.8-1.25, widened by two standard errors of 60 seeds); the same drift taken for a
    constant bias of its stationary spread, as the filter did before, reports well under half of it."""
    honest = ImuErrors(arw=ARW, vrw=VRW, accel_markov=(GM,))
    constant = ImuErrors(arw=ARW, vrw=VRW, accel_bias_sigma=GM[0])
    err, sig = _azimuth_runs(honest)
    rms = math.sqrt(np.mean(err * err))
    ratio = math.sqrt(np.mean(sig * sig)) / rms
    err_c, sig_c = _azimuth_runs(constant)
    ratio_c = math.sqrt(np.mean(sig_c * sig_c)) / math.sqrt(np.mean(err_c * err_c))
    se = 1.0 / math.sqrt(2 * SEEDS)
    print(f"\nazimuth RMS {rms * 206265:.0f} arcsec; 1-sigma / RMS {ratio:.3f} (drift states), {ratio_c:.3f} (const)")
    assert 0.8 * (1 - 2 * se) < ratio < 1.25 * (1 + 2 * se)
    assert ratio_c < 0.8 * (1 - 2 * se)  # the check can fail: a constant bias is refuted


def test_drift_states_of_a_spec_without_drift_change_nothing():
    """No Gauss-Markov term: the model is the 12-state one (its Phi and Q_d those of the constant biases)."""
    e = ImuErrors(arw=ARW, vrw=VRW, gyro_bias_sigma=1e-8, accel_bias_sigma=1e-4)
    m = BlockModel(earth_rate_n(LAT), [0.0, 0.0, 9.8], 1.0, e)
    phi, qd = m.discretise(np.eye(3))
    assert m.n == BASE_STATES and phi.shape == qd.shape == (12, 12)
    m2 = BlockModel(earth_rate_n(LAT), [0.0, 0.0, 9.8], 1.0, dataclasses.replace(e, accel_markov=(GM, GM)))
    phi2, qd2 = m2.discretise(np.eye(3))
    assert m2.n == 18
    np.testing.assert_array_equal(phi2[:12, :12], phi)


def test_drift_state_transition_and_noise_are_the_gauss_markov_process():
    """A triad's own block is the exact AR(1) step of its process, ``e^(-tau_b / tau)`` and
    ``sigma^2 (1 - e^(-2 tau_b / tau))``; its effect on the velocity over a block is ``int_0^tau_b e^(-s / tau)
    ds`` (an accelerometer term moves the velocity alone), and the stationary spread stays."""
    sigma, tau, tau_b = 10.0 * MICRO_G, 30.0, 1.0
    m = BlockModel(earth_rate_n(LAT), [0.0, 0.0, 9.8], tau_b, ImuErrors(accel_markov=((sigma, tau),)))
    phi, qd = m.discretise(np.eye(3))
    a = math.exp(-tau_b / tau)
    s = slice(12, 15)
    np.testing.assert_allclose(phi[s, s], a * np.eye(3), rtol=1e-13)
    np.testing.assert_allclose(qd[s, s], sigma**2 * (1 - a * a) * np.eye(3), rtol=1e-10)
    np.testing.assert_allclose(phi[3:6, s], tau * (1 - a) * np.eye(3), rtol=1e-12, atol=1e-12)
    # stationary: P = Phi P Phi^T + Q_d holds for the triad's block at its stationary variance
    p = sigma**2 * np.eye(3)
    np.testing.assert_allclose(phi[s, s] @ p @ phi[s, s].T + qd[s, s], p, rtol=1e-12)
