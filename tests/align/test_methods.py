"""Which method runs on a window (align/methods.py): the auto rule on still and swaying synthetic records,
streaming equals batch, refusals (kf's store: test_fine_blocks.py)."""

import math

import numpy as np
import pytest

from ins_testbed.align import ImuErrors, WindowAligner, align_increments, coarse_align, i0_align
from ins_testbed.align import methods as M
from ins_testbed.models.units import ARCSEC, DEG_PER_H, MICRO_G

from .sway_support import add_errors, cached_record, misalignment

ARW, VRW = np.deg2rad(0.002) / 60.0, 5.0 * MICRO_G
SPEC = ImuErrors(arw=ARW, vrw=VRW, gyro_bias_sigma=0.003 * DEG_PER_H, accel_bias_sigma=25 * MICRO_G)


def _coarse(dth, dvl, dt, errors=None):
    return coarse_align(dvl.mean(axis=0) / dt, dth.mean(axis=0) / dt, errors=errors, averaging_time=len(dth) * dt)


def _azimuth_error(res, rec):
    truth = rec.dcm(res.epoch_s) if res.epoch == "window end" else rec.dcm(0.5 * rec.n * rec.dt)
    return float(misalignment(res.estimate.dcm, truth)[2])


def test_auto_takes_coarse_on_a_still_window_and_i0_nolat_on_a_rocking_one():
    still, rock = cached_record(45.0, 120.0), cached_record(45.0, 300.0, rocking=True)
    r = align_increments(
        "auto", still.dtheta_b, still.dvel_b, still.dt, _coarse(still.dtheta_b, still.dvel_b, still.dt)
    )
    assert r.method == "coarse" and r.reason.startswith("auto: still window") and r.epoch == "window mean"
    assert abs(r.estimate.latitude - still.lat) < 1e-9
    c = _coarse(rock.dtheta_b, rock.dvel_b, rock.dt)
    r = align_increments("auto", rock.dtheta_b, rock.dvel_b, rock.dt, c)
    assert r.method == "i0-nolat" and r.reason.startswith("auto: swaying window") and r.epoch == "window end"
    e_auto, e_coarse = _azimuth_error(r, rock), float(misalignment(c.dcm, rock.dcm(150.0))[2])
    print(f"\nrocking, ideal: auto ({r.method}) azimuth {e_auto / ARCSEC:.3f} arcsec, coarse {e_coarse / ARCSEC:.0f}")
    assert abs(e_auto) < 1.0 * ARCSEC and abs(e_coarse) > 1e4 * ARCSEC  # README: 0.094 arcsec against 14 deg
    assert abs(r.estimate.latitude - rock.lat) < 5 * ARCSEC


def test_auto_picks_the_smaller_predicted_sigma_of_i0_nolat_and_kf():
    for rocking in (False, True):
        rec = cached_record(45.0, 300.0, rocking=rocking)
        dth, dvl = add_errors(rec, np.random.default_rng(7), arw=ARW, vrw=VRW)
        c = _coarse(dth, dvl, rec.dt, SPEC)
        auto = align_increments("auto", dth, dvl, rec.dt, c, SPEC)
        if not rocking:
            assert auto.method == "coarse"  # still: the static method, efficient there
            continue
        nl = align_increments("i0-nolat", dth, dvl, rec.dt, c, SPEC)
        kf = align_increments("kf", dth, dvl, rec.dt, c, SPEC)
        best = min((nl, kf), key=lambda r: r.sigma["azimuth"])
        assert auto.method == best.method and auto.sigma["azimuth"] == best.sigma["azimuth"]
        for r in (nl, kf):  # each within 3 of its own 1-sigma, where coarse is far off
            assert abs(_azimuth_error(r, rec)) < 3 * r.sigma["azimuth"]
            assert r.sigma["latitude"] == nl.sigma["latitude"] > 0
        assert abs(float(misalignment(c.dcm, rec.dcm(150.0))[2])) > 20 * c.sigma["azimuth"]


@pytest.mark.parametrize("method", M.METHODS)
def test_streaming_equals_batch(method):
    rec = cached_record(45.0, 300.0, rocking=True)
    dth, dvl = add_errors(rec, np.random.default_rng(1), arw=ARW, vrw=VRW)
    c = _coarse(dth, dvl, rec.dt, SPEC)
    whole = align_increments(method, dth, dvl, rec.dt, c, SPEC)
    a = WindowAligner(method, rec.dt)
    for s in range(0, rec.n, 7777):
        a.update(dth[s : s + 7777], dvl[s : s + 7777])
    a.set_errors(SPEC)
    part = a.estimate(c)
    assert part.method == whole.method and part.reason == whole.reason
    assert np.array_equal(part.estimate.dcm, whole.estimate.dcm) and part.sigma == whole.sigma


