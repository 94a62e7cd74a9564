"""The ``smooth`` method (align/smoother.py, with the latitude of align/fused.py): exact on noise-free streams,
at its own 1-sigma and near the white-noise bound under noise, in agreement with ``kf`` on long windows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ins_testbed import align
from ins_testbed.align.bound import alignment_bound
from ins_testbed.align.fine_blocks import KfBlocks
from ins_testbed.align.fused import vertical_fit, vertical_latitude, yaw_track
from ins_testbed.align.methods import METHODS
from ins_testbed.models.earth import OMEGA_IE
from ins_testbed.models.frames import dcm_from_euler
from ins_testbed.models.units import MICRO_G, wrap_pi

from .static_support import static_stream
from .sway_support import D, Sway, add_errors, misalignment, sway_record

AS = 180.0 / math.pi * 3600.0
NAV = align.ImuErrors(arw=np.deg2rad(0.002) / 60.0, vrw=5.0 * MICRO_G)
#: A spec that says the IMU is (nearly) noise-free: the smoother then trusts the data to their last digits.
QUIET = align.ImuErrors(arw=1e-12, vrw=1e-12)
#: Rocking of 0.03-0.08 deg at 0.7-1.9 Hz about the body's horizontal axes, IMU 0.86 m from the pivot.
TILT_ROCKING = Sway(
    rocking=((0, D(0.08), 0.7, 0.3), (1, D(0.05), 1.3, 1.1), (0, D(0.03), 1.9, 0.5)), lever_arm_b=(0.3, -0.2, 0.7)
)


def _smooth(dth, dvl, dt, errors):
    coarse = align.coarse_align(dvl.mean(axis=0) / dt, dth.mean(axis=0) / dt)
    return align.align_increments("smooth", dth, dvl, dt, coarse, errors)


def test_registered_everywhere():
    from ins_testbed.cli._choices import ALIGN_METHODS

    assert "smooth" in METHODS and ALIGN_METHODS == METHODS
    assert "kf" in METHODS and "i0" in METHODS  # the causal methods stay


def test_exact_on_a_still_ideal_stream():
    dth, dvl, c = static_stream(D(45.0), 60.0, np.random.default_rng(0), dt=0.02)
    r = _smooth(dth, dvl, 0.02, QUIET)
    assert r.method == "smooth" and r.epoch == "window end"
    assert np.max(np.abs(misalignment(r.estimate.dcm, c))) * AS < 1e-4
    assert abs(r.estimate.latitude - D(45.0)) * AS < 1e-4


def test_exact_on_an_ideal_rocking_stream():
    """The lever arm's displacement is in the model: sway about the body's horizontal axes leaves no error,
    where i0-nolat errs 139 arcsec in azimuth and 222 in latitude on the same 60 s."""
    rec = sway_record(D(45.0), 60.0, dt=0.01, sway=TILT_ROCKING)
    r = _smooth(rec.dtheta_b, rec.dvel_b, rec.dt, QUIET)
    phi = misalignment(r.estimate.dcm, rec.dcm(r.epoch_s))
    assert np.max(np.abs(phi)) * AS < 0.1
    assert abs(r.estimate.latitude - rec.lat) * AS < 0.1
    coarse = align.coarse_align(rec.dvel_b.mean(axis=0) / rec.dt, rec.dtheta_b.mean(axis=0) / rec.dt)
    nl = align.align_increments("i0-nolat", rec.dtheta_b, rec.dvel_b, rec.dt, coarse, QUIET)
    assert abs(nl.estimate.latitude - rec.lat) * AS > 100.0


def test_vertical_latitude_is_the_root_of_the_turn():
    """On a still ideal stream the body's turn about its z axis over the window vanishes at the true latitude,
    and the Newton steps reach it from 2 deg off (the slope is -Omega T cos lat for a level body)."""
    dth, dvl, c = static_stream(D(30.0), 20.0, np.random.default_rng(0), dt=0.05, euler=(0.5, 0.0, 0.0))
    aligner = align.I0Aligner(0.05, D(30.0))
    aligner.update(dth, dvl)
    x = aligner.estimate().dcm_b0_i0
    blocks = KfBlocks(0.05, 20).update(dth, dvl)
    t = blocks.ends * 0.05
    assert np.max(np.abs(yaw_track(x, blocks.q, t, D(30.0)))) < 1e-12
    lat, slope, kept = vertical_latitude(x, blocks.q, t, D(32.0), 1e-9)
    assert abs(lat - D(30.0)) < 1e-10 and kept.all()
    assert slope == pytest.approx(-OMEGA_IE * 20.0 * math.cos(D(30.0)), rel=1e-6)


def test_short_window_refused_in_one_line():
    dth, dvl, _ = static_stream(D(45.0), 8.0, np.random.default_rng(0), dt=0.02)
    with pytest.raises(ValueError, match="at least 12 s"):
        _smooth(dth, dvl, 0.02, NAV)


def _static_runs(seeds, duration, dt=0.05):
    c = dcm_from_euler(0.6, 0.02, -0.03)
    out = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        dth, dvl, _ = static_stream(
            D(45.0), duration, rng, dt=dt, euler=(0.6, 0.02, -0.03), arw=NAV.arw[0], vrw=NAV.vrw[0]
        )
        out.append((_smooth(dth, dvl, dt, NAV), dth, dvl))
    return out, c


@pytest.mark.slow
def test_white_noise_at_60_s_near_the_bound_and_its_own_sigma():
    """24 still navigation-grade runs of 60 s: the azimuth and latitude RMS within 1.5 times the white-noise
    bound and within 0.7-1.4 of the method's own 1-sigma (standard error of an RMS over 24 runs: 15 %)."""
    runs, c = _static_runs(range(24), 60.0)
    az = np.array([wrap_pi(r.estimate.azimuth - 0.6) for r, _, _ in runs])
    lat = np.array([r.estimate.latitude - D(45.0) for r, _, _ in runs])
    bound = alignment_bound(D(45.0), NAV, 60.0, c).white_noise
    rms_az, rms_lat = float(np.sqrt(np.mean(az * az))), float(np.sqrt(np.mean(lat * lat)))
    assert rms_az < 1.5 * bound["azimuth"] and rms_lat < 1.5 * bound["latitude"]
    s_az = np.sqrt(np.mean([r.sigma["azimuth"] ** 2 for r, _, _ in runs]))
    s_lat = np.sqrt(np.mean([r.sigma["latitude"] ** 2 for r, _, _ in runs]))
    assert 0.7 < rms_az / s_az < 1.4 and 0.7 < rms_lat / s_lat < 1.4


