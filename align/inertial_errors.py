"""Predicted errors of inertial-frame alignment (:mod:`align.inertial`): first-order propagation of the
IMU's white noise and biases (:class:`align.errors.ImuErrors`: ARW rad/sqrt(s), VRW m/s/sqrt(s), biases
rad/s and m/s^2, IMU frame) through the loci fit into the latitude (rad), the misalignment ``phi_n``
(rad, ENU at the window's end) and the Euler angles, and into the margin of the hemisphere decision.

Predicted 1-sigma
-----------------
The estimator is linearised about its solution: epoch errors ``e_k`` of the loci move the parameters
by ``-(J^T J)^-1 sum_k J_k^T e_k`` (J: Jacobian of the residuals).  The loci errors are integrals of the
sensor errors over the epoch intervals (attitude error ``psi(t) = int C_b^i0 d_omega``, velocity error
``int (-f^i0 x psi + C_b^i0 d_f)``, position its integral), so white noise (ARW, VRW per interval) and
biases (constant) map linearly into the estimate and into the misalignment at T,
``phi_n = -C_i0^n(T) (d_C + psi(T))`` (plus the latitude's share of ``C_i0^n(T)``), evaluated by
reverse cumulative sums in O(epochs).

The IMU's own sway velocity (velocity loci)
-------------------------------------------
A swaying body moves the IMU, which sits away from the pivot of the sway: a lever-arm velocity of mm/s that
swings about zero at the sway's frequencies (0.5-2 Hz on the ``rocking`` preset).  The loci sample it at the
epochs, 1 s apart, so a sway near 1 or 2 Hz aliases into a slow swing of the loci, which the fit takes for
Earth rate.  On ``rocking`` ``i0``'s azimuth erred 1301 +- 124 arcsec RMS at 60 s (runs 1000-1099 of
``compare``, navigation IMU) against 764 +- 45 on ``calm``, whose runs draw the same sensor errors (the runs'
differences, the sway's share, 882 arcsec RMS); the noise's 1-sigma is 759.  The increments show the
disturbance: the epoch velocity ``v(t_k)`` less the mean velocity over the epoch's interval,
``(p(t_k) - p(t_(k-1))) / dt_k`` (both integrated in b0; no truth), less the same of the Earth's loci (closed
form), is the sway at the epoch less its interval mean, and a sway near a whole number of hertz averages to
nothing over the interval: what is left is the sway at the epoch, which the fit sees (:func:`sway_loci`).
Its effect on the parameters, ``theta_s = sum_k lam_k s_k``, carried to the misalignment as the other loci
errors, matched the runs' differences to 61 arcsec RMS (slope 1.00, correlation 0.998).  It adds
``theta_s theta_s^T`` to the covariance: the 1-sigma counts the sway's error measured on the window as an
error of that size (1-sigma / RMS 0.90 on those runs, 0.58 without it).  On a still base ``s_k`` holds only
the noise's share (half an epoch of the loci errors' slope): 28 arcsec RMS against 760 on ``calm`` (0.99).
The position loci see the sway's displacement, 2 pi f times smaller than its velocity: no term for them.
"""

from __future__ import annotations

import numpy as np

from ins_testbed.align.errors import misalignment_to_euler_error
from ins_testbed.align.inertial_fit import drift_projector
from ins_testbed.align.linalg import skew
from ins_testbed.align.loci import dcm_n_i0, loci_basis, loci_i0, loci_i0_dlat
from ins_testbed.models.frames import quat_to_dcm


