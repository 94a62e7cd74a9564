"""PSINS .imu logs: counts to SI, the PSINS attitude convention, the time dither, and the files refused."""

import math

import numpy as np
import pytest

from ins_testbed.align.logs import align_log, read_log
from ins_testbed.models.frames import euler_from_dcm
from ins_testbed.models.units import ARCSEC

from .logs_support import (
    DT,
    LAT,
    D,
    N,
    assert_estimate,
    assert_refused,
    edit,
    ms,
    tolerance,
    wrap_deg,
)

GYRO_SF, ACCEL_SF = 0.002, 2.0  # arcsec and ug*s per count


def psins_tolerance(n=N, g=ms.PSINS_G0):
    return tolerance(LAT, n=n, gyro_q=GYRO_SF * ARCSEC, accel_q=ACCEL_SF * 1e-6 * g)


def test_psins_counts_give_the_attitude_and_latitude_within_the_quantum(tmp_path):
    att = (1.0, -3.0, 50.0)  # PSINS pitch, roll, yaw, deg
    cnb = ms.psins_cnb(*D(att))
    w_b, f_b = ms.rest_imu(cnb, LAT, N)  # noise-free: only the counts' quantum is left
    p = ms.write_psins(
        tmp_path / "a.imu",
        w_b,
        f_b,
        DT,
        att_deg=att,
        pos=(47.0, 8.5, 400.0),
        gyro_sf=GYRO_SF,
        accel_sf=ACCEL_SF,
        t0=100.0,
    )
    log = read_log(p)
    assert log.format == "psins-imu" and log.samples == N and log.dt == pytest.approx(DT)
    np.testing.assert_allclose(log.t, 100.0 + DT * np.arange(1, N + 1))
    f_mean, w_mean = log.mean()
    lat_tol, az_tol, tilt_tol = psins_tolerance()
    assert np.all(np.abs(w_mean - w_b[0]) < GYRO_SF * ARCSEC / (N * DT))
    assert np.all(np.abs(f_mean - f_b[0]) < ACCEL_SF * 1e-6 * 9.79 / (N * DT))
    az, pitch, roll = (float(a) for a in euler_from_dcm(cnb))
    out = align_log(p)
    assert_estimate(out, LAT, az, pitch, roll, psins_tolerance())
    assert out["log_position"] == {"latitude_deg": 47.0, "longitude_deg": 8.5, "height_m": 400.0}
    la = out["log_attitude"]
    assert [la["azimuth_deg"], la["pitch_deg"], la["roll_deg"]] == pytest.approx(
        [math.degrees(az), math.degrees(pitch), math.degrees(roll)], abs=1e-9
    )
    ps = out["psins"]
    assert ps["log"] == {"pitch_deg": 1.0, "roll_deg": -3.0, "yaw_deg": 50.0}
    est = [ps["estimate"][k] for k in ("pitch_deg", "roll_deg", "yaw_deg")]
    assert np.max(np.abs(np.subtract(est, att))) < math.degrees(az_tol)


@pytest.mark.parametrize(
    "psins_att, ours",
    [
        ((0.0, 0.0, 30.0), (60.0, 0.0, 0.0)),  # yaw 30 deg counter-clockwise: forward axis at 330, right axis at 60
        ((0.0, 0.0, -37.0), (127.0, 0.0, 0.0)),  # forward axis at 37 deg clockwise, right axis at 127
        ((10.0, 0.0, 0.0), (90.0, 0.0, 10.0)),  # nose up: a roll of the RFU frame about its x (right) axis
        ((0.0, 10.0, 0.0), (90.0, -10.0, 0.0)),  # right side down: the x (right) axis dips below the horizon
    ],
)
def test_psins_yaw_is_counter_clockwise_and_converts_to_our_azimuth(tmp_path, psins_att, ours):
    """Closed forms: RFU at PSINS yaw 0 has its right (x) axis east; PSINS yaw turns it counter-clockwise."""
    w_b, f_b = ms.rest_imu(ms.psins_cnb(*D(psins_att)), LAT, 400)
    p = ms.write_psins(tmp_path / "y.imu", w_b, f_b, DT, att_deg=psins_att, gyro_sf=1e-4, accel_sf=0.1)
    out = align_log(p)
    la = out["log_attitude"]
    assert wrap_deg(la["azimuth_deg"] - ours[0]) == pytest.approx(0.0, abs=1e-9)
    assert la["pitch_deg"] == pytest.approx(ours[1], abs=1e-9)
    assert la["roll_deg"] == pytest.approx(ours[2], abs=1e-9)
    assert abs(wrap_deg(out["estimate"]["azimuth_deg"] - ours[0])) < 0.01
    assert abs(wrap_deg(out["psins"]["estimate"]["yaw_deg"] - psins_att[2])) < 0.01
    # the forward (y) axis heading, clockwise from north, is -yaw
    forward = wrap_deg(out["estimate"]["azimuth_deg"] - 90.0) if psins_att[:2] == (0.0, 0.0) else None
    if forward is not None:
        assert abs(wrap_deg(forward + psins_att[2])) < 0.01