@pytest.mark.slow
def test_agrees_with_kf_on_long_windows():
    """600 s still navigation-grade runs: smooth and kf (from i0-nolat, its latitude) agree in azimuth to a
    fraction of their 1-sigma, and their 1-sigmas to 15 %."""
    runs, _ = _static_runs(range(3), 600.0, dt=0.1)
    for r, dth, dvl in runs:
        coarse = align.coarse_align(dvl.mean(axis=0) / 0.1, dth.mean(axis=0) / 0.1)
        kf = align.align_increments("kf", dth, dvl, 0.1, coarse, NAV)
        assert kf.method == "kf"
        assert abs(wrap_pi(r.estimate.azimuth - kf.estimate.azimuth)) < 0.5 * kf.sigma["azimuth"]
        assert r.sigma["azimuth"] == pytest.approx(kf.sigma["azimuth"], rel=0.15)


#: Two slow tilts of 0.2 deg about the body's x axis (8 s each, a suspension settling), each turning the body
#: about z by COUPLING times as much: tilt axes that are not normal to the IMU's z axis.
COUPLING = 0.003
CREEP = Sway(
    steps=tuple((axis, t0, 8.0, size) for t0 in (14.0, 38.0) for axis, size in ((0, D(0.2)), (2, COUPLING * D(0.2))))
)


def _creep_fit(rec, dth, dvl):
    aligner = align.I0Aligner(rec.dt, None)
    aligner.update(dth, dvl)
    nl = aligner.estimate()
    blocks = KfBlocks(rec.dt, round(1.0 / rec.dt)).update(dth, dvl)
    t = blocks.ends * rec.dt
    return nl, blocks, t


