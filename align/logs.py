"""Recorded IMU logs: read a CSV or PSINS ``.imu`` file and align it at rest (estimate only, no truth).

:func:`read_log` returns an :class:`ImuLog` of mean angular rate (rad/s) and mean specific force
(m/s^2) per sample interval, resolved in the log's own IMU frame, which is passed through unchanged:
the alignment works in any body frame, and its azimuth, pitch and roll describe that frame's axes
(:mod:`models.frames` conventions).  :func:`align_log` averages the whole record, runs
:func:`align.coarse_align` and puts the estimate beside the position and attitude the file itself
records.  ``ins-testbed align --log FILE`` prints its table (``--json``: its dict).

Which reader is used: a file whose name ends in ``.imu`` (any case), or whose first non-blank line
begins with ``%``, is read as PSINS; any other file as CSV.

CSV format
----------
UTF-8 text, one record per line, fields separated by commas (spaces around a field are ignored).
Blank lines are skipped.

* **Comment lines** begin with ``#`` and may appear anywhere.  A comment of the form
  ``# key: value`` (key: letters, digits and ``_``; case-insensitive) is a header.  These keys are
  understood; any other key is kept in :attr:`ImuLog.meta` and otherwise ignored:

  ===============  ==========================================================================
  ``rate_hz``      sample rate, Hz (> 0)
  ``gyro_units``   rate columns: ``rad/s`` (default), ``deg/s``, ``deg/h``;
                   increment columns: ``rad`` (default), ``deg``
  ``accel_units``  rate columns: ``m/s^2`` (default; also written ``m/s2``), ``g``
                   (9.80665 m/s^2); increment columns: ``m/s`` (default)
  ``lat_deg``      latitude of the site, deg in [-90, 90]
  ``lon_deg``      longitude of the site, deg (needs ``lat_deg``)
  ``height_m``     height of the site, m (needs ``lat_deg``)
  ``azimuth_deg``  initial attitude of the IMU frame: heading of its x axis, clockwise from
  ``pitch_deg``    true north; x axis above the horizon; roll about x (all three together,
  ``roll_deg``     :mod:`models.frames` convention), deg
  ===============  ==========================================================================

  A known key may be given once.
* **Column row**: the first line that is neither blank nor a comment names the columns.  The names
  (case-insensitive, any order) are either ``wx, wy, wz, fx, fy, fz`` -- angular rate and specific
  force, each the mean over the sample interval -- or ``dthx, dthy, dthz, dvx, dvy, dvz`` -- angle
  and velocity increments over the interval, which are divided by the interval to give mean rates.
  Either set may be joined by ``t``: the time at the end of the sample interval, s, strictly
  increasing.
* **Data rows**: one number per column (Python float syntax).  NaN and infinity are refused.
* **Sample interval**: with ``t``, the interval of a row is its ``t`` minus the previous row's; the
  first row's is the nominal interval, the median spacing of ``t``.  A rate (the ``rate_hz`` option,
  else the ``rate_hz`` header) is then a check: it must agree with the median spacing within 1 %.
  Without ``t``, the rate is required, every interval is ``1 / rate`` and ``t = (1, 2, ..., n) /
  rate``.
* **Units option** ``units="GYRO,ACCEL"`` (CLI ``--log-units``, e.g. ``"deg/h,g"``) overrides both
  units headers; the ``rate_hz`` option (``--log-rate``) overrides the ``rate_hz`` header.

Examples (the first rows of ``tests/data/sample_rates.csv`` and ``sample_increments.csv``)::

    # gyro_units: deg/h                      # gyro_units: rad
    # accel_units: g                         # accel_units: m/s
    # rate_hz: 100                           # rate_hz: 100
    # lat_deg: 50.0                          # lat_deg: 50.0
    t,wx,wy,wz,fx,fy,fz                      dthx,dthy,dthz,dvx,dvy,dvz
    0.010000,8.0306,5.4364,11.5237,...       3.8934e-07,2.6357e-07,5.5868e-07,0.0025682,...

PSINS ``.imu`` format
---------------------
The compact text format of ``imufile.m`` in Yan Gongmin's PSINS Matlab toolbox.  Text after ``%``
on a line is a comment (PSINS files open with a ``% PSINS-format SIMU log file`` block); blank lines
are skipped; numbers are separated by spaces, tabs or commas.  The first three numeric rows are a
header, the rest are data:

=====  =====================================================================================
row 1  ``pitch0 roll0 yaw0`` (deg) ``VE0 VN0 VU0`` (m/s): initial attitude and velocity.
       PSINS attitude: ``att = [pitch; roll; yaw]``, body-to-ENU DCM
       ``Cnb = Rz(yaw) Rx(pitch) Ry(roll)`` (a2mat), yaw positive counter-clockwise from north,
       so the heading of the forward (y) axis, clockwise from north, is ``-yaw``.  A row with
       pitch = roll = yaw = 0, which PSINS writes when it has no attitude, is read as "no
       attitude".  The velocity is kept in :attr:`ImuLog.meta` (alignment assumes rest).
row 2  ``lat0 lon0`` (deg) ``h0`` (m) ``t0`` (s) ``ts`` (ms, > 0) ``g`` (m/s^2, > 0): position,
       start time, sampling interval, and the gravity that scales the accelerometer counts.
row 3  ``gx_sf gy_sf gz_sf`` (arcsec per count) ``ax_sf ay_sf az_sf`` (ug*s per count, where
       ug = 1e-6 g with ``g`` from row 2): scale factors, nonzero.
data   ``gx gy gz ax ay az`` counts (PSINS writes integers; any number is accepted) of the angle
       and velocity increments over each sample interval, optionally followed by ``dt``, the
       sampling-time dither in microseconds (PSINS's header comment says milliseconds, but
       imufile.m writes and reads microseconds).  All data rows have the same number of columns, 6 or
       7; header rows have 6 numbers, or 7 (the 7th, which PSINS writes as 0, is ignored).
=====  =====================================================================================

Increments: angle = count * gf_sf arcsec (rad), velocity = count * af_sf * 1e-6 * g (m/s).  Time of
the k-th record (k = 1..n): ``t_k = t0 + k ts + 1e-6 * sum(dt_1..dt_k)`` s; its interval is
``t_k - t_(k-1)`` with ``t_0 = t0``.  Mean rates are the increments divided by the interval.  The
body frame is PSINS's RFU (x right, y forward, z up), passed through: the estimated azimuth is the
heading of the x (right) axis.  The recorded attitude is converted to :mod:`models.frames` Euler
angles of that same RFU frame for comparison, and the estimate is also given as PSINS
``pitch, roll, yaw``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ins_testbed.models.earth import OMEGA_IE
from ins_testbed.models.frames import euler_from_dcm, rot_x, rot_y, rot_z
from ins_testbed.models.units import ARCSEC, DEG_PER_H, G_N

from .coarse import coarse_align

#: Column names of the two CSV variants, without the optional ``t``.
CSV_RATE_COLUMNS = ("wx", "wy", "wz", "fx", "fy", "fz")
CSV_INCREMENT_COLUMNS = ("dthx", "dthy", "dthz", "dvx", "dvy", "dvz")

#: Unit name -> factor to SI (rad/s, m/s^2, rad, m/s), per column kind.
GYRO_RATE_UNITS = {"rad/s": 1.0, "deg/s": math.radians(1.0), "deg/h": DEG_PER_H}
ACCEL_RATE_UNITS = {"m/s^2": 1.0, "m/s2": 1.0, "g": G_N}
GYRO_INCREMENT_UNITS = {"rad": 1.0, "deg": math.radians(1.0)}
ACCEL_INCREMENT_UNITS = {"m/s": 1.0}

_HEADER_KEYS = (
    "rate_hz",
    "gyro_units",
    "accel_units",
    "lat_deg",
    "lon_deg",
    "height_m",
    "azimuth_deg",
    "pitch_deg",
    "roll_deg",
)
_HEADER_RE = re.compile(r"^#\s*([A-Za-z_][A-Za-z0-9_]*)\s*:\s*(.*?)\s*$")
_RATE_TOLERANCE = 0.01  # relative disagreement allowed between a stated rate and the t spacing

RFU = "RFU (x right, y forward, z up; PSINS)"
AS_RECORDED = "as recorded (the IMU frame of the file)"


@dataclass(frozen=True)
class ImuLog:
    """An IMU record read by :func:`read_log`, in SI units and the log's own IMU frame.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time at the end of each sample interval, s.
    w_b : ndarray, shape (n, 3)
        Mean angular rate over each interval, IMU frame, rad/s.
    f_b : ndarray, shape (n, 3)
        Mean specific force over each interval, IMU frame, m/s^2 (points up at rest).
    dt : float
        Nominal sample interval, s.
    format : str
        ``"csv-rates"``, ``"csv-increments"`` or ``"psins-imu"``.
    path : str
        The file read.
    t_start : float
        Start of the first sample interval, s: ``t[0] - dt`` for CSV, ``t0`` for PSINS.
    position : tuple or None
        ``(lat_rad, lon_rad, height_m)`` recorded in the file; ``lon_rad`` and ``height_m`` may be
        None (CSV without ``lon_deg`` / ``height_m``).  None when the file has no position.
    initial_attitude : tuple or None
        ``(azimuth, pitch, roll)``, rad, of the IMU frame as recorded, :mod:`models.frames`
        convention (a PSINS attitude is converted).  None when the file has none.
    meta : dict
        Everything else: ``body_frame`` (a description of the IMU frame), ``position_deg``
        ``(lat_deg, lon_deg, height_m)`` and ``attitude_deg`` ``(azimuth_deg, pitch_deg, roll_deg)``
        in degrees as written (None when absent; a PSINS attitude converted), and per format the
        headers, units and comments (CSV) or ``psins_attitude_deg``, ``velocity_enu_mps``,
        ``t0_s``, ``ts_s``, ``g_mps2``, scale factors, ``time_dither`` and comments (PSINS).
    """

    t: np.ndarray
    w_b: np.ndarray
    f_b: np.ndarray
    dt: float
    format: str
    path: str
    t_start: float
    position: tuple | None = None
    initial_attitude: tuple | None = None
    meta: dict = field(default_factory=dict)

    @property
    def samples(self) -> int:
        """Number of samples."""
        return int(self.t.shape[0])

    @property
    def intervals(self) -> np.ndarray:
        """Length of each sample interval, s, shape (n,): ``diff(t)``, the first one ``t[0] - t_start``."""
        return np.diff(self.t, prepend=self.t_start)

    @property
    def duration(self) -> float:
        """Total time covered by the samples, s: ``t[-1] - t_start``."""
        return float(self.t[-1] - self.t_start)

    def mean(self):
        """Time-weighted means over the whole record: ``(f_b, w_b)``, shapes (3,), m/s^2 and rad/s.

        Each sample is weighted by its interval, so that for increments the mean is the total
        increment over the total time.
        """
        iv = self.intervals[:, None]
        total = float(np.sum(iv))
        return np.sum(self.f_b * iv, axis=0) / total, np.sum(self.w_b * iv, axis=0) / total


# ----------------------------------------------------------------------------------------------
# Reading


def _fail(path, message: str):
    raise ValueError(f"IMU log {path}: {message}")


def _read_lines(path) -> list[str]:
    try:
        with open(path, encoding="utf-8-sig") as fh:
            return fh.read().splitlines()
    except UnicodeDecodeError as exc:
        _fail(path, f"not a text file (byte {exc.start} is not UTF-8); expected a CSV or PSINS .imu text log")
    except OSError as exc:
        raise ValueError(f"cannot read IMU log {path}: {exc.strerror or exc}") from None


def _is_psins(path, lines: list[str]) -> bool:
    if Path(path).suffix.lower() == ".imu":
        return True
    first = next((ln.strip() for ln in lines if ln.strip()), "")
    return first.startswith("%")


def read_log(path, rate_hz=None, units=None) -> ImuLog:
    """Read a recorded IMU log (CSV or PSINS ``.imu``, see the module docstring).

    Parameters
    ----------
    path : str or path-like
        The log file.
    rate_hz : float, optional
        Sample rate, Hz, for a CSV log without ``t`` or a ``rate_hz`` header (overrides the header;
        checked against ``t`` when both are there).  Not allowed for PSINS, whose row 2 gives it.
    units : str, optional
        ``"GYRO,ACCEL"`` units of a CSV log's columns, e.g. ``"deg/h,g"`` or ``"rad,m/s"``;
        overrides the ``gyro_units`` / ``accel_units`` headers.  Not allowed for PSINS.

    Returns
    -------
    ImuLog

    Raises
    ------
    ValueError
        Unreadable file, no data rows, wrong column count, non-numeric or non-finite values, unknown
        units, missing rate: one message naming the file, the line and field, and what is allowed.
    """
    path = str(path)
    if rate_hz is not None:
        try:
            rate_hz = float(rate_hz)
        except (TypeError, ValueError):
            _fail(path, f"rate_hz {rate_hz!r} is not a number")
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            _fail(path, f"rate_hz {rate_hz:g} must be a finite number > 0 (Hz)")
    lines = _read_lines(path)
    if _is_psins(path, lines):
        for name, value in (("rate_hz", rate_hz), ("units", units)):
            if value is not None:
                _fail(
                    path,
                    f"the {name} option ({value}) applies to CSV logs only: a PSINS .imu file "
                    "states its sampling interval (row 2) and scale factors (row 3)",
                )
        return _read_psins(path, lines)
    return _read_csv(path, lines, rate_hz, units)


def _parse_units(path, text: str, where: str):
    """The two unit names of a 'GYRO,ACCEL' string."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != 2:
        _fail(path, f"{where} {text!r} must be 'GYRO,ACCEL', e.g. 'deg/h,g' or 'rad,m/s'")
    return parts


