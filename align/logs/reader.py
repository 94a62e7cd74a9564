"""Read a recorded IMU log: which format a path holds (:func:`resolve_log`), the reader of each text format
(:func:`read_log`), and what every reader's record goes through last (:func:`finish_log`).

Formats (:data:`LOG_FORMATS`) and how each is found when none is forced (``log_format``, CLI ``--log-format``):

================  ==============================================================================
``record``        a folder with ``record.json`` (what ``ins-testbed record`` writes): its ``format`` and
                  ``imu`` (a path relative to the folder) name the file read; its ``lat_deg``,
                  ``lon_deg``, ``height_m`` and ``azimuth_deg``, ``pitch_deg``, ``roll_deg`` are the
                  log's position and attitude where the file itself records none
``rosbag2``       a folder with ``metadata.yaml``, or a ``.db3`` or ``.mcap`` file
``rosbag1``       a ``.bag`` file
``gnss-ins-sim``  a folder with ``gyro-0.csv`` and ``accel-0.csv``, or one of that folder's files
``euroc``         a file whose first line begins ``#timestamp``, or a folder with ``data.csv``,
                  ``imu0/data.csv`` or ``mav0/imu0/data.csv``
``psins``         a ``.imu`` file (any case), or a file whose first non-blank line begins with ``%``
``csv``           any other file
================  ==============================================================================

The bags are read by :func:`ins_testbed.formats.read_any_log`, one layer up: this package is numpy only and
does not import ``rosbags``; :func:`read_log` refuses them naming that function.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ins_testbed.align.logs._text import fail, read_lines
from ins_testbed.align.logs.axes import check_z_up, convert_axes
from ins_testbed.align.logs.csv_log import read_csv
from ins_testbed.align.logs.euroc import euroc_file, is_euroc_header, read_euroc
from ins_testbed.align.logs.gnss_ins_sim import is_gnss_ins_sim, read_gnss_ins_sim
from ins_testbed.align.logs.psins import read_psins
from ins_testbed.align.logs.record import ImuLog
from ins_testbed.models.units import G_N

#: The formats a log may be read as (``log_format``, ``--log-format``).
LOG_FORMATS = ("csv", "psins", "euroc", "gnss-ins-sim", "rosbag1", "rosbag2", "record")
#: Those read by :mod:`ins_testbed.formats` (``rosbags``), not here.
BAG_FORMATS = ("rosbag1", "rosbag2")
#: The formats ``record.json`` may name.
RECORD_FORMATS = ("csv", "psins", "rosbag2", "euroc")
#: The ``record.json`` keys that give a position and attitude to a file without them.
RECORD_POSITION_KEYS = ("lat_deg", "lon_deg", "height_m")
RECORD_ATTITUDE_KEYS = ("azimuth_deg", "pitch_deg", "roll_deg")


@dataclass(frozen=True)
class LogSource:
    """What a log path holds: the ``path`` to read, its ``format`` (:data:`LOG_FORMATS` but ``record``), and
    the ``record`` dict of a ``record.json`` folder (None otherwise)."""

    path: str
    format: str
    record: dict | None = None


def resolve_log(path, log_format=None) -> LogSource:
    """The :class:`LogSource` of ``path``: its format found as the module docstring says, or ``log_format``.

    Raises
    ------
    ValueError
        A path that does not exist, a folder none of the formats holds, an unknown ``log_format``, or a bad
        ``record.json``: one line naming the path and what is allowed.
    """
    p = Path(path)
    if log_format is not None and log_format not in LOG_FORMATS:
        fail(path, f"log format {log_format!r} is not one of {', '.join(LOG_FORMATS)}")
    if not p.exists():
        raise ValueError(f"cannot read IMU log {path}: no such file or folder")
    if log_format == "record" or (log_format is None and p.is_dir() and (p / "record.json").is_file()):
        return _record_source(p)
    fmt = log_format or _detect(p)
    if fmt == "euroc":
        return LogSource(str(euroc_file(p)), fmt)
    if fmt in ("csv", "psins") and p.is_dir():
        fail(path, f"a folder, but a {fmt} log is a file")
    return LogSource(str(path), fmt)


def _detect(p: Path) -> str:
    """The format of ``p`` from its name, its folder's files or its first line (none forced)."""
    if p.is_dir():
        if (p / "metadata.yaml").is_file():
            return "rosbag2"
        if is_gnss_ins_sim(p):
            return "gnss-ins-sim"
        if any((p / rel).is_file() for rel in ("data.csv", "imu0/data.csv", "mav0/imu0/data.csv")):
            return "euroc"
        raise ValueError(
            f"cannot read IMU log {p}: a folder that holds no log: expected record.json (ins-testbed record), "
            "metadata.yaml (a ROS 2 bag), gyro-0.csv and accel-0.csv (gnss-ins-sim), or data.csv, imu0/data.csv, "
            "mav0/imu0/data.csv (EuRoC / TUM-VI)",
        )
    suffix = p.suffix.lower()
    if suffix == ".bag":
        return "rosbag1"
    if suffix in (".db3", ".mcap"):
        return "rosbag2"
    if suffix == ".imu":
        return "psins"
    if is_gnss_ins_sim(p) and p.name in ("time.csv", "gyro-0.csv", "accel-0.csv"):
        return "gnss-ins-sim"
    first = _first_line(p)
    if first.startswith("%"):
        return "psins"
    if is_euroc_header(first):
        return "euroc"
    return "csv"


