"""The accelerometers' net tilt of a window (align/still_test.py: tilt_test, TiltEnds, tilt_noise_sigma): its noise
against the closed form on simulated white and Gauss-Markov accelerometer errors, a tilt step found at its size,
streaming equals batch, and ``coarse`` withholding its still-base 1-sigma where the net tilt, not the net rotation
that ``i0-nolat`` sees, shows that a window is not still."""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from ins_testbed.align import ImuErrors, align_increments, coarse_align
from ins_testbed.align.still_test import STILL_SIGMAS, TiltEnds, tilt_noise_sigma, tilt_test, tilt_why_prefixes
from ins_testbed.models.units import ARCSEC, MICRO_G

from .sway_support import D, Sway, add_errors, misalignment, sway_record

G = 9.80665
DT, T = 0.02, 60.0  # 50 Hz, 60 s windows: 50 samples at each 1 s end


def _windows(rng, m: int, vrw: float, markov: tuple) -> np.ndarray:
    """``m`` windows (m, n, 3) of a level IMU's specific force, m/s^2: gravity, white noise of ``vrw`` m/s/sqrt(s)
    and a stationary Gauss-Markov bias ``markov = (sigma m/s^2, tau s)`` on each axis (exact AR(1) steps)."""
    n = int(round(T / DT))
    f = np.zeros((m, n, 3))
    f[..., 2] = G
    f += vrw / math.sqrt(DT) * rng.standard_normal(f.shape)
    s, tau = markov
    phi = math.exp(-DT / tau)
    drive = s * math.sqrt(1.0 - phi * phi) * rng.standard_normal(f.shape)
    drive[:, 0] = s * rng.standard_normal((m, 3))  # a stationary start
    return f + lfilter([1.0], [1.0, -phi], drive, axis=1)


@pytest.mark.parametrize("tau", [20.0, 1e4])
def test_net_tilt_noise_matches_its_closed_form(tau):
    """On a still level IMU the net tilt's two horizontal components have the variance tilt_noise_sigma^2 each:
    over 400 windows the mean of |tilt|^2 / (2 sigma^2) is 1 within 4 of its standard errors (1 / sqrt(400):
    |tilt|^2 / sigma^2 is chi-square with 2 degrees of freedom).  A drift of 20 s decorrelates between the ends
    and adds ``2 V``; one of 10^4 s is common to both and cancels (the model without that covariance would be
    off by a factor 1.9 or 2.6)."""
    vrw, markov = 1e-4, (1e-4, tau)
    errors = ImuErrors(vrw=vrw, accel_markov=(markov,))
    sigma = tilt_noise_sigma(errors, 1.0, T)
    white = math.sqrt(2.0) * vrw / G  # the white part alone: sqrt(2) vrw / (g sqrt(1 s))
    assert sigma > 1.3 * white if tau < 100 else sigma == pytest.approx(white, rel=0.01)
    f = _windows(np.random.default_rng(11), 400, vrw, markov)
    tilt2 = []
    for w in f:
        ends = TiltEnds(DT)
        ends.update(w)
        tilt, limit = ends.test(w.mean(axis=0), errors, len(w))
        assert limit == pytest.approx(STILL_SIGMAS * sigma)
        tilt2.append(tilt**2)
    ratio = float(np.mean(tilt2)) / (2.0 * sigma**2)
    print(f"\ntau {tau:g} s: mean |tilt|^2 / (2 sigma^2) = {ratio:.3f} (sigma {sigma / ARCSEC:.2f} arcsec)")
    assert abs(ratio - 1.0) < 4.0 / math.sqrt(len(f))


