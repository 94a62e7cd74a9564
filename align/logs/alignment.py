"""Align a recorded IMU log: :func:`align_log`, and its table, :func:`format_log_result`.

The result of a log's alignment (what :func:`align_log` returns)
-----------------------------------------------------------------
A JSON-ready dict: ``log`` (``path, format, samples, duration_s, rate_hz, body_frame``, and the norms
``mean_specific_force_mps2``, ``mean_rate_deg_h``, all of the samples averaged, and ``gaps``, ``largest_gap_s``,
``largest_gap_after_s``: the gaps in the log's times closed up, the largest (s) and the time before it (s), 0
and None without gaps), ``window`` (``settle_s, duration_s``, and the whole log's ``log_duration_s``),
``estimate`` (``latitude_deg, azimuth_deg, roll_deg, pitch_deg``), ``log_position`` (``latitude_deg,
longitude_deg, height_m``; the last two may be None) or None, ``log_attitude`` (``azimuth_deg, pitch_deg,
roll_deg``) or None, ``difference`` (``latitude_arcsec`` when the log has a position; ``azimuth_arcsec,
roll_arcsec, pitch_arcsec`` when it has an attitude; angle differences wrapped to [-180, 180) deg) or None,
``method`` (:meth:`align.MethodResult.describe`: with ``sigma_note`` where there is no 1-sigma),
``predicted_sigma`` (``latitude_arcsec, azimuth_arcsec, roll_arcsec, pitch_arcsec``) or None, ``psins`` (for a
PSINS log: the estimate and the recorded attitude as PSINS ``pitch_deg, roll_deg, yaw_deg``) or None, and
``text``, the human-readable table.
"""

from __future__ import annotations

import math

import numpy as np

from ins_testbed.align.coarse import coarse_align
from ins_testbed.align.logs._text import fail
from ins_testbed.align.logs.psins import psins_euler
from ins_testbed.align.logs.reader import read_log
from ins_testbed.align.methods import align_increments
from ins_testbed.models.earth import OMEGA_IE
from ins_testbed.models.units import DEG_PER_H


def _wrap_deg(a: float) -> float:
    """Angle difference wrapped to [-180, 180) deg."""
    return (a + 180.0) % 360.0 - 180.0


def align_log(
    path,
    rate_hz=None,
    units=None,
    settle_s=0.0,
    duration_s=None,
    method="coarse",
    errors_for=None,
    allow_gaps=False,
    latitude_deg=None,
) -> dict:
    """Align a recorded IMU log by ``method`` (:mod:`align.methods`: ``coarse``, ``i0``, ``i0-nolat``, ``kf``
    or ``auto``).

    The window of the record (:meth:`ImuLog.window`) is averaged (:meth:`ImuLog.mean`) and passed
    to :func:`align.coarse_align`; the other methods take its increments (mean rate and specific force
    times the sample interval).  Nothing is known of the truth: the position and attitude the file
    records, if any, are shown beside the estimate with the difference ``estimate - log`` (the sway
    methods' attitude is that at the window's end, the log's that it records, at its start).

    Parameters
    ----------
    path, rate_hz, units, allow_gaps
        As for :func:`read_log` (gaps closed up are counted in ``log`` and said in the table).
    settle_s : float
        Seconds skipped at the start of the log (default 0).
    duration_s : float, optional
        Seconds averaged after them (default: the rest of the log).
    method : str
        Alignment method, one of :data:`align.methods.METHODS`.
    errors_for : callable, optional
        ``errors_for(duration_s, f_mean_b, w_mean_b) -> ImuErrors``: the error spec of the IMU that
        recorded the log, for the window's length and mean readings (the predicted 1-sigma and the
        ``auto`` rule's comparisons); None: no spec (no 1-sigma).
    latitude_deg : float, optional
        Latitude prior, deg (``--lat``), else the log's header ``lat_deg`` if any: i0, kf and auto's sway
        branch run at it (coarse, i0-nolat estimate their own); ``method.latitude_source`` says which.

    Returns
    -------
    dict
        JSON-ready, its keys in the module docstring (the result of a log's alignment).

    Raises
    ------
    ValueError
        From :func:`read_log`, for a window outside the log, or when the mean readings cannot be aligned
        (zero, parallel, polar), naming the file.
    """
    whole = read_log(path, rate_hz=rate_hz, units=units, allow_gaps=allow_gaps)
    log = whole.window(settle_s, duration_s)
    f_mean, w_mean = log.mean()
    ran = _align_window(log, f_mean, w_mean, method, errors_for, latitude_prior(log, latitude_deg))
    out = _log_result(whole, log, f_mean, w_mean, ran, settle_s, duration_s)
    out["text"] = format_log_result(out)
    return out


