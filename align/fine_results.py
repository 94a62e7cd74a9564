"""Results of Kalman fine alignment (:mod:`align.fine`): :class:`KalmanAlignment`, the estimate at the last
update, and :class:`KalmanHistory`, the filter after every update.

Times in s from the first sample's start; Euler angles and their sigmas in rad (conventions of
:mod:`ins_testbed.models.frames`); the misalignment ``phi_n`` in rad, ENU (PSINS convention, see
:mod:`align.errors`); biases in the IMU frame, rad/s and m/s^2; velocity in ENU, m/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ins_testbed.align.errors import misalignment_to_euler_error
from ins_testbed.align.sway_result import SwayAlignment
from ins_testbed.models.frames import euler_from_dcm


@dataclass(frozen=True)
class KalmanHistory:
    """The filter after every update (m updates).

    Attributes
    ----------
    time : ndarray (m,)
        Epoch of each update, s from the first sample's start.
    azimuth, pitch, roll : ndarray (m,)
        Euler angles of the IMU frame, rad.
    sigma_azimuth, sigma_pitch, sigma_roll : ndarray (m,)
        Their predicted 1-sigma, rad.
    phi_cov : ndarray (m, 3, 3)
        Covariance of the misalignment phi_n, rad^2.
    gyro_bias_b, accel_bias_b : ndarray (m, 3)
        Bias estimates, IMU frame, rad/s and m/s^2.
    state_sigma : ndarray (m, 12)
        1-sigma of the 12 states (phi rad, dv m/s, eps rad/s, nabla m/s^2).
    """

    time: np.ndarray
    azimuth: np.ndarray
    pitch: np.ndarray
    roll: np.ndarray
    sigma_azimuth: np.ndarray
    sigma_pitch: np.ndarray
    sigma_roll: np.ndarray
    phi_cov: np.ndarray
    gyro_bias_b: np.ndarray
    accel_bias_b: np.ndarray
    state_sigma: np.ndarray


@dataclass(frozen=True)
class KalmanAlignment(SwayAlignment):
    """Result of :func:`kf_align` and :meth:`KfAligner.estimate` (method ``"kf"``), at the last update.

    Besides the fields of :class:`align.sway_result.SwayAlignment` (``latitude`` is the given one, its
    sigma 0; ``bias_error`` is None: the filter estimates the biases):

    Attributes
    ----------
    gyro_bias_b, accel_bias_b : ndarray (3,)
        Estimated biases, IMU frame, rad/s and m/s^2.
    gyro_bias_sigma_b, accel_bias_sigma_b : ndarray (3,)
        Their 1-sigma.
    velocity_n : ndarray (3,)
        Computed ENU velocity after the update, m/s.
    history : KalmanHistory
        The filter after every update.
    """

    gyro_bias_b: np.ndarray
    accel_bias_b: np.ndarray
    gyro_bias_sigma_b: np.ndarray
    accel_bias_sigma_b: np.ndarray
    velocity_n: np.ndarray
    history: KalmanHistory


#: Updates gathered before :class:`KalmanUpdates` packs them into rows (1.9 kB each until then: 2 MB).
UPDATE_BLOCK = 1024
#: Updates whose history :func:`kalman_result` forms at once (its temporaries, some 1 kB an update, bounded).
RESULT_BLOCK = 2048
#: Columns of an update's row in :class:`KalmanUpdates`: epoch, X (9), P's phi block (9), P's diagonal (12),
#: bias states (6).
_T, _X, _PPHI, _PDIAG, _BIAS, _WIDTH = 0, slice(1, 10), slice(10, 19), slice(19, 31), slice(31, 37), 37


class KalmanUpdates:
    """A filter's updates as :func:`kalman_result` forms its result of them, packed in rows.

    Of each update (:meth:`append`) it keeps what the result and its :class:`KalmanHistory` are made of:
    the epoch (s), ``X = C_b0^i0``, the misalignment block and the diagonal of the covariance, and the
    bias states, 37 numbers (296 bytes), with the last update's ENU velocity (m/s); not the 12 x 12
    covariance and the state (1.9 kB an update), so that a filter with its every update kept grows by
    0.3 kB a second of 1 s updates.  The updates are gathered as given and packed by
    :data:`UPDATE_BLOCK` at a time (whole arrays, no per-update array work).  ``keep_all`` False keeps the
    last update only.  The numbers are copies of the filter's, so the result is the same, bit for bit,
    as one formed of the whole covariances.
    """

    def __init__(self, keep_all: bool = True):
        self.keep_all = bool(keep_all)
        self._rows: list = []  # packed blocks of rows, (j, 37) each
        self._packed = 0  # updates in self._rows
        self._pending: list = []  # (t, X, P, x, v) not yet packed
        self._velocity_n = np.zeros(3)  # ENU velocity after the last packed update, m/s

    def __len__(self) -> int:
        return self._packed + len(self._pending)

    def append(self, t: float, x_att: np.ndarray, p: np.ndarray, x: np.ndarray, v: np.ndarray) -> None:
        """One update: its epoch ``t`` (s), ``x_att`` = X (3, 3), the covariance ``p`` (12, 12), the state ``x``
        (12,) and the ENU velocity ``v`` (3,), m/s (kept as given until packed: not to be changed after)."""
        if not self.keep_all:
            self._pending = [(t, x_att, p, x, v)]
            return
        self._pending.append((t, x_att, p, x, v))
        if len(self._pending) >= UPDATE_BLOCK:
            self._rows.append(_packed(self._pending))
            self._packed += len(self._pending)
            self._velocity_n = self._pending[-1][4]
            self._pending = []

    @property
    def velocity_n(self) -> np.ndarray:
        """The ENU velocity after the last update, m/s (3,)."""
        return self._pending[-1][4] if self._pending else self._velocity_n

    def blocks(self) -> list:
        """The updates' rows in packed blocks, in order: arrays (j, 37) of the epoch (s), X (9), the phi
        covariance (9), the covariance diagonal (12) and the bias states (6)."""
        return [*self._rows, _packed(self._pending)]


def _packed(updates: list) -> np.ndarray:
    """Rows (j, 37) of updates ``(t, X, P, x, v)`` (see :class:`KalmanUpdates`)."""
    rows = np.empty((len(updates), _WIDTH))
    if updates:
        t, x_att, p, x = (np.array(c) for c in list(zip(*updates))[:4])
        rows[:, _T], rows[:, _X], rows[:, _PPHI] = t, x_att.reshape(-1, 9), p[:, :3, :3].reshape(-1, 9)
        rows[:, _PDIAG], rows[:, _BIAS] = np.diagonal(p, axis1=1, axis2=2), x[:, 6:]
    return rows


def kalman_result(latitude: float, dt: float, updates: KalmanUpdates, frames: list) -> KalmanAlignment:
    """The :class:`KalmanAlignment` of a filter's updates, its history those kept (m of them).

    ``latitude`` rad, ``dt`` the sample interval, s; ``updates`` the filter's :class:`KalmanUpdates`;
    ``frames`` pieces ``(C_i0^n, C_b^b0)`` of shape (j, 3, 3), which make (m, 3, 3) one after the other.
    The history is formed :data:`RESULT_BLOCK` updates at a time into its arrays (each update on its own:
    the same numbers, bit for bit, as of all at once), so that only the history grows with m.
    """
    rows, c_n_i0, c_b_b0 = _Pieces(updates.blocks()), _Pieces([f[0] for f in frames]), _Pieces([f[1] for f in frames])
    m = rows.n
    hist = KalmanHistory(*(np.empty(m) for _ in range(7)), *(np.empty(s) for s in ((m, 3, 3), (m, 3), (m, 3), (m, 12))))
    for i in range(0, m, RESULT_BLOCK):
        j = min(i + RESULT_BLOCK, m)
        dcm = _history_block(hist, slice(i, j), rows.take(i, j), c_n_i0.take(i, j), c_b_b0.take(i, j))
    sigma = {"latitude": 0.0, "azimuth": float(hist.sigma_azimuth[-1]), "roll": float(hist.sigma_roll[-1])}
    sigma["pitch"] = float(hist.sigma_pitch[-1])
    return KalmanAlignment(
        method="kf",
        latitude=latitude,
        azimuth=float(hist.azimuth[-1]),
        pitch=float(hist.pitch[-1]),
        roll=float(hist.roll[-1]),
        dcm=dcm[-1].copy(),
        sigma=sigma,
        bias_error=None,
        phi_cov=hist.phi_cov[-1],
        duration=float(hist.time[-1]),
        n_samples=int(round(hist.time[-1] / dt)),
        gyro_bias_b=hist.gyro_bias_b[-1],
        accel_bias_b=hist.accel_bias_b[-1],
        gyro_bias_sigma_b=hist.state_sigma[-1, 6:9],
        accel_bias_sigma_b=hist.state_sigma[-1, 9:12],
        velocity_n=updates.velocity_n,
        history=hist,
    )


def _history_block(hist: KalmanHistory, at: slice, rows, c_n_i0, c_b_b0) -> np.ndarray:
    """Fill ``hist[at]`` from those updates' rows (j, 37) and frames (j, 3, 3); returns their DCMs (j, 3, 3)."""
    j = len(rows)
    x_att, pphi = rows[:, _X].reshape(j, 3, 3), rows[:, _PPHI].reshape(j, 3, 3).copy()
    dcm = np.swapaxes(c_n_i0, -1, -2) @ x_att @ c_b_b0
    ssig = np.sqrt(rows[:, _PDIAG])
    az, pitch, roll = euler_from_dcm(dcm)
    mis = np.swapaxes(misalignment_to_euler_error(dcm[:, None], np.eye(3)[None]), -1, -2)
    eul_sigma = np.sqrt(np.einsum("mij,mjk,mik->mi", mis, pphi, mis))
    hist.time[at], hist.azimuth[at], hist.pitch[at], hist.roll[at] = rows[:, _T], az, pitch, roll
    hist.sigma_azimuth[at], hist.sigma_pitch[at], hist.sigma_roll[at] = eul_sigma.T
    hist.phi_cov[at], hist.state_sigma[at] = pphi, ssig
    hist.gyro_bias_b[at], hist.accel_bias_b[at] = rows[:, _BIAS][:, :3], rows[:, _BIAS][:, 3:]
    return dcm


class _Pieces:
    """Arrays taken as one, one after the other along their first axis, without joining them all."""

    def __init__(self, pieces: list):
        self.pieces = pieces
        self.starts = np.cumsum([0, *(len(p) for p in pieces)])
        self.n = int(self.starts[-1])

    def take(self, i: int, j: int) -> np.ndarray:
        """Items ``i`` to ``j`` (exclusive) of the whole, as one new contiguous array."""
        k = int(np.searchsorted(self.starts, i, side="right")) - 1
        out = []
        while k < len(self.pieces) and self.starts[k] < j:
            s = self.starts[k]
            out.append(self.pieces[k][max(i - s, 0) : j - s])
            k += 1
        return np.concatenate(out)
