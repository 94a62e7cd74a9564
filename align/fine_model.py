"""The error model of Kalman fine alignment (:mod:`align.fine`) over one block: its transition and noise.

States, ``12 + 3 m`` of them: ``x = (phi_n, dv_n, eps_b, nabla_b, d_1 ... d_m)``, the misalignment (rad, ENU),
the velocity error (m/s, ENU), the turn-on gyro and accelerometer biases (rad/s and m/s^2, IMU frame: random
constants) and the drifting biases of the error spec (:attr:`align.ImuErrors.gyro_markov` and
``accel_markov``, a sum of Gauss-Markov terms each): a triad ``d_j`` per term, ``m`` terms, resolved in ENU.
A term is the same on the three IMU axes and independent between them, so through the model's fixed
attitude ``C`` (the start's) its ENU triad is a Gauss-Markov triad of the same 1-sigma and correlation time::

    phi'  = -w_ie^n x phi - C eps_b - sum_(gyro j) d_j - C w_g      (w_g, w_a: white noise, PSD ARW^2, VRW^2)
    dv'   =  f^n x phi + C nabla_b + sum_(accel j) d_j + C w_a
    d_j'  = -d_j / tau_j + w_j                                        (PSD 2 sigma_j^2 / tau_j: stationary)

A drifting bias held for a constant of its stationary spread cannot move over the window, and a drifting
accelerometer bias moves the velocity as a tilt that grows with an azimuth error does: the filter took it
for azimuth information it did not have (its azimuth 1-sigma a half of its RMS error after a minute on the
navigation-grade IMU, whose flicker model has terms of 3.6 s to 10 h).

Discretisation over a block of ``tau_b`` s, once per filter (the model is constant): the navigation states
``x6 = (phi, dv)`` obey ``x6' = F6 x6 + ...`` with ``F6 = [[-w_ie x, 0], [f x, 0]]``; the turn-on biases enter
through ``Psi = int_0^tau_b e^(F6 s) ds`` and the white noise through ``vec Q6 = L vec(G D G^T)``,
``L = int_0^tau_b e^(F6 s) (x) e^(F6 s) ds`` (Van Loan's integrals of ``F6`` alone: no noise level enters an
exponential).  A term's triad and the navigation states form the system ``A_j = [[F6, S_j], [0, -I / tau_j]]``
(``S_j = [-I; 0]`` for a gyro term, ``[0; I]`` for an accelerometer one) driven by unit white noise on the
triad; Van Loan's ``exp([[-A_j, B B^T], [0, A_j^T]] tau_b)`` gives its transition and its noise covariance per
unit PSD, scaled by ``2 sigma_j^2 / tau_j`` (no noise level enters the exponent, so no tiny entry of it is
lost to the rounding of a large one).  The terms' noises are independent, so their covariances add.
"""

from __future__ import annotations

import numpy as np

from ins_testbed.align.errors import ImuErrors
from ins_testbed.align.linalg import expm, skew

#: States before the drifting-bias triads: phi (3), dv (3), eps (3), nabla (3).
BASE_STATES = 12


class BlockModel:
    """The constant discrete model of one block (module docstring).

    Parameters
    ----------
    w_ie : array_like (3,)
        Earth rate in ENU, rad/s.
    f_n : array_like (3,)
        Specific force in ENU, m/s^2 (``g up`` at rest).
    tau_b : float
        Block length, s.
    errors : ImuErrors
        ``arw``, ``vrw`` (white noise), ``gyro_markov``, ``accel_markov`` (the drifting-bias triads).
    """

    def __init__(self, w_ie, f_n, tau_b: float, errors: ImuErrors):
        f6 = np.zeros((6, 6))
        f6[:3, :3] = -skew(np.asarray(w_ie, dtype=float))
        f6[3:, :3] = skew(np.asarray(f_n, dtype=float))
        aug = np.zeros((12, 12))
        aug[:6, :6], aug[:6, 6:] = f6 * tau_b, np.eye(6) * tau_b
        e = expm(aug)
        self._phi6, self._psi = e[:6, :6], e[:6, 6:]
        kron = np.kron(f6, np.eye(6)) + np.kron(np.eye(6), f6)  # e^(F6 s) (x) e^(F6 s) = e^((F6 (+) F6) s)
        aug = np.zeros((72, 72))
        aug[:36, :36], aug[:36, 36:] = kron * tau_b, np.eye(36) * tau_b
        self._lq = expm(aug)[:36, 36:]
        self._psd = np.concatenate([np.square(errors.arw), np.square(errors.vrw)])
        terms = [(s, t, 0) for s, t in errors.gyro_markov] + [(s, t, 1) for s, t in errors.accel_markov]
        #: (sigma, tau) of each drifting-bias triad, in state order (gyro terms first).
        self.markov = [(s, t) for s, t, _ in terms]
        self.n = BASE_STATES + 3 * len(terms)
        self._terms = [_term_blocks(f6, tau_b, s, t, kind) for s, t, kind in terms]

    def prior(self) -> np.ndarray:
        """Variances (3 m,) of the drifting-bias triads at the start: their stationary spread."""
        return np.repeat(np.square([s for s, _ in self.markov]), 3) if self.markov else np.zeros(0)

    def discretise(self, c_nb: np.ndarray):
        """Phi (n, n) and Q_d (n, n) of one block at attitude ``c_nb`` (body-to-ENU DCM)."""
        g = np.zeros((6, 6))
        g[:3, :3], g[3:, 3:] = -c_nb, c_nb
        phi = np.eye(self.n)
        phi[:6, :6] = self._phi6
        phi[:6, 6:12] = self._psi @ g
        qd = np.zeros((self.n, self.n))
        qd[:6, :6] = (self._lq @ ((g * self._psd) @ g.T).reshape(36)).reshape(6, 6)
        for j, (phi_j, q_j) in enumerate(self._terms):
            s = slice(BASE_STATES + 3 * j, BASE_STATES + 3 * j + 3)
            phi[:6, s], phi[s, s] = phi_j[:6, 6:], phi_j[6:, 6:]
            qd[:6, :6] += q_j[:6, :6]
            qd[:6, s], qd[s, :6], qd[s, s] = q_j[:6, 6:], q_j[6:, :6], q_j[6:, 6:]
        return phi, qd


def _term_blocks(f6: np.ndarray, tau_b: float, sigma: float, tau: float, kind: int):
    """Transition (9, 9) and noise covariance (9, 9) over ``tau_b`` of the navigation states and one drifting
    triad (``kind`` 0: gyro, 1: accelerometer) of 1-sigma ``sigma`` and correlation time ``tau`` s."""
    a = np.zeros((9, 9))
    a[:6, :6] = f6
    a[6:, 6:] = -np.eye(3) / tau
    a[3 * kind : 3 * kind + 3, 6:] = np.eye(3) * (-1.0 if kind == 0 else 1.0)
    vl = np.zeros((18, 18))
    vl[:9, :9], vl[9:, 9:] = -a * tau_b, a.T * tau_b
    vl[6:9, 15:18] = np.eye(3) * tau_b  # B B^T: unit PSD on the triad
    e = expm(vl)
    phi = e[9:, 9:].T
    q = (phi @ e[:9, 9:]) * (2.0 * sigma * sigma / tau)
    return phi, 0.5 * (q + q.T)
