"""Strapdown integration in the frozen body frame b0: coning and sculling, the chunk-invariant quaternion scan.

The shared numerical core of inertial-frame alignment (:mod:`align.inertial`) and Kalman fine alignment
(:mod:`align.fine`).  Frames (see :mod:`models.frames` for ENU and ``dcm_nb``):

* ``b``: the IMU frame; ``b0``: the IMU frame frozen (in inertial space) at the first sample's start, t = 0.
* ``n``: local ENU, fixed to the Earth; ``i0``: the inertial frame that coincides with ``n`` at t = 0.
  ``C_n^i0(t) = Rot(e_p, Omega t)``, a turn about the polar axis ``e_p = (0, cos lat, sin lat)``
  (in i0 coordinates, the same as ENU at t = 0) at the Earth rate.

Attitude ``C_b^b0(t)``
    Gyro increments ``dtheta_k`` (rad, the integral of the inertial rate ``w_ib^b`` over sample k)
    become rotation vectors with the two-sample (one-plus-previous) coning correction
    ``phi_k = dtheta_k + (1/12) dtheta_{k-1} x dtheta_k`` (Savage, "Strapdown inertial navigation
    integration algorithm design, part 1", JGCD 21(1), 1998, eq. 37; PSINS ``cnscl``), then unit
    quaternions ``r_k``, and ``q_k = r_1 r_2 ... r_k`` (scalar first, as in :mod:`models.frames`;
    ``q_k`` rotates b-vectors into b0).  The Earth rate is in the gyro data, so ``C_b^b0`` turns with the
    Earth as well as with the sway.
Velocity ``v^b0(t)`` and position ``p^b0(t)``
    ``dv_k`` (m/s, the integral of the specific force) gets the rotation and sculling corrections
    ``dv'_k = dv_k + (1/2) dtheta_k x dv_k + (1/12) (dtheta_{k-1} x dv_k + dv_{k-1} x dtheta_k)``
    (Savage 1998, eqs. 53-56, one-plus-previous form), is resolved in b0 with ``q_{k-1}`` and summed:
    ``v_k = v_{k-1} + q_{k-1} dv'_k``; ``p_k = p_{k-1} + (v_{k-1} + v_k) dt / 2`` (Wu and Pan,
    "Velocity/position integration formula, part I", IEEE TAES 49(2), 2013, whose position form
    integrates the velocity loci once more).

Vectorised and chunk-invariant
    The products ``q_k`` are formed in blocks of :data:`BLOCK` samples aligned on the absolute sample
    index: inside a block by a Hillis-Steele scan (log2(BLOCK) vectorised quaternion products: sample
    j of a block only combines samples 0..j of it, in an order that depends on j alone), across blocks
    by one product (then normalised) per block.  ``v`` and ``p`` are sequential cumulative sums
    (``np.cumsum`` adds left to right).  Any chunking of a record therefore gives bit-identical numbers
    (:class:`StrapdownB0` buffers the current block's rotations).

The loci of the Earth in i0 that the alignment fits to ``v^b0`` and ``p^b0`` are in :mod:`align.loci`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ins_testbed.align._inputs import as_vectors
from ins_testbed.align.loci import (
    EAST,
    OBSERVATIONS,
    UP,
    dcm_n_i0,
    loci_basis,
    loci_i0,
    loci_i0_dlat,
    polar_axis_n,
)
from ins_testbed.align.quaternions import quat_from_rotvec, quat_mul, quat_rotate, quat_to_rotvec, rotvec_to_dcm
from ins_testbed.align.sway_result import SwayAlignment, check_method_latitude

# The quaternion helpers, the Earth's loci in i0 and the sway methods' result live in their own modules
# (align.quaternions, align.loci, align.sway_result); they stay importable from here.
__all__ = [
    "BLOCK",
    "EAST",
    "MAX_DT",
    "OBSERVATIONS",
    "SUBCHUNK",
    "UP",
    "StrapdownB0",
    "StrapdownSteps",
    "SwayAlignment",
    "check_dt",
    "check_increments",
    "check_method_latitude",
    "coning_sculling",
    "dcm_n_i0",
    "loci_basis",
    "loci_i0",
    "loci_i0_dlat",
    "polar_axis_n",
    "quat_from_rotvec",
    "quat_mul",
    "quat_rotate",
    "quat_to_rotvec",
    "rotvec_to_dcm",
]

#: Samples per block of the quaternion scan (a power of two): the unit of chunk invariance.
BLOCK = 256
#: Samples processed at once inside a batch (a multiple of BLOCK): bounds the memory of long records.
SUBCHUNK = 1 << 16
#: Largest time step accepted, s (1 Hz is already too slow for coning and sculling corrections to hold).
MAX_DT = 1.0


# --------------------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------------------
def check_dt(dt) -> float:
    """The sample interval ``dt`` (s) as a float in (0, :data:`MAX_DT`]; ``ValueError`` naming it otherwise."""
    try:
        value = float(dt)
    except (TypeError, ValueError):
        raise ValueError(f"dt = {dt!r} must be a number of seconds") from None
    if not np.isfinite(value) or value <= 0 or value > MAX_DT:
        raise ValueError(f"dt = {dt!r} s must be finite, > 0 and <= {MAX_DT:g} s (one increment per sample)")
    return value


def check_increments(dtheta_b, dvel_b, *, allow_empty: bool = False):
    """Gyro and accelerometer increments as float arrays (n, 3), finite, paired sample by sample.

    Parameters
    ----------
    dtheta_b : array_like, shape (n, 3)
        Delta angles, IMU frame, rad.
    dvel_b : array_like, shape (n, 3)
        Delta velocities (integrated specific force), IMU frame, m/s.
    allow_empty : bool
        Accept n = 0 (a streaming chunk may be empty).
    """
    arrays = []
    for x, name, unit in ((dtheta_b, "dtheta_b", "rad"), (dvel_b, "dvel_b", "m/s")):
        a = np.asarray(x, dtype=float)
        if allow_empty and a.shape == (0, 3):
            arrays.append(a.reshape(0, 3))
            continue
        if a.ndim != 2:
            raise ValueError(f"{name} must have shape (n, 3), one row per sample, got shape {a.shape}")
        arrays.append(as_vectors(a, name, unit))
    th, dv = arrays
    if th.shape != dv.shape:
        raise ValueError(f"dtheta_b of shape {th.shape} and dvel_b of shape {dv.shape} must pair sample by sample")
    return th, dv


# --------------------------------------------------------------------------------------------------
# Quaternions, component-first for the hot path (the (..., 4) forms are in align.quaternions)
# --------------------------------------------------------------------------------------------------
# Component-first forms for the hot path: arrays (4, ...) or (3, ...) whose rows are contiguous.
#: Signs and factor indices of the Hamilton product: row k of ``a b`` is sum_j sign * a[i] * b[j].
_QMUL = (
    ((1, 0, 0), (-1, 1, 1), (-1, 2, 2), (-1, 3, 3)),
    ((1, 0, 1), (1, 1, 0), (1, 2, 3), (-1, 3, 2)),
    ((1, 0, 2), (-1, 1, 3), (1, 2, 0), (1, 3, 1)),
    ((1, 0, 3), (1, 1, 2), (-1, 2, 1), (1, 3, 0)),
)


#: The same table as arrays (4 terms, 4 rows): ``b``'s factor indices (``a``'s is the term's) and the signs of
#: terms 1..3.
_QMUL_J = np.array([[t[2] for t in row] for row in _QMUL]).T
_QMUL_S = np.array([[t[0] for t in row[1:]] for row in _QMUL], dtype=float).T


def _qmul_cf(a, b):
    """Hamilton product of component-first quaternions (4, ...), broadcasting over the trailing axes.

    Row k of ``a b`` is ``sum_i a[i] s_ki b[j_ki]`` (:data:`_QMUL`), added term by term in the table's order: ``b``
    gathered and signed once, (4 terms, 4 rows, ...), then each term ``a[i]`` times its rows (``x - y`` is
    ``x + (-y)`` and ``a (-b)`` is ``-(a b)`` in IEEE arithmetic, so the bits are those of the written-out sums
    of :func:`align.quaternions.quat_mul`)."""
    if a.ndim != b.ndim:  # the fewer trailing axes of the two padded with 1s after the component axis
        a, b = (x.reshape(4, *(1,) * (max(a.ndim, b.ndim) - x.ndim), *x.shape[1:]) for x in (a, b))
    tail = (1,) * (a.ndim - 1)
    rb = b[_QMUL_J]  # (4 terms, 4 rows, ...)
    rb[1:] *= _QMUL_S.reshape(3, 4, *tail)
    out = a[0, None] * rb[0]
    for i in (1, 2, 3):
        out += a[i, None] * rb[i]
    return out


#: Row orders of a cross product written out: (a x b)_i = a_(i+1) b_(i+2) - a_(i+2) b_(i+1).
_YZX, _ZXY = np.array([1, 2, 0]), np.array([2, 0, 1])


def _cross_cf(a, b):
    """Cross product of component-first vectors (3, ...): row i is ``a[i+1] b[i+2] - a[i+2] b[i+1]``."""
    return a[_YZX] * b[_ZXY] - a[_ZXY] * b[_YZX]


def _block_starts(q0: np.ndarray, ends: np.ndarray) -> list:
    """The attitudes at the start of each block and after the last: ``q0`` (4,), then each one times the next
    block's inclusive product ``ends`` (nb, 4), normalised.  A recurrence (each start needs the one before), so
    in Python floats: the operations of :func:`align.quaternions.quat_mul` in its order, and of
    ``s / np.sqrt(np.sum(s * s))`` (numpy adds four squares left to right), bit for bit, without an array per block."""
    w, x, y, z = q0.tolist()
    out = [[w, x, y, z]]
    for e0, e1, e2, e3 in ends.tolist():
        s0 = w * e0 - x * e1 - y * e2 - z * e3
        s1 = w * e1 + x * e0 + y * e3 - z * e2
        s2 = w * e2 - x * e3 + y * e0 + z * e1
        s3 = w * e3 + x * e2 - y * e1 + z * e0
        norm = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2 + s3 * s3)
        w, x, y, z = s0 / norm, s1 / norm, s2 / norm, s3 / norm
        out.append([w, x, y, z])
    return out


def _block_scan(r: np.ndarray) -> np.ndarray:
    """Inclusive prefix products inside blocks of :data:`BLOCK` of component-first quaternions r (4, m).

    m is a multiple of BLOCK.  Hillis-Steele: after the step of span d, column j holds the product of
    columns max(0, j - 2d + 1)..j of its block.
    """
    y = r.reshape(4, -1, BLOCK).copy()
    d = 1
    while d < BLOCK:
        y[:, :, d:] = _qmul_cf(y[:, :, :-d], y[:, :, d:])
        d *= 2
    return y.reshape(4, -1)


# --------------------------------------------------------------------------------------------------
# Coning and sculling
# --------------------------------------------------------------------------------------------------
def coning_sculling(dtheta: np.ndarray, dvel: np.ndarray, prev_dtheta: np.ndarray, prev_dvel: np.ndarray):
    """Rotation vectors and corrected velocity increments of samples, one-plus-previous form.

    ``dtheta``, ``dvel``: component-first (3, m), rad and m/s; ``prev_*`` (3,) are the increments of
    the sample before the first (zero before a record's first sample).  Returns ``phi`` (3, m), rad,
    and ``dv'`` (3, m), m/s, in the IMU frame at each sample's start (formulas in the module docstring).
    """
    th0 = np.concatenate([prev_dtheta[:, None], dtheta[:, :-1]], axis=1)
    dv0 = np.concatenate([prev_dvel[:, None], dvel[:, :-1]], axis=1)
    phi = dtheta + _cross_cf(th0, dtheta) / 12.0
    dvc = dvel + 0.5 * _cross_cf(dtheta, dvel) + (_cross_cf(th0, dvel) + _cross_cf(dv0, dtheta)) / 12.0
    return phi, dvc


@dataclass(frozen=True)
class StrapdownSteps:
    """The b0 strapdown solution after each sample of a chunk (m samples).

    Attributes
    ----------
    index : ndarray of int, shape (m,)
        Absolute sample count after each sample (1 for a record's first sample).
    q : ndarray, shape (m, 4)
        ``C_b^b0`` at each sample's end, unit quaternion (scalar first; norm 1 to 1e-13).
    dv_b0 : ndarray, shape (m, 3)
        Corrected velocity increment of each sample resolved in b0, m/s.
    v_b0 : ndarray, shape (m, 3)
        Integrated specific force in b0 at each sample's end, m/s.
    p_b0 : ndarray, shape (m, 3)
        Integral of ``v_b0``, m (trapezoidal).
    """

    index: np.ndarray
    q: np.ndarray
    dv_b0: np.ndarray
    v_b0: np.ndarray
    p_b0: np.ndarray


class StrapdownB0:
    """Streaming strapdown integrator in the frozen body frame b0 (formulas in the module docstring).

    Feed increments chunk by chunk with :meth:`update`; any chunking gives bit-identical results.

    Parameters
    ----------
    dt : float
        Sample interval, s.

    Attributes
    ----------
    n : int
        Samples integrated so far.
    q : ndarray, shape (4,)
        ``C_b^b0`` after the last sample.
    v, p : ndarray, shape (3,)
        ``v^b0`` (m/s) and ``p^b0`` (m) after the last sample.
    """

    def __init__(self, dt):
        self.dt = check_dt(dt)
        self.reset()

    def reset(self) -> None:
        """Forget every sample: the next one starts a new record (b0 = its IMU frame)."""
        self.n = 0
        self._q_block = np.array([1.0, 0.0, 0.0, 0.0])  # C_b^b0 at the start of the current block
        self._pending = np.empty((4, 0))  # rotations r_k of the current block so far (component-first)
        self._prev = np.zeros((2, 3))  # dtheta, dvel of the last sample
        self.q = self._q_block.copy()
        self.v = np.zeros(3)
        self.p = np.zeros(3)

    def update(self, dtheta_b, dvel_b) -> StrapdownSteps:
        """Integrate the next samples (m, 3) each of delta angles (rad) and delta velocities (m/s)."""
        th, dv = check_increments(dtheta_b, dvel_b, allow_empty=True)
        parts = [self._chunk(th[s : s + SUBCHUNK], dv[s : s + SUBCHUNK]) for s in range(0, th.shape[0], SUBCHUNK)]
        if not parts:
            e3, e4 = np.empty((0, 3)), np.empty((0, 4))
            return StrapdownSteps(np.empty(0, dtype=int), e4, e3, e3, e3)
        return StrapdownSteps(*(np.concatenate([getattr(p, f) for p in parts]) for f in StrapdownSteps.__annotations__))

    def _chunk(self, th: np.ndarray, dv: np.ndarray) -> StrapdownSteps:
        m = th.shape[0]
        phi, dvc = coning_sculling(th.T, dv.T, self._prev[0], self._prev[1])
        lead = self._pending.shape[1]  # = n mod BLOCK: the columns start at a block boundary
        cols = lead + m
        nb = -(-cols // BLOCK)
        r = np.zeros((4, nb * BLOCK))
        r[0] = 1.0
        r[:, :lead] = self._pending
        r[:, lead:cols] = quat_from_rotvec(phi.T).T
        pre = _block_scan(r)
        starts = np.array(_block_starts(self._q_block, pre[:, BLOCK - 1 :: BLOCK].T))
        after = _qmul_cf(starts[:nb].T[:, :, None], pre.reshape(4, nb, BLOCK)).reshape(4, -1)
        before = np.concatenate([starts[:1].T, after[:, :-1]], axis=1)
        before[:, ::BLOCK] = starts[:nb].T  # each block starts from its normalised start
        q_new = after[:, lead:cols]
        qb = before[:, lead:cols]
        t = 2.0 * _cross_cf(qb[1:], dvc)  # dv' resolved in b0 by q_{k-1}: v + w t + r x t
        dv_b0 = (dvc + qb[0] * t + _cross_cf(qb[1:], t)).T
        v = np.cumsum(np.concatenate([self.v[None], dv_b0]), axis=0)
        p = np.cumsum(np.concatenate([self.p[None], (v[:-1] + v[1:]) * (0.5 * self.dt)]), axis=0)
        full = cols // BLOCK
        self._q_block = starts[full].copy()
        self._pending = r[:, full * BLOCK : cols].copy()
        self._prev = np.stack([th[-1], dv[-1]])
        index = np.arange(self.n + 1, self.n + m + 1)
        self.n += m
        q_new = np.ascontiguousarray(q_new.T)
        self.q, self.v, self.p = q_new[-1].copy(), v[-1].copy(), p[-1].copy()
        return StrapdownSteps(index, q_new, dv_b0, v[1:], p[1:])
