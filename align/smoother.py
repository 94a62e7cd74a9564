"""Fixed-interval smoothing of the whole window (method ``smooth``): the short-window alignment, no latitude prior.

Why the other methods fall off on a short swaying window
--------------------------------------------------------
Over 60 s of the testbed's ``rocking`` preset (navigation IMU, 45 deg, 20 runs) i0's azimuth errs 717 arcsec
(median; the white-noise bound of :mod:`align.bound` is 312 as a 1-sigma) and i0-nolat's latitude 730
(bound 221).  Two causes.  The loci fit weighs its epochs alike while the gyro's random walk makes their
errors grow and correlate (on a still base with white noise alone i0 is 1.5 times the bound at 60 s), and
the velocity loci see the IMU's lever-arm velocity (mm/s) against a misalignment signal of the same size:
an azimuth error ``psi`` turns the Earth rate into a tilt rate ``Omega cos(lat) psi``, so a velocity of
``g Omega cos(lat) psi t^2 / 2`` (1.3 mm/s at 60 s for 300 arcsec).  ``kf`` takes the velocity as its
measurement too, with a noise wide enough for the sway, which throws the signal away.  The displacement
grows as ``t^3`` (26 mm at 60 s for the same 300 arcsec) while the sway's stays at millimetres.

The estimator
-------------
The linear error model of :mod:`align.fine` with the position error and the latitude added, 16 states
``a = (phi, dv, dp, eps, nabla, d_lat)`` (ENU misalignment, velocity and position errors, the IMU-frame
biases, the latitude's error; and the drifting accelerometer bias's, below), about a reference solution: the
strapdown solution of a parked IMU ``C_b^n(t) = C_i0^n(t; lat_r) X C_b^b0(t)`` (``X``, ``lat_r`` from
:mod:`align.fused`), whose ENU position ``p_c(t)`` is integrated from the window's 1 s blocks
(:mod:`align.fine_blocks`).  A wrong latitude is a wrong Earth rate:
``phi' = -w_ie x phi - C eps + Omega (0, -sin lat, cos lat) d_lat``, so the latitude is a state like a bias.
The true IMU moves only as the sway swings it about its pivot: by ``(C_b^n(t) -
C_b^n(0)) l`` for a lever arm ``l`` (IMU frame, 3 more unknowns, prior 3 m each), whose attitude history the
gyros give in full (the testbed's ``rocking`` preset moves its IMU by 0.3 mm RMS from one epoch to the next;
with the lever arm fitted, 0.03 mm remain).  So the horizontal computed position at every epoch is a
measurement of ``dp + (C_b^n(t) - C_b^n(0)) l``, its noise the displacement the lever arm leaves unexplained,
taken white with the spread the data show (the second differences of ``p_c`` after the lever arm's, in which
the slow error terms vanish; at least :data:`MIN_SWAY_M`).  The latitude of the body's vertical turn
(:func:`align.fused.vertical_fit`, the z gyro less the share of the tilts' turn that their axes give it:
information the positions barely hold) is one more measurement, of ``d_lat``.

The accelerometer's drifting bias (the spec's flicker terms, :attr:`align.ImuErrors.accel_markov`) is no
constant over a short window: the navigation preset's terms of 3 micro-g each with correlation times of 3.6 s
to 10 h move the velocity more over 60 s than its white noise does, and the tilt they leave is read as
azimuth.  Each term whose correlation time is within :data:`MARKOV_SPLIT` times of the window's length is
three more states (first-order Markov, IMU frame, :func:`_accel_terms`); faster ones add their low-frequency
density ``2 sigma^2 tau`` to the white noise, slower ones their variance to the constant bias.  Without them
smooth's 1-sigma fell short of its Monte Carlo RMS by 1.4-1.8 times at 60-120 s on the testbed's presets.

The whole window is solved at once, as the Bayesian least squares of the start state ``a(0)`` (prior: the
broad start of :mod:`align.fine`, the spec's biases, a 1 deg latitude) and of the gyro and accelerometer noise
that the model integrates: the measurements' covariance holds the random walks' correlation from epoch to
epoch exactly (``cov(a(t_j), a(t_k)) = Phi(t_j - t_k) Q(t_k)``), and the misalignment at the window's end is
estimated with its noise part (:func:`_solve`, in information form: the prior's degrees and the sway's
hundredths of a millimetre in one covariance would lose every digit).  That is what the forward Kalman filter
and the Rauch-Tung-Striebel backward pass give together (the smoothed state at every epoch; here the end), in
one linear solve of ``2 K + 1`` measurements for ``K`` epochs.  The solve is repeated once about the corrected
reference (the backtracking scheme: the second pass starts from the first pass's start attitude and latitude),
which removes the first pass's linearisation error; the second pass takes the sway's variance times what the
first pass's whitened position residuals say of it (their mean square per degree of freedom times their
correlation factor from epoch to epoch, :func:`_residual_factor`, at least 1): the displacement the lever
arm leaves is not white.  At most :data:`MAX_EPOCHS` epochs are used (a longer window's epochs are spaced
wider: each is an exact cumulative position).  The model is a parked vehicle's: one driven during the window
breaks it.  Without an error spec (a log) the model's noise is the white noise
measured on the window (:meth:`align.WindowAligner.measured_errors`), which the sway inflates: the estimate is
then sound but weighs the data less than it could, and reports no 1-sigma.

Pure numpy; angles in rad, frames as in :mod:`align.strapdown` (b0, i0) and ENU; PSINS misalignment
convention (:mod:`align.errors`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ins_testbed.align.errors import ImuErrors, misalignment_to_euler_error
from ins_testbed.align.fine import DEFAULT_PHI_SIGMA
from ins_testbed.align.fine_blocks import Blocks
from ins_testbed.align.fused import correlation_factor, fuse_latitude
from ins_testbed.align.linalg import expm, rodrigues, skew
from ins_testbed.align.loci import dcm_n_i0, polar_axis_n
from ins_testbed.align.method_result import MethodResult, arcsec, sway_method_result
from ins_testbed.models.earth import normal_gravity
from ins_testbed.models.frames import euler_from_dcm, quat_to_dcm

#: Most position epochs the smoother solves for (the solve is of ``2 K + 1`` equations).
MAX_EPOCHS = 600
#: Prior 1-sigma of the IMU's velocity at the window's start, m/s (the sway's, broad).
V0_SIGMA = 0.1
#: Prior 1-sigma of the latitude about the reference's, rad (1 deg: the data decide).
LAT_SIGMA = math.radians(1.0)
#: Smallest sway displacement 1-sigma, m (an ideal IMU's position is exact to far below).
MIN_SWAY_M = 1e-5
#: Smallest 1-sigma of the vertical turn's latitude, rad (a noise-free spec's is 0).
MIN_VERTICAL_SIGMA = 1e-9
#: Prior 1-sigma of each component of the IMU's lever arm from the pivot of the sway, m.
LEVER_SIGMA_M = 3.0
#: A drifting accelerometer bias term whose correlation time is under the window over this is taken as white
#: noise, one whose correlation time is over the window times this as a constant bias; those between are states.
MARKOV_SPLIT = 20.0
#: Passes of the solve (the second about the first's corrected reference).
PASSES = 2
_PHI, _VEL, _POS, _EPS, _NAB, _LAT = slice(0, 3), slice(3, 6), slice(6, 8), slice(9, 12), slice(12, 15), 15


def positions(x, lat: float, blocks: Blocks, dt: float, omega: float) -> np.ndarray:
    """Computed ENU positions (K, 3), m, at the blocks' ends, of the reference ``C_b^n(t) = C_i0^n(t) X C_b^b0(t)``
    started at rest at the origin: per block (k samples, ``tau`` s) the ENU velocity increment from the
    block's three moments (:meth:`align.KfAligner._cycle`) and the position increment ``v tau + (tau/2) sum dv
    - sum dt_i dv - g tau^2/2 up``, both to second order in the Earth's turn over the block."""
    k = blocks.ends[0] if len(blocks) else 1
    tau = float(k) * dt
    t_mid = (blocks.ends - 0.5 * k) * dt
    c_i0_n = np.swapaxes(dcm_n_i0(t_mid, lat, omega), -1, -2)  # C_i0^n at each block's middle
    y = np.einsum("kij,jl,kml->kmi", c_i0_n, x, blocks.mom)  # rows: C_i0^n X mom_m
    kk = omega * skew(polar_axis_n(lat))
    s0 = y[:, 0] - y[:, 1] @ kk.T + y[:, 2] @ (kk @ kk).T  # sum dv^n
    s1 = y[:, 1] - 2.0 * y[:, 2] @ kk.T  # sum dt_i dv^n
    g_up = np.array([0.0, 0.0, float(normal_gravity(lat))])
    dv = s0 - g_up * tau
    v_end = np.cumsum(dv, axis=0)
    v_start = v_end - dv
    dp = v_start * tau + 0.5 * tau * s0 - s1 - 0.5 * g_up * tau * tau
    return np.cumsum(dp, axis=0)