def test_with_latitude_is_i0_align_to_the_bit():
    rec = cached_record(45.0, 300.0, rocking=True)
    a = M.I0Aligner(rec.dt, None, errors=SPEC)
    a.update(rec.dtheta_b, rec.dvel_b)
    lat = a.estimate().latitude
    b = a.with_latitude(lat).estimate()
    ref = i0_align(rec.dtheta_b, rec.dvel_b, rec.dt, lat, errors=SPEC)
    assert b.method == "i0" and np.array_equal(b.dcm, ref.dcm) and b.sigma == ref.sigma
    assert a.estimate().method == "i0-nolat"  # the original is untouched


def test_scattered_windows_and_unknown_methods_are_refused():
    with pytest.raises(ValueError, match="method 'i0' integrates every increment"):
        WindowAligner("i0", 0.005, contiguous=False)
    with pytest.raises(ValueError, match=r"alignment method 'wahba' is not one of auto, coarse"):
        WindowAligner("wahba", 0.005)
    rec = cached_record(45.0, 120.0)
    a = WindowAligner("auto", rec.dt, contiguous=False)
    a.update(rec.dtheta_b, rec.dvel_b)
    r = a.estimate(_coarse(rec.dtheta_b, rec.dvel_b, rec.dt))
    assert r.method == "coarse" and "scattered" in r.reason


def test_auto_on_a_window_too_short_for_i0_falls_back_to_coarse():
    rec = cached_record(45.0, 120.0)
    n = 300  # 1.5 s: under three loci epochs
    r = align_increments(
        "auto", rec.dtheta_b[:n], rec.dvel_b[:n], rec.dt, _coarse(rec.dtheta_b[:n], rec.dvel_b[:n], rec.dt)
    )
    assert r.method == "coarse" and "too short for i0-nolat" in r.reason
    with pytest.raises(ValueError, match="at least 3 loci epochs"):
        align_increments("i0-nolat", rec.dtheta_b[:n], rec.dvel_b[:n], rec.dt, None)


def test_measured_errors_recover_the_white_noise():
    rec = cached_record(45.0, 120.0)
    dth, dvl = add_errors(rec, np.random.default_rng(3), arw=ARW, vrw=VRW)
    a = WindowAligner("auto", rec.dt)
    a.update(dth, dvl)
    m = a.measured_errors()
    assert m.arw[0] == pytest.approx(ARW, rel=0.02) and m.vrw[0] == pytest.approx(VRW, rel=0.02)
    assert math.isclose(a.sway_rate_rms(), math.sqrt(3) * ARW / math.sqrt(rec.dt), rel_tol=0.02)


def test_coarse_withholds_its_latitude_and_azimuth_1_sigma_where_the_still_test_finds_sway():
    """``coarse`` asked for runs ``auto``'s still test: on a swaying window its still-base latitude and azimuth
    1-sigma are NaN with the reason (roll and pitch, from the mean specific force, kept); a still one keeps all."""
    for rocking in (False, True):
        rec = cached_record(45.0, 300.0, rocking=rocking)
        dth, dvl = add_errors(rec, np.random.default_rng(7), arw=ARW, vrw=VRW)
        c = _coarse(dth, dvl, rec.dt, SPEC)
        r = align_increments("coarse", dth, dvl, rec.dt, c, SPEC)
        assert r.method == "coarse" and r.estimate is c and r.reason == "asked for"
        auto = align_increments("auto", dth, dvl, rec.dt, c, SPEC)
        assert (auto.method == "coarse") == (not rocking)  # the same test decides
        if not rocking:
            assert r.sigma == c.sigma and r.sigma_note is None and "sigma_note" not in r.describe()
            continue
        assert math.isnan(r.sigma["azimuth"]) and math.isnan(r.sigma["latitude"])
        assert (r.sigma["roll"], r.sigma["pitch"]) == (c.sigma["roll"], c.sigma["pitch"])
        assert r.sigma_note.startswith("window not still") and r.describe()["sigma_note"] == r.sigma_note
        # the note is due: coarse errs far beyond the still-base 1-sigma it would have printed
        assert abs(float(misalignment(c.dcm, rec.dcm(150.0))[2])) > 20 * c.sigma["azimuth"]
    plain = align_increments("coarse", rec.dtheta_b, rec.dvel_b, rec.dt, _coarse(rec.dtheta_b, rec.dvel_b, rec.dt))
    assert plain.sigma is None and plain.sigma_note is None  # no error spec: no 1-sigma to withhold
