"""Input checks shared by the alignment functions: one clear message naming the bad value.

The thresholds live here so that :mod:`align.latitude`, :mod:`align.coarse` and :mod:`align.errors`
agree on where the geometry stops being usable.
"""

from __future__ import annotations

import numpy as np

#: Smallest sine of the angle between the sensed Earth rate and the sensed vertical that is accepted.
#: Below it w is taken as parallel to f: the east direction w x f has no direction, and the
#: latitude sits at its singular point +-90 deg (where arcsin, the paper's formula (4), has an
#: infinite derivative).  1e-9 rad is far below any sensor's resolution, so only degenerate data
#: (a pole to 0.2 milliarcsec, or synthetic inputs) trips it.
PARALLEL_SIN_TOL = 1e-9

#: Largest |latitude| (rad) at which azimuth is computed: 89.9 deg.  The horizontal Earth rate is
#: then OMEGA_IE cos(89.9 deg) = 1.3e-7 rad/s, so a 0.01 deg/h gyro bias already turns the heading by
#: 0.4 rad (22 deg); closer to the pole the azimuth is not defined by the data.
POLE_LATITUDE_LIMIT = np.deg2rad(89.9)


def as_vectors(x, name: str, unit: str) -> np.ndarray:
    """Return ``x`` as a float array of shape (3,) or (n, 3), every component finite.

    Raises ``ValueError`` naming ``name``, the bad sample and its value otherwise.
    """
    a = np.asarray(x, dtype=float)
    if a.ndim not in (1, 2) or a.shape[-1] != 3 or a.size == 0:
        raise ValueError(f"{name} must have shape (3,) or (n, 3) with n >= 1, got shape {a.shape}")
    if np.isfinite(a).all():  # the common case, in a tenth of the time of the row-wise test below
        return a
    bad = ~np.all(np.isfinite(a), axis=-1)
    if np.any(bad):
        i = int(np.argmax(np.atleast_1d(bad)))
        where = f" sample {i}" if a.ndim == 2 else ""
        raise ValueError(
            f"{name}{where} = {np.atleast_2d(a)[i].tolist()} {unit} is not finite (NaN and infinity are not allowed)"
        )
    return a


def check_pairs(a: np.ndarray, b: np.ndarray, name_a: str, name_b: str, hint: str = "") -> None:
    """Refuse two arrays of vectors that do not pair sample by sample: (n, 3) with (m, 3), n != m.

    A single vector (3,) pairs with any number of samples.  ``ValueError`` naming both and their shapes,
    ``hint`` (``"; ..."``) added to the message.
    """
    try:
        np.broadcast_shapes(a.shape, b.shape)
    except ValueError:
        raise ValueError(
            f"{name_a} of shape {a.shape} and {name_b} of shape {b.shape} do not pair sample by "
            f"sample; give (3,) or (n, 3) arrays with the same n{hint}"
        ) from None


def check_sum(total, name: str, unit: str, samples: int) -> np.ndarray:
    """Return ``total``, a sum over ``samples`` samples of ``name``; ``ValueError`` naming ``name`` when a
    component overflowed to infinity (finite samples too large to add up)."""
    total = np.asarray(total, dtype=float)
    bad = ~np.isfinite(total)
    if np.any(bad):
        v = np.ravel(total)[np.argmax(np.ravel(bad))]
        raise ValueError(
            f"{name}: the sum of its {samples} samples overflows to {v} {unit}: the samples are too large to "
            f"average (at most about {np.finfo(float).max / max(samples, 1):.3g} {unit} each)"
        )
    return total


def sample_mean(a: np.ndarray, name: str, unit: str) -> np.ndarray:
    """The mean (3,) of the samples ``a`` (n, 3), or ``a`` itself when it is one vector (3,).

    The mean is the sum divided by n, as :func:`numpy.mean` computes it; a sum that overflows is refused
    (:func:`check_sum`) rather than averaged to infinity.
    """
    if a.ndim == 1:
        return a
    with np.errstate(over="ignore"):
        total = a.sum(axis=0)
    return check_sum(total, name, unit, a.shape[0]) / a.shape[0]


def check_finite(x, name: str, unit: str) -> np.ndarray:
    """Return ``x`` as a float array; ``ValueError`` naming the first non-finite value."""
    a = np.asarray(x, dtype=float)
    bad = ~np.isfinite(a)
    if np.any(bad):
        v = np.ravel(a)[np.argmax(np.ravel(bad))]
        unit = f" {unit}" if unit else ""
        raise ValueError(f"{name} = {v}{unit} is not finite (NaN and infinity are not allowed)")
    return a


def _sample(mask: np.ndarray) -> str:
    """' (sample i)' for the first True of a per-sample mask, '' for a single vector."""
    return f" (sample {int(np.argmax(mask))})" if mask.ndim else ""


def unit_scale(v: np.ndarray) -> np.ndarray:
    """``v`` (rows) times the power of two that makes its largest |component| lie in [0.5, 1)."""
    exponent = np.frexp(np.max(np.abs(v), axis=-1, keepdims=True))[1]
    return np.ldexp(v, -exponent)


