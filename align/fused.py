"""The latitude of a short window without a prior, from both parts of the Earth rate (for method ``smooth``).

Why ``i0-nolat`` falls off on a short window
--------------------------------------------
The Earth rate ``Omega (0, cos lat, sin lat)`` (ENU) holds the latitude in both its horizontal and its
vertical part, and the white-noise bound of :mod:`align.bound` uses both: ``sigma_lat = N / (Omega sqrt(T))``
(N the ARW, rad/sqrt(s)).  ``i0-nolat`` reads it from the loci's ``t^2`` term alone (:mod:`align.inertial`),
the size of the horizontal Earth rate, ``d/dlat (Omega cos lat) = -Omega sin lat``: ``1 / |sin lat|`` worse
than the bound from the gyros, and on a swaying base the IMU's lever-arm velocity (mm/s) enters that term
with a weight that falls as ``1 / T^2`` only.  Over 60 s of the testbed's ``rocking`` preset (navigation
IMU, 45 deg) i0-nolat's latitude errs 1000 arcsec (median of 20 runs) against its own 1-sigma of 410 and
the bound's 221, and its sign (from the ``t^3`` term) is wrong in half of the runs.

The vertical part
-----------------
The body turns with the Earth by ``Omega T`` about the polar axis; its sway turns it about its own
horizontal axes (a parked vehicle rocks and settles on its springs; its tyres hold its yaw).  So, with
``X = C_b0^i0`` from the loci and ``C_b^b0(T)`` from the gyros, the body's rotation relative to the
Earth over the window,

.. code-block:: text

    R(T; lat) = Rot(p_b0(lat), -Omega T) C_b^b0(T),      p_b0(lat) = X^T (0, cos lat, sin lat)

(``p_b0`` the polar axis in the IMU frame at t = 0), has no component about the IMU's z axis at the
true latitude: the latitude is the root of ``z(lat) = [log R(T; lat)]_z`` (Newton on the exact rotation
vector, so that the sway's own tilts, up to degrees, leave no second-order term).  Its slope is
``dz/dlat = -Omega T cos(lat)`` for a level IMU, so its white-noise 1-sigma is
``N_z sqrt(T) / (Omega T cos lat)``: the vertical gyro's ``1 / cos lat`` share of the bound (formula (4)
of the static method, made immune to the sway's tilts).  It is independent of the loci's latitude (other
gyro axes, the accelerometers), and the two fused by inverse variance reach the bound at 45 deg.

Where the body tilts and yaws
-----------------------------
A parked body tilts about axes fixed in it (its suspension's), and they need not be normal to the IMU's
z axis (a mounting error, a roll axis that is not level): each tilt then turns the IMU about its z axis by a
fixed share ``k`` of its turn about x and y.  On the testbed's ``settling`` preset (a passenger's slides
tilt the body by 0.05-0.3 deg and the tilt stays) ``k`` is about 0.003, so the slides turn the IMU about z by
1-4 arcsec over 60 s, and 1 arcsec of such a turn over a 60 s window at 45 deg moves this latitude by 330
arcsec.  So the increments of the track over the 1 s epochs are fitted as ``d_z = k . d_xy + w`` for the
latitude and ``k`` together (:func:`vertical_fit`; the gyros measure ``d_xy``, the tilts, to far better than
``k`` needs), which costs the latitude only the variance of the few epochs that fix ``k``
(:attr:`VerticalFit.inflation`).  A yaw of the body that no tilt explains (a vehicle that slides as its load
shifts) is read as Earth rate; the epochs whose residual increment stands out are left out (yaw events),
and the residual track ``sum (d_z - k . d_xy)`` at every epoch, 0 at both ends by construction, wanders
about its chord by the gyro's random walk (a Brownian bridge, mean square ``N_z^2 T / 6``) and by any yaw
left: the excess of its mean square over the bridge's is taken as the variance of the yaw the window's end
may hold (:attr:`LatitudeFusion.yaw_wander`), added to this latitude's variance.  Likewise the loci's
latitude carries, besides i0-nolat's own white-noise 1-sigma, the a-posteriori spread of its fit (the loci
residuals' mean square times the least-squares covariance of the latitude): the sway's lever-arm velocity
that the white-noise model leaves out.

What it gives
-------------
The fused latitude (its sign that of the vertical latitude, which ``Omega T sin lat`` decides far more
surely than the loci's ``t^3`` term: 640 arcsec of rotation in 60 s at 45 deg against a gyro random walk
of 1 arcsec), its 1-sigma, each part with its own, and the epochs free of yaw events: the linearisation
point and the vertical-turn measurement of :mod:`align.smoother` (method ``smooth``).

Pure numpy; angles in rad, times in s, frames as in :mod:`align.strapdown` (b0, i0) and ENU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ins_testbed.align.errors import ImuErrors
from ins_testbed.align.fine_blocks import Blocks
from ins_testbed.align.inertial_fit import drift_projector
from ins_testbed.align.linalg import skew
from ins_testbed.align.loci import loci_basis, loci_i0, loci_i0_dlat
from ins_testbed.align.quaternions import quat_from_rotvec, quat_mul, quat_to_rotvec
from ins_testbed.models.earth import OMEGA_IE

#: Fewest 1 s epochs the fusion needs (the loci fit's 5 parameters and 3 of the initial velocity, and a few
#: degrees of freedom for its residual spread).
MIN_EPOCHS = 12
#: Newton steps on the vertical latitude (quadratic convergence: 3 reach 1e-12 rad from i0-nolat's).
NEWTON_STEPS = 4
#: End-point variance over the mean square of a bridge (0 at both ends) of a random walk or of one step at a
#: uniformly random time: both 6 (``T / (T / 6)``; ``h^2 / (h^2 / 6)``).
BRIDGE_FACTOR = 6.0
#: An epoch whose turn about z departs from the median by more than this many sigmas holds a yaw of the body.
YAW_EVENT_SIGMAS = 5.0
#: Most lags of the residuals' autocorrelation summed (epochs; a sway correlated longer is counted to here).
MAX_LAG = 120
#: Latitude step of the numerical derivative of ``z(lat)``, rad.
DLAT = 1e-6
#: Prior 1-sigma of the turn about the IMU's z per turn about its x and y (:func:`vertical_fit`'s ``k``).
COUPLING_SIGMA = 0.05
#: A vertical fit whose kept residuals' mean square exceeds this many times the gyro's random walk over an
#: epoch squared is no solution (it began in the wrong hemisphere, and took the Earth rate for yaw events):
#: :func:`vertical_fit` begins again from the equator.
MAX_FIT_CHI2 = 25.0


@dataclass(frozen=True)
class LatitudeFusion:
    """The latitude of ``fused`` and its two parts (rad; 1-sigmas None without an error spec).

    Attributes
    ----------
    latitude, sigma : float, float or None
        The fused latitude and its 1-sigma.
    loci, loci_sigma : float, float or None
        i0-nolat's ``|lat|`` with the vertical latitude's sign, and its 1-sigma: i0-nolat's own and the
        fit's a-posteriori spread (module docstring) together.
    vertical, vertical_sigma : float, float or None
        The latitude of the body's turn about its z axis, and its 1-sigma (white noise, the z gyro's bias,
        the yaw wander).
    yaw_wander : float
        Yaw (rad) the window's track holds beyond the gyro's random walk (0 where it holds none).
    loci_weight, vertical_weight : float
        The two latitudes' 1-sigmas by the spec that weighed them (the measured white noise without a spec).
    quiet : ndarray of bool (K,) or None
        The epochs that held no yaw event (:func:`vertical_latitude`'s ``kept``).
    """

    latitude: float
    sigma: float | None
    loci: float
    loci_sigma: float | None
    vertical: float
    vertical_sigma: float | None
    yaw_wander: float
    loci_weight: float = math.nan
    vertical_weight: float = math.nan
    quiet: np.ndarray | None = None


def turn_track(x: np.ndarray, q: np.ndarray, t: np.ndarray, lat: float, omega: float = OMEGA_IE) -> np.ndarray:
    """The body's rotation relative to the Earth from the window's start to each epoch, as a rotation vector
    in the IMU frame at t = 0, rad, (K, 3).

    ``x`` is ``C_b0^i0`` (3, 3), ``q`` the unit quaternions (K, 4) of ``C_b^b0`` at the epochs ``t`` (K,), s.
    """
    p = x.T @ np.array([0.0, math.cos(lat), math.sin(lat)])
    earth = quat_from_rotvec(-omega * np.asarray(t, dtype=float)[:, None] * p[None, :])
    return quat_to_rotvec(quat_mul(earth, q))


def yaw_track(x: np.ndarray, q: np.ndarray, t: np.ndarray, lat: float, omega: float = OMEGA_IE) -> np.ndarray:
    """``z(t_k; lat)``: the z component of :func:`turn_track`, rad, (K,)."""
    return turn_track(x, q, t, lat, omega)[:, 2]


@dataclass(frozen=True)
class VerticalFit:
    """What :func:`vertical_fit` found (rad, rad/rad).

    Attributes
    ----------
    latitude, slope : float, float
        The latitude at which the turn about z that the tilts do not explain is nil, and the derivative of
        the kept increments' sum with respect to the latitude.
    kept : ndarray of bool (K,)
        The epochs used (no yaw event).
    coupling : ndarray (2,)
        ``k``: the turn about z per turn about the IMU's x and y axes (the tilt axes' z component).
    inflation : float
        The latitude's variance over what it would be with ``k`` known (>= 1).
    residual : ndarray (K,)
        The kept epochs' increments of the turn about z less ``k`` times those about x and y, at the
        latitude (0 at the epochs left out).
    """

    latitude: float
    slope: float
    kept: np.ndarray
    coupling: np.ndarray
    inflation: float
    residual: np.ndarray


def _events(r: np.ndarray, noise: float) -> np.ndarray:
    """The epochs (K,) to keep: those whose increment ``r`` departs from the median by at most
    :data:`YAW_EVENT_SIGMAS` times the larger of ``noise`` and the robust spread, and not next to one that does."""
    dev = np.abs(r - np.median(r))
    event = dev > YAW_EVENT_SIGMAS * max(noise, 1.4826 * float(np.median(dev)))
    near = event.copy()  # an event's neighbouring epochs hold its edges
    near[1:] |= event[:-1]
    near[:-1] |= event[1:]
    return ~near


def vertical_fit(x, q, t, lat0: float, noise: float, omega: float = OMEGA_IE) -> VerticalFit:
    """:func:`_fit_from` ``lat0``; where that is no solution (its kept residuals' mean square over ``noise``
    squared above :data:`MAX_FIT_CHI2`, or a latitude clipped at a pole: a start in the wrong hemisphere,
    whose first step overshoots, and whose Earth rate the event test may then leave out as yaw), the better of
    it and :func:`_fit_from` the equator (the one from the equator, after a pole; from there the first
    step, over every epoch, lands near the latitude whatever its sign).  The other arguments and the
    result as :func:`_fit_from`."""
    fit = _fit_from(x, q, t, lat0, noise, omega)
    at_pole = abs(fit.latitude) >= 0.5 * math.pi  # a step from the wrong hemisphere clipped there: no slope
    if lat0 == 0.0 or (_chi2(fit, noise) <= MAX_FIT_CHI2 and not at_pole):
        return fit
    again = _fit_from(x, q, t, 0.0, noise, omega)
    return again if at_pole or _chi2(again, noise) < _chi2(fit, noise) else fit


def _chi2(fit: VerticalFit, noise: float) -> float:
    """The mean square of a fit's kept residuals over ``noise`` (rad) squared."""
    n = max(int(np.count_nonzero(fit.kept)), 1)
    return float(np.sum(fit.residual**2)) / n / max(noise, 1e-30) ** 2