_UNITS = {
    ("gyro", False): GYRO_RATE_UNITS,
    ("accel", False): ACCEL_RATE_UNITS,
    ("gyro", True): GYRO_INCREMENT_UNITS,
    ("accel", True): ACCEL_INCREMENT_UNITS,
}


def _unit_factor(path, name: str, kind: str, increments: bool, where: str) -> float:
    """Factor to SI of unit ``name`` for the ``kind`` ("gyro"/"accel") columns; a clear refusal otherwise."""
    table = _UNITS[(kind, increments)]
    key = name.strip().lower()
    if key in table:
        return table[key]
    columns = "increment columns (dth*, dv*)" if increments else "rate columns (w*, f*)"
    hint = ""
    if key in _UNITS[(kind, not increments)]:
        hint = f" ({name!r} is a unit of {'rate' if increments else 'increment'} columns)"
    _fail(path, f"{where}: unknown {kind} unit {name!r} for {columns}{hint}; allowed: {', '.join(table)}")


def _header_float(path, headers, key, check=None, allowed=""):
    if key not in headers:
        return None
    lineno, text = headers[key]
    try:
        v = float(text)
    except ValueError:
        _fail(path, f"line {lineno}: header {key} {text!r} is not a number")
    if not math.isfinite(v) or (check is not None and not check(v)):
        _fail(path, f"line {lineno}: header {key} {text!r} is not allowed; {allowed or 'must be finite'}")
    return v


