"""The parameters every stillness function takes, checked: one clear message naming the bad value.

Detector name, window length (samples), positive figures (sigmas, dt, threshold), gravity (``g`` or
``lat_rad``) and the paired ``(n, 3)`` sample arrays.
"""

from __future__ import annotations

import math
import operator

import numpy as np

from ins_testbed.models.earth import normal_gravity

#: Detector names, as accepted by every function of :mod:`align.stillness`.
DETECTORS = ("shoe", "mv", "mag", "are")


def check_name(name) -> str:
    """The detector name in lower case, one of :data:`DETECTORS`."""
    if not isinstance(name, str) or name.lower() not in DETECTORS:
        raise ValueError(f"unknown stillness detector {name!r}; allowed: {', '.join(DETECTORS)}")
    return name.lower()


def check_window(window, name: str) -> int:
    """The window length W, samples, as an int >= 1 (>= 2 for "mv"); a float that is a whole number is accepted."""
    if isinstance(window, bool):
        raise ValueError(f"window {window!r} must be a whole number of samples >= 1, not a bool")
    try:
        W = operator.index(window)
    except TypeError:
        try:
            x = float(window)
        except (TypeError, ValueError):
            raise ValueError(f"window {window!r} must be a whole number of samples >= 1") from None
        if not (math.isfinite(x) and x.is_integer()):
            raise ValueError(
                f"window {window!r} must be a whole number of samples >= 1 "
                "(for a length in seconds use window_samples(window_s, dt))"
            ) from None
        W = int(x)
    if W < 1:
        raise ValueError(f"window {window!r} samples must be >= 1")
    if name == "mv" and W < 2:
        raise ValueError(
            f"window {window!r} samples is too short for 'mv': the moving variance of one "
            "sample is identically zero; use window >= 2"
        )
    return W


def check_positive(x, what: str, unit: str) -> float:
    """``x`` as a float, finite and > 0 (``what`` and ``unit`` name it in the message)."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{what} {x!r} must be a finite number > 0 {unit}".rstrip()) from None
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{what} = {x!r} {unit} must be finite and > 0".replace("  ", " "))
    return v


def check_gravity(g, lat_rad):
    """Constant g (m/s^2) from ``g`` or ``lat_rad``; None for the causal running-mean estimate."""
    if g is not None and lat_rad is not None:
        raise ValueError(f"give g ({g!r} m/s^2) or lat_rad ({lat_rad!r} rad), not both")
    if lat_rad is not None:
        return float(normal_gravity(float(lat_rad)))
    if g is not None:
        return check_positive(g, "gravity g", "m/s^2")
    return None


def _check_samples(x, what: str, unit: str, allow_empty: bool, batch: bool = False) -> np.ndarray:
    """``x`` as a float array of shape (n, 3) (or (B, n, 3) with ``batch``), every sample finite."""
    a = np.asarray(x, dtype=float)
    ndims = (2, 3) if batch else (2,)
    if a.ndim not in ndims or a.shape[-1] != 3 or (a.shape[-2] == 0 and not allow_empty):
        least = 0 if allow_empty else 1
        shapes = "(n, 3) or (B, n, 3)" if batch else "(n, 3)"
        raise ValueError(f"{what} must have shape {shapes} with n >= {least}, got shape {a.shape}")
    bad = ~np.all(np.isfinite(a), axis=-1)
    if np.any(bad):
        i = np.unravel_index(int(np.argmax(bad)), bad.shape)
        at = int(i[0]) if a.ndim == 2 else tuple(int(j) for j in i)
        bad_value = a[i].tolist()
        raise ValueError(f"{what} sample {at} = {bad_value} {unit} is not finite (NaN and infinity are not allowed)")
    return a


def check_pair(f_b, w_b, allow_empty: bool = False, batch: bool = False):
    """``(f, w)``: specific force (m/s^2) and angular rate (rad/s), shapes (n, 3) (or (B, n, 3), a batch of
    B records, with ``batch``), paired sample by sample."""
    f = _check_samples(f_b, "f_b", "m/s^2", allow_empty, batch)
    w = _check_samples(w_b, "w_b", "rad/s", allow_empty, batch)
    if f.shape != w.shape:
        raise ValueError(f"f_b of shape {f.shape} and w_b of shape {w.shape} must pair sample by sample")
    return f, w