def test_net_tilt_finds_a_step_and_not_one_that_returns():
    """A 5 arcsec tilt step about body x within the window is found at its size (the turn is about -x: the
    specific force turns the other way); a step that returns leaves no tilt; no spec or a window under two ends:
    no test."""
    n, k = int(round(T / DT)), int(round(1.0 / DT))
    f = np.tile([0.0, 0.0, G], (n, 1))
    step = 5.0 * ARCSEC
    g_turned = G * np.array([0.0, math.sin(step), math.cos(step)])
    moved = f.copy()
    moved[n // 2 :] = g_turned
    tilt, limit = tilt_test(moved[:k].mean(axis=0), moved[-k:].mean(axis=0), moved.mean(axis=0), 1e-6)
    assert tilt == pytest.approx(step, rel=1e-3) and limit == STILL_SIGMAS * 1e-6
    back = moved.copy()
    back[3 * n // 4 :] = f[0]
    assert tilt_test(back[:k].mean(axis=0), back[-k:].mean(axis=0), back.mean(axis=0), 1e-6)[0] < 1e-12
    errors = ImuErrors(vrw=1 * MICRO_G)  # noise 0.29 arcsec
    ends = TiltEnds(DT)
    ends.update(moved)
    assert "net tilt of the accelerometers 5 >" in ends.why(moved.mean(axis=0), errors, n)
    assert ends.test(moved.mean(axis=0), None, n) == (0.0, math.inf)  # no spec
    short = TiltEnds(DT)
    short.update(moved[: 2 * k - 1])
    assert short.test(moved.mean(axis=0), errors, 2 * k - 1) == (0.0, math.inf)


def test_tilt_ends_fed_in_chunks_equal_the_whole_window_and_the_prefixes():
    f = _windows(np.random.default_rng(3), 1, 1e-4, (1e-4, 20.0))[0]
    errors = ImuErrors(vrw=1e-4, accel_markov=((1e-4, 20.0),))
    whole, chunked = TiltEnds(DT), TiltEnds(DT)
    whole.update(f)
    for part in np.array_split(f, [7, 8, 60, 1000, 2999]):
        chunked.update(part)
    # the same samples, summed in another order
    assert chunked.test(f.mean(axis=0), errors, len(f)) == pytest.approx(whole.test(f.mean(axis=0), errors, len(f)))
    ends = [60, 1500, len(f)]
    got = tilt_why_prefixes(f, ends, DT, errors)
    for n, why in zip(ends, got):
        one = TiltEnds(DT)
        one.update(f[:n])
        assert why == one.why(f[:n].mean(axis=0), errors, n)


def test_coarse_withholds_its_1_sigma_where_the_net_tilt_shows_a_shift_that_the_net_rotation_hides():
    """A passenger's shifts that nearly return the body (pitch +0.2 deg at 15 s, back to a net 5 arcsec at 35 s,
    60 s navigation-grade window at 45 deg): i0-nolat's net rotation is within its still test's noise, the net
    tilt (17 times its noise) is not, and ``coarse``'s azimuth errs several of the still-base 1-sigma it would
    print; ``auto`` leaves the static method for i0-nolat."""
    sway = Sway(steps=((1, 15.0, 1.5, D(0.2)), (1, 35.0, 1.5, 5.0 * ARCSEC - D(0.2))))
    rec = sway_record(D(45.0), T, dt=0.005, sway=sway)
    vrw = 1 * MICRO_G  # net tilt noise 0.29 arcsec
    spec = ImuErrors(arw=np.deg2rad(0.002) / 60.0, vrw=vrw)
    dth, dvl = add_errors(rec, np.random.default_rng(5), arw=spec.arw, vrw=vrw)
    c = coarse_align(dvl.mean(axis=0) / rec.dt, dth.mean(axis=0) / rec.dt, errors=spec, averaging_time=T)
    r = align_increments("coarse", dth, dvl, rec.dt, c, spec)
    assert r.sigma_note.startswith("window not still (net tilt of the accelerometers")
    assert math.isnan(r.sigma["azimuth"]) and math.isnan(r.sigma["latitude"]) and r.sigma["roll"] == c.sigma["roll"]
    err = abs(float(misalignment(c.dcm, rec.dcm(0.5 * T))[2]))
    print(f"\ncoarse azimuth error {err / ARCSEC:.0f} arcsec, still-base 1-sigma {c.sigma['azimuth'] / ARCSEC:.0f}")
    assert err > 3.0 * c.sigma["azimuth"]
    auto = align_increments("auto", dth, dvl, rec.dt, c, spec)
    assert auto.method != "coarse" and auto.reason.startswith("auto: swaying window (net tilt of the accelerometers")