def sensitivities(interval, R, F, lam, observation):
    """Linear maps of the sensor errors into the parameter errors ``theta = sum_k lam_k e_k``.

    Parameters (K epochs; interval k ends at epoch k)
    ----------
    interval : (K,) s.  R : (K, 3, 3) ``C_b^i0`` over each interval.  F : (K, 3) mean ``f^i0``, m/s^2.
    lam : (K, q, 3) weights of the epoch errors (i0 frame).  observation : "position" or "velocity".

    Returns
    -------
    j_gyro, j_accel : (K, q, 3)
        Per interval: d theta / d(integral of the gyro (rad) / accelerometer (m/s) white error over it).
    j_eps, j_nabla : (q, 3)
        d theta / d(constant gyro bias, rad/s / accelerometer bias, m/s^2), IMU frame.
    psi : (K, 3, 3), (3, 3)
        d psi(T) / d(gyro error of each interval), and / d(gyro bias): the attitude error at the end.
    """
    dt = interval[:, None, None]
    if observation == "velocity":
        mv = lam
    else:  # e^p_k = sum_{i<=k} dt_i (e^v_{i-1} + e^v_i) / 2
        lc = np.cumsum(lam[::-1], axis=0)[::-1]
        mv = 0.5 * dt * lc
        mv[:-1] += 0.5 * dt[1:] * lc[1:]
    mu = np.cumsum(mv[::-1], axis=0)[::-1]  # d theta / d u_i, u_i the velocity-error increment of interval i
    del mv  # the (K, q, 3) temporaries go as soon as they are used: a long window's peak memory
    j_accel = mu @ R
    m_psibar = -dt * (mu @ skew(F))  # u_i = -dt_i f_i x psibar_i + R_i (a_i + dt_i nabla)
    del mu
    tail = np.cumsum(m_psibar[::-1], axis=0)[::-1] - m_psibar  # through psibar_m, m > i
    j_gyro = (0.5 * m_psibar + tail) @ R  # psibar_i = psi_{i-1} + R_i g_i / 2
    del m_psibar, tail
    return j_gyro, j_accel, np.sum(j_gyro * dt, 0), np.sum(j_accel * dt, 0), R, np.sum(R * dt, 0)


def error_moments(errors, interval, out_g, out_a, out_eps, out_nab):
    """Covariance (q, q) from the random errors, and mean (q,) from the deterministic biases, of outputs
    whose linear maps are given per epoch interval (white noise) and for the constant biases."""
    e = errors
    cov = np.einsum("k,kia,a,kja->ij", interval, out_g, np.square(e.arw), out_g)
    cov += np.einsum("k,kia,a,kja->ij", interval, out_a, np.square(e.vrw), out_a)
    cov += (out_eps * np.square(e.gyro_bias_sigma)) @ out_eps.T
    cov += (out_nab * np.square(e.accel_bias_sigma)) @ out_nab.T
    for sigma, tau in e.gyro_markov:
        cov += sigma * sigma * markov_moments(interval, out_g, tau)
    for sigma, tau in e.accel_markov:
        cov += sigma * sigma * markov_moments(interval, out_a, tau)
    return cov, out_eps @ np.asarray(e.gyro_bias) + out_nab @ np.asarray(e.accel_bias)


def markov_moments(interval, out, tau):
    """Covariance (q, q) of outputs ``sum_k out_k B_k`` per unit variance of a Gauss-Markov bias of correlation
    time ``tau`` (s) on each axis, ``B_k`` the bias integrated over the epoch interval k (rad or m/s).

    The intervals ``[e_(k-1), e_k]`` (lengths ``interval``, s, K of them) follow one another; for a stationary
    process of unit variance and correlation ``e^(-|t - s| / tau)``, exactly,
    ``var B_k = 2 tau^2 (d_k / tau - 1 + e^(-d_k / tau))`` and, for k < l,
    ``cov(B_k, B_l) = u_k u_l e^(-(e_(l-1) - e_k) / tau)``, ``u_k = tau (1 - e^(-d_k / tau))``.
    The double sum over k < l is a first-order recursion, ``h_(l+1) = e^(-d_l / tau) h_l + u_l out_l``
    (``scipy.signal.lfilter`` over each run of equal intervals): O(K), no K x K matrix.
    """
    from scipy.signal import lfilter

    r = interval / tau
    var = 2.0 * tau * tau * (r + np.expm1(-r))
    u = (-tau * np.expm1(-r))[:, None, None] * out  # (K, q, 3)
    decay = np.exp(-r)
    flat = u.reshape(u.shape[0], -1)
    y = np.empty_like(flat)  # y_l = h_(l+1) = decay_l y_(l-1) + u_l
    prev = np.zeros(flat.shape[1])
    cuts = np.flatnonzero(np.diff(decay) != 0.0) + 1
    for a, b in zip(np.concatenate([[0], cuts]), np.concatenate([cuts, [len(decay)]])):
        c = float(decay[a])
        y[a:b] = lfilter([1.0], [1.0, -c], flat[a:b], axis=0, zi=np.broadcast_to(c * prev, (1, flat.shape[1])))[0]
        prev = y[b - 1]
    h = np.concatenate([np.zeros((1, flat.shape[1])), y[:-1]]).reshape(u.shape)
    cross = np.einsum("kia,kja->ij", h, u)
    return np.einsum("k,kia,kja->ij", var, out, out) + cross + cross.T


