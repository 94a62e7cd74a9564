"""The facts of a recording that ``ins-testbed review`` prints, read back as numbers and strings.

The text itself is :func:`ins_testbed.envs.report.review.format_summary`.
"""

from __future__ import annotations

import json
import math

from ins_testbed.align.stillness import DETECTORS

from .entities import EVENTS_ENTITY, PROPERTY
from .reader import Recording, load_recording

#: Entities :func:`summarize` reads (the IMU columns themselves are not decoded, only their times).
_SUMMARY_ENTITIES = (
    "/__properties/**",
    "/events",
    "/align/final",
    "/imu/rate_rad_s",
    *(f"/detect/{n}/score" for n in DETECTORS),
)
_PROPERTY_ENTITY = "/__properties/" + PROPERTY
_STREAM_ENTITY = "/imu/rate_rad_s"


def summarize(path) -> dict:
    """The facts ``ins-testbed review`` prints, read back from a recording.

    Returns
    -------
    dict
        ``path``, ``version``, ``rerun_version``, ``imu``, ``scenario`` (dict or None), ``samples``
        and ``t_first_s``/``t_last_s`` (s) of the IMU stream, ``final`` (the ``align/final``
        values, possibly empty), ``detectors`` (``{name: detect/<name>/score values}``, possibly
        empty) and ``events`` (list of (t_s, level, text)).

    Raises
    ------
    ValueError
        Not a readable Rerun recording, or one without ins-testbed content.
    """
    r = load_recording(path, _SUMMARY_ENTITIES)
    if not r.has(_PROPERTY_ENTITY) and not r.has(_STREAM_ENTITY):
        raise ValueError(
            f"{str(r.path)!r} is a Rerun recording but not one written by ins-testbed "
            f"(no {_PROPERTY_ENTITY} property and no {_STREAM_ENTITY})"
        )
    return {
        "path": str(r.path),
        **_metadata(r),
        **_stream(r),
        "final": r.any_values("/align/final"),
        "detectors": {n: r.any_values(f"/detect/{n}/score") for n in DETECTORS if r.has(f"/detect/{n}/score")},
        "events": _events(r),
    }


def _metadata(r: Recording) -> dict:
    """``version``, ``rerun_version``, ``imu`` and ``scenario`` (parsed JSON) of the property (None if absent)."""
    if not r.has(_PROPERTY_ENTITY):
        return {"version": None, "rerun_version": None, "imu": None, "scenario": None}
    p = _PROPERTY_ENTITY
    return {
        "version": r.static(p, "version"),
        "rerun_version": r.static(p, "rerun_version") if r.has(p, "rerun_version") else None,
        "imu": r.static(p, "imu"),
        "scenario": json.loads(r.static(p, "scenario_json")),
    }


def _stream(r: Recording) -> dict:
    """``samples`` of the IMU stream and the sim times of its first and last, s (NaN without a stream)."""
    if not r.has(_STREAM_ENTITY):
        return {"samples": 0, "t_first_s": math.nan, "t_last_s": math.nan}
    t = r.times(_STREAM_ENTITY)
    return {"samples": int(t.size), "t_first_s": float(t[0]), "t_last_s": float(t[-1])}


def _events(r: Recording) -> list[tuple[float, str, str]]:
    """(sim time s, level, text) of every event, in time order (level INFO where none was logged)."""
    if not r.has(EVENTS_ENTITY, "TextLog:text"):
        return []
    t, text = r.temporal(EVENTS_ENTITY, "TextLog:text")
    _, level = (
        r.temporal(EVENTS_ENTITY, "TextLog:level")
        if r.has(EVENTS_ENTITY, "TextLog:level")
        else (t, ["INFO"] * len(text))
    )
    return [(float(a), str(b), str(c)) for a, b, c in zip(t, level, text)]