def _numeric_rows(path, rows, names):
    """Float array (n, k) from [(lineno, [field, ...]), ...]; refuses bad counts, text, NaN, inf."""
    k = len(names)
    for lineno, fields in rows:
        if len(fields) != k:
            _fail(path, f"line {lineno}: {len(fields)} fields, expected {k} ({', '.join(names)})")
    try:
        data = np.array([f for _, f in rows], dtype=float).reshape(len(rows), k)
    except ValueError:
        data = None
    if data is None:
        for lineno, fields in rows:
            for name, text in zip(names, fields):
                try:
                    float(text)
                except ValueError:
                    _fail(path, f"line {lineno}: {name} {text!r} is not a number")
        _fail(path, "data rows are not numeric")  # pragma: no cover - float() and numpy agree
    bad = ~np.isfinite(data)
    if np.any(bad):
        i, j = np.argwhere(bad)[0]
        _fail(
            path,
            f"line {rows[i][0]}: {names[j]} = {data[i, j]} is not finite (NaN and infinity are not allowed in a log)",
        )
    return data


def _check_time(path, t, linenos):
    step = np.diff(t)
    bad = step <= 0
    if np.any(bad):
        i = int(np.argmax(bad)) + 1
        _fail(
            path,
            f"line {linenos[i]}: t = {t[i]:.9g} s does not increase (previous row t = {t[i - 1]:.9g} s); "
            "t must be strictly increasing",
        )