def latitude_prior(log, latitude_deg) -> dict:
    """The ``latitude`` (rad) and ``latitude_source`` of :func:`align_log`'s window: ``latitude_deg`` given, else
    the log's header, else none (an empty dict)."""
    if latitude_deg is not None:
        lat = float(latitude_deg)
        if not (math.isfinite(lat) and abs(lat) <= 90.0):
            raise ValueError(f"--lat {latitude_deg!r} deg must be finite and within [-90, 90]")
        return {"latitude": math.radians(lat), "latitude_source": f"given (--lat {lat:g} deg)"}
    if log.position is not None:
        lat = log.meta["position_deg"][0]
        return {"latitude": math.radians(lat), "latitude_source": f"the log's header (lat_deg {lat:g})"}
    return {}


def _align_window(log, f_mean, w_mean, method, errors_for, prior=None):
    """The :class:`align.MethodResult` of ``method`` on the window ``log`` of :func:`align_log`, whose mean
    specific force ``f_mean`` (m/s^2) and rate ``w_mean`` (rad/s) give the coarse attitude the method starts
    from; ``ValueError`` naming the file where they cannot be aligned."""
    errors = None if errors_for is None else errors_for(log.duration, f_mean, w_mean)
    try:
        c = coarse_align(f_mean, w_mean, errors=errors, averaging_time=log.duration if errors else None)
    except ValueError as exc:
        fail(log.path, f"cannot align the mean of {log.samples} samples: {exc}")
    try:
        ran = align_increments(method, log.w_b * log.dt, log.f_b * log.dt, log.dt, c, errors, **(prior or {}))
    except ValueError as exc:
        fail(log.path, f"cannot align {log.samples} samples by {method}: {exc}")
    return ran


def _log_result(whole, log, f_mean, w_mean, ran, settle_s, duration_s) -> dict:
    """The JSON-ready result of :func:`align_log` but its ``text``: the whole log ``whole``, its window ``log``
    and the method's result ``ran``; angles in deg, differences and sigmas in arcsec."""
    a = ran.estimate
    deg = math.degrees
    estimate = {
        "latitude_deg": deg(a.latitude),
        "azimuth_deg": deg(a.azimuth),
        "roll_deg": deg(a.roll),
        "pitch_deg": deg(a.pitch),
    }
    log_position, log_attitude, difference = _against_the_log(log, estimate)
    return {
        "log": _log_summary(log, f_mean, w_mean),
        "window": {
            "settle_s": float(settle_s),
            "duration_s": whole.duration - settle_s if duration_s is None else float(duration_s),
            "log_duration_s": whole.duration,
        },
        "estimate": estimate,
        "log_position": log_position,
        "log_attitude": log_attitude,
        "difference": difference,
        "method": ran.describe(),
        "predicted_sigma": _predicted_sigma(ran),
        "psins": _psins_attitudes(log, a.dcm),
    }


def _predicted_sigma(ran) -> dict | None:
    """The result's ``predicted_sigma`` (arcsec; None without an error spec), with ``KEY_note`` beside each
    1-sigma the method withheld (NaN: ``coarse``'s latitude and azimuth on a swaying window), saying why, as
    ``align``'s simulated runs write it."""
    if ran.sigma is None:
        return None
    return ran.with_notes(
        {f"{k}_arcsec": math.degrees(ran.sigma[k]) * 3600.0 for k in ("latitude", "azimuth", "roll", "pitch")}
    )


def _against_the_log(log, estimate):
    """``(log_position, log_attitude, difference)`` of :func:`align_log`: what the file records, and estimate - log."""
    log_position = log_attitude = difference = None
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
    return log_position, log_attitude, difference