def _accel_terms(errors: ImuErrors, duration: float):
    """The drifting accelerometer bias terms (:attr:`align.ImuErrors.accel_markov`) as the model takes them over a
    window of ``duration`` s: ``(states, white, constant)``, the ``(sigma, tau)`` terms that are states, the PSD
    ((m/s^2)^2/Hz, ``2 sigma^2 tau`` each) of those far faster than the window, taken as white noise, and the
    variance of those far slower, taken as a constant bias (:data:`MARKOV_SPLIT`)."""
    states, white, constant = [], 0.0, 0.0
    for sigma, tau in errors.accel_markov:
        if tau * MARKOV_SPLIT < duration:
            white += 2.0 * sigma * sigma * tau
        elif tau > MARKOV_SPLIT * duration:
            constant += sigma * sigma
        else:
            states.append((sigma, tau))
    return states, white, constant


def _model(c_nb, lat: float, g: float, errors: ImuErrors, step: float, omega: float, accel=((), 0.0, 0.0)):
    """``Phi`` and ``Q_d`` (ns, ns) of one epoch step (s) of the model (module docstring): the 16 states and,
    for each drifting accelerometer bias term of ``accel`` (:func:`_accel_terms`), three first-order Markov
    states (IMU frame) added to the accelerometers; by Van Loan's integrals."""
    terms, white = accel[0], accel[1]
    ns = 16 + 3 * len(terms)
    f = np.zeros((ns, ns))
    w_ie = omega * polar_axis_n(lat)
    f[_PHI, _PHI] = -skew(w_ie)
    f[_PHI, _EPS] = -c_nb
    f[_PHI, _LAT] = omega * np.array([0.0, -math.sin(lat), math.cos(lat)])
    f[_VEL, _PHI] = skew(np.array([0.0, 0.0, g]))
    f[_VEL, _NAB] = c_nb
    f[6:9, _VEL] = np.eye(3)
    gd = np.zeros((ns, ns - 10))
    gd[_PHI, :3], gd[_VEL, 3:6] = -c_nb, c_nb
    psd = [np.square(errors.arw), np.square(errors.vrw) + white]
    for j, (sigma, tau) in enumerate(terms):
        k = slice(16 + 3 * j, 19 + 3 * j)
        f[k, k], f[_VEL, k], gd[k, 6 + 3 * j : 9 + 3 * j] = -np.eye(3) / tau, c_nb, np.eye(3)
        psd.append(np.full(3, 2.0 * sigma * sigma / tau))
    qc = gd @ np.diag(np.concatenate(psd)) @ gd.T
    m = np.zeros((2 * ns, 2 * ns))
    m[:ns, :ns], m[:ns, ns:], m[ns:, ns:] = -f * step, qc * step, f.T * step
    e = expm(m)
    phi = e[ns:, ns:].T
    return phi, phi @ e[:ns, ns:]