def _first_line(p: Path) -> str:
    """The first non-blank line of the file (from its first 64 KiB), stripped; "" for a binary file."""
    try:
        with open(p, "rb") as fh:
            head = fh.read(65536)
    except OSError as exc:
        raise ValueError(f"cannot read IMU log {p}: {exc.strerror or exc}") from None
    text = head.decode("utf-8-sig", errors="replace")
    return next((ln.strip() for ln in text.splitlines() if ln.strip()), "")


def _record_source(folder: Path) -> LogSource:
    """The :class:`LogSource` of a folder ``record`` wrote, from its ``record.json``."""
    meta = folder / "record.json"
    try:
        record = json.loads(meta.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        fail(meta, f"not a readable JSON file ({exc})")
    if not isinstance(record, dict):
        fail(meta, "expected a JSON object with the keys format and imu")
    fmt, imu = record.get("format"), record.get("imu")
    if fmt not in RECORD_FORMATS:
        fail(meta, f"format {fmt!r} is not one of {', '.join(RECORD_FORMATS)}")
    if not isinstance(imu, str) or not imu or Path(imu).is_absolute() or ".." in Path(imu).parts:
        fail(meta, f"imu {imu!r} must be a path inside the folder, relative to it")
    for key in RECORD_POSITION_KEYS + RECORD_ATTITUDE_KEYS:
        v = record.get(key)
        if v is not None and not (isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)):
            fail(meta, f"{key} {v!r} must be a finite number")
    if record.get("lat_deg") is not None and abs(record["lat_deg"]) > 90.0:
        fail(meta, f"lat_deg {record['lat_deg']:g} is outside [-90, 90] deg")
    target = folder / imu
    if not target.exists():
        fail(meta, f"imu {imu!r}: no such file or folder in {folder}")
    spec = record.get("imu_spec")
    if spec is not None and (
        not isinstance(spec, str) or not spec or Path(spec).is_absolute() or ".." in Path(spec).parts
    ):
        fail(meta, f"imu_spec {spec!r} must be null or the name of a file inside the folder")
    if spec is not None and not (folder / spec).is_file():
        fail(meta, f"imu_spec {spec!r}: no such file in {folder}")
    source = resolve_log(target, fmt)
    return LogSource(source.path, source.format, record)


