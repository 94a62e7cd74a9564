"""Recorded IMU logs: CSV (rates, increments) and PSINS .imu read into SI, aligned, refused clearly."""

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ins_testbed.align.logs import ImuLog, align_log, read_log
from ins_testbed.envs.cli import main
from ins_testbed.models.earth import OMEGA_IE, normal_gravity
from ins_testbed.models.frames import dcm_from_euler, euler_from_dcm
from ins_testbed.models.units import ARCSEC, DEG_PER_H

DATA = Path(__file__).parents[1] / "data"
_spec = importlib.util.spec_from_file_location("make_samples", DATA / "make_samples.py")
ms = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ms)

D = np.deg2rad
LAT = D(47.0)
RATE_HZ = 100.0
DT = 1.0 / RATE_HZ
N = 2000


def wrap_deg(a):
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def tolerance(lat, n=N, dt=DT, gyro_q=0.0, accel_q=0.0, gyro_sigma=0.0, accel_sigma=0.0):
    """First-order bounds (rad) on the (latitude, azimuth, tilt) error from the quantisation and noise of a log.

    Per axis the mean rate is off by less than one count ``q`` over the record time ``T`` (PSINS
    quantises the running sum) plus 5 sigma of the mean of white noise; the latitude moves by at
    most ``|dw| / Omega + |df| / g`` (SCIENCE.md), the heading by that over cos(lat), the tilt by
    ``|df| / g``; factor 2 for the azimuth's two routes and slack for the 10-digit CSV text.
    """
    T = n * dt
    dw = math.sqrt(3) * (gyro_q / T + 5 * gyro_sigma / math.sqrt(n)) + 1e-9 * OMEGA_IE
    df = math.sqrt(3) * (accel_q / T + 5 * accel_sigma / math.sqrt(n)) + 1e-9 * 9.8
    lat_tol = dw / OMEGA_IE + df / 9.8
    return lat_tol, 2 * lat_tol / math.cos(lat), 2 * df / 9.8


def assert_estimate(out, lat, az, pitch, roll, tol):
    lat_tol, az_tol, tilt_tol = (math.degrees(x) for x in tol)
    e = out["estimate"]
    assert abs(e["latitude_deg"] - math.degrees(lat)) < lat_tol
    assert abs(wrap_deg(e["azimuth_deg"] - math.degrees(az))) < az_tol
    assert abs(e["pitch_deg"] - math.degrees(pitch)) < tilt_tol
    assert abs(wrap_deg(e["roll_deg"] - math.degrees(roll))) < tilt_tol


ATT = (D(123.0), D(2.5), D(-4.0))  # azimuth, pitch, roll of the IMU frame (models.frames)
GYRO_SIGMA = 0.002 * DEG_PER_H  # per-sample white noise, rad/s
ACCEL_SIGMA = 2e-6  # per-sample white noise, m/s^2


def noisy_rest(dcm=None, n=N, seed=7):
    dcm = dcm_from_euler(*ATT) if dcm is None else dcm
    return ms.rest_imu(dcm, LAT, n, np.random.default_rng(seed), GYRO_SIGMA, ACCEL_SIGMA)


NOISE_TOL = tolerance(LAT, gyro_sigma=GYRO_SIGMA, accel_sigma=ACCEL_SIGMA)


# ---- CSV ---------------------------------------------------------------------------------------


def test_csv_rates_in_deg_h_and_g_with_t(tmp_path):
    w_b, f_b = noisy_rest()
    p = ms.write_csv(
        tmp_path / "r.csv", w_b, f_b, DT, gyro_units="deg/h", accel_units="g", headers={"rate_hz": 100, "lat_deg": 47.0}
    )
    log = read_log(p)
    assert isinstance(log, ImuLog) and log.format == "csv-rates" and log.samples == N
    np.testing.assert_allclose(log.w_b, w_b, rtol=1e-9, atol=1e-9 * OMEGA_IE)
    np.testing.assert_allclose(log.f_b, f_b, rtol=1e-9)
    np.testing.assert_allclose(log.t, DT * np.arange(1, N + 1), atol=1e-9)
    assert log.dt == pytest.approx(DT) and log.duration == pytest.approx(N * DT)
    assert log.position[0] == pytest.approx(LAT) and log.position[1:] == (None, None)
    out = align_log(p)
    assert_estimate(out, LAT, *ATT, NOISE_TOL)
    assert out["log"]["rate_hz"] == pytest.approx(RATE_HZ) and out["log"]["duration_s"] == pytest.approx(20.0)
    assert out["log_position"] == {"latitude_deg": 47.0, "longitude_deg": None, "height_m": None}
    assert out["log_attitude"] is None and out["psins"] is None
    assert out["difference"]["latitude_arcsec"] == pytest.approx((out["estimate"]["latitude_deg"] - 47.0) * 3600.0)
    # the mean |w| a user checks against the Earth rate: unit mistakes show here first
    assert out["log"]["mean_rate_deg_h"] == pytest.approx(OMEGA_IE / DEG_PER_H, rel=1e-4)