def _read_csv(path, lines, rate_opt, units_opt) -> ImuLog:
    headers: dict[str, tuple[int, str]] = {}
    extra: dict[str, str] = {}
    comments: list[str] = []
    columns = None
    rows = []
    for lineno, raw in enumerate(lines, start=1):
        s = raw.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = _HEADER_RE.match(s)
            if m and m.group(1).lower() in _HEADER_KEYS:
                key = m.group(1).lower()
                if key in headers:
                    _fail(path, f"line {lineno}: header {key} given twice (first on line {headers[key][0]})")
                headers[key] = (lineno, m.group(2))
            elif m:
                extra[m.group(1)] = m.group(2)
            else:
                comments.append(s[1:].strip())
            continue
        fields = [f.strip() for f in s.split(",")]
        if columns is None:
            columns = _csv_columns(path, lineno, fields)
            continue
        rows.append((lineno, fields))
    if columns is None:
        _fail(
            path,
            "no column row and no data rows; expected a line 't,wx,wy,wz,fx,fy,fz' or "
            "'t,dthx,dthy,dthz,dvx,dvy,dvz' followed by samples",
        )
    if not rows:
        _fail(path, f"no data rows after the column row ({','.join(columns[0])})")
    names, sensor = columns
    increments = sensor is CSV_INCREMENT_COLUMNS
    data = _numeric_rows(path, rows, names)
    col = {n: data[:, i] for i, n in enumerate(names)}

    # units: the option overrides the headers
    if units_opt is not None:
        gyro_u, accel_u = _parse_units(path, units_opt, "units option")
        where_g = where_a = f"units option {units_opt!r}"
    else:
        gyro_u = headers.get("gyro_units", (0, "rad" if increments else "rad/s"))
        accel_u = headers.get("accel_units", (0, "m/s" if increments else "m/s^2"))
        where_g = f"line {gyro_u[0]}: header gyro_units" if gyro_u[0] else "default"
        where_a = f"line {accel_u[0]}: header accel_units" if accel_u[0] else "default"
        gyro_u, accel_u = gyro_u[1], accel_u[1]
    k_gyro = _unit_factor(path, gyro_u, "gyro", increments, where_g)
    k_accel = _unit_factor(path, accel_u, "accel", increments, where_a)

    # sample interval
    rate = rate_opt
    rate_where = "rate_hz option"
    if rate is None:
        rate = _header_float(path, headers, "rate_hz", lambda v: v > 0, "must be a number > 0 (Hz)")
        rate_where = f"line {headers['rate_hz'][0]}: header rate_hz" if rate is not None else ""
    linenos = [ln for ln, _ in rows]
    if "t" in col:
        t = col["t"]
        _check_time(path, t, linenos)
        if len(t) < 2 and rate is None:
            _fail(
                path,
                "one sample with t but no rate: give a rate_hz header or the rate_hz option "
                "(--log-rate) to know its interval",
            )
        dt = float(np.median(np.diff(t))) if len(t) >= 2 else 1.0 / rate
        if rate is not None and abs(dt * rate - 1.0) > _RATE_TOLERANCE:
            _fail(
                path,
                f"{rate_where} {rate:g} Hz disagrees with the t column, whose median spacing "
                f"{dt:.6g} s is {1.0 / dt:.6g} Hz (allowed: within {_RATE_TOLERANCE:.0%}); check the units of t",
            )
    else:
        if rate is None:
            _fail(
                path,
                "no sample rate: the file has no t column and no rate_hz header; add '# rate_hz: "
                "RATE' or give the rate_hz option (--log-rate RATE)",
            )
        dt = 1.0 / rate
        t = dt * np.arange(1, len(rows) + 1)
    intervals = np.diff(t, prepend=t[0] - dt)

    w = np.stack([col[n] for n in sensor[:3]], axis=-1) * k_gyro
    f = np.stack([col[n] for n in sensor[3:]], axis=-1) * k_accel
    if increments:
        w = w / intervals[:, None]
        f = f / intervals[:, None]

    position_deg = _csv_position(path, headers)
    attitude_deg = _csv_attitude(path, headers)
    meta = {
        "body_frame": AS_RECORDED,
        "gyro_units": gyro_u,
        "accel_units": accel_u,
        "headers": {k: v for k, (_, v) in headers.items()} | extra,
        "comments": comments,
        "position_deg": position_deg,
        "attitude_deg": attitude_deg,
    }
    position = attitude = None
    if position_deg is not None:
        lat, lon, height = position_deg
        position = (math.radians(lat), None if lon is None else math.radians(lon), height)
    if attitude_deg is not None:
        attitude = tuple(math.radians(a) for a in attitude_deg)
    return ImuLog(
        t, w, f, dt, "csv-increments" if increments else "csv-rates", path, float(t[0] - dt), position, attitude, meta
    )