def recorded_imu_spec(path, log_format=None) -> Path | None:
    """The IMU error spec (a TOML file) that a folder ``ins-testbed record`` wrote holds: its ``record.json``'s
    ``imu_spec``, as a path; None for any other log, or a record of the ideal IMU (``imu_spec`` null or absent,
    as in a record written before the key existed).  A bad ``record.json`` is refused as :func:`resolve_log`
    refuses it."""
    p = Path(path)
    if log_format not in (None, "record") or not (p.is_dir() and (p / "record.json").is_file()):
        return None
    spec = resolve_log(p, log_format).record.get("imu_spec")
    return None if spec is None else p / spec


def read_log(path, rate_hz=None, units=None, allow_gaps=False, log_format=None, axes=None) -> ImuLog:
    """Read a recorded IMU log of a text format (CSV, PSINS ``.imu``, EuRoC, gnss-ins-sim, or a ``record``
    folder holding one; see the module docstring for how the format is found).

    Parameters
    ----------
    path : str, path-like or ImuLog
        The log file or folder.  An :class:`ImuLog` already read (by :func:`ins_testbed.formats.read_any_log`)
        is returned as it is (its gaps were refused or closed up as it was read; the other options must be
        left at None).
    rate_hz : float, optional
        Sample rate, Hz, for a CSV log without ``t`` or a ``rate_hz`` header (overrides the header;
        checked against ``t`` when both are there).  CSV only: the other formats state their times.
    units : str, optional
        ``"GYRO,ACCEL"`` units of a CSV log's columns, e.g. ``"deg/h,g"`` or ``"rad,m/s"``;
        overrides the ``gyro_units`` / ``accel_units`` headers.  CSV only.
    allow_gaps : bool
        A gap in the sample times (a spacing of more than :data:`~align.logs.record.MAX_GAP_INTERVALS`
        nominal intervals) is refused unless this is True; then each gap is closed up (the times after it
        moved earlier, the sample after it covering one nominal interval) and listed in
        ``ImuLog.meta["gaps"]`` (:func:`~align.logs.record.close_gaps`).
    log_format : str, optional
        One of :data:`LOG_FORMATS` but the bags, to read the path as; None: found from the path.
    axes : str, optional
        Where the file's x, y, z axes point (:func:`align.logs.axes.parse_axes`, e.g. ``"frd"``): the
        readings are converted to FLU.  None: as recorded.

    Returns
    -------
    ImuLog

    Raises
    ------
    ValueError
        Unreadable file, no data rows, wrong column count, non-numeric or non-finite values, unknown
        units, missing rate, time going back or a gap in it, an option the format does not take, a bag, or
        a z axis not up at rest (:func:`finish_log`): one message naming the file, the line and field,
        and what is allowed.
    """
    if isinstance(path, ImuLog):
        if (rate_hz, units, log_format, axes) != (None, None, None, None):
            fail(path.path, "an IMU log already read takes no reading options (rate_hz, units, log_format, axes)")
        return path
    source = resolve_log(path, log_format)
    if source.format in BAG_FORMATS:
        fail(
            path,
            f"a ROS bag ({source.format}) is read by ins_testbed.formats.read_any_log (the rosbags package); "
            "ins_testbed.align reads the text formats only",
        )
    check_text_options(source, _rate_option(path, rate_hz), units)
    log = _read_text(source, _rate_option(path, rate_hz), units, allow_gaps)
    return finish_log(log, source, axes)


def check_text_options(source: LogSource, rate_hz, units) -> None:
    """Refuse ``rate_hz`` or ``units`` for a format other than CSV, which states its own sampling and units."""
    if source.format == "csv":
        return
    for name, value in (("rate_hz", rate_hz), ("units", units)):
        if value is not None:
            fail(
                source.path,
                f"the {name} option ({value}) applies to CSV logs only: a {source.format} log states its "
                "sample times and units",
            )