@pytest.mark.parametrize("lat_deg", [30.0, 45.0, 60.0])
def test_vertical_fit_from_the_other_hemisphere(lat_deg):
    """Begun at minus the latitude (``i0-nolat``'s, where its hemisphere is uncertain): the first Newton step
    overshoots, at 60 deg to the pole, where the turn's slope vanishes (the fit ended at 90 deg), at 45 deg to
    a point whose residuals are 70 times the noise (34 arcsec off; on a noisy settling run the event test then
    left the Earth rate out as yaw and ended 90 deg off); the fit begins again from the equator and finds the
    latitude, as from the right side."""
    dth, dvl, _ = static_stream(D(lat_deg), 60.0, np.random.default_rng(0), dt=0.05, euler=(0.5, 0.0, 0.0))
    aligner = align.I0Aligner(0.05, D(lat_deg))
    aligner.update(dth, dvl)
    blocks = KfBlocks(0.05, 20).update(dth, dvl)
    t = blocks.ends * 0.05
    for start in (-lat_deg, lat_deg):
        fit = vertical_fit(aligner.estimate().dcm_b0_i0, blocks.q, t, D(start), 1e-9)
        assert abs(fit.latitude - D(lat_deg)) * AS < 0.1, start


def test_tilt_coupling_fitted_on_an_ideal_stream():
    """Closed form: the tilts turn the IMU about z by ``COUPLING * 0.4 deg`` (4.3 arcsec), which the plain root
    of the turn about z reads as ``4.3 / (Omega T cos lat)`` arcsec of latitude (1400 arcsec at 60 s, 45 deg);
    the fit of the coupling finds it (``k`` about x to 1e-4; about y the tilts hold nothing to fix it) and leaves
    the latitude exact."""
    rec = sway_record(D(45.0), 60.0, dt=0.01, sway=CREEP)
    nl, blocks, t = _creep_fit(rec, rec.dtheta_b, rec.dvel_b)
    fit = vertical_fit(nl.dcm_b0_i0, blocks.q, t, nl.latitude, 1e-12)
    assert abs(fit.latitude - rec.lat) * AS < 0.5
    assert fit.coupling[0] == pytest.approx(COUPLING, abs=1e-4)
    assert 1.0 <= fit.inflation < 1.5  # the epochs that fix k are lost to the latitude: a few of the 60
    # the plain root, the tilts' turn read as Earth rate
    x = nl.dcm_b0_i0
    z_end = yaw_track(x, blocks.q[-1:], t[-1:], rec.lat)[0]
    assert z_end * AS == pytest.approx(COUPLING * D(0.4) * AS, rel=0.02)
    assert abs(z_end / (OMEGA_IE * 60.0 * math.cos(rec.lat))) * AS > 1300.0


@pytest.mark.slow
def test_smooth_latitude_on_a_creeping_noisy_stream():
    """Navigation-grade white noise on the creeping stream: the tilts' turn (0.27 arcsec an epoch, 2 sigmas of
    the gyro's random walk, no yaw event) would move the vertical latitude by 1400 arcsec; fitted, 24 seeded
    runs of smooth's latitude have an RMS within 1.5 times the white-noise bound and within 0.7-1.4 of its own
    1-sigma, as on a still base (standard error of an RMS over 24 runs: 15 %).  Without the fit: 2.3 times the
    bound and 1.7 times its 1-sigma (12 runs)."""
    rec = sway_record(D(45.0), 60.0, dt=0.01, sway=CREEP)
    bound = alignment_bound(D(45.0), NAV, 60.0, rec.dcm(60.0)).white_noise["latitude"]
    err, sig = [], []
    for seed in range(24):
        dth, dvl = add_errors(rec, np.random.default_rng(seed), arw=NAV.arw[0], vrw=NAV.vrw[0])
        r = _smooth(dth, dvl, rec.dt, NAV)
        err.append(r.estimate.latitude - rec.lat)
        sig.append(r.sigma["latitude"])
    rms, s = float(np.sqrt(np.mean(np.square(err)))), float(np.sqrt(np.mean(np.square(sig))))
    assert rms < 1.5 * bound
    assert 0.7 < rms / s < 1.4