def _csv_columns(path, lineno, fields):
    """(names in file order, sensor column set) from the column row, or a clear refusal."""
    names = tuple(f.lower() for f in fields)
    allowed = "'t,wx,wy,wz,fx,fy,fz' or 't,dthx,dthy,dthz,dvx,dvy,dvz' (t optional, any order)"
    if all(_is_number(f) for f in fields):
        _fail(
            path,
            f"line {lineno}: a data row where the column row belongs; the first line that is not a "
            f"comment must name the columns: {allowed}",
        )
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        _fail(path, f"line {lineno}: column {dup[0]!r} named twice; expected {allowed}")
    body = set(names) - {"t"}
    for sensor in (CSV_RATE_COLUMNS, CSV_INCREMENT_COLUMNS):
        if body == set(sensor):
            return names, sensor
    unknown = sorted(set(names) - {"t"} - set(CSV_RATE_COLUMNS) - set(CSV_INCREMENT_COLUMNS))
    why = f"unknown column {unknown[0]!r}" if unknown else "incomplete or mixed column set"
    _fail(path, f"line {lineno}: columns {','.join(fields)}: {why}; expected {allowed}")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _csv_position(path, headers):
    """``(lat_deg, lon_deg or None, height_m or None)`` from the headers, or None without lat_deg."""
    lat = _header_float(path, headers, "lat_deg", lambda v: abs(v) <= 90.0, "latitude must be within [-90, 90] deg")
    lon = _header_float(path, headers, "lon_deg")
    height = _header_float(path, headers, "height_m")
    if lat is None:
        for key in ("lon_deg", "height_m"):
            if key in headers:
                _fail(path, f"line {headers[key][0]}: header {key} without lat_deg; a position needs lat_deg")
        return None
    return lat, lon, height