def _psins_attitudes(log, dcm_nb):
    """The ``psins`` entry of :func:`align_log`: estimate (``dcm_nb``) and log as PSINS angles, deg, or None."""
    if log.format != "psins-imu":
        return None
    p, r, y = (math.degrees(v) for v in psins_euler(dcm_nb))
    return {
        "estimate": {"pitch_deg": p, "roll_deg": r, "yaw_deg": y},
        "log": None
        if log.meta["psins_attitude_deg"] is None
        else {k + "_deg": v for k, v in log.meta["psins_attitude_deg"].items()},
    }


def _log_summary(log, f_mean, w_mean):
    """The ``log`` entry of :func:`align_log`: the file, its sampling, and the norms of the means."""
    return {
        "path": log.path,
        "format": log.format,
        "samples": log.samples,
        "duration_s": log.duration,
        "rate_hz": 1.0 / log.dt,
        "body_frame": log.meta["body_frame"],
        "mean_specific_force_mps2": float(np.linalg.norm(f_mean)),
        "mean_rate_deg_h": float(np.linalg.norm(w_mean) / DEG_PER_H),
        **_gap_summary(log.meta.get("gaps", [])),
    }


def _gap_summary(gaps: list) -> dict:
    """The ``gaps`` entries of :func:`_log_summary`: how many gaps were closed up, the largest (s) and the time
    before it (s)."""
    largest = max(gaps, key=lambda g: g["gap_s"], default=None)
    return {
        "gaps": len(gaps),
        "largest_gap_s": None if largest is None else largest["gap_s"],
        "largest_gap_after_s": None if largest is None else largest["t_s"],
    }


def method_line(m: dict) -> str:
    """One line: the method that ran, the epoch of its attitude, where its latitude came from, and why."""
    epoch = m["attitude_epoch"] + (f" ({m['attitude_epoch_s']:.6g} s)" if m["attitude_epoch_s"] is not None else "")
    asked = "" if m["asked"] == m["ran"] else f" (asked {m['asked']})"
    return f"method {m['ran']}{asked}: attitude at the {epoch}, latitude {m['latitude_source']}; {m['reason']}"


def _gap_line(lg: dict) -> list[str]:
    """The table's line on the gaps closed up in the log's times (none without gaps)."""
    if not lg.get("gaps"):
        return []
    n = lg["gaps"]
    return [
        f"{n} gap{'s' if n > 1 else ''} in t closed up (allow_gaps), the largest {lg['largest_gap_s']:.6g} s "
        f"after t = {lg['largest_gap_after_s']:.9g} s: the samples are averaged as one continuous record"
    ]


def format_log_result(out: dict) -> str:
    """The human-readable table of :func:`align_log`: estimate, the log's own values, difference."""
    lg, w = out["log"], out["window"]
    part = ""
    if w["settle_s"] > 0 or w["settle_s"] + w["duration_s"] < w["log_duration_s"]:
        part = f" after {w['settle_s']:g} s skipped, of a {w['log_duration_s']:.6g} s log"
    lines = [
        f"log {lg['path']}: {lg['format']}, {lg['samples']} samples at {lg['rate_hz']:.6g} Hz, "
        f"{lg['duration_s']:.6g} s averaged{part}; body frame {lg['body_frame']}",
        f"mean |f| {lg['mean_specific_force_mps2']:.6f} m/s^2, mean |w| {lg['mean_rate_deg_h']:.4f} deg/h "
        f"(Earth rate {OMEGA_IE / DEG_PER_H:.4f} deg/h)",
        *_gap_line(lg),
        "",
        method_line(out["method"]),
        *([f"1-sigma: {out['method']['sigma_note']}"] if "sigma_note" in out["method"] else []),
        "",
        f"{'':10s} {'estimate [deg]':>15s} {'log [deg]':>15s} {'est - log [arcsec]':>19s} {'1-sigma [arcsec]':>17s}",
    ]
    pos, att, diff = out["log_position"], out["log_attitude"], out["difference"] or {}

    sig = out.get("predicted_sigma") or {}

    def row(name, est, logged, d, unit_fmt="15.7f"):
        e = "-" if est is None else format(est, unit_fmt)
        v = "-" if logged is None else format(logged, unit_fmt)
        dd = "-" if d is None else f"{d:.4f}"
        s = sig.get(f"{name}_arcsec")
        ss = "-" if s is None or est is None else (f"{s:.4f}" if math.isfinite(s) else "n/a")
        return f"{name:10s} {e:>15s} {v:>15s} {dd:>19s} {ss:>17s}"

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
