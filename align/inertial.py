"""Inertial-frame (i0) alignment on a swaying base, with or without a latitude prior.

PSINS ``aligni0`` / ``aligni0noL`` (Yan Gongmin's toolbox); Silson, "Coarse alignment of a ship's strapdown
inertial attitude reference system using velocity loci", IEEE Trans. Instrum. Meas. 60(6), 2011; Wu and Pan,
"Velocity/position integration formula, parts I and II", IEEE TAES 49(2), 2013.  Frames, the strapdown
integration in b0 and the closed-form loci of the Earth in i0 are in :mod:`align.strapdown`.

Why it works on a rocking base
------------------------------
The mean of the gyro over a window that holds a net rotation is biased by that rotation over the window
length (:func:`align.coarse_align` turns a 0.1 deg tilt step over 300 s into a 1.2 deg/h rate error,
a tenth of the horizontal Earth rate).  Here the rotation is tracked instead: ``C_b^b0(t)`` integrates
every increment, so ``f^b0(t) = C_b^b0(t) f^b(t) = C_i0^b0 C_n^i0(t) f^n`` and, since the specific force
of a parked IMU is ``f^n = g up`` whatever its tilt, the integrated loci ``v^b0(t)`` (m/s) or ``p^b0(t)``
(m) equal ``C_i0^b0`` times the Earth's loci ``g r(t; lat)`` in i0, known in closed form.  Sway only
adds the IMU's own lever-arm motion (the IMU sits away from the pivot): a velocity of order mm/s to cm/s
that swings about zero, and a displacement of order mm that each tilt step leaves behind.  The IMU's
velocity at t = 0, which the increments cannot hold, is a free parameter ``v0`` of the fit (it adds
``v0`` to the velocity loci and ``v0 t`` to the position loci), eliminated exactly by projecting data
and model on the complement of that locus (variable projection).  The velocity loci (default, PSINS
``aligni0``) average the swinging velocity; the position loci (Wu and Pan's position integration,
``observation="position"``) are smoother but see every tilt step's displacement as a lasting offset:
on the tests' rocking base with a 0.8 m lever arm the velocity loci err 0.1 arcsec in azimuth, the
position loci 0.5 arcsec, and under white noise the velocity loci are 4 % better.

With the latitude given (method ``"i0"``)
-----------------------------------------
At every epoch ``t_k`` (one per ``epoch_s`` seconds, and the last sample) the pair ``(y_k, r_k)``,
``y_k = v^b0(t_k)`` (or ``p^b0``), ``r_k = g r(t_k; lat)``, both projected as above, enters Wahba's problem
``min_C sum_k |r_k - C y_k|^2`` over rotations, solved by the SVD of ``B = sum_k r_k y_k^T``:
``C_b0^i0 = U diag(1, 1, det U det V) V^T`` (Markley, "Attitude determination using vector
observations and the singular value decomposition", J. Astronaut. Sci. 36(3), 1988).  The attitude at
the window's end is ``C_b^n(T) = C_i0^n(T) C_b0^i0 C_b^b0(T)``.

Without a latitude prior (method ``"i0-nolat"``)
------------------------------------------------
``f^b0(t) = g Rot(e_p^b0, Omega t) up^b0``: the specific force sweeps a cone about the polar axis of
half-angle ``pi/2 - lat``, so ``y(t) = C_i0^b0 g r(t; lat)`` is a helix about the polar axis.  The same
least squares is solved over ``C_b0^i0``, ``lat`` and ``g`` (g free, so that a gravity anomaly or an
accelerometer scale error does not bias the latitude): for fixed ``lat`` Wahba gives the rotation and g in
closed form, so the profile ``s(lat)^2 / N(lat)`` (s: Wahba's sum of singular values, N: ``sum |r/g|^2``)
is maximised over a 0.25 deg grid, refined by golden section and polished by Gauss-Newton on all five
parameters.  The polar axis in b0 is ``C_i0^b0 e_p``, and the latitude is 90 deg less its angle to the
vertical, both from the IMU alone: no tilt enters ``f^n``, so tilt steps leave them unbiased.

Accuracy of the latitude without a prior (derived; leading order in Omega T)
-----------------------------------------------------------------------------
Over a window T the cone turns by only ``Omega T`` (0.022 rad in 300 s), and the latitude enters the loci
at second order in it.  In i0, with up u, east e, north n at t = 0, the velocity locus is

    v^i0(t) / g = u t + e cos(lat) Omega t^2/2 - (cos(lat) u - sin(lat) n) cos(lat) Omega^2 t^3/6 + O(t^4)

(the position locus integrates it once more).  The ``t`` term is levelling, the east ``t^2`` term is
gyrocompassing (its direction is east, its size ``g Omega cos(lat) / 2``), and a small turn of the frame
(3 parameters) can only add ``t`` terms to it (about north) or move it to north (about up): only its
size carries latitude, ``d/dlat = -g Omega sin(lat) t^2/2`` (the ``t^3`` term carries the sign of the
latitude and takes over at the equator).  Fitting the east locus with ``{1, t, t^2}`` (velocity:
``v0``, the turn, the latitude) or ``{t, t^2, t^3}`` (position) on [0, T], a disturbance of the east
locus bounded by D (velocity, m/s, or position, m: lever-arm motion, integration residual) moves the
fitted ``t^2`` (``t^3``) coefficient by at most ``D int|w| / T^2`` (``/ T^3``), ``int|w|`` the L1
norm of the least-squares weight function on [0, 1] (20/sqrt(3) = 11.55 and 34.99), so

    |d lat| <= 23.1 D_v / (g Omega |sin lat| T^2)      (velocity loci)
    |d lat| <= 210 D_p / (g Omega |sin lat| T^3)       (position loci)

The latitude error falls as ``1/T^2`` or ``1/T^3`` at a given disturbance.  At 45 deg over 300 s
(``g Omega sin(lat) T^3 = 1.36e4 m s``) a still ideal IMU (integration residual D_p ~ 1e-7 m) is
bounded to 2e-9 rad, and the tests' rocking base (IMU 0.8 m from the pivot, largest displacement
from its start 5.8 mm) to 9e-5 rad (18 arcsec) with the position loci; the errors found are 1e-13 rad
and 1.8 arcsec.  The bound is a worst case for a disturbance that conspires with the fit: one that
swings averages far below it (the velocity bound at the tests' 10 mm/s of sway is 5e-3 rad; the error
found is 8e-6 rad).

White noise gives (Cramer-Rao, same model; ARW N in rad/sqrt(s), VRW in m/s/sqrt(s))
``sigma_lat >= N / (Omega |sin lat| sqrt(T))`` from the gyros and
``sqrt(12) VRW / (g Omega |sin lat| T^1.5)`` from the accelerometers: the gyrocompass latitude's
``1/sin(lat)`` (the vertical Earth rate turns the body about the vertical, which gravity cannot see,
so it only shows in the ``t^3`` term).  Formula (4) of the paper, which uses the gyros' vertical
projection directly, is better on a still base (``N / (Omega sqrt(T))``) and fails on a rocking one.
:attr:`InertialAlignment.sigma` is not this bound but the exact first-order propagation through this
estimator (below), which the tests check by Monte Carlo.

Predicted 1-sigma
-----------------
The estimator is linearised about its solution: epoch errors ``e_k`` of the loci move the parameters
by ``-(J^T J)^-1 sum_k J_k^T e_k`` (J: Jacobian of the residuals).  The loci errors are integrals of the
sensor errors over the epoch intervals (attitude error ``psi(t) = int C_b^i0 d_omega``, velocity error
``int (-f^i0 x psi + C_b^i0 d_f)``, position its integral), so white noise (ARW, VRW per interval) and
biases (constant) map linearly into the estimate and into the misalignment at T,
``phi_n = -C_i0^n(T) (d_C + psi(T))`` (plus the latitude's share of ``C_i0^n(T)``), evaluated by
reverse cumulative sums in O(epochs).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ins_testbed.models.earth import OMEGA_IE, normal_gravity
from ins_testbed.models.frames import euler_from_dcm, quat_to_dcm

from ._inputs import check_not_polar
from .errors import ImuErrors, misalignment_to_euler_error
from .strapdown import (
    OBSERVATIONS,
    SUBCHUNK,
    StrapdownB0,
    SwayAlignment,
    check_dt,
    check_increments,
    check_method_latitude,
    dcm_n_i0,
    loci_basis,
    loci_i0,
    loci_i0_dlat,
    polar_axis_n,
    rotvec_to_dcm,
)

#: Fewest epochs an estimate needs (three non-parallel loci vectors).
MIN_EPOCHS = 3
#: Latitude grid of the profile search without a prior, rad (0.25 deg steps).
_LAT_GRID = np.deg2rad(np.linspace(-89.75, 89.75, 719))


@dataclass(frozen=True)
class InertialAlignment(SwayAlignment):
    """Result of :func:`i0_align`, :func:`i0_align_nolat` and :meth:`I0Aligner.estimate`.

    Besides the fields of :class:`align.strapdown.SwayAlignment`:

    Attributes
    ----------
    dcm_b0_i0 : ndarray, shape (3, 3)
        ``C_b0^i0``: the IMU frame at the first sample's start to ENU at that time (the attitude at t = 0).
    polar_axis_b0 : ndarray, shape (3,)
        Unit polar axis (Earth's rotation axis) in b0.
    gravity : float
        Magnitude of the specific force fitted, m/s^2 (WGS-84 normal gravity where the latitude is given).
    epochs : int
        Loci epochs used.
    observation : str
        ``"velocity"`` or ``"position"`` loci.
    hemisphere_z : float or None
        Without a latitude prior: the margin of the hemisphere decision, ``(J_other - J) / sd``, J the
        residual sums of squares of the best fits with the latitude in either hemisphere and sd the
        predicted 1-sigma of their difference, to first order (from ``errors``).  The sign of the latitude
        lives in the ``t^3`` term alone (``|lat|`` is set by the ``t^2`` term), so it is decided far less
        surely than ``sigma["latitude"]`` suggests on short or noisy windows.  A flag, not a calibrated
        probability: in the tests' Monte Carlo no run took the wrong hemisphere at z >= 2.3 (60 runs each
        at z = 2.3, 2.5, 4.4, 4.6), while at z = 0.2 to 0.9 a third did (first order, Phi(-z) says 0.18 to
        0.41).  None with the latitude given or without an error spec; inf for a noise-free spec.
    """

    dcm_b0_i0: np.ndarray
    polar_axis_b0: np.ndarray
    gravity: float
    epochs: int
    observation: str
    hemisphere_z: float | None


def _skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices (..., 3, 3) of vectors (..., 3): ``[v x] w = v x w``."""
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2)