def _csv_attitude(path, headers):
    """``(azimuth_deg in [0, 360), pitch_deg, roll_deg)`` from the headers, or None."""
    keys = ("azimuth_deg", "pitch_deg", "roll_deg")
    given = [k for k in keys if k in headers]
    if not given:
        return None
    if len(given) < 3:
        missing = [k for k in keys if k not in headers]
        _fail(
            path,
            f"line {headers[given[0]][0]}: attitude headers need all of azimuth_deg, pitch_deg, "
            f"roll_deg; missing {', '.join(missing)}",
        )
    az, pitch, roll = (_header_float(path, headers, k) for k in keys)
    if abs(pitch) > 90.0:
        _fail(path, f"line {headers['pitch_deg'][0]}: header pitch_deg {pitch:g} is outside [-90, 90] deg")
    return az % 360.0, pitch, roll


# PSINS -----------------------------------------------------------------------------------------

_PSINS_ROWS = (
    ("attitude and velocity", ("pitch0 [deg]", "roll0 [deg]", "yaw0 [deg]", "VE0 [m/s]", "VN0 [m/s]", "VU0 [m/s]")),
    ("position, time and interval", ("lat0 [deg]", "lon0 [deg]", "h0 [m]", "t0 [s]", "ts [ms]", "g [m/s^2]")),
    (
        "scale factors",
        ("gx_sf [arcsec]", "gy_sf [arcsec]", "gz_sf [arcsec]", "ax_sf [ug*s]", "ay_sf [ug*s]", "az_sf [ug*s]"),
    ),
)
_PSINS_DATA = ("gx", "gy", "gz", "ax", "ay", "az", "dt [us]")
_SPLIT = re.compile(r"[,\s]+")


def psins_dcm(pitch, roll, yaw):
    """PSINS body-to-ENU DCM ``Cnb = Rz(yaw) Rx(pitch) Ry(roll)`` (PSINS a2mat), angles in rad.

    The body frame is RFU (x right, y forward, z up); yaw is counter-clockwise from north.
    """
    return rot_z(yaw) @ rot_x(pitch) @ rot_y(roll)


def psins_euler(dcm_nb):
    """PSINS ``(pitch, roll, yaw)``, rad, from a body-to-ENU DCM (PSINS m2att): the inverse of :func:`psins_dcm`."""
    c = np.asarray(dcm_nb, dtype=float)
    return (
        float(np.arcsin(np.clip(c[2, 1], -1.0, 1.0))),
        float(np.arctan2(-c[2, 0], c[2, 2])),
        float(np.arctan2(-c[0, 1], c[1, 1])),
    )