def test_csv_increments_without_t_use_the_header_rate(tmp_path):
    w_b, f_b = noisy_rest()
    p = ms.write_csv(tmp_path / "i.csv", w_b, f_b, DT, increments=True, with_t=False, headers={"rate_hz": 100})
    log = read_log(p)
    assert log.format == "csv-increments"
    np.testing.assert_allclose(log.w_b, w_b, rtol=1e-9, atol=1e-9 * OMEGA_IE)
    np.testing.assert_allclose(log.f_b, f_b, rtol=1e-9)
    assert_estimate(align_log(p), LAT, *ATT, NOISE_TOL)


def test_csv_increments_in_deg_over_uneven_intervals_are_divided_by_each_interval(tmp_path):
    rng = np.random.default_rng(3)
    n = 500
    dts = np.round(DT * (1.0 + 0.2 * rng.uniform(-1, 1, n)), 6)  # jittered, whole microseconds
    w_b, f_b = noisy_rest(n=n)
    p = ms.write_csv(tmp_path / "j.csv", w_b, f_b, dts, increments=True, gyro_units="deg", t0=5.0)
    log = read_log(p)
    np.testing.assert_allclose(log.intervals[1:], dts[1:], rtol=1e-9)
    np.testing.assert_allclose(log.w_b[1:], w_b[1:], rtol=1e-8)
    np.testing.assert_allclose(log.f_b[1:], f_b[1:], rtol=1e-8)
    # the interval-weighted mean is the total increment over the total time
    f_mean, w_mean = log.mean()
    np.testing.assert_allclose(w_mean * log.duration, (w_b * dts[:, None]).sum(0), rtol=1e-9)
    np.testing.assert_allclose(f_mean * log.duration, (f_b * dts[:, None]).sum(0), rtol=1e-9)


def test_units_option_overrides_the_headers(tmp_path):
    w_b, f_b = noisy_rest()
    p = ms.write_csv(
        tmp_path / "u.csv",
        w_b,
        f_b,
        DT,
        gyro_units="deg/h",
        accel_units="g",
        units_in_header=False,
        headers={"rate_hz": 100, "gyro_units": "rad/s", "accel_units": "m/s^2"},
    )
    wrong = align_log(p)
    assert wrong["log"]["mean_rate_deg_h"] == pytest.approx(OMEGA_IE / DEG_PER_H / DEG_PER_H, rel=1e-3)
    right = align_log(p, units="deg/h, g")
    assert right["log"]["mean_rate_deg_h"] == pytest.approx(OMEGA_IE / DEG_PER_H, rel=1e-4)
    assert right["log"]["mean_specific_force_mps2"] == pytest.approx(normal_gravity(LAT), rel=1e-6)
    assert_estimate(right, LAT, *ATT, NOISE_TOL)


def test_rate_option_when_the_file_has_neither_t_nor_a_rate(tmp_path):
    w_b, f_b = noisy_rest()
    p = ms.write_csv(tmp_path / "n.csv", w_b * DT, f_b * DT, 1.0, increments=True, with_t=False)
    log = read_log(p, rate_hz=RATE_HZ)
    assert log.dt == pytest.approx(DT)
    np.testing.assert_allclose(log.w_b, w_b, rtol=1e-9, atol=1e-9 * OMEGA_IE)
    assert_estimate(align_log(p, rate_hz=RATE_HZ), LAT, *ATT, NOISE_TOL)


