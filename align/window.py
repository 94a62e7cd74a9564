"""Coarse alignment on a growing averaging window: the estimates as the record grows, vectorised.

:func:`align.coarse_align` averages a whole record once.  To see the estimates converge, the same
analytic alignment is evaluated on every prefix ``[0, k)`` of a record at a set of window ends
``k``: the prefix means come from cumulative sums, and the levelling, gyrocompass and latitude
formulas and the first-order 1-sigma model run on all window ends at once (no per-window loop).

Unlike :func:`align.coarse_align`, a window end where the geometry is unusable (``w`` parallel to
``f``, a zero mean vector, or the latitude beyond :data:`align.POLE_LATITUDE_LIMIT`) does not
raise: its angles and sigmas are NaN, so that a short, noise-dominated first window does not stop
the sequence.  Frames and Euler conventions are those of :mod:`models.frames`.
"""

from __future__ import annotations

import numpy as np

from ins_testbed.models.frames import euler_from_dcm

from ._inputs import PARALLEL_SIN_TOL, POLE_LATITUDE_LIMIT, as_vectors
from .errors import ImuErrors, error_jacobian


def window_ends(n_samples: int, n_points: int = 200) -> np.ndarray:
    """Sample counts ``k`` (1 <= k <= n_samples) of ``n_points`` evenly spaced windows ending at the record's end.

    Returns fewer points for a record shorter than ``n_points`` samples (one per sample).
    """
    n, m = int(n_samples), int(n_points)
    if n < 1:
        raise ValueError(f"a growing window needs at least one sample, got {n_samples!r}")
    if m < 1:
        raise ValueError(f"number of window ends {n_points!r} must be >= 1")
    return np.unique(np.round(np.linspace(n / m, n, m)).astype(int).clip(1, n))


