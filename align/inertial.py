"""Inertial-frame (i0) alignment on a swaying base, with or without a latitude prior.

PSINS ``aligni0`` / ``aligni0noL`` (Yan Gongmin's toolbox); Silson, "Coarse alignment of a ship's strapdown
inertial attitude reference system using velocity loci", IEEE Trans. Instrum. Meas. 60(6), 2011; Wu and Pan,
"Velocity/position integration formula, parts I and II", IEEE TAES 49(2), 2013.  Frames and the strapdown
integration in b0 are in :mod:`align.strapdown`, the closed-form loci of the Earth in i0 in :mod:`align.loci`.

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
Sensor errors propagated to first order, and the IMU's sway velocity that the 1 s epochs alias into the
loci: :mod:`align.inertial_errors`; the fits (Wahba, the elimination of ``v0``, the profile search without
a prior): :mod:`align.inertial_fit`.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from ins_testbed.align._inputs import POLE_LATITUDE_LIMIT, check_not_polar
from ins_testbed.align.errors import ImuErrors
from ins_testbed.align.inertial_errors import hemisphere_margin, predicted_errors
from ins_testbed.align.inertial_fit import LatitudeSaturated, drift_projector, fit_latitude, wahba
from ins_testbed.align.loci import OBSERVATIONS, dcm_n_i0, loci_basis, loci_i0, polar_axis_n
from ins_testbed.align.strapdown import SUBCHUNK, StrapdownB0, check_dt, check_increments
from ins_testbed.align.sway_result import SwayAlignment, check_method_latitude
from ins_testbed.models.earth import OMEGA_IE, normal_gravity
from ins_testbed.models.frames import euler_from_dcm, quat_to_dcm

#: Fewest epochs an estimate needs (three non-parallel loci vectors).
MIN_EPOCHS = 3


@dataclass(frozen=True)
class InertialAlignment(SwayAlignment):
    """Result of :func:`i0_align`, :func:`i0_align_nolat` and :meth:`I0Aligner.estimate`.

    Besides the fields of :class:`align.sway_result.SwayAlignment`:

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
        predicted 1-sigma of their difference, to first order (from ``errors``, drifting biases
        included: a Gauss-Markov bias changes over the window and so moves the ``t^3`` term, which a
        constant bias hardly does).  The sign of the latitude lives in the ``t^3`` term alone (``|lat|``
        is set by the ``t^2`` term), so it is decided far less surely than ``sigma["latitude"]``
        suggests on short or noisy windows.  None with the latitude given or without an error spec; inf
        for a noise-free spec.  :attr:`hemisphere_p_wrong` turns it into a probability.
    start_cov : ndarray (3, 9) or None
        Covariance of the misalignment at the window's start (rad) with itself and with the turn-on gyro
        (rad/s) and accelerometer (m/s^2) biases, IMU frame (:func:`align.inertial_errors.predicted_errors`):
        the prior of a Kalman filter started from this solution (:class:`align.methods.WindowAligner`).
        None without an error spec.
    """

    dcm_b0_i0: np.ndarray
    polar_axis_b0: np.ndarray
    gravity: float
    epochs: int
    observation: str
    hemisphere_z: float | None
    start_cov: np.ndarray | None = None

    @property
    def hemisphere_p_wrong(self) -> float | None:
        """Chance that the latitude's sign is the wrong one, ``Phi(-hemisphere_z)`` (None where z is None).

        To first order the gap of the two hemispheres' fits is normal about its noise-free value with the
        predicted sd; with no prior on that value the wrong sign has this probability.  On static 600 s
        streams at 31.5 deg with a 0.1 deg/h Gauss-Markov gyro bias (tau 100 s) it predicted 3.2 wrong
        hemispheres in 20 runs and 2 were (at z = 0.04 and 0.07; a spec that takes the drift for a constant
        bias read z = 2.3 and 3.3 there and predicted 0.012): tests/align/test_honest_sigmas.py checks such
        counts against this probability.
        """
        z = self.hemisphere_z
        return None if z is None else 0.5 * math.erfc(z / math.sqrt(2.0))


class EpochStore:
    """The loci epochs an :class:`I0Aligner` keeps, in arrays grown by doubling (88 bytes an epoch): the
    sample count, ``C_b^b0`` (unit quaternion, scalar first), ``v^b0`` (m/s) and ``p^b0`` (m) at each."""

    def __init__(self):
        self._n = 0
        self._a = (np.empty(0, dtype=int), np.empty((0, 4)), np.empty((0, 3)), np.empty((0, 3)))

    def __len__(self) -> int:
        return self._n

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays kept (their capacity)."""
        return sum(a.nbytes for a in self._a)

    def append(self, index, q, v, p) -> None:
        """Keep m more epochs: ``index`` (m,), ``q`` (m, 4), ``v`` and ``p`` (m, 3)."""
        n, m = self._n, len(index)
        if n + m > self._a[0].shape[0]:
            cap = max(64, 2 * (n + m))
            self._a = tuple(np.concatenate([a[:n], np.empty((cap - n, *a.shape[1:]), a.dtype)]) for a in self._a)
        for a, x in zip(self._a, (index, q, v, p)):
            a[n : n + m] = x
        self._n = n + m

    def arrays(self) -> tuple:
        """The epochs kept: index (k,), q (k, 4), v (k, 3), p (k, 3) (views, contiguous)."""
        return tuple(a[: self._n] for a in self._a)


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
        self._epochs = EpochStore()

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
        other._epochs = copy.deepcopy(self._epochs)
        return other

    def update(self, dtheta_b, dvel_b, steps=None) -> None:
        """Feed the next samples: delta angles (m, 3), rad, and delta velocities (m, 3), m/s, IMU frame.

        ``steps``, if given, is called with the b0 strapdown solution of each piece of at most
        :data:`align.strapdown.SUBCHUNK` samples (an :class:`align.strapdown.StrapdownSteps`, in time
        order): a consumer of the same integration (:meth:`align.fine_blocks.KfBlocks.feed`) then needs
        no second one.
        """
        th, dv = check_increments(dtheta_b, dvel_b, allow_empty=True)
        for s in range(0, th.shape[0], SUBCHUNK):  # bounded memory: only the epochs are kept
            st = self._sd.update(th[s : s + SUBCHUNK], dv[s : s + SUBCHUNK])
            sel = st.index % self.epoch_k == 0
            if np.any(sel):
                self._epochs.append(st.index[sel], st.q[sel], st.v_b0[sel], st.p_b0[sel])
            if steps is not None:
                steps(st)

    def _gather(self):
        parts = [self._epochs.arrays()] if len(self._epochs) else []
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
        project = drift_projector(t, self.observation)
        y = project(p if self.observation == "position" else v)
        basis = project(loci_basis(t, self.observation, self.omega))
        other = None
        if self.latitude is not None:
            lat = self.latitude
            g = float(normal_gravity(lat))
            x = wahba(g * loci_i0(basis, lat), y)
        else:
            (lat, g, x), other, gap = fit_latitude(basis, y)
            if abs(lat) > POLE_LATITUDE_LIMIT:
                raise LatitudeSaturated(lat)
        c_end = dcm_n_i0(t[-1], lat, self.omega).T
        dcm = c_end @ x @ quat_to_dcm(q[-1])
        azimuth, pitch, roll = (float(a) for a in euler_from_dcm(dcm))
        sigma = bias_error = phi_cov = hemisphere_z = start_cov = None
        if self.errors is not None:
            fitted = self.latitude is None
            sigma, bias_error, phi_cov, start_cov = predicted_errors(
                self.errors, self.observation, self.omega, fitted, t, q, (v, p), basis, lat, g, x, dcm, c_end
            )
            if other is not None:
                hemisphere_z = hemisphere_margin(self.errors, self.observation, t, q, v, x, other, gap)
        return InertialAlignment(
            method=self.method,
            latitude=lat,
            azimuth=azimuth,
            pitch=pitch,
            roll=roll,
            dcm=dcm,
            sigma=sigma,
            bias_error=bias_error,
            phi_cov=phi_cov,
            duration=float(t[-1]),
            n_samples=int(self._sd.n),
            dcm_b0_i0=x,
            polar_axis_b0=x.T @ polar_axis_n(lat),
            gravity=g,
            epochs=k,
            observation=self.observation,
            hemisphere_z=hemisphere_z,
            start_cov=start_cov,
        )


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
