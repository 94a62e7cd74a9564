"""Stillness (zero-velocity) detectors: MV, MAG, ARE and the GLRT SHOE, batch and streaming.

The standard detector family of Skog, Haendel, Nilsson and Rantakokko, "Zero-velocity detection -- an
algorithm evaluation", IEEE Trans. Biomed. Eng. 57(11), 2010 (the OpenShoe detectors).  Pure numpy:
usable on simulated and on recorded IMU data.

Test statistics
---------------
For the window of ``W`` samples ending at sample ``k`` (a trailing, causal window: samples
``k-W+1 .. k``), with specific force ``a_j`` (m/s^2), angular rate ``w_j`` (rad/s), the window mean
``abar = (1/W) sum_j a_j``, gravity magnitude ``g`` and per-sample noise standard deviations
``sigma_a``, ``sigma_w`` (the paper's formulas, dimensionless):

=======  =========================================================================================
SHOE     ``T = (1/W) sum_j [ |a_j - g abar/|abar||^2 / sigma_a^2 + |w_j|^2 / sigma_w^2 ]``
MV       ``T = 1/(sigma_a^2 W) sum_j |a_j - abar|^2``
MAG      ``T = 1/(sigma_a^2 W) sum_j (|a_j| - g)^2``
ARE      ``T = 1/(sigma_w^2 W) sum_j |w_j|^2``
=======  =========================================================================================

The window is declared still where ``T < threshold`` (the paper's ``gamma``).  Since
``sum_j a_j . abar/|abar| = W |abar|``, the accelerometer part of SHOE is exactly
``MV + (|abar| - g)^2 / sigma_a^2``; that identity is how it is computed here (no cancellation).

The rate ``w`` is used as measured ("minus nothing", as in the paper): at rest it still holds the
Earth rate (7.29e-5 rad/s) and the gyro bias.  They add ``|w_rest|^2 / sigma_w^2`` to ARE and SHOE.
That is negligible for MEMS gyros (0.3 deg/sqrt(h) at 100 Hz: sigma_w = 8.7e-4 rad/s, +0.007), small
for a tactical FOG (0.05 deg/sqrt(h) at 100 Hz: sigma_w = 1.5e-4 rad/s, +0.25) and dominant for a
navigation-grade gyro (0.002 deg/sqrt(h) at 100 Hz: sigma_w = 5.8e-6 rad/s, +158).  This is why
:func:`noise_sigmas` floors ``sigma_w`` at the Earth rate by default (the Earth rate then adds at most
1), and why :func:`threshold_for_false_alarm` takes the rate at rest as ``rate_rad_s``.

Under the still hypothesis (``a_j = a0 + n_j`` with ``|a0| = g``, ``w_j = n'_j``, white Gaussian noise
of the stated sigmas, ``sigma_a << g``) ``W T`` is chi-square distributed:

=======  =====================  ==================  ===========================================
name     ``W T`` ~              ``E[T]``            note
=======  =====================  ==================  ===========================================
SHOE     chi2(6W - 2)           6 - 2/W             to first order in sigma_a / g
MV       chi2(3(W - 1))         3 (W - 1) / W       exact (Cochran)
MAG      chi2(W)                1                   to first order in sigma_a / g
ARE      chi2(3W)               3                   exact
=======  =====================  ==================  ===========================================

(SHOE: ``a_j - g abar/|abar|`` is, to first order, ``n_j`` less the window-mean noise across the
gravity direction: ``W`` degrees of freedom along it and ``2(W - 1)`` across it, plus ``3W`` from
the gyros.)  A constant rate ``rho`` at rest makes ARE and SHOE non-central, with non-centrality
``lambda = W rho^2 / sigma_w^2``.

Windows and the first samples
-----------------------------
The statistic of sample ``k`` uses samples ``k-W+1 .. k`` only, so the batch functions and the
streaming :class:`StillnessDetector` give the same numbers; the first ``W - 1`` samples of a record
have no full window and get ``NaN`` (and are never declared still).

Moving sums are taken blockwise: the record is cut into blocks of ``W`` samples aligned on the
absolute sample index, each window is the suffix of one block plus the prefix of the next, and
prefix and suffix sums are ``np.cumsum`` within a block, of deviations from a sample of that block.
Every window is therefore a sum of at most ``2W`` terms of the size of the signal's spread inside
it -- no running total over the whole record, so a quiet window after a violent one keeps its
precision -- and the result does not depend on how a record is chunked: streaming is bit-identical
to batch.  MV and ARE keep full float64 precision; MAG and SHOE form ``|a_j|``, whose rounding
(1e-15 g) is 1e-9 of a quiet window's spread at ``sigma_a = 1e-6`` m/s^2.

Gravity
-------
``g`` is the gravity magnitude the accelerometers read at rest, m/s^2 (used by SHOE and MAG).  Give
it, or ``lat_rad`` for WGS-84 normal gravity (:func:`models.earth.normal_gravity`), or neither: then
``g`` at sample ``k`` is the mean of ``|a_j|`` over samples ``0 .. k`` (causal).  The estimate absorbs
accelerometer scale-factor error and local gravity anomalies, which a model value does not: an error
``dg`` in ``g`` adds ``dg^2 / sigma_a^2`` to MAG and SHOE, already 1 for ``dg = sigma_a``.
"""