def _drift_projector(t: np.ndarray, observation: str):
    """Remove from loci (K, 3) their least-squares component along the initial velocity's locus.

    An IMU swaying at t = 0 has a velocity ``v0`` there that the increments do not hold: it adds
    ``v0 t`` to the position loci (``v0`` to the velocity loci).  ``v0`` enters linearly, so it is
    eliminated exactly by projecting data and model alike (variable projection).
    """
    b = t if observation == "position" else np.ones_like(t)
    b = b / np.linalg.norm(b)

    def project(x: np.ndarray) -> np.ndarray:
        return x - np.multiply.outer(b, np.tensordot(b, x, axes=(0, 0)))

    return project


def _wahba(r: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The rotation C minimising ``sum_k |r_k - C y_k|^2`` (r, y: (K, 3)), by SVD."""
    u, _, vt = np.linalg.svd(r.T @ y)
    return u @ np.diag([1.0, 1.0, np.linalg.det(u) * np.linalg.det(vt)]) @ vt


def _profile(lat: np.ndarray, yb: np.ndarray, gram: np.ndarray):
    """Wahba's objective ``s^2 / N`` and the best g of each latitude (g free), for the basis-weighted loci.

    ``yb`` (3, 3): rows ``sum_k alpha_k y_k``, ``sum_k beta_k y_k``, ``sum_k gamma_k y_k``;
    ``gram`` (3, 3): the Gram matrix of (alpha, beta, gamma).
    """
    s, c = np.sin(lat)[..., None], np.cos(lat)[..., None]
    b = np.stack([c * yb[1], s * c * yb[2], yb[0] + s * s * yb[2]], axis=-2)  # sum_k r_k(lat)/g y_k^T
    u, sv, vt = np.linalg.svd(b)
    d = np.sign(np.linalg.det(u) * np.linalg.det(vt))
    total = sv[..., 0] + sv[..., 1] + d * sv[..., 2]
    s, c = s[..., 0], c[..., 0]
    # |r/g|^2 with u.e = e.e_p = 0 and u.e_p = sin(lat)
    n = c * c * gram[1, 1] + (s * c) ** 2 * gram[2, 2] + gram[0, 0] + 2 * s * s * gram[0, 2] + s**4 * gram[2, 2]
    return total * total / n, total / n


def _fit_hemisphere(basis, ys, yb, gram, north: bool):
    """The best fit (lat, g, C_b0^i0, residuals (K, 3)) with the latitude in one hemisphere (scaled loci)."""
    grid = _LAT_GRID[_LAT_GRID > 0] if north else _LAT_GRID[_LAT_GRID < 0]
    obj, _ = _profile(grid, yb, gram)
    i = int(np.argmax(obj))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    for _ in range(40):  # golden section: the bracket shrinks to 1e-10 of the grid step
        x1, x2 = b - ratio * (b - a), a + ratio * (b - a)
        f = _profile(np.array([x1, x2]), yb, gram)[0]
        a, b = (a, x2) if f[0] >= f[1] else (x1, b)
    lat = 0.5 * (a + b)
    g = float(_profile(np.array([lat]), yb, gram)[1][0])
    x = _wahba(g * loci_i0(basis, lat), ys)
    for _ in range(10):  # Gauss-Newton on (turn of C, lat, g): the profile's optimum to full precision
        z = ys @ x.T
        res = z - g * loci_i0(basis, lat)
        jac = np.concatenate(
            [-_skew(z), -g * loci_i0_dlat(basis, lat)[..., None], -loci_i0(basis, lat)[..., None]], axis=-1
        )
        step = np.linalg.lstsq(jac.reshape(-1, 5), -res.reshape(-1), rcond=None)[0]
        x = rotvec_to_dcm(step[:3]) @ x
        lat, g = lat + step[3], g + step[4]
        if np.max(np.abs(step[:4])) < 1e-15:
            break
    lat = float(np.clip(lat, -np.pi / 2, np.pi / 2))
    return lat, g, x, ys @ x.T - g * loci_i0(basis, lat)


def _fit_latitude(basis: np.ndarray, y: np.ndarray):
    """Latitude, gravity and C_b0^i0 fitted to the loci y (K, 3) without a prior (see the module docstring).

    ``basis`` and ``y`` come projected (:func:`_drift_projector`); the projection is linear, so the loci
    model stays ``C y = g r(lat)`` with the projected basis.  Each hemisphere has its own optimum (the
    sign of the latitude shows only in the ``t^3`` term); the better one is returned as
    ``(lat, g, C_b0^i0)``, with the other's ``(C_b0^i0, residuals (K, 3), m or m/s)`` and the gap of the
    two residual sums of squares (>= 0).
    """
    scale = 1.0 / np.max(np.abs(y))
    ys = y * scale
    yb, gram = basis.T @ ys, basis.T @ basis
    fits = [_fit_hemisphere(basis, ys, yb, gram, north) for north in (True, False)]
    loss = [float(np.sum(f[3] * f[3])) for f in fits]
    best, other = (fits[0], fits[1]) if loss[0] <= loss[1] else (fits[1], fits[0])
    gap = abs(loss[1] - loss[0]) / scale**2
    return (best[0], best[1] / scale, best[2]), (other[2], other[3] / scale), gap


def _sensitivities(interval, R, F, lam, observation):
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
    j_accel = mu @ R
    m_psibar = -dt * (mu @ _skew(F))  # u_i = -dt_i f_i x psibar_i + R_i (a_i + dt_i nabla)
    tail = np.cumsum(m_psibar[::-1], axis=0)[::-1] - m_psibar  # through psibar_m, m > i
    j_gyro = (0.5 * m_psibar + tail) @ R  # psibar_i = psi_{i-1} + R_i g_i / 2
    return j_gyro, j_accel, np.sum(j_gyro * dt, 0), np.sum(j_accel * dt, 0), R, np.sum(R * dt, 0)


def _error_moments(errors, interval, out_g, out_a, out_eps, out_nab):
    """Covariance (q, q) from the random errors, and mean (q,) from the deterministic biases, of outputs
    whose linear maps are given per epoch interval (white noise) and for the constant biases."""
    e = errors
    cov = np.einsum("k,kia,a,kja->ij", interval, out_g, np.square(e.arw), out_g)
    cov += np.einsum("k,kia,a,kja->ij", interval, out_a, np.square(e.vrw), out_a)
    cov += (out_eps * np.square(e.gyro_bias_sigma)) @ out_eps.T
    cov += (out_nab * np.square(e.accel_bias_sigma)) @ out_nab.T
    return cov, out_eps @ np.asarray(e.gyro_bias) + out_nab @ np.asarray(e.accel_bias)


def _euler_matrix(dcm: np.ndarray) -> np.ndarray:
    """Matrix (3, 3) from the misalignment phi_n to errors of (azimuth, pitch, roll), at ``dcm``."""
    return misalignment_to_euler_error(dcm, np.eye(3)).T


class I0Aligner:
    """Streaming inertial-frame alignment: feed increments in chunks, ask for the estimate at any time.

    Any chunking gives the same numbers, bit for bit, as the batch functions :func:`i0_align` and
    :func:`i0_align_nolat` on the whole record.  The estimate is for the end of the last sample fed.

    Parameters
    ----------
    dt : float
        Sample interval, s.
    latitude : float, optional
        Latitude prior, rad (method ``"i0"``); None to estimate it (method ``"i0-nolat"``).
    errors : ImuErrors, optional
        Error spec of the IMU: with it the estimate carries the predicted ``sigma`` (random biases and
        white noise) and ``bias_error`` (the deterministic biases).
    observation : {"velocity", "position"}
        Loci fitted: ``v^b0`` (default, PSINS ``aligni0``) or ``p^b0`` (Wu and Pan's position form).
    epoch_s : float
        Interval between loci epochs, s (rounded to whole samples; default 1 s).
    omega : float
        Earth rate, rad/s.
    """

    def __init__(self, dt, latitude=None, *, errors=None, observation="velocity", epoch_s=1.0, omega=OMEGA_IE):
        self.dt = check_dt(dt)
        self.latitude = None
        if latitude is not None:
            self.latitude = check_method_latitude(latitude)
            check_not_polar(self.latitude, "azimuth")
        if errors is not None and not isinstance(errors, ImuErrors):
            raise ValueError(f"errors must be an ImuErrors or None, got {type(errors).__name__}")
        self.errors = errors
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation = {observation!r} must be one of {', '.join(OBSERVATIONS)}")
        self.observation = observation
        try:
            epoch = float(epoch_s)
        except (TypeError, ValueError):
            raise ValueError(f"epoch_s = {epoch_s!r} must be a number of seconds") from None
        if not np.isfinite(epoch) or epoch < self.dt:
            raise ValueError(f"epoch_s = {epoch_s!r} s must be finite and >= dt = {self.dt:g} s")
        self.epoch_k = int(round(epoch / self.dt))
        omega = float(omega)
        if not np.isfinite(omega) or omega <= 0:
            raise ValueError(f"omega = {omega!r} rad/s must be finite and > 0")
        self.omega = omega
        self._sd = StrapdownB0(self.dt)
        self.reset()

    @property
    def method(self) -> str:
        return "i0" if self.latitude is not None else "i0-nolat"

    @property
    def n_samples(self) -> int:
        """Samples fed so far."""
        return self._sd.n

    def reset(self) -> None:
        """Forget every sample: the next one starts a new window (b0 and i0 at its start)."""
        self._sd.reset()
        self._epochs = []

    def with_latitude(self, latitude) -> I0Aligner:
        """A copy that aligns the samples fed so far with the latitude prior ``latitude`` (rad; method ``"i0"``).

        E.g. an ``i0-nolat`` aligner's own latitude estimate, without a second pass over the data: the
        copy's estimate equals :func:`i0_align` on the same samples with that latitude, bit for bit.  The
        copy can be fed on independently.
        """
        other = copy.copy(self)
        other.latitude = check_method_latitude(latitude)
        check_not_polar(other.latitude, "azimuth")
        other._sd = copy.deepcopy(self._sd)
        other._epochs = list(self._epochs)
        return other

    def update(self, dtheta_b, dvel_b) -> None:
        """Feed the next samples: delta angles (m, 3), rad, and delta velocities (m, 3), m/s, IMU frame."""
        th, dv = check_increments(dtheta_b, dvel_b, allow_empty=True)
        for s in range(0, th.shape[0], SUBCHUNK):  # bounded memory: only the epochs are kept
            st = self._sd.update(th[s : s + SUBCHUNK], dv[s : s + SUBCHUNK])
            sel = st.index % self.epoch_k == 0
            if np.any(sel):
                self._epochs.append((st.index[sel], st.q[sel], st.v_b0[sel], st.p_b0[sel]))

    def _gather(self):
        parts = list(self._epochs)
        if self._sd.n % self.epoch_k:
            sd = self._sd
            parts.append((np.array([sd.n]), sd.q[None], sd.v[None], sd.p[None]))
        if not parts:
            return None
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(4))

    def estimate(self) -> InertialAlignment:
        """The alignment at the end of the last sample fed (formulas in the module docstring)."""
        data = self._gather()
        k = 0 if data is None else data[0].size
        if k < MIN_EPOCHS:
            raise ValueError(
                f"i0 alignment needs at least {MIN_EPOCHS} loci epochs of epoch_s = {self.epoch_k * self.dt:g} s; "
                f"got {k} ({self._sd.n * self.dt:g} s of data)"
            )
        index, q, v, p = data
        t = index * self.dt
        project = _drift_projector(t, self.observation)
        y = project(p if self.observation == "position" else v)
        basis = project(loci_basis(t, self.observation, self.omega))
        other = None
        if self.latitude is not None:
            lat = self.latitude
            g = float(normal_gravity(lat))
            x = _wahba(g * loci_i0(basis, lat), y)
        else:
            (lat, g, x), other, gap = _fit_latitude(basis, y)
            check_not_polar(lat, "azimuth")
        c_end = dcm_n_i0(t[-1], lat, self.omega).T
        dcm = c_end @ x @ quat_to_dcm(q[-1])
        azimuth, pitch, roll = (float(a) for a in euler_from_dcm(dcm))
        sigma = bias_error = phi_cov = hemisphere_z = None
        if self.errors is not None:
            sigma, bias_error, phi_cov = self._predict(t, q, v, basis, lat, g, x, dcm, c_end)
            if other is not None:
                hemisphere_z = self._hemisphere_z(t, q, v, x, other, gap)
        return InertialAlignment(
            self.method,
            lat,
            azimuth,
            pitch,
            roll,
            dcm,
            sigma,
            bias_error,
            phi_cov,
            float(t[-1]),
            int(self._sd.n),
            x,
            x.T @ polar_axis_n(lat),
            g,
            k,
            self.observation,
            hemisphere_z,
        )

    def _intervals(self, t, q, v, x):
        """Length (K,), s, ``C_b^i0`` (K, 3, 3) and mean ``f^i0`` (K, 3), m/s^2, of each epoch interval."""
        interval = np.diff(np.concatenate([[0.0], t]))
        f = np.diff(np.concatenate([np.zeros((1, 3)), v]), axis=0) @ x.T / interval[:, None]
        return interval, x @ quat_to_dcm(q), f

    def _hemisphere_z(self, t, q, v, x, other, gap) -> float:
        """Margin of the hemisphere choice in units of its predicted noise (see :class:`InertialAlignment`).

        The other hemisphere's residual sum exceeds the chosen one's by ``gap``; to first order the
        errors move the gap by ``2 sum_k rho_k . e_k`` (rho: the other fit's residuals, in the chosen
        i0 frame; the envelope theorem), whose variance follows from the same linear maps as sigma.
        """
        x_other, rho = other
        lam = (rho @ x_other @ x.T)[:, None, :]  # (K, 1, 3): rho_k resolved in the chosen i0 frame
        interval, R, F = self._intervals(t, q, v, x)
        j_g, j_a, j_eps, j_nab, _, _ = _sensitivities(interval, R, F, lam, self.observation)
        var, _ = _error_moments(self.errors, interval, j_g, j_a, j_eps, j_nab)
        sd = 2.0 * float(np.sqrt(var[0, 0]))
        return float(gap / sd) if sd > 0 else float("inf")

    def _predict(self, t, q, v, basis, lat, g, x, dcm, c_end):
        """sigma, bias_error and phi_cov by first-order propagation (module docstring)."""
        r_tilde = loci_i0(basis, lat)
        jac = -_skew(g * r_tilde)  # d residual / d turn of C_b0^i0, i0 frame
        a_theta = -c_end
        if self.latitude is None:
            h = 1e-6
            d = dcm_n_i0(t[-1], lat + h, self.omega).T @ c_end.T
            mu = 0.5 * np.array([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]]) / h
            jac = np.concatenate([jac, -g * loci_i0_dlat(basis, lat)[..., None], -r_tilde[..., None]], axis=-1)
            a_theta = np.concatenate([-c_end, -mu[:, None], np.zeros((3, 1))], axis=1)
        normal = np.einsum("kiq,kir->qr", jac, jac)
        lam = -np.einsum("qr,kir->kqi", np.linalg.inv(normal), jac)
        interval, R, F = self._intervals(t, q, v, x)
        j_g, j_a, j_eps, j_nab, psi_g, psi_eps = _sensitivities(interval, R, F, lam, self.observation)
        out_g = np.concatenate([j_g, a_theta @ j_g - c_end @ psi_g], axis=1)
        out_a = np.concatenate([j_a, a_theta @ j_a], axis=1)
        out_eps = np.concatenate([j_eps, a_theta @ j_eps - c_end @ psi_eps], axis=0)
        out_nab = np.concatenate([j_nab, a_theta @ j_nab], axis=0)
        cov, bias = _error_moments(self.errors, interval, out_g, out_a, out_eps, out_nab)
        nq = a_theta.shape[1]
        phi_cov = cov[nq:, nq:]
        m = _euler_matrix(dcm)
        eul_cov = m @ phi_cov @ m.T
        eul_bias = m @ bias[nq:]
        lat_sigma = float(np.sqrt(cov[3, 3])) if self.latitude is None else 0.0
        lat_bias = float(bias[3]) if self.latitude is None else 0.0
        sig = np.sqrt(np.diag(eul_cov))
        sigma = {"latitude": lat_sigma, "azimuth": float(sig[0]), "roll": float(sig[2]), "pitch": float(sig[1])}
        bias_error = {
            "latitude": lat_bias,
            "azimuth": float(eul_bias[0]),
            "roll": float(eul_bias[2]),
            "pitch": float(eul_bias[1]),
        }
        return sigma, bias_error, phi_cov


def i0_align(dtheta_b, dvel_b, dt, latitude, **options) -> InertialAlignment:
    """Inertial-frame alignment with a latitude prior (PSINS ``aligni0``), batch form of :class:`I0Aligner`.

    Parameters
    ----------
    dtheta_b : array_like, shape (n, 3)
        Gyro increments (delta angles), IMU frame, rad.
    dvel_b : array_like, shape (n, 3)
        Accelerometer increments (delta velocities), IMU frame, m/s.
    dt : float
        Sample interval, s.
    latitude : float
        Latitude prior, rad.
    **options
        ``errors``, ``observation``, ``epoch_s``, ``omega`` of :class:`I0Aligner`.

    Returns
    -------
    InertialAlignment
        Attitude at the end of the record, ``method = "i0"``.
    """
    if latitude is None:
        raise ValueError("latitude = None: i0_align needs a latitude prior (use i0_align_nolat without one)")
    aligner = I0Aligner(dt, latitude, **options)
    aligner.update(dtheta_b, dvel_b)
    return aligner.estimate()


def i0_align_nolat(dtheta_b, dvel_b, dt, **options) -> InertialAlignment:
    """Inertial-frame alignment that estimates the latitude too (PSINS ``aligni0noL``), batch form.

    Parameters are those of :func:`i0_align` without ``latitude``.  The accuracy bound of the latitude
    is derived in the module docstring.

    Returns
    -------
    InertialAlignment
        Attitude at the end of the record and the latitude, ``method = "i0-nolat"``.
    """
    aligner = I0Aligner(dt, None, **options)
    aligner.update(dtheta_b, dvel_b)
    return aligner.estimate()