def test_columns_in_any_order_and_case(tmp_path):
    w_b, f_b = noisy_rest(n=50)
    cols = ["FZ", "wy", "T", "fx", "Wz", "wx", "fy"]
    src = {
        "t": DT * np.arange(1, 51),
        "wx": w_b[:, 0],
        "wy": w_b[:, 1],
        "wz": w_b[:, 2],
        "fx": f_b[:, 0],
        "fy": f_b[:, 1],
        "fz": f_b[:, 2],
    }
    lines = [",".join(cols)] + [",".join(repr(float(src[c.lower()][k])) for c in cols) for k in range(50)]
    p = tmp_path / "o.csv"
    p.write_text("\n".join(lines) + "\n")
    log = read_log(p)
    np.testing.assert_array_equal(log.w_b, w_b)
    np.testing.assert_array_equal(log.f_b, f_b)


def test_difference_is_estimate_minus_log_and_angles_wrap(tmp_path):
    """Header latitude 36 arcsec south, azimuth 0.02 deg west of the truth (across north)."""
    dcm = dcm_from_euler(D(0.01), 0.0, 0.0)
    w_b, f_b = ms.rest_imu(dcm, LAT, 100)
    p = ms.write_csv(
        tmp_path / "d.csv",
        w_b,
        f_b,
        DT,
        headers={
            "rate_hz": 100,
            "lat_deg": 47.0 - 0.01,
            "lon_deg": 8.5,
            "height_m": 400,
            "azimuth_deg": -0.01,
            "pitch_deg": 0.0,
            "roll_deg": 0.0,
        },
    )
    out = align_log(p)
    d = out["difference"]
    assert d["latitude_arcsec"] == pytest.approx(36.0, abs=1e-4)
    assert d["azimuth_arcsec"] == pytest.approx(72.0, abs=1e-4)  # not -1295928
    assert abs(d["pitch_arcsec"]) < 1e-4 and abs(d["roll_arcsec"]) < 1e-4
    assert out["log_attitude"]["azimuth_deg"] == pytest.approx(359.99)
    assert out["log_position"] == {"latitude_deg": 46.99, "longitude_deg": 8.5, "height_m": 400.0}


# ---- PSINS -------------------------------------------------------------------------------------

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


# ---- the shipped samples -----------------------------------------------------------------------


@pytest.mark.parametrize("name", ["sample_rates.csv", "sample_increments.csv", "sample.imu"])
def test_shipped_samples_align_to_their_recorded_site_and_are_reproducible(tmp_path, name):
    out = align_log(DATA / name)
    assert out["log"]["samples"] == ms.SAMPLES
    lat = D(ms.LAT_DEG)
    if name.endswith(".imu"):
        tol = tolerance(
            lat,
            n=ms.SAMPLES,
            gyro_q=ms.GYRO_SF_ARCSEC * ARCSEC,
            accel_q=ms.ACCEL_SF_UGS * 1e-5,
            gyro_sigma=ms.GYRO_NOISE,
            accel_sigma=ms.ACCEL_NOISE,
        )
    else:
        tol = tolerance(lat, n=ms.SAMPLES, gyro_sigma=ms.GYRO_NOISE, accel_sigma=ms.ACCEL_NOISE)
    la = out["log_attitude"]
    assert_estimate(out, lat, *D([la["azimuth_deg"], la["pitch_deg"], la["roll_deg"]]), tol)
    assert out["log_position"]["latitude_deg"] == ms.LAT_DEG
    regenerated = {p.name: p for p in ms.main(tmp_path)}
    new, old = read_log(regenerated[name]), read_log(DATA / name)
    np.testing.assert_allclose(new.t, old.t)
    q = ms.GYRO_SF_ARCSEC * ARCSEC / DT if name.endswith(".imu") else 1e-12
    np.testing.assert_allclose(new.w_b, old.w_b, atol=1.01 * q)
    np.testing.assert_allclose(new.f_b, old.f_b, atol=1.01 * ms.ACCEL_SF_UGS * 1e-5 / DT, rtol=1e-9)


# ---- errors ------------------------------------------------------------------------------------