def test_psins_dither_column_times_and_intervals(tmp_path):
    rng = np.random.default_rng(5)
    n = 400
    offsets = np.round(rng.uniform(-2e-3, 2e-3, n), 6)  # whole microseconds
    w_b, f_b = ms.rest_imu(ms.psins_cnb(*D((0.5, 0.5, 10.0))), LAT, n)
    p = ms.write_psins(
        tmp_path / "t.imu",
        w_b,
        f_b,
        DT,
        att_deg=(0.5, 0.5, 10.0),
        offsets_s=offsets,
        gyro_sf=1e-4,
        accel_sf=0.1,
        t0=3.0,
    )
    log = read_log(p)
    assert log.meta["time_dither"] is True
    np.testing.assert_allclose(log.t, 3.0 + DT * np.arange(1, n + 1) + offsets, atol=1e-9)
    f_mean, w_mean = log.mean()
    T = log.duration
    assert T == pytest.approx(n * DT + offsets[-1], abs=1e-9)
    assert np.all(np.abs(w_mean - w_b[0]) < 1e-4 * ARCSEC / T)
    assert np.all(np.abs(f_mean - f_b[0]) < 0.1e-6 * 9.79 / T)


def test_psins_zero_attitude_row_means_no_attitude_and_any_extension_with_percent(tmp_path):
    w_b, f_b = ms.rest_imu(ms.psins_cnb(0.0, 0.0, D(20.0)), LAT, 200)
    p = ms.write_psins(tmp_path / "z.txt", w_b, f_b, DT, att_deg=(0.0, 0.0, 0.0))
    out = align_log(p)
    assert out["log"]["format"] == "psins-imu"
    assert out["log_attitude"] is None and out["psins"]["log"] is None
    assert set(out["difference"]) == {"latitude_arcsec"}


# ---- errors ------------------------------------------------------------------------------------

PSINS = [
    "% PSINS-format SIMU log file",
    "0 0 10 0 0 0",
    "47 8 400 0 10 9.8",
    "0.01 0.01 0.01 1 1 1",
    "-54 80 115 349 262 10021",
    "-54 80 115 350 263 10022",
]  # data on lines 5..6


ERRORS = [
    # (id, file name, lines, kwargs, message pattern)
    ("psins no header", "e.imu", PSINS[:3], {}, r"needs 3 header rows .* found 2"),
    ("psins no data", "e.imu", PSINS[:4], {}, r"no data rows after the 3 PSINS header rows"),
    (
        "psins short header row",
        "e.imu",
        edit(PSINS, 2, "47 8 400 0 10"),
        {},
        r"line 3: 5 fields, expected 6 \(lat0 \[deg\], lon0 \[deg\], h0 \[m\], t0 \[s\], ts \[ms\], g \[m/s\^2\]\)",
    ),
    ("psins data columns", "e.imu", edit(PSINS, 4, "1 2 3 4 5"), {}, r"line 5: 5 fields, expected 6 .* or 7"),
    ("psins ragged data", "e.imu", edit(PSINS, 5, "1 2 3 4 5 6 7"), {}, r"line 6: 7 fields, expected 6"),
    ("psins text count", "e.imu", edit(PSINS, 5, "-54 x80 115 350 263 10022"), {}, r"line 6: gy 'x80' is not a number"),
    ("psins NaN", "e.imu", edit(PSINS, 5, "-54 80 115 NaN 263 10022"), {}, r"line 6: ax = nan is not finite"),
    ("psins NaN header", "e.imu", edit(PSINS, 1, "0 0 inf 0 0 0"), {}, r"line 2: yaw0 \[deg\] = inf is not finite"),
    (
        "psins ts zero",
        "e.imu",
        edit(PSINS, 2, "47 8 400 0 0 9.8"),
        {},
        r"line 3: ts = 0 ms must be within \[0.01, 1000\]",
    ),
    # blamed on a corrupt gx row, after numpy's warnings, before
    ("psins ts tiny", "e.imu", edit(PSINS, 2, "47 8 400 0 1e-300 9.8"), {}, r"line 3: ts = 1e-300 ms must be within"),
    ("psins t0 huge", "e.imu", edit(PSINS, 2, "47 8 400 1e308 10 9.8"), {}, r"line 3: t0 = 1e\+308 s is too large"),
    ("psins g zero", "e.imu", edit(PSINS, 2, "47 8 400 0 10 0"), {}, r"line 3: g = 0 m/s\^2 must be > 0"),
    ("psins lat", "e.imu", edit(PSINS, 2, "147 8 400 0 10 9.8"), {}, r"line 3: lat0 = 147 deg is outside"),
    (
        "psins zero scale",
        "e.imu",
        edit(PSINS, 3, "0.01 0 0.01 1 1 1"),
        {},
        r"line 4: scale factor gy_sf \[arcsec\] is 0",
    ),
    ("psins units option", "e.imu", PSINS, {"units": "deg/h,g"}, r"units option \(deg/h,g\) applies to CSV logs only"),
    ("psins rate option", "e.imu", PSINS, {"rate_hz": 100}, r"rate_hz option \(100.0\) applies to CSV logs only"),
]


@pytest.mark.parametrize("name, lines, kwargs, pattern", [e[1:] for e in ERRORS], ids=[e[0] for e in ERRORS])
def test_bad_logs_are_refused_naming_the_file_and_the_row(tmp_path, name, lines, kwargs, pattern):
    assert_refused(tmp_path, name, lines, kwargs, pattern)


def test_a_psins_log_stamped_in_unix_seconds_is_read(tmp_path):
    """A t0 of GPS or Unix seconds (1.7e9 s) is an ordinary start time: only one that the sample times
    could not resolve at this interval (1e308 s) is refused."""
    path = tmp_path / "unix.imu"
    path.write_text("\n".join(edit(PSINS, 2, "47 8 400 1714000000 10 9.8")) + "\n", encoding="utf-8")
    log = read_log(path)
    assert log.t[0] == pytest.approx(1714000000.01) and log.dt == pytest.approx(0.01)