def euler_matrix(dcm: np.ndarray) -> np.ndarray:
    """Matrix (3, 3) from the misalignment phi_n to errors of (azimuth, pitch, roll), at ``dcm``."""
    return misalignment_to_euler_error(dcm, np.eye(3)).T


def epoch_intervals(t, q, v, x):
    """Length (K,), s, ``C_b^i0`` (K, 3, 3) and mean ``f^i0`` (K, 3), m/s^2, of each epoch interval."""
    interval = np.diff(np.concatenate([[0.0], t]))
    f = np.diff(np.concatenate([np.zeros((1, 3)), v]), axis=0) @ x.T / interval[:, None]
    return interval, x @ quat_to_dcm(q), f


def hemisphere_margin(errors, observation, t, q, v, x, other, gap) -> float:
    """Margin of the hemisphere choice in units of its predicted noise (see :class:`align.inertial.InertialAlignment`).

    The other hemisphere's residual sum exceeds the chosen one's by ``gap``; to first order the
    errors move the gap by ``2 sum_k rho_k . e_k`` (rho: the other fit's residuals, in the chosen
    i0 frame; the envelope theorem), whose variance follows from the same linear maps as sigma.
    """
    x_other, rho = other
    lam = (rho @ x_other @ x.T)[:, None, :]  # (K, 1, 3): rho_k resolved in the chosen i0 frame
    interval, R, F = epoch_intervals(t, q, v, x)
    j_g, j_a, j_eps, j_nab, _, _ = sensitivities(interval, R, F, lam, observation)
    var, _ = error_moments(errors, interval, j_g, j_a, j_eps, j_nab)
    sd = 2.0 * float(np.sqrt(var[0, 0]))
    return float(gap / sd) if sd > 0 else float("inf")


def sway_loci(t, v, p, x, lat, g, omega):
    """The sway velocity at the epochs that the velocity loci hold (m/s, i0 frame; module docstring): epoch
    velocities ``v`` (K, 3) less the mean over each epoch interval from the positions ``p`` (K, 3, m; both b0),
    turned into i0 by ``x`` (``C_b0^i0``), less the same of the Earth's loci ``g r(t; lat)``; ``t`` (K,) s."""
    dt = np.diff(np.concatenate([[0.0], t]))[:, None]
    mean_v = np.diff(np.concatenate([np.zeros((1, 3)), p]), axis=0) / dt
    r_v = g * loci_i0(loci_basis(t, "velocity", omega), lat)
    r_p = g * loci_i0(loci_basis(t, "position", omega), lat)
    mean_r = np.diff(np.concatenate([np.zeros((1, 3)), r_p]), axis=0) / dt
    return (v - mean_v) @ x.T - (r_v - mean_r)