def _read_text(source: LogSource, rate_hz, units, allow_gaps) -> ImuLog:
    """The reader of ``source.format`` (a text format) on ``source.path``."""
    if source.format == "euroc":
        return read_euroc(source.path, allow_gaps)
    if source.format == "gnss-ins-sim":
        return read_gnss_ins_sim(source.path, allow_gaps)
    lines = read_lines(source.path)
    if source.format == "psins":
        return read_psins(source.path, lines, allow_gaps)
    return read_csv(source.path, lines, rate_hz, units, allow_gaps)


def finish_log(log: ImuLog, source: LogSource, axes=None) -> ImuLog:
    """What every reader's record goes through last: the position and attitude of a ``record.json`` where the
    file has none, the ``axes`` conversion to FLU (:func:`align.logs.axes.convert_axes`; refused for a
    gnss-ins-sim folder, converted from its FRD by its reader), and the checks that its z axis is up at rest
    (:func:`align.logs.axes.check_z_up`) and that it reads about 1 g (:func:`check_gravity`)."""
    if source.record is not None:
        log = _with_record(log, source.record)
    if axes is not None and log.format == "gnss-ins-sim":
        fail(
            log.path,
            f"--log-axes {axes}: a gnss-ins-sim folder is in its FRD body frame, which the reader converts to FLU; "
            "leave --log-axes out",
        )
    log = convert_axes(log, axes)
    check_z_up(log)
    check_gravity(log)
    return log


#: The size of the median specific force a log at rest may have, in standard gravity: a still IMU reads 1 g
#: to a few thousandths (latitude, height, bias); outside this a unit is wrong (g read as m/s^2, or mg).
GRAVITY_RANGE_G = (0.5, 2.0)


def check_gravity(log) -> None:
    """Refuse a log whose median specific force is not about 1 g: its accelerometer units are wrong.

    The median of each axis is the reading at rest (:func:`~align.logs.axes.check_z_up`); its size outside
    :data:`GRAVITY_RANGE_G` times standard gravity is refused in one line naming it and how to give the units.
    """
    f = np.linalg.norm(np.median(log.f_b, axis=0)) / G_N
    lo, hi = GRAVITY_RANGE_G
    if lo <= f <= hi:
        return
    how = (
        "give the units with --log-units GYRO,ACCEL or the accel_units header"
        if log.format.startswith("csv")
        else f"a {log.format} log states m/s^2: the file's figures are not in that unit"
    )
    fail(
        log.path,
        f"the median specific force is {f * G_N:.6g} m/s^2 ({f:.4g} g), where an IMU at rest reads 1 g "
        f"({G_N} m/s^2): the accelerometer units are not those read; {how}",
    )


def _with_record(log: ImuLog, record: dict) -> ImuLog:
    """``log`` with the position and attitude of ``record`` (``record.json``) where it has none of its own."""
    meta = {**log.meta, "record": record}
    position, attitude = log.position, log.initial_attitude
    if position is None and record.get("lat_deg") is not None:
        lat, lon, h = (record.get(k) for k in RECORD_POSITION_KEYS)
        meta["position_deg"] = (float(lat), None if lon is None else float(lon), None if h is None else float(h))
        position = (math.radians(lat), None if lon is None else math.radians(lon), meta["position_deg"][2])
    if attitude is None and all(record.get(k) is not None for k in RECORD_ATTITUDE_KEYS):
        az, pitch, roll = (float(record[k]) for k in RECORD_ATTITUDE_KEYS)
        meta["attitude_deg"] = (az % 360.0, pitch, roll)
        attitude = tuple(math.radians(a) for a in meta["attitude_deg"])
    return replace(log, position=position, initial_attitude=attitude, meta=meta)


def _rate_option(path, rate_hz):
    """The ``rate_hz`` option as a float, Hz, finite and > 0; None stays None."""
    if rate_hz is not None:
        try:
            rate_hz = float(rate_hz)
        except (TypeError, ValueError):
            fail(path, f"rate_hz {rate_hz!r} is not a number")
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            fail(path, f"rate_hz {rate_hz:g} must be a finite number > 0 (Hz)")
    return rate_hz
