"""CSV logs (rates, increments) read into SI: times, intervals, column order, and the files refused."""

import numpy as np
import pytest

from ins_testbed.align.logs import ImuLog, align_log, read_log
from ins_testbed.models.earth import OMEGA_IE
from ins_testbed.models.units import DEG_PER_H

from .logs_support import (
    ATT,
    CSV,
    DT,
    GOOD_ROWS,
    LAT,
    NOISE_TOL,
    RATE_HZ,
    N,
    assert_estimate,
    assert_refused,
    edit,
    ms,
    noisy_rest,
)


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


# ---- errors ------------------------------------------------------------------------------------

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
    ("underscore", "e.csv", edit(CSV, 4, "0.03,1e-5,1_0,5e-5,0.1,0.2,9.8"), {}, r"line 5: wy '1_0' is not a number"),
    ("NaN", "e.csv", edit(CSV, 5, "0.04,1e-5,2e-5,5e-5,0.1,0.2,nan"), {}, r"line 6: fz = nan is not finite"),
    ("inf", "e.csv", edit(CSV, 5, "0.04,inf,2e-5,5e-5,0.1,0.2,9.8"), {}, r"line 6: wx = inf is not finite"),
    ("no rate", "e.csv", ["wx,wy,wz,fx,fy,fz", "1e-5,2e-5,5e-5,0.1,0.2,9.8"], {}, r"no sample rate: .*--log-rate"),
    ("one row with t and no rate", "e.csv", [CSV[1], GOOD_ROWS[0]], {}, r"one sample with t but no rate"),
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
    # a rate of 1e308 Hz overflowed an integer deep in the alignment (a traceback)
    (
        "rate beyond the limit",
        "e.csv",
        ["# rate_hz: 1e308", "wx,wy,wz,fx,fy,fz", "1e-5,2e-5,5e-5,0.1,0.2,9.8"],
        {},
        r"line 1: header rate_hz 1e\+308 Hz is beyond the limit of 100000 Hz",
    ),
    (
        "rate option beyond the limit",
        "e.csv",
        CSV[1:],
        {"rate_hz": 1e6},
        r"rate_hz option 1e\+06 Hz is beyond the limit",
    ),
    (
        "t spacing beyond the limit",
        "e.csv",
        [CSV[1], "1e-7,1e-5,2e-5,5e-5,0.1,0.2,9.8", "2e-7,1e-5,2e-5,5e-5,0.1,0.2,9.8"],
        {},
        r"median spacing 1e-07 s is beyond the limit of 100000 Hz",
    ),
]


@pytest.mark.parametrize("name, lines, kwargs, pattern", [e[1:] for e in ERRORS], ids=[e[0] for e in ERRORS])
def test_bad_logs_are_refused_naming_the_file_and_the_row(tmp_path, name, lines, kwargs, pattern):
    assert_refused(tmp_path, name, lines, kwargs, pattern)


def test_a_log_at_exactly_the_highest_rate_is_read(tmp_path):
    """100 kHz with a t column: the median spacing of k * 1e-5 s comes out a little under 1e-5 s, and the
    bound must not refuse it (a rate_hz header of 100000 is accepted too)."""
    rows = [f"{k * 1e-5!r},1e-5,2e-5,5e-5,0.1,0.2,9.8" for k in range(1, 2001)]
    for lines in (
        ["t,wx,wy,wz,fx,fy,fz", *rows],
        ["# rate_hz: 100000", "wx,wy,wz,fx,fy,fz", *[r.split(",", 1)[1] for r in rows]],
    ):
        path = tmp_path / "fast.csv"
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        assert read_log(path).dt == pytest.approx(1e-5)


def test_a_header_number_with_an_underscore_is_refused(tmp_path):
    path = tmp_path / "u.csv"
    path.write_text("\n".join(["# rate_hz: 1_00", *CSV[1:]]) + "\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"line 1: header rate_hz '1_00' is not a number"):
        read_log(path)