def _read_psins(path, lines) -> ImuLog:
    comments = []
    rows = []
    for lineno, raw in enumerate(lines, start=1):
        s, _, comment = raw.partition("%")
        if comment.strip():
            comments.append(comment.strip())
        s = s.strip().strip(",")
        if s:
            rows.append((lineno, _SPLIT.split(s)))
    if len(rows) < 3:
        _fail(
            path,
            f"PSINS .imu needs 3 header rows (attitude and velocity; position, t0, ts, g; scale "
            f"factors) before the data, found {len(rows)} numeric row(s)",
        )
    header = []
    for (lineno, fields), (_what, names) in zip(rows[:3], _PSINS_ROWS):
        if len(fields) == 7:
            fields = fields[:6]  # PSINS pads the header to the 7 columns of dithered data
        header.append(_numeric_rows(path, [(lineno, fields)], names)[0])
    data_rows = rows[3:]
    if not data_rows:
        _fail(path, "no data rows after the 3 PSINS header rows")
    ncol = len(data_rows[0][1])
    if ncol not in (6, 7):
        _fail(
            path,
            f"line {data_rows[0][0]}: {ncol} fields, expected 6 (gx gy gz ax ay az counts) or 7 "
            "(with the time dither dt in microseconds)",
        )
    counts = _numeric_rows(path, data_rows, _PSINS_DATA[:ncol])

    att_deg, vel = header[0][:3], header[0][3:]
    lat0, lon0, h0, t0, ts_ms, g = header[1]
    scales = header[2]
    ln = [r[0] for r in rows[:3]]
    if not ts_ms > 0:
        _fail(path, f"line {ln[1]}: ts = {ts_ms:g} ms must be > 0 (sampling interval, ms)")
    if not g > 0:
        _fail(path, f"line {ln[1]}: g = {g:g} m/s^2 must be > 0 (it scales the accelerometer counts)")
    if abs(lat0) > 90.0:
        _fail(path, f"line {ln[1]}: lat0 = {lat0:g} deg is outside [-90, 90] deg")
    zero = np.flatnonzero(scales == 0)
    if zero.size:
        _fail(path, f"line {ln[2]}: scale factor {_PSINS_ROWS[2][1][zero[0]]} is 0; scale factors must be nonzero")

    ts = ts_ms * 1e-3
    n = counts.shape[0]
    t = t0 + ts * np.arange(1, n + 1)
    if ncol == 7:
        t = t + 1e-6 * np.cumsum(counts[:, 6])
        _check_time(path, np.concatenate([[t0], t]), [ln[1]] + [r[0] for r in data_rows])
    intervals = np.diff(t, prepend=t0)
    dtheta = counts[:, :3] * (scales[:3] * ARCSEC)
    dv = counts[:, 3:6] * (scales[3:] * 1e-6 * g)
    w = dtheta / intervals[:, None]
    f = dv / intervals[:, None]

    attitude = None
    if np.any(att_deg != 0):
        pitch, roll, yaw = np.radians(att_deg)
        az, p, r = euler_from_dcm(psins_dcm(pitch, roll, yaw))
        attitude = (float(az), float(p), float(r))
    meta = {
        "body_frame": RFU,
        "psins_attitude_deg": None
        if attitude is None
        else {"pitch": float(att_deg[0]), "roll": float(att_deg[1]), "yaw": float(att_deg[2])},
        "velocity_enu_mps": tuple(float(v) for v in vel),
        "t0_s": float(t0),
        "ts_s": ts,
        "g_mps2": float(g),
        "gyro_scale_arcsec": tuple(float(s) for s in scales[:3]),
        "accel_scale_ugs": tuple(float(s) for s in scales[3:]),
        "time_dither": ncol == 7,
        "position_deg": (float(lat0), float(lon0), float(h0)),
        "attitude_deg": None if attitude is None else tuple(math.degrees(a) for a in attitude),
        "comments": comments,
    }
    position = (math.radians(lat0), math.radians(lon0), float(h0))
    return ImuLog(t, w, f, ts, "psins-imu", path, float(t0), position, attitude, meta)


# ----------------------------------------------------------------------------------------------
# Alignment


def _wrap_deg(a: float) -> float:
    """Angle difference wrapped to [-180, 180) deg."""
    return (a + 180.0) % 360.0 - 180.0