def unit_vector(v: np.ndarray) -> np.ndarray:
    """``v / |v|`` (rows), computed on the power-of-two-scaled vector so that no magnitude overflows."""
    u = unit_scale(np.asarray(v, dtype=float))
    # One vector: the same norm (a dot product) as before the scaling was added, to the last bit.
    return u / (np.linalg.norm(u) if u.ndim == 1 else np.linalg.norm(u, axis=-1, keepdims=True))


def rest_geometry(f_b: np.ndarray, w_b: np.ndarray):
    """Dot and cross products of the sensed rate and specific force, with the degenerate cases refused.

    Parameters
    ----------
    f_b : ndarray, shape (3,) or (n, 3)
        Specific force in any body frame, m/s^2 (points up at rest).
    w_b : ndarray, shape (3,) or (n, 3)
        Angular rate in the same frame, rad/s.

    Returns
    -------
    dot : ndarray, shape () or (n,)
        ``w . f`` of the scaled vectors (see below).
    cross : ndarray, shape (3,) or (n, 3)
        ``w x f`` of the scaled vectors (points east at rest).
    norm_cross : ndarray, shape () or (n,)
        ``|w x f|`` of the scaled vectors.

    Each vector is first scaled by a power of two that brings its largest component near 1: exact in
    floating point, so only the scale of the products changes, and they can neither overflow nor
    underflow whatever the magnitudes (``f * 1e200`` gives the same latitude as ``f``).  Only ratios of
    the three results and the direction of ``cross`` carry meaning.
    """
    check_pairs(f_b, w_b, "f_b", "w_b")
    f_b, w_b = unit_scale(f_b), unit_scale(w_b)
    norm_f = np.linalg.norm(f_b, axis=-1)
    norm_w = np.linalg.norm(w_b, axis=-1)
    tiny = np.finfo(float).tiny
    for norm, name, unit in ((norm_f, "f_b", "m/s^2"), (norm_w, "w_b", "rad/s")):
        zero = norm <= tiny
        if np.any(zero):
            raise ValueError(
                f"{name} is the zero vector{_sample(zero)} (norm {np.max(norm * zero):.3g} {unit}): it has no direction"
            )
    cross = np.cross(w_b, f_b)
    norm_cross = np.linalg.norm(cross, axis=-1)
    sin_angle = norm_cross / (norm_f * norm_w)
    parallel = sin_angle < PARALLEL_SIN_TOL
    if np.any(parallel):
        s = float(np.min(sin_angle))
        raise ValueError(
            f"w_b is parallel to f_b{_sample(parallel)} (angle {s:.3g} rad from (anti)parallel, "
            f"below {PARALLEL_SIN_TOL:g}): the latitude is singular and the east direction "
            "w x f is undefined"
        )
    return np.sum(w_b * f_b, axis=-1), cross, norm_cross


def check_not_polar(lat_rad, what: str) -> np.ndarray:
    """Refuse latitudes beyond :data:`POLE_LATITUDE_LIMIT`, where ``what`` (heading) is undefined."""
    lat = np.asarray(lat_rad, dtype=float)
    polar = np.abs(lat) > POLE_LATITUDE_LIMIT
    if np.any(polar):
        v = np.ravel(lat)[np.argmax(np.ravel(polar))]
        raise ValueError(
            f"{what} undefined near the pole: latitude {np.rad2deg(v):.6g} deg is beyond "
            f"+-{np.rad2deg(POLE_LATITUDE_LIMIT):g} deg (horizontal Earth rate cos(lat) * "
            "OMEGA_IE too small)"
        )
    return lat


def check_rows(a: np.ndarray, name: str, unit: str) -> np.ndarray:
    """Return ``a`` (k, ...) unchanged when every element is finite; ``ValueError`` naming ``name``, the first
    sample (row) with a NaN or infinity and its value otherwise.  An empty ``a`` (k = 0) passes."""
    bad = ~np.isfinite(a.reshape(len(a), -1)).all(axis=1) if a.ndim else ~np.isfinite(np.atleast_1d(a))
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueError(f"{name} sample {i} = {a[i].tolist()} {unit} is not finite (NaN and infinity are not allowed)")
    return a


def check_positive_times(t, name: str, shape: tuple) -> np.ndarray:
    """``t`` as a float array broadcast to ``shape``, every value finite and > 0 s; ``ValueError`` naming
    ``name`` and the first bad value (or the shapes that do not match)."""
    a = np.asarray(t, dtype=float)
    try:
        a = np.broadcast_to(a, shape)
    except ValueError:
        raise ValueError(
            f"{name} of shape {a.shape} does not match the {shape[0]} windows (give (m,) or a scalar)"
        ) from None
    bad = ~(np.isfinite(a) & (a > 0))
    if np.any(bad):
        v = np.ravel(a)[np.argmax(np.ravel(bad))]
        raise ValueError(f"{name} = {v} s is not allowed: averaging times must be finite and > 0 s")
    return a
