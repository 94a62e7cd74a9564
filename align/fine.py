"""Kalman fine alignment with zero-velocity measurements, at rest or on a swaying base (PSINS ``alignvn``).

Titterton and Weston, "Strapdown Inertial Navigation Technology", 2nd ed., ch. 10 (fine alignment) and
ch. 12 (the error equations); Yan Gongmin's PSINS toolbox, ``alignvn``.  Frames and misalignment
convention: :mod:`align.errors` (PSINS: the computed body-to-ENU DCM is ``(I - [phi x]) C_b^n``) and
:mod:`align.strapdown` (b0, i0).

Navigation solution
-------------------
The filter starts from a coarse attitude ``C_b^n(0)`` (:func:`align.coarse_align`, :func:`align.i0_align`
on earlier data, or any guess within a few degrees) and runs the strapdown solution of a parked vehicle
(no transport rate): ``C_b^n(t) = C_i0^n(t) X C_b^b0(t)``, ``X = C_b0^i0`` (initially ``C_b^n(0)``),
``C_b^b0`` from :class:`align.strapdown.StrapdownB0`, and the ground velocity
``v^n += C_i0^n(t_mid) X dv^b0 - g up dt`` per sample (WGS-84 normal gravity; Coriolis ``2 Omega x v``
left out: below 1.5e-7 m/s^2 at v < 1 mm/s).  Over a block of k samples X is constant, so the block's
velocity increment follows from three moments of the b0 increments about the block's middle
(:meth:`KfAligner._cycle`), formed for all blocks at once: the per-sample work is vectorised, the filter
runs once per block.

Error states and model (12, and 3 a drifting-bias term): ``x = (phi_n, dv_n, eps_b, nabla_b, d_1 .. d_m)``
    phi'  = -w_ie^n x phi - C_b^n eps_b - sum d_gyro - C_b^n w_g  (w_g: gyro white noise, PSD ARW^2)
    dv'   =  f^n x phi + C_b^n nabla_b + sum d_accel + C_b^n w_a  (w_a: accelerometer white noise, PSD VRW^2)
    eps', nabla' = 0                                             (random constants, prior bias sigmas)
    d_j'  = -d_j / tau_j + w_j                                   (the spec's Gauss-Markov terms, ENU triads)
``F`` is constant, and so are its exact discretisation over a block (Van Loan's integrals,
:class:`align.fine_model.BlockModel`, which says why the drift needs its states) and ``Q_d``: its ``C_b^n``
is the start attitude and its ``f^n`` is ``g up``. A parked body turns only by its sway (tenths of a degree),
which the model leaves out together with the little information that turn carries; any attitude that the
filter computes instead would turn for no physical reason and read to the model as the body turning against
its biases (the information of a multi-position alignment, which the body never had).  The fed-back estimate jumps
by up to the starting error while the filter converges (the tilt sigma then fell 14 % below its limit
with a 0.6 deg start error), and the start attitude carried by the gyros drifts by that error times
the Earth rate (the tilt sigma fell by 97 %).  Likewise the measured specific force: the accelerometer
noise of a block's mean (5 ug over 1 s for a navigation-grade VRW) would look like horizontal
acceleration, through which ``f x phi`` makes the azimuth seem observable (2 % below its limit).

Measurement
    At the end of every block (``update_s``, default 1 s) the computed velocity is the measurement of
    ``dv_n``: ``z = v^n``, ``H = [0 I 0 0]``, ``R = zupt_sigma^2 I``.  The filter assumes the IMU's true
    velocity is zero-mean white noise of that sigma.  On a swaying base the IMU sits away from the pivot,
    so it moves at ``w x l`` (lever arm l): the filter does not model the lever arm; it treats this
    swinging velocity as measurement noise, so ``zupt_sigma`` must cover it (0.1 deg of rocking at 1 Hz
    1 m from the pivot is 1.1e-2 m/s), and since a periodic sway is correlated from one update to the
    next, the reported covariance is somewhat optimistic under strong sway.  A tilt step's lasting
    lever-arm displacement (mm) is a velocity pulse, which the same noise covers.
Closed loop
    After each update ``phi`` is fed back into X (``X <- Rot(C_n^i0 phi) X``) and ``dv`` into ``v``, and
    both are reset; the biases stay in the state (the increments are not compensated, the model carries
    their effect).  The Joseph form keeps P symmetric and positive (with ``H = [0 I 0 0]`` it is
    ``P - K H P - (K H P)^T + K S K^T``, S the innovation covariance: no n x n products with I - K H).

What the covariance must show (and the tests check)
    At rest the east gyro bias cannot be told from an azimuth error (both tilt the east axis at the
    same rate), nor the horizontal accelerometer biases from tilt.  P therefore converges to the static
    limits of :mod:`align.errors`, from above: ``sigma_azimuth -> sqrt((sigma_eps_E / (Omega cos lat))^2
    + (sigma_nabla_E tan(lat) / g)^2)``.  Exactly, the unobservable directions are ``phi`` with
    ``nabla_E = g phi_N``, ``nabla_N = -g phi_E``, ``eps_n = -w_ie x phi`` and P tends to the inverse of
    the information the bias and start priors hold on them: the tilt limit is ``sigma_nabla / g``
    lowered a little by the gyro-bias prior (``eps_N = -Omega sin(lat) phi_E`` ties phi_E to it too:
    10.28 instead of 10.31 arcsec for 50 ug and 0.01 deg/h), the azimuth limit lowered by the start
    prior (a 1/4000 share for a 20 deg start sigma).

Batch and streaming
    :func:`kf_align` feeds the record to a :class:`KfAligner`; the blocks are aligned on the absolute
    sample index, so any chunking gives bit-identical numbers.  The estimate is that of the last
    completed block: up to ``k - 1`` trailing samples wait for the next update.  Of a block's increments
    the filter needs 13 numbers that depend on neither its start nor its latitude (:mod:`align.fine_blocks`):
    :meth:`KfAligner.feed` runs it on blocks kept so, later, when the start is known, with the same numbers
    as :meth:`KfAligner.update` on the increments.

The results (:class:`KalmanAlignment`, :class:`KalmanHistory`) are defined in :mod:`align.fine_results`, the
small matrix functions of the filter cycle in :mod:`align.linalg`.
"""