def _fit_from(x, q, t, lat0: float, noise: float, omega: float = OMEGA_IE) -> VerticalFit:
    """The latitude at which the body's turn about its z axis over the window, less what its tilts explain,
    is nil.

    A parked body tilts about axes fixed in it (its suspension's) that need not be normal to the IMU's z:
    each tilt then turns the IMU about z by ``k`` times its turn about x and y (``k`` (2,) the axes' z
    component; the testbed's ``settling`` preset: about 0.003, so a slide of 0.3 deg turns it by 3 arcsec,
    which is 1000 arcsec of latitude).  The increments ``d`` (K, 3) of :func:`turn_track` over the epochs
    are fitted by Gauss-Newton as ``d_z = k . d_xy + w`` (``w`` the gyro's random walk, independent from epoch
    to epoch) for the latitude and ``k`` together (``k`` with a prior of :data:`COUPLING_SIGMA`, so that a
    still base, whose ``d_xy`` is noise, leaves it near 0).  Epochs whose residual increment departs from the
    median by more than :data:`YAW_EVENT_SIGMAS` times the larger of ``noise`` (the gyro's random walk over
    one epoch, rad) and the residuals' robust spread (a yaw of the body: a slide), and their neighbours, are
    left out.  ``x``, ``q``, ``t`` as in :func:`turn_track`; ``lat0`` the start, rad.
    """
    lat, k = float(lat0), np.zeros(2)
    kept = np.ones(len(t), dtype=bool)
    slope, inflation = 0.0, 1.0
    prior = np.diag([0.0, 1.0, 1.0]) * (max(noise, 1e-30) / COUPLING_SIGMA)
    for step in range(NEWTON_STEPS):
        d, d_up, d_down = (np.diff(turn_track(x, q, t, lat + s, omega), axis=0, prepend=0.0) for s in (0, DLAT, -DLAT))
        jac = (d_up - d_down) @ np.array([-k[0], -k[1], 1.0]) / (2.0 * DLAT)  # of d_z - k . d_xy
        if step > 0:
            kept = _events(d[:, 2] - d[:, :2] @ k, noise)
        a = np.column_stack([jac, d[:, :2]])[kept]
        if not np.any(a[:, 0]):
            break
        sol = np.linalg.lstsq(np.vstack([a, prior]), np.concatenate([d[kept, 2], np.zeros(3)]), rcond=None)[0]
        k, slope = sol[1:], float(np.sum(jac[kept]))
        inflation = float(np.linalg.inv(a.T @ a + prior.T @ prior)[0, 0] * np.sum(a[:, 0] ** 2))
        lat = float(np.clip(lat - sol[0], -0.5 * math.pi, 0.5 * math.pi))
    d = np.diff(turn_track(x, q, t, lat, omega), axis=0, prepend=0.0)
    r = np.where(kept, d[:, 2] - d[:, :2] @ k, 0.0)
    return VerticalFit(lat, slope, kept, k, max(inflation, 1.0), r)


