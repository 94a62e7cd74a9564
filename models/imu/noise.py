"""The noise processes of the IMU error model: Gauss-Markov terms, the flicker approximation built
from them, and the first-order recursion that runs them.

Pure numpy.  ``u`` is the unit of the sensor (rad/s for gyros, m/s^2 for accelerometers).

Bias instability (why a sum of Gauss-Markov processes)
------------------------------------------------------
Datasheets quote bias instability ``B`` as the flat floor of the Allan deviation, ``0.664 B``: the
signature of flicker (1/f) rate noise, ``S(f) = B^2 / (2 pi f)`` (IEEE Std 952).  Flicker noise has no
finite-state exact form, so it is approximated by the sum of ``FLICKER_TERMS`` (9) independent
first-order Gauss-Markov processes of *equal* variance whose correlation times are log-spaced,
``FLICKER_TERMS_PER_DECADE`` (2) per decade over ``FLICKER_DECADES`` (4) decades ending at
``bias_corr_time_s``: equal-variance Lorentzians with log-uniform corners add up to a 1/f spectrum
between the corners (:func:`flicker_terms`).  The common variance is calibrated once, on first use,
from the closed-form Allan variance of a Gauss-Markov process (:func:`gauss_markov_avar`), so that the
Allan deviation of the sum peaks at exactly ``0.664 B``; it stays within 2 % below that from ``1.6e-3``
to ``0.19 bias_corr_time_s`` (within 5 % from ``7e-4`` to ``0.44``) and falls off as ``tau^-1/2``
beyond, like white noise, unless the rate random walk takes over.

Each term is discretised exactly and starts in its stationary distribution:
``x_{k+1} = exp(-dt/tc) x_k + sigma sqrt(1 - exp(-2 dt/tc)) n_k``.  What a step reports is the
*mean* of the term over the step (an IMU integrates), drawn jointly with the state
(:class:`GaussMarkovStep`), so that summed increments are the exact integrals of the continuous
process and no statistic depends on ``dt``, even for correlation times shorter than ``dt``; for
``tc > 1000 dt`` the point value is used (it differs from the mean by a variance fraction below 3e-4).
Cost: 9 first-order recursions per axis and step, vectorised (:class:`Ar1Filter`).
"""

from __future__ import annotations

import functools

import numpy as np

from ins_testbed.models.units import FLICKER_FLOOR

#: Flicker (bias instability) approximation: decades spanned by the correlation times below
#: ``bias_corr_time_s``, terms per decade, and the resulting number of Gauss-Markov terms.
FLICKER_DECADES = 4
FLICKER_TERMS_PER_DECADE = 2
FLICKER_TERMS = FLICKER_DECADES * FLICKER_TERMS_PER_DECADE + 1


def gauss_markov_avar(taus, var, tc):
    """Allan variance of a stationary first-order Gauss-Markov process, u^2.

    ``AVAR(tau) = var (tc/tau)^2 (2 tau/tc - 3 + 4 exp(-tau/tc) - exp(-2 tau/tc))``, evaluated by its
    series for ``tau << tc`` where the closed form cancels.

    Parameters
    ----------
    taus : array_like
        Averaging times, s.
    var : float
        Stationary variance, u^2.
    tc : float
        Correlation time, s.
    """
    r = np.asarray(taus, dtype=float) / tc
    small = r < 1e-2
    rs = np.where(small, r, 0.0)
    rb = np.where(small, 1.0, r)
    series = rs**3 * (2.0 / 3.0 - rs * (0.5 - rs * (7.0 / 30.0 - rs / 12.0)))
    closed = 2.0 * rb - 3.0 + 4.0 * np.exp(-rb) - np.exp(-2.0 * rb)
    return var * np.where(small, series, closed) / r**2