from __future__ import annotations

import math
import operator
from statistics import NormalDist

import numpy as np

from ins_testbed.models.earth import OMEGA_IE, normal_gravity

from ._inputs import check_finite

#: Detector names, as accepted by every function here.
DETECTORS = ("shoe", "mv", "mag", "are")

#: Default floor of the per-sample accelerometer sigma, m/s^2 (about 1 micro-g): below the per-sample
#: white noise of any real accelerometer sampled at 1 Hz or faster (a navigation-grade 5 ug/sqrt(Hz)
#: unit has 49 ug at 1 Hz), so it only bites on ideal (noise-free) or synthetic IMUs, where it keeps
#: the statistic finite.  Raise it if an ideal IMU's residual simulated jitter reads as motion.
SIGMA_A_FLOOR = 1e-5
#: Default floor of the per-sample gyro sigma, rad/s: the Earth rate.  At rest a gyro always senses
#: it; with sigma_w at least that, the Earth rate adds at most 1 to ARE and SHOE, so ideal and
#: navigation-grade gyros are not read as moving by the rotation of the Earth.
SIGMA_W_FLOOR = OMEGA_IE

#: Degrees of freedom of ``W T`` under the still hypothesis, as a function of W, and whether the gyro
#: rate enters (and so the rate at rest makes it non-central).
_DOF = {"shoe": lambda W: 6 * W - 2, "mv": lambda W: 3 * (W - 1), "mag": lambda W: W, "are": lambda W: 3 * W}
_USES_RATE = {"shoe": True, "mv": False, "mag": False, "are": True}


# --------------------------------------------------------------------------------------------------
# Parameter checks: one clear message naming the bad value
# --------------------------------------------------------------------------------------------------
def _check_name(name) -> str:
    if not isinstance(name, str) or name.lower() not in DETECTORS:
        raise ValueError(f"unknown stillness detector {name!r}; allowed: {', '.join(DETECTORS)}")
    return name.lower()


def _check_window(window, name: str) -> int:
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


def _check_positive(x, what: str, unit: str) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ValueError(f"{what} {x!r} must be a finite number > 0 {unit}".rstrip()) from None
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{what} = {x!r} {unit} must be finite and > 0".replace("  ", " "))
    return v


def _gravity(g, lat_rad):
    """Constant g (m/s^2) from ``g`` or ``lat_rad``; None for the causal running-mean estimate."""
    if g is not None and lat_rad is not None:
        raise ValueError(f"give g ({g!r} m/s^2) or lat_rad ({lat_rad!r} rad), not both")
    if lat_rad is not None:
        return float(normal_gravity(float(lat_rad)))
    if g is not None:
        return _check_positive(g, "gravity g", "m/s^2")
    return None