from __future__ import annotations

import numpy as np

from ins_testbed.align._inputs import check_not_polar
from ins_testbed.align.errors import ImuErrors
from ins_testbed.align.fine_blocks import Blocks, KfBlocks
from ins_testbed.align.fine_model import BASE_STATES, BlockModel
from ins_testbed.align.fine_results import KalmanAlignment, KalmanUpdates, kalman_result
from ins_testbed.align.fine_results import KalmanHistory as KalmanHistory  # re-exported with the results
from ins_testbed.align.linalg import inv3, rodrigues, skew
from ins_testbed.align.loci import dcm_n_i0
from ins_testbed.align.strapdown import check_dt
from ins_testbed.align.sway_result import check_method_latitude
from ins_testbed.models.earth import OMEGA_IE, earth_rate_n, normal_gravity
from ins_testbed.models.frames import quat_to_dcm
from ins_testbed.models.units import DEG_PER_H, MICRO_G

#: Default error spec of the filter: the navigation-grade preset (models/imu/presets/navigation.toml,
#: Honeywell HG9900 class): ARW 0.002 deg/sqrt(h), VRW 5 ug/sqrt(Hz), turn-on biases 0.003 deg/h and 25 ug.
DEFAULT_ERRORS = ImuErrors(
    gyro_bias_sigma=0.003 * DEG_PER_H,
    accel_bias_sigma=25.0 * MICRO_G,
    arw=np.deg2rad(0.002) / 60.0,
    vrw=5.0 * MICRO_G,
)
#: Default 1-sigma of the starting misalignment (phi_E, phi_N, phi_U), rad: 0.1, 0.1 and 1 deg, the
#: order of a coarse alignment on a still base.
DEFAULT_PHI_SIGMA = np.deg2rad([0.1, 0.1, 1.0])
#: Default 1-sigma of the IMU's velocity about zero, m/s (a still base with some residual vibration).
DEFAULT_ZUPT_SIGMA = 1e-3
#: Largest ZUPT sigma, m/s: a velocity known to no better than this is not known (its square overflows long
#: before any float limit, 1e308 m/s once did).
MAX_ZUPT_SIGMA = 1e3
#: Most blocks whose frames :meth:`KfAligner.feed` forms at once (bounded temporaries: 36 numbers a block).
FEED_BLOCKS = 4096