def vertical_latitude(x, q, t, lat0: float, noise: float, omega: float = OMEGA_IE):
    """:func:`vertical_fit`'s ``(latitude, slope, kept)``."""
    fit = vertical_fit(x, q, t, lat0, noise, omega)
    return fit.latitude, fit.slope, fit.kept


def loci_spread(x, gravity: float, lat: float, t, v, omega: float = OMEGA_IE) -> float:
    """A-posteriori 1-sigma (rad) of the loci fit's latitude: the velocity loci ``v`` (K, 3), m/s, at epochs
    ``t`` (K,) s, about the fit ``X v = g r(t; lat)`` (the drift of the initial velocity projected out),
    their residuals' mean square times the least-squares covariance of the latitude (5 parameters: the turn
    of X, the latitude and g)."""
    project = drift_projector(t, "velocity")
    basis = project(loci_basis(t, "velocity", omega))
    z = project(np.asarray(v, dtype=float)) @ x.T
    res = z - gravity * loci_i0(basis, lat)
    cols = [-skew(z), -gravity * loci_i0_dlat(basis, lat)[..., None], -loci_i0(basis, lat)[..., None]]
    jac = np.concatenate(cols, axis=-1).reshape(-1, 5)
    dof = max(res.size - 8, 1)
    cov = np.linalg.pinv(jac.T @ jac) * float(np.sum(res * res)) / dof * correlation_factor(res)
    return math.sqrt(max(float(cov[3, 3]), 0.0))