def _check_samples(x, what: str, unit: str, allow_empty: bool) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3 or (a.shape[0] == 0 and not allow_empty):
        least = 0 if allow_empty else 1
        raise ValueError(f"{what} must have shape (n, 3) with n >= {least}, got shape {a.shape}")
    bad = ~np.all(np.isfinite(a), axis=1)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise ValueError(f"{what} sample {i} = {a[i].tolist()} {unit} is not finite (NaN and infinity are not allowed)")
    return a


def _check_pair(f_b, w_b, allow_empty: bool = False):
    f = _check_samples(f_b, "f_b", "m/s^2", allow_empty)
    w = _check_samples(w_b, "w_b", "rad/s", allow_empty)
    if f.shape != w.shape:
        raise ValueError(f"f_b of shape {f.shape} and w_b of shape {w.shape} must pair sample by sample")
    return f, w


# --------------------------------------------------------------------------------------------------
# Noise figures and window length
# --------------------------------------------------------------------------------------------------
def noise_sigmas(vrw_m_s_rts, arw_rad_rts, dt, floor_a=SIGMA_A_FLOOR, floor_w=SIGMA_W_FLOOR):
    """Per-sample noise sigmas for the detectors from the IMU white-noise densities.

    ``sigma = max(N / sqrt(dt), floor)``: white noise of density N averaged over one sample interval
    (the convention of :class:`models.imu.ImuModel`).  For a preset, ``N`` are the SI figures of
    ``ImuSpec.errors_for_alignment()`` (``"vrw"``, ``"arw"``).

    Parameters
    ----------
    vrw_m_s_rts : float
        Accelerometer velocity random walk, m/s/sqrt(s) (= m/s^2 sqrt(s)); >= 0.
    arw_rad_rts : float
        Gyro angle random walk, rad/sqrt(s); >= 0.
    dt : float
        Sample interval of the data the detector sees, s; > 0.
    floor_a : float
        Smallest sigma_a returned, m/s^2 (default :data:`SIGMA_A_FLOOR`, about 1 micro-g); >= 0.
    floor_w : float
        Smallest sigma_w returned, rad/s (default :data:`SIGMA_W_FLOOR`, the Earth rate); >= 0.

    Returns
    -------
    sigma_a : float
        m/s^2.
    sigma_w : float
        rad/s.

    Raises
    ------
    ValueError
        A negative or non-finite figure, a non-positive ``dt``, or a zero sigma (zero noise and a
        zero floor: the statistic would divide by zero).
    """
    dt = _check_positive(dt, "dt", "s")
    out = []
    for v, what, unit in (
        (vrw_m_s_rts, "vrw_m_s_rts", "m/s/sqrt(s)"),
        (arw_rad_rts, "arw_rad_rts", "rad/sqrt(s)"),
        (floor_a, "floor_a", "m/s^2"),
        (floor_w, "floor_w", "rad/s"),
    ):
        x = float(check_finite(v, what, unit))
        if x < 0.0:
            raise ValueError(f"{what} = {v!r} {unit} must be >= 0")
        out.append(x)
    vrw, arw, fa, fw = out
    sigma_a = max(vrw / math.sqrt(dt), fa)
    sigma_w = max(arw / math.sqrt(dt), fw)
    for s, what in (
        (sigma_a, "sigma_a (vrw_m_s_rts = 0 and floor_a = 0)"),
        (sigma_w, "sigma_w (arw_rad_rts = 0 and floor_w = 0)"),
    ):
        if s <= 0.0:
            raise ValueError(f"{what} is 0: the detector statistic would divide by zero; give a floor > 0")
    return sigma_a, sigma_w


def window_samples(window_s, dt) -> int:
    """Window length in samples for a length in seconds: ``round(window_s / dt)``, at least 1 sample.

    Parameters
    ----------
    window_s : float
        Window length, s; > 0.
    dt : float
        Sample interval, s; > 0.
    """
    T = _check_positive(window_s, "window_s", "s")
    dt = _check_positive(dt, "dt", "s")
    W = int(round(T / dt))
    if W < 1:
        raise ValueError(f"window_s = {window_s!r} s is shorter than half a sample (dt = {dt!r} s)")
    return W


