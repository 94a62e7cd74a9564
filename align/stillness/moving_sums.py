"""Blockwise moving sums over trailing windows: the numerical core of the stillness statistics.

Moving sums are taken blockwise: the record is cut into blocks of ``W`` samples aligned on the
absolute sample index, each window is the suffix of one block plus the prefix of the next, and
prefix and suffix sums are ``np.cumsum`` within a block, of deviations from a sample of that block.
Every window is therefore a sum of at most ``2W`` terms of the size of the signal's spread inside
it -- no running total over the whole record, so a quiet window after a violent one keeps its
precision -- and the result does not depend on how a record is chunked: streaming is bit-identical
to batch.  MV and ARE keep full float64 precision; MAG and SHOE form ``|a_j|``, whose rounding
(1e-15 g) is 1e-9 of a quiet window's spread at ``sigma_a = 1e-6`` m/s^2.

``lead`` is the absolute index, modulo ``W``, of the first sample passed: the block boundaries stay
where they are in the whole record, however it is chunked.

Time is the first axis; axes after it (before the vector axis of :func:`window_moments`) are a batch of
records of equal length, each summed as if alone (the sums are ``np.cumsum`` along time and elementwise
arithmetic, so every record's numbers are bit-identical to its own call's).
"""

from __future__ import annotations

import numpy as np


def sumsq(y: np.ndarray) -> np.ndarray:
    """Sum of squares over the last axis, in a fixed order (bit-reproducible)."""
    out = y[..., 0] * y[..., 0]
    for c in range(1, y.shape[-1]):
        out = out + y[..., c] * y[..., c]
    return out


def norm(x: np.ndarray) -> np.ndarray:
    return np.sqrt(sumsq(x))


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


def _col(v: np.ndarray, ndim: int) -> np.ndarray:
    """The per-window ``v`` (K,) shaped to broadcast against an array of ``ndim`` axes, windows first."""
    return v.reshape((-1,) + (1,) * (ndim - 1))


def _window_index(m: int, W: int, lead: int):
    """Padded indices of the window ends and starts with a full window, and the split counts."""
    end = np.arange(lead + W - 1, lead + m)
    start = end - W + 1
    n_b = end % W + 1  # samples of the window in the block of its last sample
    return end, start, n_b, W - n_b


def window_sum(q: np.ndarray, W: int, lead: int) -> np.ndarray:
    """Moving sum of a non-negative per-sample quantity q (m, ...) over every full trailing window."""
    end, start, n_b, n_a = _window_index(q.shape[0], W, lead)
    b = _blocks(q, W, lead)
    P, S = _prefix(b), _suffix(b)
    return P[end] + np.where(_col(n_a > 0, q.ndim), S[start], 0.0)


def window_moments(x: np.ndarray, W: int, lead: int):
    """Mean (K, ..., d) and sum of squared deviations from it (K, ...) of x (m, ..., d) over every full window.

    The prefix part of a window is summed as deviations from the first sample of its block, the
    suffix part as deviations from the last sample of its block (both inside the window), and the
    two parts are merged with the pairwise update of Chan, Golub and LeVeque (1979).
    """
    end, start, n_b, n_a = _window_index(x.shape[0], W, lead)
    b = _blocks(x, W, lead)
    first = np.repeat(b[:, :1], W, axis=1)
    last = np.repeat(b[:, -1:], W, axis=1)
    yf, yl = b - first, b - last
    P1, P2 = _prefix(yf), _prefix(sumsq(yf))
    S1, S2 = _suffix(yl), _suffix(sumsq(yl))
    first = first.reshape((-1,) + x.shape[1:])
    last = last.reshape((-1,) + x.shape[1:])
    v, s = x.ndim, x.ndim - 1  # axes of the vector and the scalar quantities
    nb_ = n_b.astype(float)
    na_ = np.maximum(n_a, 1).astype(float)
    dev_b = P1[end] / _col(nb_, v)  # part means, less their references
    dev_a = S1[start] / _col(na_, v)
    m2_b = P2[end] - sumsq(P1[end]) / _col(nb_, s)
    m2_a = S2[start] - sumsq(S1[start]) / _col(na_, s)
    # the difference of the part means without forming either: adding a mean to its reference
    # would round it to the ulp of |f| (2e-15 m/s^2), 1e-8 of a quiet window's spread
    delta = (first[end] - last[start]) + (dev_b - dev_a)
    two = n_a > 0
    mean = np.where(_col(two, v), (last[start] + dev_a) + delta * _col(nb_ / W, v), first[end] + dev_b)
    m2 = np.where(_col(two, s), m2_a + m2_b + sumsq(delta) * _col(n_a * nb_ / W, s), m2_b)
    return mean, np.maximum(m2, 0.0)
