"""Monte Carlo of the Kalman fine alignment on a still base: its attitude errors against its own covariance.

Each seed draws the IMU's turn-on biases from the filter's own priors (``spec.gyro_bias_sigma``,
``spec.accel_bias_sigma``), its white noise from ``spec.arw`` and ``spec.vrw`` (:func:`sway_support.add_errors`)
and the start misalignment from ``phi_sigma``: the filter's model is then the truth, and the spread of its
errors over the seeds must match the covariance it reports (a filter that is right about itself).  Used by
``tests/align/test_fine_consistency.py`` (sized) and ``benchmarks/bench_kf_consistency.py`` (the heavy run).
"""

from __future__ import annotations

import numpy as np

from ins_testbed.align.fine import DEFAULT_ERRORS, kf_align
from ins_testbed.align.strapdown import rotvec_to_dcm
from ins_testbed.models.frames import dcm_from_euler

from .sway_support import D, add_errors, misalignment, sway_record

#: Start misalignment prior (phi_E, phi_N, phi_U), rad: a coarse start on a still base.
PHI0 = D(np.array([0.05, 0.05, 0.5]))
#: The IMU is exactly still; a zero-velocity sigma far below the white noise's velocity keeps the model the truth.
ZUPT_SIGMA = 1e-6


def kf_monte_carlo(seeds: int, duration_s: float, times_s, *, dt=0.05, lat_deg=45.0, spec=DEFAULT_ERRORS, seed=0):
    """Misalignment errors and the filter's 1-sigma at ``times_s`` over ``seeds`` runs.

    Returns
    -------
    errors : (seeds, len(times_s), 3) rad
        PSINS misalignment (phi_E, phi_N, phi_U) of the filter's estimate at each time.
    sigma : (seeds, len(times_s), 3) rad
        The filter's own 1-sigma of it (square roots of the diagonal of ``phi_cov``).
    """
    lat = D(lat_deg)
    rec = sway_record(lat, duration_s, dt=dt)
    k = np.round(np.asarray(times_s, dtype=float)).astype(int) - 1  # update index (one a second)
    truth = rec.dcm(0.0)
    rng = np.random.default_rng(seed)
    errors, sigma = [], []
    for _ in range(seeds):
        eps = np.asarray(spec.gyro_bias_sigma) * rng.standard_normal(3)
        nab = np.asarray(spec.accel_bias_sigma) * rng.standard_normal(3)
        dth, dvl = add_errors(rec, rng, arw=spec.arw, vrw=spec.vrw, gyro_bias=eps, accel_bias=nab)
        start = rotvec_to_dcm(-PHI0 * rng.standard_normal(3)) @ truth
        a = kf_align(dth, dvl, rec.dt, lat, start, errors=spec, phi_sigma=PHI0, zupt_sigma=ZUPT_SIGMA)
        h = a.history
        dcm = dcm_from_euler(h.azimuth[k], h.pitch[k], h.roll[k])
        errors.append([misalignment(d, truth) for d in dcm])  # still: the truth is the same at every time
        sigma.append(np.sqrt(np.diagonal(h.phi_cov[k], axis1=1, axis2=2)))
    return np.array(errors), np.array(sigma)


def spread_over_sigma(errors: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Monte Carlo spread (std over seeds) over the RMS of the reported 1-sigma, (times, 3)."""
    return np.std(errors, axis=0, ddof=1) / np.sqrt(np.mean(sigma * sigma, axis=0))