def _start_dcm(start) -> np.ndarray:
    dcm = getattr(start, "dcm", start)
    a = np.asarray(dcm, dtype=float)
    if a.shape != (3, 3) or not np.all(np.isfinite(a)):
        raise ValueError(f"start must be a body-to-ENU DCM of shape (3, 3) or an alignment result, got {a!r}")
    err = float(np.max(np.abs(a @ a.T - np.eye(3))))
    if err > 1e-6 or np.linalg.det(a) < 0:
        raise ValueError(f"start DCM is not a rotation (|C C^T - I| = {err:.3g}, det = {np.linalg.det(a):.6g})")
    return a


def _positive(value, name: str, unit: str, shape=()):
    a = np.asarray(value, dtype=float)
    if a.shape != shape and not (shape and a.ndim == 0):
        raise ValueError(f"{name} must have shape {shape or 'scalar'}, got shape {a.shape}")
    if not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise ValueError(f"{name} = {np.ravel(a).tolist() if a.ndim else float(a)} {unit} must be finite and > 0")
    return np.broadcast_to(a, shape).astype(float) if shape else float(a)


def check_zupt_sigma(value, name: str = "zupt_sigma") -> float:
    """``value`` (m/s) as a float if finite, > 0 and at most :data:`MAX_ZUPT_SIGMA`; else a ValueError naming
    ``name``."""
    v = _positive(value, name, "m/s")
    if v > MAX_ZUPT_SIGMA:
        raise ValueError(f"{name} = {v:g} m/s is beyond the limit of {MAX_ZUPT_SIGMA:g} m/s")
    return v