def flicker_terms(bias_instability: float, bias_corr_time_s: float):
    """Correlation times (s, shortest first) and common variance (u^2) of the Gauss-Markov terms that
    approximate flicker noise of bias instability ``B = bias_instability`` (u); none if ``B <= 0``."""
    if bias_instability <= 0:
        return np.zeros(0), 0.0
    tc = bias_corr_time_s * 10.0 ** (-np.arange(FLICKER_TERMS) / FLICKER_TERMS_PER_DECADE)
    return tc[::-1].copy(), (bias_instability / _flicker_gain()) ** 2


# Cached rather than computed at import: importing the package does no numerical work.
@functools.cache
def _flicker_gain() -> float:
    """B / sigma_term that puts the peak of the flicker model's Allan deviation at 0.664 B."""
    tcs = 10.0 ** (-np.arange(FLICKER_TERMS) / FLICKER_TERMS_PER_DECADE)
    taus = np.logspace(-FLICKER_DECADES - 1, 1, 3001)
    adev = np.sqrt(sum(gauss_markov_avar(taus, 1.0, tc) for tc in tcs))
    return float(adev.max() / FLICKER_FLOOR)


#: Longest block of the closed-form recursion, shortest block worth it, and the largest exponent
#: ``|k log a|`` a block may reach (it bounds the rounding error of ``a^k`` and ``a^-k`` to ~64 ulp).
_AR1_BLOCK = 4096
_AR1_MIN_BLOCK = 256
_AR1_MAX_EXP = 64.0


class Ar1Filter:
    """First-order recursion ``x_k = a x_{k-1} + u_k`` along axis 0, vectorised, exact to rounding.

    Slowly decaying channels use the closed form ``x_k = a^k (x_{-1} + sum_j a^-j u_j)`` (cumulative
    sums) in blocks short enough that ``|k log a| <= 64`` (no overflow, and the rounding error stays
    within ~1e-14 of ``x``); fast channels (``a < exp(-1/4)``) use a doubling (Hillis-Steele) scan that
    stops once ``a^s`` is below 1e-20.  The power tables are computed once, here.

    Parameters
    ----------
    a : array_like, shape (c,)
        Coefficients in [0, 1].
    """

    def __init__(self, a):
        self.a = np.asarray(a, dtype=float)
        with np.errstate(divide="ignore"):
            la = np.log(self.a)  # <= 0, -inf for a == 0
        self.slow = -la * _AR1_MIN_BLOCK <= _AR1_MAX_EXP
        ls = la[self.slow]
        worst = float(np.max(-ls)) if ls.size else 0.0
        self.block = int(min(_AR1_BLOCK, _AR1_MAX_EXP / worst)) if worst > 0 else _AR1_BLOCK
        kk = np.arange(1, self.block + 1)[:, None] * ls  # k log a, in [-64, 0]
        self._up, self._down = np.exp(-kk), np.exp(kk)
        fast_la = la[~self.slow]
        # carry-in of the fast channels decays as a^(k+1): tabulate it until it underflows
        k_carry = int(np.ceil(745.0 / float(np.min(-fast_la)))) if fast_la.size and np.isfinite(np.min(-fast_la)) else 0
        with np.errstate(under="ignore"):
            self._carry = np.exp(np.arange(1, k_carry + 1)[:, None] * fast_la)

    def __call__(self, u, x0):
        """Run the recursion.

        Parameters
        ----------
        u : ndarray, shape (n, c)
            Inputs.
        x0 : ndarray, shape (c,)
            State before the first sample.

        Returns
        -------
        ndarray, shape (n, c)
            ``x_0 .. x_{n-1}``; the last row is the state to carry to the next call.
        """
        u = np.asarray(u, dtype=float)
        x0 = np.asarray(x0, dtype=float)
        n = u.shape[0]
        x = np.empty_like(u)
        if n == 0:
            return x
        slow = self.slow
        if slow.any():
            every = bool(slow.all())
            us = u if every else u[:, slow]
            xs = x if every else np.empty_like(us)  # written in place when every channel is slow
            prev = x0[slow]
            buf = np.empty((min(n, self.block), us.shape[1]))
            for start in range(0, n, self.block):
                blk = us[start : start + self.block]
                m = blk.shape[0]
                b = buf[:m]
                np.multiply(self._up[:m], blk, out=b)
                np.cumsum(b, axis=0, out=b)
                b += prev
                np.multiply(self._down[:m], b, out=xs[start : start + m])
                prev = xs[start + m - 1]
            if not every:
                x[:, slow] = xs
        fast = ~slow
        if fast.any():
            af = self.a[fast]
            xf = u[:, fast].copy()
            p, s = af.copy(), 1
            while s < n and p.max() > 1e-20:
                xf[s:] += p * xf[:-s]  # the right side is evaluated before the in-place add
                p, s = p * p, 2 * s
            k = min(n, self._carry.shape[0])
            xf[:k] += self._carry[:k] * x0[fast]
            x[:, fast] = xf
        return x


