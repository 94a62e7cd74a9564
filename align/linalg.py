"""Small dense linear algebra shared by the sway alignments (:mod:`align.inertial`, :mod:`align.fine`):
cross-product matrices, the rotation of a rotation vector, a 3x3 inverse and the matrix exponential,
in float64 and pure numpy.  Rotation vectors are in rad; the frames are those of the caller.
"""

from __future__ import annotations

import math

import numpy as np


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices (..., 3, 3) of vectors (..., 3): ``[v x] w = v x w``."""
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2)


def rodrigues(phi: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a rotation vector phi (3,), rad: ``I + sin(a)/a K + (1 - cos a)/a^2 K^2``."""
    x, y, z = phi.tolist()
    a2 = x * x + y * y + z * z
    if a2 < 1e-12:  # series: error below 1e-25
        s, c = 1.0 - a2 / 6.0, 0.5 - a2 / 24.0
    else:
        a = math.sqrt(a2)
        s, c = math.sin(a) / a, 2.0 * math.sin(0.5 * a) ** 2 / a2
    # I + s K + c K^2 with K^2 = phi phi^T - a2 I
    return np.array(
        [
            [1.0 + c * (x * x - a2), c * x * y - s * z, c * x * z + s * y],
            [c * x * y + s * z, 1.0 + c * (y * y - a2), c * y * z - s * x],
            [c * x * z - s * y, c * y * z + s * x, 1.0 + c * (z * z - a2)],
        ]
    )


def inv3(m: np.ndarray) -> np.ndarray:
    """Inverse of a 3x3 matrix by cofactors, in floats (no LAPACK call per filter cycle)."""
    (a, b, c), (d, e, f), (g, h, i) = m.tolist()
    c00, c10, c20 = e * i - f * h, f * g - d * i, d * h - e * g
    r = 1.0 / (a * c00 + b * c10 + c * c20)
    return np.array(
        [
            [c00 * r, (c * h - b * i) * r, (b * f - c * e) * r],
            [c10 * r, (a * i - c * g) * r, (c * d - a * f) * r],
            [c20 * r, (b * g - a * h) * r, (a * e - b * d) * r],
        ]
    )


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a degree-12 Taylor sum (pure numpy).

    The scaled matrix has norm <= 1/4, where the truncation error is below 4^-13 / 13! = 2e-18.
    """
    norm = np.max(np.sum(np.abs(a), axis=1))
    s = max(0, int(np.ceil(np.log2(norm / 0.25)))) if norm > 0 else 0
    b = a / 2.0**s
    out = np.eye(a.shape[0])
    term = np.eye(a.shape[0])
    for k in range(1, 13):
        term = term @ b / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out