def _prior(errors: ImuErrors, accel=None) -> np.ndarray:
    """Prior covariance (ns, ns) of the start state: broad attitude and velocity, the spec's biases (the drifting
    accelerometer terms of ``accel`` that are states apart, :func:`_accel_terms`; None: every term a constant),
    1 deg of latitude, a start position of 0."""
    var_g, var_a = errors.markov_var()
    accel = ((), 0.0, var_a) if accel is None else accel
    d = np.concatenate(
        [
            np.square(DEFAULT_PHI_SIGMA),
            np.full(3, V0_SIGMA**2),
            np.zeros(3),
            np.square(errors.gyro_bias_sigma) + var_g,
            np.square(errors.accel_bias_sigma) + accel[2],
            [LAT_SIGMA**2],
            *(np.full(3, sigma * sigma) for sigma, _ in accel[0]),
        ]
    )
    return np.diag(d)


def _covariances(phi: np.ndarray, qd: np.ndarray, n: int):
    """``Phi^k`` (n + 1, ns, ns) and the noise's covariance ``Q_k`` at epochs 0..n (n + 1, ns, ns)."""
    powers, q = [np.eye(phi.shape[0])], [np.zeros_like(phi)]
    for _ in range(n):
        powers.append(phi @ powers[-1])
        q.append(phi @ q[-1] @ phi.T + qd)
    return np.array(powers), np.array(q)