def coarse_align_batch(f_mean_b, w_mean_b, errors: ImuErrors | None = None, averaging_time_s=None) -> dict:
    """Analytic coarse alignment of many mean vector pairs at once (see :func:`align.coarse_align`).

    Parameters
    ----------
    f_mean_b : array_like, shape (m, 3)
        Mean specific force of each window, IMU frame, m/s^2.
    w_mean_b : array_like, shape (m, 3)
        Mean angular rate of each window, IMU frame, rad/s.
    errors : ImuErrors, optional
        Error specification for the predicted 1-sigma.
    averaging_time_s : array_like, shape (m,) or scalar, optional
        Length of each window, s; needed when ``errors`` has white noise.

    Returns
    -------
    dict
        ``latitude, azimuth, pitch, roll`` (m,) rad of the IMU frame; ``dcm`` (m, 3, 3) IMU-to-ENU
        DCMs (rows east, north, up); ``valid`` (m,) bool; ``sigma``: dict of (m,) 1-sigma, rad, keyed
        ``latitude, azimuth, roll, pitch`` (None without ``errors``).  NaN where not ``valid``.
    """
    f = np.atleast_2d(as_vectors(f_mean_b, "f_mean_b", "m/s^2"))
    w = np.atleast_2d(as_vectors(w_mean_b, "w_mean_b", "rad/s"))
    if f.shape != w.shape:
        raise ValueError(f"f_mean_b of shape {f.shape} and w_mean_b of shape {w.shape} must match")
    norm_f = np.linalg.norm(f, axis=-1)
    norm_w = np.linalg.norm(w, axis=-1)
    cross = np.cross(w, f)
    norm_cross = np.linalg.norm(cross, axis=-1)
    dot = np.sum(w * f, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        sin_angle = norm_cross / (norm_f * norm_w)
        lat = np.arctan2(dot, norm_cross)
        valid = (sin_angle >= PARALLEL_SIN_TOL) & (np.abs(lat) <= POLE_LATITUDE_LIMIT)
        up = f / norm_f[:, None]
        east = cross / norm_cross[:, None]
    dcm = np.stack([east, np.cross(up, east), up], axis=-2)
    dcm[~valid] = np.nan
    lat = np.where(valid, lat, np.nan)
    azimuth, pitch, roll = euler_from_dcm(dcm)
    out = {"latitude": lat, "azimuth": azimuth, "pitch": pitch, "roll": roll, "dcm": dcm, "valid": valid, "sigma": None}
    if errors is not None:
        out["sigma"] = predicted_sigma_batch(dcm, lat, errors, averaging_time_s)
    return out


def predicted_sigma_batch(dcm_nb, lat_rad, errors: ImuErrors, averaging_time_s=None) -> dict:
    """:func:`align.predicted_sigma` for many windows, each with its own averaging time.

    Parameters
    ----------
    dcm_nb : array_like, shape (m, 3, 3)
        Body-to-ENU DCMs (estimates are good enough: the model is first order); NaN rows allowed.
    lat_rad : array_like, shape (m,)
        Latitudes, rad; NaN where the window is unusable.
    errors : ImuErrors
        Error specification.
    averaging_time_s : array_like, shape (m,) or scalar, optional
        Window lengths, s; needed when ``errors`` has white noise.

    Returns
    -------
    dict
        Keys ``latitude, azimuth, roll, pitch``: (m,) 1-sigma, rad (NaN where ``lat_rad`` is NaN).
    """
    if not isinstance(errors, ImuErrors):
        raise ValueError(f"errors must be an ImuErrors, got {type(errors).__name__}")
    dcm = np.asarray(dcm_nb, dtype=float).reshape(-1, 3, 3)
    lat = np.asarray(lat_rad, dtype=float).reshape(-1)
    valid = np.isfinite(lat) & np.all(np.isfinite(dcm), axis=(-2, -1))
    m = len(lat)
    bias_var = np.square(np.concatenate([errors.gyro_bias_sigma, errors.accel_bias_sigma]))
    white_var = np.square(np.concatenate([errors.arw, errors.vrw]))
    if errors.has_white_noise:
        if averaging_time_s is None:
            raise ValueError("averaging_time_s is needed to predict the white-noise part (arw, vrw) of the error")
        t = np.broadcast_to(np.asarray(averaging_time_s, dtype=float), (m,))
        if not np.all(np.isfinite(t) & (t > 0)):
            raise ValueError(f"averaging times must be finite and > 0 s, got min {np.min(t)!r}")
    else:
        t = np.ones(m)
    var = np.full((m, 4), np.nan)
    if np.any(valid):
        jac_sq = np.square(error_jacobian(dcm[valid], lat[valid]))  # (k, 4, 6), rows latitude, azimuth, pitch, roll
        # The mean-error covariance is diagonal: var_i = sum_j J_ij^2 (bias_j + white_j / T).
        var[valid] = jac_sq @ bias_var + (jac_sq @ white_var) / t[valid, None]
    sd = np.sqrt(var)
    return {"latitude": sd[:, 0], "azimuth": sd[:, 1], "roll": sd[:, 3], "pitch": sd[:, 2]}


def growing_window(f_b, w_b, dt_s: float, n_points: int = 200, errors: ImuErrors | None = None) -> dict:
    """Coarse alignment on the prefixes of a record, at ``n_points`` evenly spaced window ends.

    Parameters
    ----------
    f_b : array_like, shape (n, 3)
        Specific-force samples, IMU frame, m/s^2.
    w_b : array_like, shape (n, 3)
        Angular-rate samples, IMU frame, rad/s.
    dt_s : float
        Sample interval, s.
    n_points, errors
        Number of window ends (:func:`window_ends`) and the error spec for the 1-sigma.

    Returns
    -------
    dict
        ``n_samples`` (m,) window lengths in samples, ``averaging_time_s`` (m,) in s, and the keys
        of :func:`coarse_align_batch`.  The last window is the whole record: its estimate equals
        ``coarse_align(f_b, w_b)`` to rounding.
    """
    f = as_vectors(f_b, "f_b", "m/s^2")
    w = as_vectors(w_b, "w_b", "rad/s")
    if f.ndim != 2 or f.shape != w.shape:
        raise ValueError(f"f_b {f.shape} and w_b {w.shape} must both have shape (n, 3)")
    ends = window_ends(len(f), n_points)
    f_sum = np.cumsum(f, axis=0)[ends - 1]
    w_sum = np.cumsum(w, axis=0)[ends - 1]
    t = ends * float(dt_s)
    out = coarse_align_batch(f_sum / ends[:, None], w_sum / ends[:, None], errors, t)
    out.update(n_samples=ends, averaging_time_s=t)
    return out