# --------------------------------------------------------------------------------------------------
# Blockwise moving sums (see the module docstring)
# --------------------------------------------------------------------------------------------------
def _sumsq(y: np.ndarray) -> np.ndarray:
    """Sum of squares over the last axis, in a fixed order (bit-reproducible)."""
    out = y[..., 0] * y[..., 0]
    for c in range(1, y.shape[-1]):
        out = out + y[..., c] * y[..., c]
    return out


def _norm(x: np.ndarray) -> np.ndarray:
    return np.sqrt(_sumsq(x))


def _blocks(x: np.ndarray, W: int, lead: int) -> np.ndarray:
    """``x`` (m, ...) with ``lead`` zeros in front and zeros behind, reshaped to (blocks, W, ...)."""
    m = x.shape[0]
    nb = -(-(lead + m) // W)
    out = np.zeros((nb * W,) + x.shape[1:])
    out[lead : lead + m] = x
    return out.reshape((nb, W) + x.shape[1:])


def _prefix(b: np.ndarray) -> np.ndarray:
    return np.cumsum(b, axis=1).reshape((-1,) + b.shape[2:])


def _suffix(b: np.ndarray) -> np.ndarray:
    return np.flip(np.cumsum(np.flip(b, axis=1), axis=1), axis=1).reshape((-1,) + b.shape[2:])


def _window_index(m: int, W: int, lead: int):
    """Padded indices of the window ends and starts with a full window, and the split counts."""
    end = np.arange(lead + W - 1, lead + m)
    start = end - W + 1
    n_b = end % W + 1  # samples of the window in the block of its last sample
    return end, start, n_b, W - n_b


def _window_sum(q: np.ndarray, W: int, lead: int) -> np.ndarray:
    """Moving sum of a non-negative per-sample quantity q (m,) over every full trailing window."""
    end, start, n_b, n_a = _window_index(q.shape[0], W, lead)
    b = _blocks(q, W, lead)
    P, S = _prefix(b), _suffix(b)
    return P[end] + np.where(n_a > 0, S[start], 0.0)


def _window_moments(x: np.ndarray, W: int, lead: int):
    """Mean (K, d) and sum of squared deviations from it (K,) of x (m, d) over every full window.

    The prefix part of a window is summed as deviations from the first sample of its block, the
    suffix part as deviations from the last sample of its block (both inside the window), and the
    two parts are merged with the pairwise update of Chan, Golub and LeVeque (1979).
    """
    end, start, n_b, n_a = _window_index(x.shape[0], W, lead)
    b = _blocks(x, W, lead)
    first = np.repeat(b[:, :1], W, axis=1)
    last = np.repeat(b[:, -1:], W, axis=1)
    yf, yl = b - first, b - last
    P1, P2 = _prefix(yf), _prefix(_sumsq(yf))
    S1, S2 = _suffix(yl), _suffix(_sumsq(yl))
    first = first.reshape((-1,) + x.shape[1:])
    last = last.reshape((-1,) + x.shape[1:])
    nb_ = n_b.astype(float)
    na_ = np.maximum(n_a, 1).astype(float)
    dev_b = P1[end] / nb_[:, None]  # part means, less their references
    dev_a = S1[start] / na_[:, None]
    m2_b = P2[end] - _sumsq(P1[end]) / nb_
    m2_a = S2[start] - _sumsq(S1[start]) / na_
    # the difference of the part means without forming either: adding a mean to its reference
    # would round it to the ulp of |f| (2e-15 m/s^2), 1e-8 of a quiet window's spread
    delta = (first[end] - last[start]) + (dev_b - dev_a)
    two = n_a > 0
    mean = np.where(two[:, None], (last[start] + dev_a) + delta * (nb_ / W)[:, None], first[end] + dev_b)
    m2 = np.where(two, m2_a + m2_b + _sumsq(delta) * (n_a * nb_ / W), m2_b)
    return mean, np.maximum(m2, 0.0)


def _statistic(name, f, w, W, sigma_a, sigma_w, g_k, lead):
    """Statistics of every full window of (f, w), whose first sample has absolute index = lead mod W.

    ``g_k`` is a float, or an array of the gravity estimate at each full window's last sample.
    """
    if f.shape[0] < W:
        return np.empty(0)
    if name == "are":
        return _window_sum(_sumsq(w), W, lead) / (sigma_w * sigma_w * W)
    if name == "mag":
        mean, m2 = _window_moments(_norm(f)[:, None], W, lead)
        return (m2 + W * (mean[:, 0] - g_k) ** 2) / (sigma_a * sigma_a * W)
    mean, m2 = _window_moments(f, W, lead)
    if name == "mv":
        return m2 / (sigma_a * sigma_a * W)
    acc = (m2 + W * (_norm(mean) - g_k) ** 2) / (sigma_a * sigma_a * W)
    return acc + _window_sum(_sumsq(w), W, lead) / (sigma_w * sigma_w * W)


# --------------------------------------------------------------------------------------------------
# Batch API
# --------------------------------------------------------------------------------------------------
def detector_statistic(name, f_b, w_b, window, sigma_a, sigma_w, g=None, *, lat_rad=None) -> np.ndarray:
    """Test statistic of a stillness detector for every sample, over a trailing window.

    Parameters
    ----------
    name : {"shoe", "mv", "mag", "are"}
        Detector (see the module docstring for the formulas).
    f_b : array_like, shape (n, 3)
        Specific force in the IMU frame, m/s^2, one row per sample.
    w_b : array_like, shape (n, 3)
        Angular rate in the IMU frame, rad/s.
    window : int
        Window length W, samples (>= 1; >= 2 for "mv").  From seconds: :func:`window_samples`.
    sigma_a : float
        Per-sample accelerometer noise sigma, m/s^2 (> 0), e.g. from :func:`noise_sigmas`.
    sigma_w : float
        Per-sample gyro noise sigma, rad/s (> 0).
    g : float, optional
        Gravity magnitude at rest, m/s^2 (SHOE and MAG).  Default: ``normal_gravity(lat_rad)`` if
        ``lat_rad`` is given, else the running mean of ``|f_b|`` up to each sample.
    lat_rad : float, optional
        Geodetic latitude, rad, for WGS-84 normal gravity; not together with ``g``.

    Returns
    -------
    ndarray, shape (n,)
        Dimensionless statistic ``T`` of the window ending at each sample; NaN for the first W - 1.
    """
    name = _check_name(name)
    W = _check_window(window, name)
    sigma_a = _check_positive(sigma_a, "sigma_a", "m/s^2")
    sigma_w = _check_positive(sigma_w, "sigma_w", "rad/s")
    g0 = _gravity(g, lat_rad)
    f, w = _check_pair(f_b, w_b)
    n = f.shape[0]
    out = np.full(n, np.nan)
    if n < W:
        return out
    g_k = g0 if g0 is not None else (np.cumsum(_norm(f)) / np.arange(1.0, n + 1.0))[W - 1 :]
    out[W - 1 :] = _statistic(name, f, w, W, sigma_a, sigma_w, g_k, 0)
    return out


def detect(name, f_b, w_b, window, sigma_a, sigma_w, threshold, g=None, *, lat_rad=None) -> np.ndarray:
    """Stillness decision per sample: ``detector_statistic(...) < threshold``.

    Parameters are those of :func:`detector_statistic`, plus ``threshold`` (the paper's gamma,
    dimensionless, > 0; e.g. from :func:`threshold_for_false_alarm`).

    Returns
    -------
    ndarray of bool, shape (n,)
        True where the window ending at the sample is declared still; False for the first W - 1.
    """
    threshold = _check_positive(threshold, "threshold", "")
    with np.errstate(invalid="ignore"):
        return detector_statistic(name, f_b, w_b, window, sigma_a, sigma_w, g, lat_rad=lat_rad) < threshold


# --------------------------------------------------------------------------------------------------
# Streaming API
# --------------------------------------------------------------------------------------------------
class StillnessDetector:
    """Streaming stillness detector: feed chunks of samples, get the statistic and decision of each.

    Keeps the last ``W - 1`` samples (and the running sum of ``|f_b|`` when ``g`` is estimated) across
    calls, so that any chunking of a record gives results bit-identical to :func:`detector_statistic`
    and :func:`detect` on the whole record.

    Parameters
    ----------
    name : {"shoe", "mv", "mag", "are"}
        Detector.
    window : int
        Window length W, samples.
    sigma_a : float
        Per-sample accelerometer noise sigma, m/s^2.
    sigma_w : float
        Per-sample gyro noise sigma, rad/s.
    threshold : float
        Declared still where the statistic is below it (dimensionless, > 0).
    g : float, optional
        Gravity magnitude, m/s^2; default as in :func:`detector_statistic`.
    lat_rad : float, optional
        Latitude, rad, for WGS-84 normal gravity.

    Attributes
    ----------
    n_seen : int
        Samples fed so far.
    """

    def __init__(self, name, window, sigma_a, sigma_w, threshold, g=None, *, lat_rad=None):
        self.name = _check_name(name)
        self.window = _check_window(window, self.name)
        self.sigma_a = _check_positive(sigma_a, "sigma_a", "m/s^2")
        self.sigma_w = _check_positive(sigma_w, "sigma_w", "rad/s")
        self.threshold = _check_positive(threshold, "threshold", "")
        self.g = _gravity(g, lat_rad)
        self.reset()

    def reset(self) -> None:
        """Forget every sample: the next one is sample 0 of a new record."""
        self.n_seen = 0
        self._f = np.empty((0, 3))
        self._w = np.empty((0, 3))
        self._norm_sum = 0.0

    def update(self, f_chunk, w_chunk):
        """Process the next samples.

        Parameters
        ----------
        f_chunk : array_like, shape (m, 3)
            Specific force, m/s^2 (m >= 0).
        w_chunk : array_like, shape (m, 3)
            Angular rate, rad/s.

        Returns
        -------
        statistic : ndarray, shape (m,)
            Statistic of the window ending at each new sample; NaN while fewer than W samples were seen.
        still : ndarray of bool, shape (m,)
            ``statistic < threshold``.
        """
        f_new, w_new = _check_pair(f_chunk, w_chunk, allow_empty=True)
        m, W = f_new.shape[0], self.window
        f = np.concatenate([self._f, f_new])
        w = np.concatenate([self._w, w_new])
        start = self.n_seen - self._f.shape[0]
        if self.g is None:
            run = np.cumsum(np.concatenate([[self._norm_sum], _norm(f_new)]))[1:]
            g_all = run / np.arange(self.n_seen + 1.0, self.n_seen + m + 1.0)
        stat = np.full(m, np.nan)
        k = max(0, f.shape[0] - W + 1)  # new samples with a full window: the last k of the chunk
        if k:
            g_k = self.g if self.g is not None else g_all[m - k :]
            stat[m - k :] = _statistic(self.name, f, w, W, self.sigma_a, self.sigma_w, g_k, start % W)
        if self.g is None and m:
            self._norm_sum = float(run[-1])
        keep = min(W - 1, f.shape[0])
        self._f, self._w = f[f.shape[0] - keep :].copy(), w[w.shape[0] - keep :].copy()
        self.n_seen += m
        with np.errstate(invalid="ignore"):
            return stat, stat < self.threshold


# --------------------------------------------------------------------------------------------------
# Thresholds
# --------------------------------------------------------------------------------------------------
def chi2_isf_approx(p, dof, nc=0.0) -> float:
    """Upper-tail quantile x with P(X >= x) = p of a (non-central) chi-square, in closed form.

    Central: the Wilson-Hilferty cube-root normal approximation, ``(X/k)^(1/3)`` normal with mean
    ``1 - 2/(9k)`` and variance ``2/(9k)``, so ``x = k (1 - 2/(9k) + z sqrt(2/(9k)))^3`` with z the
    standard normal quantile of 1 - p.  Non-central (``nc`` = lambda > 0): Sankaran's (1959)
    extension, ``(X/(k + lambda))^h`` normal with ``h = 1 - (2/3)(k + lambda)(k + 3 lambda)/(k + 2 lambda)^2``,
    ``q = (k + 2 lambda)/(k + lambda)^2``, ``m = (h - 1)(1 - 3h)``, mean ``1 + h q (h - 1 - (1 - h/2) m q)``
    and standard deviation ``h sqrt(2 q (1 + m q / 2))``; it reduces to Wilson-Hilferty at lambda = 0.
    Against exact quantiles for p in [1e-3, 0.2] and any lambda: within 0.6 % at k = 10, 0.2 % at
    k = 27, 0.01 % at k = 300.

    Parameters
    ----------
    p : float
        Upper-tail probability, in (0, 1).
    dof : float
        Degrees of freedom k, > 0.
    nc : float
        Non-centrality lambda, >= 0.
    """
    k, lam = float(dof), float(nc)
    z = NormalDist().inv_cdf(1.0 - p)
    h = 1.0 - (2.0 / 3.0) * (k + lam) * (k + 3.0 * lam) / (k + 2.0 * lam) ** 2
    q = (k + 2.0 * lam) / (k + lam) ** 2
    m = (h - 1.0) * (1.0 - 3.0 * h)
    mean = 1.0 + h * q * (h - 1.0 - (1.0 - h / 2.0) * m * q)
    sd = h * math.sqrt(2.0 * q * (1.0 + m * q / 2.0))
    return (k + lam) * max(mean + z * sd, 0.0) ** (1.0 / h)


def threshold_for_false_alarm(name, sigma_a, sigma_w, window, p, *, rate_rad_s=0.0, method="auto") -> float:
    """Threshold at which a truly still window is declared moving with probability ``p``.

    Under the still hypothesis with white Gaussian noise of the given per-sample sigmas, ``W T`` is
    chi-square with the degrees of freedom of the module docstring's table (SHOE 6W - 2, MV
    3(W - 1), MAG W, ARE 3W), non-central with ``lambda = W rate_rad_s^2 / sigma_w^2`` for ARE and
    SHOE; the threshold is its upper ``p`` quantile divided by W.  The statistics are normalised by
    the sigmas, so the sigmas only matter through that non-centrality.

    Parameters
    ----------
    name : {"shoe", "mv", "mag", "are"}
        Detector.
    sigma_a : float
        Per-sample accelerometer sigma the detector uses, m/s^2 (> 0).
    sigma_w : float
        Per-sample gyro sigma the detector uses, rad/s (> 0).
    window : int
        Window length W, samples.
    p : float
        False-alarm ("moving" while still) probability per window, in (0, 1).
    rate_rad_s : float
        Magnitude of the constant rate the gyros read at rest (Earth rate plus bias), rad/s; >= 0.
        Default 0: pure noise, as in the paper.  ``models.earth.OMEGA_IE`` for a vehicle on Earth.
    method : {"auto", "scipy", "wilson-hilferty"}
        Quantile: ``scipy.stats`` (``chi2.isf``, ``ncx2.isf``) or the closed form
        :func:`chi2_isf_approx` (Wilson-Hilferty, Sankaran); "auto" takes scipy where it imports.

    Returns
    -------
    float
        Threshold gamma, dimensionless.
    """
    name = _check_name(name)
    W = _check_window(window, name)
    sigma_a = _check_positive(sigma_a, "sigma_a", "m/s^2")
    sigma_w = _check_positive(sigma_w, "sigma_w", "rad/s")
    pv = float(check_finite(p, "false-alarm probability p", ""))
    if not 0.0 < pv < 1.0:
        raise ValueError(f"false-alarm probability p = {p!r} must be in (0, 1)")
    rho = float(check_finite(rate_rad_s, "rate_rad_s", "rad/s"))
    if rho < 0.0:
        raise ValueError(f"rate_rad_s = {rate_rad_s!r} rad/s must be >= 0 (it is a magnitude)")
    if method not in ("auto", "scipy", "wilson-hilferty"):
        raise ValueError(f"unknown method {method!r}; allowed: auto, scipy, wilson-hilferty")
    dof = float(_DOF[name](W))
    nc = W * rho * rho / (sigma_w * sigma_w) if _USES_RATE[name] else 0.0
    if method != "wilson-hilferty":
        try:
            from scipy import stats
        except ImportError:
            if method == "scipy":
                raise ValueError(
                    "method 'scipy' needs scipy, which does not import here; use method 'wilson-hilferty'"
                ) from None
        else:
            q = stats.ncx2.isf(pv, dof, nc) if nc > 0.0 else stats.chi2.isf(pv, dof)
            return float(q) / W
    return chi2_isf_approx(pv, dof, nc) / W


# --------------------------------------------------------------------------------------------------
# Scoring against the truth
# --------------------------------------------------------------------------------------------------
def _check_labels(x, what: str) -> np.ndarray:
    a = np.asarray(x)
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"{what} must be a 1-D sequence of booleans with n >= 1, got shape {a.shape}")
    if a.dtype != bool:
        if not np.issubdtype(a.dtype, np.number) or not np.all(np.isin(a, (0, 1))):
            raise ValueError(f"{what} must hold booleans (or 0/1), got dtype {a.dtype}")
        a = a.astype(bool)
    return a