def _noise_cov(powers: np.ndarray, q: np.ndarray, n: int) -> np.ndarray:
    """Covariance (2n, 2n) of the noise part of the horizontal position errors at epochs 1..n:
    ``cov(dp_j, dp_k) = [Phi^(j-k) Q_k]_pos,pos`` for j >= k."""
    c = np.zeros((n, 2, n, 2))
    qk = q[1:, :, _POS]  # (n, 16, 2)
    for lag in range(n):
        blk = np.einsum("ab,kbc->kac", powers[lag][_POS], qk[: n - lag])  # (n - lag, 2, 2)
        j = np.arange(lag, n)
        c[j, :, j - lag, :] = blk
        c[j - lag, :, j, :] = np.swapaxes(blk, -1, -2)
    return c.reshape(2 * n, 2 * n)


def _sway_sigma(z: np.ndarray, quiet: np.ndarray) -> float:
    """White displacement 1-sigma (m) from the second differences of the horizontal positions (K, 2) about the
    epochs marked ``quiet`` (K,): ``var(d_(k+1) - 2 d_k + d_(k-1)) = 6 sigma^2``, in which the smooth error
    terms vanish."""
    if z.shape[0] < 3:
        return MIN_SWAY_M
    d2 = np.diff(z, n=2, axis=0)
    use = quiet[:-2] & quiet[1:-1] & quiet[2:]
    d2 = d2[use] if np.count_nonzero(use) >= 3 else d2
    return max(math.sqrt(float(np.mean(d2 * d2)) / 6.0), MIN_SWAY_M)


def _lever_columns(x, lat: float, blocks: Blocks, dt: float, sel: np.ndarray, omega: float) -> np.ndarray:
    """How a lever arm ``l`` (IMU frame, m) from the pivot of the sway moves the IMU: ``(C_b^n(t_k) - C_b^n(0)) l``,
    horizontal rows at the epochs ``sel`` (2n, 3), from the reference attitude (its sway, to first order)."""
    t = blocks.ends[sel] * dt
    c = np.swapaxes(dcm_n_i0(t, lat, omega), -1, -2) @ x @ quat_to_dcm(blocks.q[sel])
    return (c - x)[:, :2, :].reshape(-1, 3)


def _lever_fit(z: np.ndarray, lever: np.ndarray) -> np.ndarray:
    """The lever arm (3,), m, that best explains the second differences of the positions (n, 2) by those of
    :func:`_lever_columns` (2n, 3): the sway's displacement, free of the smooth error terms."""
    n = z.shape[0]
    if n < 5:
        return np.zeros(3)
    d2z = np.diff(z, n=2, axis=0).reshape(-1)
    d2l = np.diff(lever.reshape(n, 2, 3), n=2, axis=0).reshape(-1, 3)
    return np.linalg.lstsq(d2l, d2z, rcond=None)[0]