def align_log(path, rate_hz=None, units=None) -> dict:
    """Align a recorded IMU log at rest: latitude (formula (4)) and analytic coarse alignment.

    The whole record is averaged (:meth:`ImuLog.mean`) and passed to :func:`align.coarse_align`.
    Nothing is known of the truth: the position and attitude the file records, if any, are shown
    beside the estimate with the difference ``estimate - log``.

    Parameters
    ----------
    path, rate_hz, units
        As for :func:`read_log`.

    Returns
    -------
    dict
        JSON-ready: ``log`` (``path, format, samples, duration_s, rate_hz, body_frame``, and the
        norms ``mean_specific_force_mps2``, ``mean_rate_deg_h``), ``estimate`` (``latitude_deg,
        azimuth_deg, roll_deg, pitch_deg``), ``log_position`` (``latitude_deg, longitude_deg,
        height_m``; the last two may be None) or None, ``log_attitude`` (``azimuth_deg, pitch_deg,
        roll_deg``) or None, ``difference`` (``latitude_arcsec`` when the log has a position;
        ``azimuth_arcsec, roll_arcsec, pitch_arcsec`` when it has an attitude; angle differences
        wrapped to [-180, 180) deg) or None, ``psins`` (for a PSINS log: the estimate and the
        recorded attitude as PSINS ``pitch_deg, roll_deg, yaw_deg``) or None, and ``text``, the
        human-readable table.

    Raises
    ------
    ValueError
        From :func:`read_log`, or when the mean readings cannot be aligned (zero, parallel, polar),
        naming the file.
    """
    log = read_log(path, rate_hz=rate_hz, units=units)
    f_mean, w_mean = log.mean()
    try:
        a = coarse_align(f_mean, w_mean)
    except ValueError as exc:
        _fail(log.path, f"cannot align the mean of {log.samples} samples: {exc}")
    deg = math.degrees
    estimate = {
        "latitude_deg": deg(a.latitude),
        "azimuth_deg": deg(a.azimuth),
        "roll_deg": deg(a.roll),
        "pitch_deg": deg(a.pitch),
    }
    log_position = log_attitude = difference = psins = None
    diff = {}
    # the degrees as written in the file, not a round trip through radians
    if log.position is not None:
        lat, lon, h = log.meta["position_deg"]
        log_position = {"latitude_deg": lat, "longitude_deg": lon, "height_m": h}
        diff["latitude_arcsec"] = (estimate["latitude_deg"] - lat) * 3600.0
    if log.initial_attitude is not None:
        az, pitch, roll = log.meta["attitude_deg"]
        log_attitude = {"azimuth_deg": az, "pitch_deg": pitch, "roll_deg": roll}
        diff["azimuth_arcsec"] = _wrap_deg(estimate["azimuth_deg"] - log_attitude["azimuth_deg"]) * 3600.0
        diff["roll_arcsec"] = _wrap_deg(estimate["roll_deg"] - log_attitude["roll_deg"]) * 3600.0
        diff["pitch_arcsec"] = (estimate["pitch_deg"] - log_attitude["pitch_deg"]) * 3600.0
    if diff:
        difference = diff
    if log.format == "psins-imu":
        p, r, y = (deg(v) for v in psins_euler(a.dcm))
        psins = {
            "estimate": {"pitch_deg": p, "roll_deg": r, "yaw_deg": y},
            "log": None
            if log.meta["psins_attitude_deg"] is None
            else {k + "_deg": v for k, v in log.meta["psins_attitude_deg"].items()},
        }
    out = {
        "log": {
            "path": log.path,
            "format": log.format,
            "samples": log.samples,
            "duration_s": log.duration,
            "rate_hz": 1.0 / log.dt,
            "body_frame": log.meta["body_frame"],
            "mean_specific_force_mps2": float(np.linalg.norm(f_mean)),
            "mean_rate_deg_h": float(np.linalg.norm(w_mean) / DEG_PER_H),
        },
        "estimate": estimate,
        "log_position": log_position,
        "log_attitude": log_attitude,
        "difference": difference,
        "psins": psins,
    }
    out["text"] = format_log_result(out)
    return out


def format_log_result(out: dict) -> str:
    """The human-readable table of :func:`align_log`: estimate, the log's own values, difference."""
    lg = out["log"]
    lines = [
        f"log {lg['path']}: {lg['format']}, {lg['samples']} samples at {lg['rate_hz']:.6g} Hz, "
        f"{lg['duration_s']:.6g} s averaged; body frame {lg['body_frame']}",
        f"mean |f| {lg['mean_specific_force_mps2']:.6f} m/s^2, mean |w| {lg['mean_rate_deg_h']:.4f} deg/h "
        f"(Earth rate {OMEGA_IE / DEG_PER_H:.4f} deg/h)",
        "",
        f"{'':10s} {'estimate [deg]':>15s} {'log [deg]':>15s} {'est - log [arcsec]':>19s}",
    ]
    pos, att, diff = out["log_position"], out["log_attitude"], out["difference"] or {}

    def row(name, est, logged, d, unit_fmt="15.7f"):
        e = "-" if est is None else format(est, unit_fmt)
        v = "-" if logged is None else format(logged, unit_fmt)
        dd = "-" if d is None else f"{d:.4f}"
        return f"{name:10s} {e:>15s} {v:>15s} {dd:>19s}"

    est = out["estimate"]
    lines.append(row("latitude", est["latitude_deg"], pos and pos["latitude_deg"], diff.get("latitude_arcsec")))
    lines.append(row("longitude", None, pos and pos["longitude_deg"], None))
    for k in ("azimuth", "roll", "pitch"):
        lines.append(row(k, est[k + "_deg"], att and att[k + "_deg"], diff.get(k + "_arcsec")))
    if pos is not None and pos["height_m"] is not None:
        lines.append(row("height [m]", None, pos["height_m"], None, "15.3f"))
    if out["psins"] is not None:
        ps = out["psins"]
        lines += ["", "PSINS attitude (att = [pitch; roll; yaw], yaw counter-clockwise from north; RFU body):"]
        for k in ("pitch", "roll", "yaw"):
            lines.append(row(k, ps["estimate"][k + "_deg"], ps["log"] and ps["log"][k + "_deg"], None))
    lines.append("")
    lines.append(
        "azimuth: heading of the log's x axis, clockwise from true north; longitude is not sensed "
        "inertially (needs a reference point)"
    )
    return "\n".join(lines)


__all__ = ["ImuLog", "align_log", "format_log_result", "psins_dcm", "psins_euler", "read_log"]