GOOD_ROWS = [f"{0.01 * k:.2f},1e-5,2e-5,5e-5,0.1,0.2,9.8" for k in range(1, 6)]
CSV = ["# rate_hz: 100", "t,wx,wy,wz,fx,fy,fz"] + GOOD_ROWS  # data on lines 3..7
PSINS = [
    "% PSINS-format SIMU log file",
    "0 0 10 0 0 0",
    "47 8 400 0 10 9.8",
    "0.01 0.01 0.01 1 1 1",
    "-54 80 115 349 262 10021",
    "-54 80 115 350 263 10022",
]  # data on lines 5..6


def edit(lines, i, text):
    out = list(lines)
    out[i] = text
    return out


ERRORS = [
    # (id, file name, lines, kwargs, message pattern)
    ("empty", "e.csv", [], {}, r"no column row and no data rows"),
    ("only comments and columns", "e.csv", CSV[:2], {}, r"no data rows after the column row"),
    ("data before the column row", "e.csv", GOOD_ROWS, {}, r"line 1: a data row where the column row belongs"),
    ("unknown column", "e.csv", edit(CSV, 1, "t,wx,wy,wq,fx,fy,fz"), {}, r"line 2: .*unknown column 'wq'"),
    ("duplicate column", "e.csv", edit(CSV, 1, "t,wx,wx,wz,fx,fy,fz"), {}, r"column 'wx' named twice"),
    ("mixed columns", "e.csv", edit(CSV, 1, "t,wx,wy,wz,dvx,dvy,dvz"), {}, r"incomplete or mixed column set"),
    ("too few fields", "e.csv", edit(CSV, 4, "0.03,1e-5,2e-5,0.1,0.2,9.8"), {}, r"line 5: 6 fields, expected 7"),
    ("too many fields", "e.csv", edit(CSV, 4, GOOD_ROWS[2] + ",1"), {}, r"line 5: 8 fields, expected 7"),
    ("non-numeric", "e.csv", edit(CSV, 4, "0.03,1e-5,abc,5e-5,0.1,0.2,9.8"), {}, r"line 5: wy 'abc' is not a number"),
    ("empty field", "e.csv", edit(CSV, 4, "0.03,1e-5,,5e-5,0.1,0.2,9.8"), {}, r"line 5: wy '' is not a number"),
    ("NaN", "e.csv", edit(CSV, 5, "0.04,1e-5,2e-5,5e-5,0.1,0.2,nan"), {}, r"line 6: fz = nan is not finite"),
    ("inf", "e.csv", edit(CSV, 5, "0.04,inf,2e-5,5e-5,0.1,0.2,9.8"), {}, r"line 6: wx = inf is not finite"),
    (
        "unknown gyro unit",
        "e.csv",
        ["# gyro_units: furlong/s"] + CSV,
        {},
        r"line 1: header gyro_units: unknown gyro unit 'furlong/s' .*allowed: rad/s, deg/s, deg/h",
    ),
    (
        "rate unit on increments",
        "e.csv",
        ["# rate_hz: 100", "# gyro_units: deg/h", "dthx,dthy,dthz,dvx,dvy,dvz", "1e-7,1e-7,1e-7,0.1,0.1,0.1"],
        {},
        r"unknown gyro unit 'deg/h' for increment columns .*is a unit of rate columns.*allowed: rad, deg",
    ),
    (
        "unknown accel unit option",
        "e.csv",
        CSV,
        {"units": "deg/h,kg"},
        r"units option 'deg/h,kg': unknown accel unit 'kg' .*allowed: m/s\^2, m/s2, g",
    ),
    ("units option not two", "e.csv", CSV, {"units": "deg/h"}, r"units option 'deg/h' must be 'GYRO,ACCEL'"),
    ("no rate", "e.csv", ["wx,wy,wz,fx,fy,fz", "1e-5,2e-5,5e-5,0.1,0.2,9.8"], {}, r"no sample rate: .*--log-rate"),
    ("one row with t and no rate", "e.csv", [CSV[1], GOOD_ROWS[0]], {}, r"one sample with t but no rate"),
    (
        "rate header text",
        "e.csv",
        edit(CSV, 0, "# rate_hz: fast"),
        {},
        r"line 1: header rate_hz 'fast' is not a number",
    ),
    ("rate header negative", "e.csv", edit(CSV, 0, "# rate_hz: -5"), {}, r"line 1: header rate_hz '-5' is not allowed"),
    ("rate option zero", "e.csv", CSV, {"rate_hz": 0.0}, r"rate_hz 0 must be a finite number > 0"),
    (
        "rate disagrees with t",
        "e.csv",
        edit(CSV, 0, "# rate_hz: 1000"),
        {},
        r"line 1: header rate_hz 1000 Hz disagrees with the t column.* 100 Hz",
    ),
    (
        "t not increasing",
        "e.csv",
        edit(CSV, 5, "0.03,1e-5,2e-5,5e-5,0.1,0.2,9.8"),
        {},
        r"line 6: t = 0.03 s does not increase \(previous row t = 0.03 s\)",
    ),
    ("latitude out of range", "e.csv", ["# lat_deg: 91"] + CSV, {}, r"line 1: header lat_deg '91'.*\[-90, 90\]"),
    ("longitude without latitude", "e.csv", ["# lon_deg: 30"] + CSV, {}, r"line 1: header lon_deg without lat_deg"),
    ("partial attitude", "e.csv", ["# azimuth_deg: 30"] + CSV, {}, r"missing pitch_deg, roll_deg"),
    ("header twice", "e.csv", ["# rate_hz: 100"] + CSV, {}, r"line 2: header rate_hz given twice \(first on line 1\)"),
    ("binary", "e.csv", b"\xff\xfe\x00\x01\x80", {}, r"not a text file"),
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
    ("psins ts zero", "e.imu", edit(PSINS, 2, "47 8 400 0 0 9.8"), {}, r"line 3: ts = 0 ms must be > 0"),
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
    (
        "zero rate cannot be aligned",
        "e.csv",
        ["# rate_hz: 10", "wx,wy,wz,fx,fy,fz", "0,0,0,0.1,0.2,9.8"],
        {},
        r"cannot align the mean of 1 samples: w_b is the zero vector",
    ),
]