def smooth_pass(x, lat: float, blocks: Blocks, dt: float, errors: ImuErrors, vertical, quiet, omega: float, scale=1.0):
    """One solve about the reference ``(X, lat)``: ``(phi_start, phi_end, cov_end (3, 3), d_lat, var_lat,
    sway_m, factor)``; ``vertical`` is ``(latitude, 1-sigma)`` of the vertical turn (rad) or None, ``quiet``
    (nb,) the blocks without a yaw event (:attr:`align.fused.LatitudeFusion.quiet`), ``scale`` the factor on the
    sway's variance (a previous pass's ``factor``: the whitened position residuals' variance factor times their
    correlation factor, :func:`_residual_factor`)."""
    nb = len(blocks)
    m = max(1, math.ceil(nb / MAX_EPOCHS))  # blocks per epoch
    sel = np.arange(m - 1, nb, m)
    n = sel.size
    step = float(blocks.ends[0]) * dt * m
    z = positions(x, lat, blocks, dt, omega)[sel, :2]
    c_nb = x  # the start attitude: the model's C_b^n is held at it (the sway's tilts are tenths of a degree)
    accel = _accel_terms(errors, step * n)
    phi, qd = _model(c_nb, lat, float(normal_gravity(lat)), errors, step, omega, accel)
    powers, q = _covariances(phi, qd, n)
    ns = phi.shape[0]
    quiet_sel = np.array([bool(np.all(quiet[max(0, b - m + 1) : b + 1])) for b in sel])
    lever = _lever_columns(x, lat, blocks, dt, sel, omega)
    sway = _sway_sigma(z - (lever @ _lever_fit(z, lever)).reshape(n, 2), quiet_sel)
    # the start state's free parts (a start position of 0, a bias the spec holds exactly: left out) and the
    # lever arm, against the horizontal positions and the vertical turn's latitude
    p0 = np.diag(np.concatenate([np.diagonal(_prior(errors, accel)), np.full(3, LEVER_SIGMA_M**2)]))
    h = np.concatenate([powers[1:, _POS].reshape(2 * n, ns), lever], axis=1)
    c = _noise_cov(powers, q, n) + np.eye(2 * n) * (sway**2 * scale)
    c_ne = np.einsum("kab,kbc->akc", powers[n - np.arange(1, n + 1)][:, _PHI], q[1:, :, _POS]).reshape(3, 2 * n)
    zz = z.reshape(-1)
    if vertical is not None:
        h = np.vstack([h, np.eye(ns + 3)[_LAT]])
        c = np.block([[c, np.zeros((2 * n, 1))], [np.zeros((1, 2 * n)), np.array([[vertical[1] ** 2]])]])
        c_ne = np.hstack([c_ne, np.zeros((3, 1))])
        zz = np.append(zz, lat - vertical[0])
    a_end = np.concatenate([powers[n][_PHI], np.zeros((3, 3))], axis=1)
    x_hat, post, phi_end, cov_end, res = _solve(h, c, np.diagonal(p0), a_end, c_ne, q[n][_PHI, _PHI], zz)
    factor = _residual_factor(res[: 2 * n].reshape(n, 2), 2 * n - int(np.count_nonzero(np.diagonal(p0))))
    return x_hat[_PHI], phi_end, cov_end, float(x_hat[_LAT]), float(post[_LAT, _LAT]), sway, factor * scale


def _residual_factor(res: np.ndarray, dof: int) -> float:
    """How much more the whitened position residuals (n, 2) vary than the model says: their mean square per
    degree of freedom times their correlation factor (:func:`align.fused.correlation_factor`), at least 1."""
    if dof <= 0:
        return 1.0
    return max(float(np.sum(res * res)) / dof * correlation_factor(res), 1.0)


def _solve(h, c, p0_diag, a_end, c_ne, q_end, z):
    """The Bayesian least squares of the start state ``x0`` (prior ``N(0, diag(p0_diag))``) and of the end
    misalignment ``A x0 + n`` from ``z = H x0 + e``, ``e ~ N(0, C)``, ``cov(n, e) = C_ne``, ``cov(n) = Q``,
    in information form (the prior's huge and the sway's tiny variances kept apart, Cholesky-whitened):
    ``x_hat = (P0^-1 + H^T C^-1 H)^-1 H^T C^-1 z``, ``E[phi_T | z] = (A - G H) x_hat + G z`` with
    ``G = C_ne C^-1``, and its covariance ``(A - G H) P (A - G H)^T + Q - G C_ne^T``.
    Returns ``(x_hat, P, phi_end, cov_end, whitened residuals)``; the states of zero prior variance stay 0."""
    free = p0_diag > 0.0
    chol = np.linalg.cholesky(c)
    hw = np.linalg.solve(chol, h[:, free])
    zw = np.linalg.solve(chol, z)
    gw = np.linalg.solve(chol, c_ne.T).T  # G chol = C_ne chol^-T
    info = hw.T @ hw + np.diag(1.0 / p0_diag[free])
    post_free = np.linalg.inv(info)
    post_free = 0.5 * (post_free + post_free.T)
    x_free = post_free @ (hw.T @ zw)
    x_hat, post = np.zeros(p0_diag.size), np.zeros((p0_diag.size, p0_diag.size))
    x_hat[free] = x_free
    post[np.ix_(free, free)] = post_free
    a_g = a_end[:, free] - gw @ hw
    phi_end = a_g @ x_free + gw @ zw
    cov_end = a_g @ post_free @ a_g.T + q_end - gw @ gw.T
    return x_hat, post, phi_end, 0.5 * (cov_end + cov_end.T), zw - hw @ x_free