def _ratio(num, den) -> float:
    return float(num) / float(den) if den else math.nan


def score(still_pred, still_true, dt) -> dict:
    """Score stillness decisions against the truth labels; "positive" means still.

    Parameters
    ----------
    still_pred : array_like of bool, shape (n,)
        Detector decisions (True = declared still).
    still_true : array_like of bool, shape (n,)
        True stillness labels.
    dt : float
        Sample interval, s.

    Returns
    -------
    dict
        ``precision`` = TP / (TP + FP) (of the samples declared still, the share truly still);
        ``recall`` = TP / (TP + FN) (of the truly still samples, the share declared still);
        ``f1`` = their harmonic mean; ``false_still_fraction`` = FP / (truly moving samples);
        ``n_transitions``: samples where the truth turns from moving to still (a disturbance has
        ended; a record that starts still has none at sample 0); ``latencies_s`` (array, s): for each
        transition, the time from it to the first sample declared still within that still run, NaN
        where the detector declares none before the run ends; ``n_missed``: how many are NaN;
        ``latency_mean_s``, ``latency_max_s``: mean and max over the detected transitions, s.
        Every ratio is NaN where its denominator is zero.
    """
    pred = _check_labels(still_pred, "still_pred")
    true = _check_labels(still_true, "still_true")
    if pred.shape != true.shape:
        raise ValueError(
            f"still_pred of shape {pred.shape} and still_true of shape {true.shape} must have the same length"
        )
    dt = _check_positive(dt, "dt", "s")
    tp = int(np.sum(pred & true))
    fp = int(np.sum(pred & ~true))
    fn = int(np.sum(~pred & true))
    precision, recall = _ratio(tp, tp + fp), _ratio(tp, tp + fn)
    f1 = 2.0 * precision * recall / (precision + recall) if precision + recall > 0 else math.nan
    starts = np.flatnonzero(true[1:] & ~true[:-1]) + 1
    # the end (exclusive) of each still run: the next moving sample, or the record end
    moving = np.flatnonzero(~true)
    ends = np.concatenate([moving, [true.size]])[np.searchsorted(moving, starts)]
    latencies = np.full(starts.size, np.nan)
    for j, (s, e) in enumerate(zip(starts, ends)):
        hit = np.flatnonzero(pred[s:e])
        if hit.size:
            latencies[j] = hit[0] * dt
    found = latencies[np.isfinite(latencies)]
    return {
        "precision": precision,
        "recall": recall,
        "f1": f1,
        "false_still_fraction": _ratio(fp, int(np.sum(~true))),
        "n_transitions": int(starts.size),
        "n_missed": int(starts.size - found.size),
        "latencies_s": latencies,
        "latency_mean_s": float(np.mean(found)) if found.size else math.nan,
        "latency_max_s": float(np.max(found)) if found.size else math.nan,
    }