def correlation_factor(res: np.ndarray) -> float:
    """Variance inflation of a mean over residuals (K, 3) correlated from epoch to epoch: ``1 + 2 sum rho_j``
    over the lags j whose autocorrelation rho_j (pooled over the axes) is positive up to the first that is
    not (the effective number of independent epochs is K over it); at least 1."""
    r = res - res.mean(axis=0)
    c0 = float(np.sum(r * r))
    if c0 == 0.0:
        return 1.0
    total = 1.0
    for j in range(1, min(r.shape[0] // 2, MAX_LAG + 1)):
        rho = float(np.sum(r[j:] * r[:-j])) / c0
        if rho <= 0.0:
            break
        total += 2.0 * rho
    return total


def _vertical_sigma(errors: ImuErrors, duration: float, slope: float, wander: float, inflation: float = 1.0) -> float:
    """1-sigma (rad) of the vertical latitude: the z gyro's white noise (its variance times ``inflation``, the
    share the tilt coupling's fit takes) and constant (and drifting) bias over the window, and the yaw wander."""
    var_markov, _ = errors.markov_var()
    bias_var = float(np.square(errors.gyro_bias_sigma)[2]) + var_markov
    var = float(np.square(errors.arw)[2]) * duration * inflation + bias_var * duration**2 + wander**2
    return math.sqrt(var) / abs(slope)


def fuse_latitude(nl, blocks: Blocks, dt: float, errors: ImuErrors | None, weights: ImuErrors) -> LatitudeFusion:
    """The latitude of ``fused`` (module docstring) from i0-nolat's estimate ``nl``
    (:class:`align.InertialAlignment`) and the window's 1 s blocks (:class:`align.fine_blocks.Blocks`:
    ``C_b^b0`` and the velocity increments at each block's end), ``dt`` the sample interval, s.

    ``errors`` is the IMU's spec (its 1-sigmas are reported; None: none are), ``weights`` the spec that
    weighs the two latitudes (the same, or the white noise measured on the window where there is none).
    """
    if len(blocks) < MIN_EPOCHS:
        raise ValueError(f"fused needs at least {MIN_EPOCHS} s of window (1 s epochs); got {len(blocks)}")
    t = blocks.ends * dt
    v = np.cumsum(blocks.mom[:, 0], axis=0)  # v^b0 at each block's end, m/s
    x = nl.dcm_b0_i0
    tau = float(np.median(np.diff(t, prepend=0.0)))
    fit = vertical_fit(x, blocks.q, t, nl.latitude, float(weights.arw[2]) * math.sqrt(tau))
    lat_v, slope, kept = fit.latitude, fit.slope, fit.kept
    quiet = tau * float(np.count_nonzero(kept))  # s of window that the vertical latitude uses
    track = np.cumsum(fit.residual)
    bridge = float(np.square(weights.arw)[2]) * quiet / 6.0
    wander = math.sqrt(BRIDGE_FACTOR * max(float(np.mean(track[kept] ** 2)) - bridge, 0.0))
    lat_l = math.copysign(abs(nl.latitude), lat_v)
    spread = loci_spread(x, nl.gravity, nl.latitude, t, v)
    own = 0.0 if nl.sigma is None else nl.sigma["latitude"]
    w_l, w_v = math.hypot(own, spread), _vertical_sigma(weights, quiet, slope, wander, fit.inflation)
    lat = lat_v if w_v == 0.0 else (lat_l if w_l == 0.0 else (lat_l / w_l**2 + lat_v / w_v**2) / (w_l**-2 + w_v**-2))
    s_l = s_v = sigma = None
    if errors is not None and nl.sigma is not None:
        s_l, s_v = w_l, _vertical_sigma(errors, quiet, slope, wander, fit.inflation)
        sigma = min(s_l, s_v) if 0.0 in (s_l, s_v) else s_l * s_v / math.hypot(s_l, s_v)
    return LatitudeFusion(float(lat), sigma, lat_l, s_l, lat_v, s_v, wander, w_l, w_v, kept)