def sway_share(observation, lam, t, v, p, x, lat, g, omega) -> np.ndarray:
    """The parameters' error (q,) from the sway the velocity loci alias, ``sum_k lam_k s_k`` (module docstring;
    ``s`` of :func:`sway_loci`, projected as the data); zeros for the position loci."""
    if observation != "velocity":
        return np.zeros(lam.shape[1])
    return np.einsum("kqi,ki->q", lam, drift_projector(t, observation)(sway_loci(t, v, p, x, lat, g, omega)))


def predicted_errors(errors, observation, omega, latitude_fitted, t, q, loci, basis, lat, g, x, dcm, c_end):
    """sigma, bias_error, phi_cov and start_cov by first-order propagation (module docstring);
    ``latitude_fitted``: the latitude is a parameter of the fit (method ``"i0-nolat"``); ``loci``: the epochs'
    velocities and positions in b0, (K, 3) each (m/s, m).

    ``start_cov`` (3, 9): the covariance of the misalignment at the window's start, ``phi_0 = -theta``
    (theta the turn of ``C_b0^i0``, rad), with itself and with the random turn-on biases
    ``(eps_b, nabla_b)``: the start a filter takes from this solution is off by what those biases did
    to it, which a prior that held them independent would count twice.
    """
    r_tilde = loci_i0(basis, lat)
    jac = -skew(g * r_tilde)  # d residual / d turn of C_b0^i0, i0 frame
    a_theta = -c_end
    if latitude_fitted:
        h = 1e-6
        d = dcm_n_i0(t[-1], lat + h, omega).T @ c_end.T
        mu = 0.5 * np.array([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]]) / h
        jac = np.concatenate([jac, -g * loci_i0_dlat(basis, lat)[..., None], -r_tilde[..., None]], axis=-1)
        a_theta = np.concatenate([-c_end, -mu[:, None], np.zeros((3, 1))], axis=1)
    normal = np.einsum("kiq,kir->qr", jac, jac)
    lam = -np.einsum("qr,kir->kqi", np.linalg.inv(normal), jac)
    del jac, r_tilde  # (K, 3, q) temporaries: gone before the next ones (a long window's peak memory)
    v, p = loci
    theta_s = sway_share(observation, lam, t, v, p, x, lat, g, omega)
    interval, R, F = epoch_intervals(t, q, v, x)
    j_g, j_a, j_eps, j_nab, psi_g, psi_eps = sensitivities(interval, R, F, lam, observation)
    del lam
    out_g = np.concatenate([j_g, a_theta @ j_g - c_end @ psi_g], axis=1)
    del j_g
    out_a = np.concatenate([j_a, a_theta @ j_a], axis=1)
    del j_a
    out_eps = np.concatenate([j_eps, a_theta @ j_eps - c_end @ psi_eps], axis=0)
    out_nab = np.concatenate([j_nab, a_theta @ j_nab], axis=0)
    cov, bias = error_moments(errors, interval, out_g, out_a, out_eps, out_nab)
    out_s = np.concatenate([theta_s, a_theta @ theta_s])
    cov += np.outer(out_s, out_s)
    nq = a_theta.shape[1]
    start_cov = np.concatenate(
        [
            cov[:3, :3],
            -out_eps[:3] * np.square(errors.gyro_bias_sigma),
            -out_nab[:3] * np.square(errors.accel_bias_sigma),
        ],
        axis=1,
    )
    phi_cov = cov[nq:, nq:]
    m = euler_matrix(dcm)
    eul_cov = m @ phi_cov @ m.T
    eul_bias = m @ bias[nq:]
    lat_sigma = float(np.sqrt(cov[3, 3])) if latitude_fitted else 0.0
    lat_bias = float(bias[3]) if latitude_fitted else 0.0
    sig = np.sqrt(np.diag(eul_cov))
    sigma = {"latitude": lat_sigma, "azimuth": float(sig[0]), "roll": float(sig[2]), "pitch": float(sig[1])}
    bias_error = {
        "latitude": lat_bias,
        "azimuth": float(eul_bias[0]),
        "roll": float(eul_bias[2]),
        "pitch": float(eul_bias[1]),
    }
    return sigma, bias_error, phi_cov, start_cov