@pytest.mark.parametrize("name, lines, kwargs, pattern", [e[1:] for e in ERRORS], ids=[e[0] for e in ERRORS])
def test_bad_logs_are_refused_naming_the_file_and_the_row(tmp_path, name, lines, kwargs, pattern):
    p = tmp_path / name
    if isinstance(lines, bytes):
        p.write_bytes(lines)
    else:
        p.write_text("\n".join(lines) + ("\n" if lines else ""))
    with pytest.raises(ValueError, match=pattern) as exc:
        align_log(p, **kwargs)
    assert str(p) in str(exc.value)


@pytest.mark.parametrize("make", [lambda d: d / "missing.csv", lambda d: d])
def test_unreadable_path(tmp_path, make):
    p = make(tmp_path)
    with pytest.raises(ValueError, match=r"cannot read IMU log " + str(p).replace("\\", "\\\\")):
        read_log(p)


# ---- CLI ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["sample_rates.csv", "sample_increments.csv", "sample.imu"])
def test_cli_align_log_table_and_json(capsys, name):
    path = str(DATA / name)
    assert main(["align", "--log", path]) == 0
    text = capsys.readouterr().out
    assert path in text and "latitude" in text and "azimuth" in text
    assert main(["align", "--log", path, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["log"]["path"] == path and out["log"]["samples"] == ms.SAMPLES
    assert abs(out["estimate"]["latitude_deg"] - ms.LAT_DEG) < 0.01
    assert out["text"].startswith("log ")


def test_cli_log_options_reach_the_reader(tmp_path, capsys):
    w_b, f_b = noisy_rest(n=200)
    p = ms.write_csv(
        tmp_path / "c.csv", w_b, f_b, DT, gyro_units="deg/h", accel_units="g", units_in_header=False, with_t=False
    )
    assert main(["align", "--log", str(p), "--log-rate", "100", "--log-units", "deg/h,g", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["log"]["rate_hz"] == pytest.approx(100.0)
    assert out["log"]["mean_rate_deg_h"] == pytest.approx(OMEGA_IE / DEG_PER_H, rel=1e-3)


def test_cli_bad_log_exits_2_with_one_line(tmp_path, capsys):
    p = tmp_path / "bad.csv"
    p.write_text("\n".join(edit(CSV, 5, "0.04,1e-5,2e-5,5e-5,0.1,0.2,nan")) + "\n")
    assert main(["align", "--log", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "line 6" in err and str(p) in err and "Traceback" not in err