class KfAligner:
    """Streaming Kalman fine alignment: feed increments in chunks, ask for the estimate at any time.

    Formulas and assumptions in the module docstring.  Any chunking gives the same numbers, bit for bit,
    as :func:`kf_align` on the whole record.

    Parameters
    ----------
    dt : float
        Sample interval, s.
    latitude : float
        Latitude, rad (given: the filter does not estimate it).
    start : array_like (3, 3) or alignment result
        Attitude (body-to-ENU DCM) at the first sample's start, or a result with ``.dcm`` (and, for the
        sway methods, ``.phi_cov``, used as the starting covariance unless ``phi_sigma`` is given, and
        optionally ``.phi_bias_cov`` (3, 6), its covariance with the turn-on biases, rad x rad/s and m/s^2).
    errors : ImuErrors, optional
        Noise and bias spec of the filter: ``arw``, ``vrw`` (process noise), ``gyro_bias_sigma``,
        ``accel_bias_sigma`` (prior of the bias states).  Default :data:`DEFAULT_ERRORS` (navigation grade).
    phi_sigma : array_like (3,), optional
        1-sigma of the starting misalignment (phi_E, phi_N, phi_U), rad.  Default: the start result's
        ``phi_cov``, else :data:`DEFAULT_PHI_SIGMA`.
    zupt_sigma : float
        1-sigma of the IMU's true velocity about zero, m/s: the measurement noise (and the starting
        velocity sigma).  On a swaying base at least the lever-arm speed.  Default 1e-3 m/s.
    update_s : float
        Interval between measurement updates, s (rounded to whole samples; default 1 s).
    gravity : float, optional
        Gravity magnitude, m/s^2; default WGS-84 normal gravity at ``latitude``.
    omega : float
        Earth rate, rad/s.
    history : bool
        Keep every update for :attr:`KalmanAlignment.history` (about 0.5 kB an update: :class:`KalmanUpdates`
        and the frames); False keeps the last one only (the history then holds it alone), so that the
        filter's memory does not grow with its run.
    """

    def __init__(
        self,
        dt,
        latitude,
        start,
        *,
        errors=None,
        phi_sigma=None,
        zupt_sigma=DEFAULT_ZUPT_SIGMA,
        update_s=1.0,
        gravity=None,
        omega=OMEGA_IE,
        history=True,
    ):
        self.dt = check_dt(dt)
        self.latitude = check_method_latitude(latitude)
        check_not_polar(self.latitude, "azimuth")
        self.start = _start_dcm(start)
        if errors is None:
            errors = DEFAULT_ERRORS
        if not isinstance(errors, ImuErrors):
            raise ValueError(f"errors must be an ImuErrors or None, got {type(errors).__name__}")
        self.errors = errors
        if phi_sigma is not None:
            self._phi_cov0 = np.diag(np.square(_positive(phi_sigma, "phi_sigma", "rad", (3,))))
        elif getattr(start, "phi_cov", None) is not None:
            self._phi_cov0 = np.array(start.phi_cov, dtype=float)
        else:
            self._phi_cov0 = np.diag(np.square(DEFAULT_PHI_SIGMA))
        cross = getattr(start, "phi_bias_cov", None) if phi_sigma is None else None
        self._phi_bias0 = None if cross is None else np.array(cross, dtype=float).reshape(3, 6)
        self.zupt_sigma = check_zupt_sigma(zupt_sigma)
        update = _positive(update_s, "update_s", "s")
        if update < self.dt:
            raise ValueError(f"update_s = {update_s!r} s must be >= dt = {self.dt:g} s")
        self.k = int(round(update / self.dt))
        self.g = float(normal_gravity(self.latitude)) if gravity is None else _positive(gravity, "gravity", "m/s^2")
        self.omega = _positive(omega, "omega", "rad/s")
        self._w_ie = earth_rate_n(self.latitude) * (self.omega / OMEGA_IE)
        self._f_n = np.array([0.0, 0.0, self.g])
        self._g_tau = np.array([0.0, 0.0, self.g * self.k * self.dt])
        self._model = BlockModel(self._w_ie, self._f_n, self.k * self.dt, self.errors)
        self._phi, self._qd = self._model.discretise(self.start)
        self._phi_t = self._phi.T.copy()
        self._r = np.eye(3) * self.zupt_sigma**2
        k = self.omega * skew(earth_rate_n(self.latitude) / OMEGA_IE)
        self._e_mix = np.concatenate([np.eye(3), -k, k @ k], axis=1)  # [I, -Omega K, Omega^2 K^2]
        self.history = bool(history)
        self._blocks = KfBlocks(self.dt, self.k)
        self.reset()

    @property
    def n_samples(self) -> int:
        """Samples fed so far (the estimate uses the completed blocks: ``n_updates * k`` of them)."""
        return max(self._blocks.n, self._end)

    @property
    def n_updates(self) -> int:
        return self._n_updates

    def reset(self) -> None:
        """Forget every sample and return to the starting attitude and covariance."""
        self._blocks.reset()
        self._x_att = self.start.copy()  # X = C_b0^i0
        self._v = np.zeros(3)
        n = self._model.n
        self._x = np.zeros(n)
        e = self.errors
        p = np.zeros((n, n))
        p[:3, :3] = self._phi_cov0
        p[3:6, 3:6] = np.eye(3) * self.zupt_sigma**2
        p[6:9, 6:9] = np.diag(np.square(e.gyro_bias_sigma))
        p[9:12, 9:12] = np.diag(np.square(e.accel_bias_sigma))
        p[BASE_STATES:, BASE_STATES:] = np.diag(self._model.prior())  # drifting biases: their stationary spread
        if self._phi_bias0 is not None:
            p[:3, 6:12] = self._phi_bias0
            p[6:12, :3] = self._phi_bias0.T
        self._p = p
        self._end, self._n_updates = 0, 0  # sample count at the last update, updates so far
        self._hist = KalmanUpdates(self.history)  # per update (the last one only without history)
        self._hist_frames = []  # per piece of updates: C_i0^n and C_b^b0 at its updates

    def update(self, dtheta_b, dvel_b) -> None:
        """Feed the next samples: delta angles (m, 3), rad, and delta velocities (m, 3), m/s, IMU frame."""
        self.feed(self._blocks.update(dtheta_b, dvel_b))

    def feed(self, blocks: Blocks) -> None:
        """Run the filter over the next completed blocks (:class:`align.fine_blocks.Blocks` of this ``dt`` and
        ``k``, e.g. kept in a :class:`align.fine_blocks.BlockStore` until the start was known): the same
        numbers, bit for bit, as :meth:`update` with the blocks' increments."""
        if len(blocks) == 0:
            return
        if int(blocks.ends[0]) != self._end + self.k or np.any(np.diff(blocks.ends) != self.k):
            raise ValueError(
                f"blocks ending at sample {int(blocks.ends[0])} do not follow the filter's last update "
                f"(next at {self._end + self.k}, {self.k} samples a block)"
            )
        for s in range(0, len(blocks), FEED_BLOCKS):  # bounded temporaries: 36 numbers a block
            ends = blocks.ends[s : s + FEED_BLOCKS]
            c_b_b0 = quat_to_dcm(blocks.q[s : s + FEED_BLOCKS])
            t_mid = (ends - 0.5 * self.k) * self.dt
            c_n_i0 = dcm_n_i0(np.stack([ends * self.dt, t_mid], axis=1), self.latitude, self.omega)
            for j, mom in enumerate(blocks.mom[s : s + FEED_BLOCKS]):  # one filter cycle per block
                self._cycle(float(ends[j] * self.dt), mom, c_n_i0[j, 0], c_n_i0[j, 1], c_b_b0[j])
            if self.history:
                self._hist_frames.append((c_n_i0[:, 0], c_b_b0))
            else:
                self._hist_frames = [(c_n_i0[-1:, 0].copy(), c_b_b0[-1:].copy())]
            self._end = int(ends[-1])

    def _cycle(self, t_end, mom, c_n_i0, c_mid_i0, c_b_b0) -> None:
        """Propagate over one block, update with the zero-velocity measurement, feed back.

        ``mom`` (3, 3): rows ``sum dv^b0``, ``sum dt_i dv^b0``, ``sum dt_i^2/2 dv^b0`` about the block's
        middle; with ``C_i0^n(t_c + dt) = E(dt) C_i0^n(t_c)``, ``E = I - Omega dt K + (Omega dt)^2/2 K^2``
        (K = [e_p x]; the next term is (Omega tau)^3 / 6 = 6e-14 of the increment at tau = 1 s), the
        block's specific-force increment in ENU is ``y0 - Omega K y1 + Omega^2 K^2 y2``, ``y = C_i0^n X mom``.
        """
        y = c_mid_i0.T @ self._x_att @ mom.T  # columns: C_i0^n(t_c) X mom_m
        v = self._v + self._e_mix @ y.T.reshape(9) - self._g_tau
        x = self._phi @ self._x
        p = self._phi @ self._p @ self._phi_t + self._qd
        s = p[3:6, 3:6] + self._r
        gain = p[:, 3:6] @ inv3(s)
        x = x + gain @ (v - x[3:6])
        # Joseph form (I - K H) P (I - K H)^T + K R K^T, with H = [0 I 0 0]: P - KHP - (KHP)^T + K S K^T
        khp = gain @ p[3:6]
        p = p - khp - khp.T + gain @ s @ gain.T
        p = 0.5 * (p + p.T)
        self._x_att = rodrigues(c_n_i0 @ x[:3]) @ self._x_att
        self._v = v - x[3:6]
        x[:6] = 0.0
        self._x, self._p = x, p
        self._n_updates += 1
        self._hist.append(t_end, self._x_att, p[:BASE_STATES, :BASE_STATES], x[:BASE_STATES], self._v)

    def estimate(self) -> KalmanAlignment:
        """The alignment at the last update (the end of the last complete block of ``k`` samples)."""
        if not self._hist:
            raise ValueError(
                f"kf alignment needs at least one update: {self.k} samples (update_s = {self.k * self.dt:g} s); "
                f"got {self.n_samples}"
            )
        return kalman_result(self.latitude, self.dt, self._hist, self._hist_frames)


def kf_align(dtheta_b, dvel_b, dt, latitude, start, **options) -> KalmanAlignment:
    """Kalman fine alignment of a record (PSINS ``alignvn``), batch form of :class:`KfAligner`.

    Parameters
    ----------
    dtheta_b : array_like, shape (n, 3)
        Gyro increments (delta angles), IMU frame, rad.
    dvel_b : array_like, shape (n, 3)
        Accelerometer increments (delta velocities), IMU frame, m/s.
    dt : float
        Sample interval, s.
    latitude : float
        Latitude, rad.
    start : array_like (3, 3) or alignment result
        Attitude at the first sample's start (see :class:`KfAligner`).
    **options
        ``errors``, ``phi_sigma``, ``zupt_sigma``, ``update_s``, ``gravity``, ``omega`` of :class:`KfAligner`.

    Returns
    -------
    KalmanAlignment
        Attitude and covariance at the last update, with the history of every update.
    """
    aligner = KfAligner(dt, latitude, start, **options)
    aligner.update(dtheta_b, dvel_b)
    return aligner.estimate()