def _euler_sigma(dcm, cov) -> np.ndarray:
    """1-sigmas (rad) of azimuth, pitch and roll of a misalignment covariance (3, 3) at ``dcm``."""
    jm = misalignment_to_euler_error(np.broadcast_to(dcm, (3, 3, 3)), np.eye(3)).T
    return np.sqrt(np.maximum(np.diagonal(jm @ cov @ jm.T), 0.0))


def smooth_estimate(nolat_aligner, nl, blocks: Blocks, errors: ImuErrors | None, weights: ImuErrors):
    """``smooth`` on the window fed to ``nolat_aligner`` (an :class:`align.I0Aligner` without a prior, whose
    estimate is ``nl``), from its 1 s blocks: ``(InertialAlignment with method "smooth", LatitudeFusion,
    sway displacement 1-sigma m)``.  ``errors`` the IMU's spec (1-sigmas reported; None: none), ``weights``
    the spec of the model (the same, or the white noise measured on the window)."""
    dt, omega = nolat_aligner.dt, nolat_aligner.omega
    fusion = fuse_latitude(nl, blocks, dt, errors, weights)
    vertical = (fusion.vertical, max(fusion.vertical_weight, MIN_VERTICAL_SIGMA))
    lat = fusion.latitude
    ref = nolat_aligner.with_latitude(lat).estimate()
    x = ref.dcm_b0_i0
    scale = 1.0
    for _ in range(PASSES):
        out = smooth_pass(x, lat, blocks, dt, weights, vertical, fusion.quiet, omega, scale)
        phi0, phi_end, cov, d_lat, var_lat, sway, scale = out
        x, lat = rodrigues(phi0) @ x, float(np.clip(lat - d_lat, -0.5 * math.pi, 0.5 * math.pi))
    t_end = float(blocks.ends[-1]) * dt
    c_comp = dcm_n_i0(t_end, lat, omega).T @ x @ quat_to_dcm(blocks.q[-1])
    dcm = rodrigues(phi_end) @ c_comp
    azimuth, pitch, roll = (float(a) for a in euler_from_dcm(dcm))
    sigma = None
    if errors is not None:
        s_az, s_pitch, s_roll = _euler_sigma(dcm, cov)
        sigma = {"latitude": math.sqrt(max(var_lat, 0.0)), "azimuth": s_az, "pitch": s_pitch, "roll": s_roll}
        sigma = {k: float(v) for k, v in sigma.items()}
    est = dataclasses.replace(
        ref,
        method="smooth",
        latitude=lat,
        azimuth=azimuth,
        pitch=pitch,
        roll=roll,
        dcm=dcm,
        sigma=sigma,
        bias_error=None,
        phi_cov=cov if errors is not None else None,
        duration=t_end,
        n_samples=int(blocks.ends[-1]),
        dcm_b0_i0=x,
        polar_axis_b0=x.T @ polar_axis_n(lat),
        start_cov=None,
    )
    return est, fusion, sway


def smooth_result(nolat_aligner, nl, blocks: Blocks, errors: ImuErrors | None, weights: ImuErrors) -> MethodResult:
    """The :class:`align.MethodResult` of ``smooth`` on a window (:class:`align.WindowAligner`, no latitude
    prior), its reason saying what the solve used."""
    est, fu, sway = smooth_estimate(nolat_aligner, nl, blocks, errors, weights)
    deg = math.degrees
    reason = (
        f"asked for: the window's horizontal positions and vertical turn smoothed over {est.duration:g} s "
        f"(sway displacement {sway * 1e3:.3g} mm, linearised at the latitude {deg(fu.latitude):.4f} deg of "
        f"i0-nolat's loci {deg(fu.loci):.4f} and the vertical turn {deg(fu.vertical):.4f})"
    )
    if fu.yaw_wander > 0.0:
        reason += f"; the window's yaw wander {arcsec(fu.yaw_wander)} arcsec counted in the vertical turn's 1-sigma"
    source = "smoothed from the window's positions and vertical turn (no latitude prior)"
    # the latitude's sign is the vertical turn's, not i0-nolat's t^3 term: no hemisphere margin to report
    return sway_method_result("smooth", est, reason, est, source, sigma=est.sigma)