#: Gauss-Markov terms with ``dt / tc`` above this are output as exact step means; below it the
#: point value differs from the step mean by a variance fraction under ``dt / (3 tc)`` = 3e-4.
_GM_MEAN_ABOVE = 1e-3


class GaussMarkovStep:
    """Exact discretisation of stationary first-order Gauss-Markov processes, read as step means.

    State ``x_k = a x_{k-1} + e1``, output ``y_k = (1/dt) int x dt = beta x_{k-1} + e2`` over step k,
    with ``a = exp(-r)``, ``r = dt / tc``, ``beta = (1 - a) / r`` and ``(e1, e2)`` jointly Gaussian:
    ``var e1 = q (1 - a^2)``, ``cov = q (1 - a)^2 / r``, ``var e2 = 2 q (r - 2 (1 - a) + (1 - a^2) / 2) / r^2``.
    Integrated over any number of steps this is the continuous process' integral, whatever ``dt``.
    For ``r <= 1e-3`` the point value ``x_k`` is output instead (one normal deviate instead of two).
    """

    def __init__(self, tc, var, dt):
        tc, var = np.asarray(tc, dtype=float), np.asarray(var, dtype=float)
        self.size = tc.size
        r = dt / tc if tc.size else np.zeros(0)
        om_a = -np.expm1(-r)  # 1 - a
        om_a2 = -np.expm1(-2.0 * r)  # 1 - a^2
        self.filter = Ar1Filter(np.exp(-r))
        self.s1 = np.sqrt(var * om_a2)
        self.mean = r > _GM_MEAN_ABOVE
        self._mean_idx = np.flatnonzero(self.mean)
        rm, vm, om, om2 = r[self.mean], var[self.mean], om_a[self.mean], om_a2[self.mean]
        bracket = np.where(
            rm < 1e-2,
            rm**3 * (1.0 / 3.0 - rm * (0.25 - rm * (7.0 / 60.0 - rm / 24.0))),
            rm - 2.0 * om + 0.5 * om2,
        )
        var2 = 2.0 * vm * bracket / rm**2
        cov = vm * om**2 / rm
        self.beta = om / rm
        s1m = self.s1[self.mean]
        # a variance that underflows to 0 (a bias instability of 1e-300) is no process: 0, not 0 / 0
        self.c21 = np.divide(cov, s1m, out=np.zeros_like(cov), where=s1m > 0)
        self.s2 = np.sqrt(np.clip(var2 - self.c21**2, 0.0, None))

    def __call__(self, rng, n, x_prev):
        """``(y, x_last)``: outputs (n, size) and the state after the last step."""
        mi = self._mean_idx
        k = mi.size
        z = rng.standard_normal((n, self.size + k))
        z1 = z[:, : self.size]
        x = self.filter(self.s1 * z1, x_prev)
        if not n:
            return x, x_prev
        y = x.copy()
        if k:
            before = np.empty((n, k))
            before[0] = x_prev[mi]
            before[1:] = x[:-1, mi]
            y[:, mi] = self.beta * before + self.c21 * z1[:, mi] + self.s2 * z[:, self.size :]
        return y, x[-1].copy()
