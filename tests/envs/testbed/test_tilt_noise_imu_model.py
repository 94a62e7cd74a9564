"""The net tilt test's noise (align/still_test.py: tilt_noise_sigma) against the testbed's own IMU model on a
still level IMU: white noise, the flicker model's bank of Gauss-Markov terms and the rate random walk as
``ImuModel.corrupt`` draws them, not a synthetic stand-in."""

import math

import numpy as np
import pytest

from ins_testbed.align.still_test import STILL_SIGMAS, TiltEnds, tilt_noise_sigma
from ins_testbed.envs.testbed.error_spec import imu_errors
from ins_testbed.models.imu.error_model import ImuModel
from ins_testbed.models.imu.spec import load_imu

G = 9.80665


@pytest.mark.slow
def test_the_net_tilt_of_the_navigation_imu_model_has_the_noise_of_its_closed_form():
    """Over 200 windows of 30 s (200 Hz, each its own seed) the mean of |tilt|^2 / (2 sigma^2) is 1 within 4 of its
    standard errors (1 / sqrt(200)).  The navigation IMU's drifting bias is most of the noise here (white alone
    would read 2.0), and its long terms cancel between the ends only through their covariance."""
    spec, dt, t = load_imu("navigation"), 0.005, 30.0
    n = int(round(t / dt))
    errors = imu_errors(spec, t)
    sigma = tilt_noise_sigma(errors, 1.0, t)
    ideal_w, ideal_f = np.zeros((n, 3)), np.tile([0.0, 0.0, G], (n, 1))
    ratios = []
    for seed in range(200):
        _, f, _ = ImuModel(spec, dt, seed=seed).corrupt(ideal_w, ideal_f)
        ends = TiltEnds(dt)
        ends.update(f)
        tilt, limit = ends.test(f.mean(axis=0), errors, n)
        assert limit == pytest.approx(STILL_SIGMAS * sigma)
        ratios.append(tilt**2 / (2.0 * sigma**2))
    ratio = float(np.mean(ratios))
    arcsec = math.degrees(sigma) * 3600
    print(f"\nnavigation, 30 s: mean |tilt|^2 / (2 sigma^2) = {ratio:.3f} (sigma {arcsec:.2f} arcsec)")
    assert abs(ratio - 1.0) < 4.0 / math.sqrt(len(ratios))
