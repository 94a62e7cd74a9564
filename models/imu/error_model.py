"""The IMU error model: a streaming generator that turns ideal readings into what a real IMU reports.

Pure numpy (no MuJoCo): the simulation hands over *ideal* per-physics-step readings in the IMU frame
(angular rate ``w_b`` in rad/s, specific force ``f_b`` in m/s^2) and :class:`ImuModel` returns what a
real IMU of the given grade (:class:`~ins_testbed.models.imu.spec.ImuSpec`) would have reported.

Error model (per sensor triad, per physics step ``k`` of length ``dt``)::

    y_k = (I + S + M) x_k + b_const + b_bi(t_k) + b_rw(t_k) + G f_k + n_k

=================  ==========================================================================
``S``              diagonal scale-factor errors, N(0, scale_ppm) each, drawn once
``M``              zero-diagonal 3x3 small-angle matrix, each of the six entries N(0, misalign)
                   drawn once: axis misalignment *and* non-orthogonality (``M`` is not skew)
``b_const``        turn-on bias, N(0, bias) per axis, drawn once
``b_bi``           bias instability: flicker (1/f) noise, a sum of Gauss-Markov terms
                   (:mod:`~ins_testbed.models.imu.noise`), each reported as its step mean
``b_rw``           rate random walk: ``b_rw += K sqrt(dt) n``, starts at 0 at turn-on, reported
                   as its step mean
``G f``            gyro g-sensitivity, ``G = g_sens I`` (a gyro axis sees the specific force along
                   itself; accelerometers have none)
``n_k``            white noise of per-step sigma ``N / sqrt(dt)`` (ARW / VRW), so that the
                   integrated angle or velocity error grows as ``N sqrt(T)`` whatever ``dt`` is
=================  ==========================================================================

``x_k`` is the ideal rate (gyros) or specific force (accelerometers).  Then every axis beyond the
sensor range is clipped and the step flagged as saturated.  The output stage,
:class:`OutputIncrements`, sums the readings of each output interval into delta-angle and
delta-velocity increments and quantises them with residual carry-over, as real IMUs do
(:class:`IncrementQuantizer`, built for a spec by :meth:`ImuModel.quantizers`).

Randomness
----------
All randomness comes from one seed (or ``np.random.Generator``) split into independent child streams
(constant errors, white noise, random walk, bias instability), each consumed sample by sample in a
fixed order: feeding :meth:`ImuModel.corrupt` in chunks gives the same numbers as one call on the whole
record (to floating-point rounding of the carried state), and two presets run with the same seed
share their underlying normal deviates.
"""

from __future__ import annotations

import math

import numpy as np

from ins_testbed.models.imu.noise import GaussMarkovStep
from ins_testbed.models.imu.spec import SensorSI, load_imu

_INV_SQRT12 = 1.0 / math.sqrt(12.0)


class ImuModel:
    """Streaming, stateful IMU error generator at the physics step ``dt``.

    Parameters
    ----------
    spec : ImuSpec or str
        The IMU (a spec, a preset name or a TOML path: see :func:`load_imu`).
    dt : float
        Physics step, s (one ideal reading per step).
    seed : int, np.random.Generator, np.random.SeedSequence or None
        Source of all randomness.  Turn-on bias, scale factor and misalignment are drawn here, once.

    Attributes
    ----------
    gyro_matrix, accel_matrix : ndarray, shape (3, 3)
        ``I + S + M`` of each triad.
    gyro_bias_const, accel_bias_const : ndarray, shape (3,)
        Turn-on biases, rad/s and m/s^2.
    gyro_g_sens : ndarray, shape (3, 3)
        ``G``, (rad/s) / (m/s^2).
    gyro_si, accel_si : SensorSI
    """

    #: Samples processed per internal pass (bounds memory for long calls).
    max_chunk = 1 << 15

    def __init__(self, spec, dt: float, seed=None):
        self.spec = load_imu(spec)
        try:
            self.dt = float(dt)
        except (TypeError, ValueError):
            raise ValueError(f"IMU step dt {dt!r} must be a finite number > 0 s") from None
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"IMU step dt {dt!r} must be a finite number > 0 s")
        self.gyro_si, self.accel_si = self.spec.to_si()
        base = np.random.default_rng(seed)
        rng_const, self._rng_white, self._rng_rw, self._rng_bi = base.spawn(4)

        g, acc = self.gyro_si, self.accel_si
        z = rng_const.standard_normal((2, 3))
        self.gyro_bias_const = g.bias * z[0]
        self.accel_bias_const = acc.bias * z[1]
        self.gyro_matrix = self._draw_matrix(rng_const, g)
        self.accel_matrix = self._draw_matrix(rng_const, acc)
        self.gyro_g_sens = g.g_sens * np.eye(3)

        # white noise: per-step sigma N / sqrt(dt); rate random walk: per-step increment K sqrt(dt)
        self._white_sigma = np.repeat([g.white, acc.white], 3) / math.sqrt(self.dt)
        self._rw_sigma = np.repeat([g.rrw, acc.rrw], 3) * math.sqrt(self.dt)
        self._rw_state = np.zeros(6)

        # bias instability: channel layout [gyro x terms, y terms, z terms, accel x terms, ...]
        tc_list, v_list = [], []
        self._bi_terms = []  # number of terms per sensor
        for sen in (g, acc):
            tcs, var = sen.flicker_terms()
            self._bi_terms.append(len(tcs))
            tc_list.append(np.tile(tcs, 3))
            v_list.append(np.full(3 * len(tcs), var))
        tc, var = np.concatenate(tc_list), np.concatenate(v_list)
        self._bi = GaussMarkovStep(tc, var, self.dt)
        self._bi_state = np.sqrt(var) * rng_const.standard_normal(tc.size)
        self.n_steps = 0

    @staticmethod
    def _draw_matrix(rng, sen: SensorSI):
        z = rng.standard_normal((2, 3, 3))
        off = sen.misalign * z[1]
        np.fill_diagonal(off, 0.0)
        return np.eye(3) + np.diag(sen.scale * np.diag(z[0])) + off

    # ------------------------------------------------------------------------------------------
    def corrupt(self, w_b, f_b):
        """Corrupt ideal per-step readings; advances the error state by ``n`` steps.

        Parameters
        ----------
        w_b : array_like, shape (n, 3)
            Ideal angular rate of the IMU frame, rad/s, IMU axes.
        f_b : array_like, shape (n, 3)
            Ideal specific force, m/s^2, IMU axes (at rest: +g up).

        Returns
        -------
        w_meas : ndarray, shape (n, 3)
            Measured angular rate, rad/s.
        f_meas : ndarray, shape (n, 3)
            Measured specific force, m/s^2.
        saturated : ndarray of bool, shape (n,)
            True where any gyro or accelerometer axis was beyond range (and was clipped).
        """
        w = np.asarray(w_b, dtype=float)
        f = np.asarray(f_b, dtype=float)
        if w.ndim != 2 or w.shape[1] != 3 or f.shape != w.shape:
            raise ValueError(f"w_b and f_b must both have shape (n, 3), got {w.shape} and {f.shape}")
        n = w.shape[0]
        w_meas, f_meas = np.empty((n, 3)), np.empty((n, 3))
        sat = np.zeros(n, dtype=bool)
        for s in range(0, n, self.max_chunk):
            e = min(n, s + self.max_chunk)
            w_meas[s:e], f_meas[s:e], sat[s:e] = self._corrupt_chunk(w[s:e], f[s:e])
        return w_meas, f_meas, sat

    def _corrupt_chunk(self, w, f):
        n = w.shape[0]
        bias = np.zeros((n, 6))
        bias += np.concatenate([self.gyro_bias_const, self.accel_bias_const])
        if self._white_sigma.any():
            bias += self._white_sigma * self._rng_white.standard_normal((n, 6))
        if self._rw_sigma.any():
            # the step mean of a Wiener process: W_{k-1} + (z1 / 2 + z2 / sqrt(12)) sigma sqrt(dt)
            z = self._rng_rw.standard_normal((n, 12))
            walk = self._rw_state + np.cumsum(self._rw_sigma * z[:, :6], axis=0)
            prev = np.concatenate([self._rw_state[None], walk[:-1]])
            bias += prev + self._rw_sigma * (0.5 * z[:, :6] + _INV_SQRT12 * z[:, 6:])
            if n:
                self._rw_state = walk[-1].copy()
        if self._bi.size:
            y, self._bi_state = self._bi(self._rng_bi, n, self._bi_state)
            ng, na = self._bi_terms
            if ng:
                bias[:, :3] += y[:, : 3 * ng].reshape(n, 3, ng).sum(axis=2)
            if na:
                bias[:, 3:] += y[:, 3 * ng :].reshape(n, 3, na).sum(axis=2)
        # explicit 3-term products, not BLAS: the rounding must not depend on the chunk length
        w_meas = _apply(self.gyro_matrix, w) + _apply(self.gyro_g_sens, f) + bias[:, :3]
        f_meas = _apply(self.accel_matrix, f) + bias[:, 3:]
        sat = np.zeros(n, dtype=bool)
        for y, lim in ((w_meas, self.gyro_si.range), (f_meas, self.accel_si.range)):
            if math.isfinite(lim):
                over = np.abs(y) > lim
                sat |= over.any(axis=1)
                np.clip(y, -lim, lim, out=y)
        self.n_steps += n
        return w_meas, f_meas, sat

    def quantizers(self):
        """Fresh ``(gyro, accel)`` :class:`IncrementQuantizer` for this spec (``None`` where LSB is 0)."""
        return tuple(IncrementQuantizer(s.quant) if s.quant > 0 else None for s in (self.gyro_si, self.accel_si))

    def errors_for_alignment(self, duration_s: float | None = None) -> dict:
        """Plain-number error summary for the alignment error models: see :meth:`ImuSpec.errors_for_alignment`."""
        return self.spec.errors_for_alignment(duration_s)


def _apply(mat, x):
    """``x @ mat.T`` for x of shape (n, 3), as explicit elementwise products (chunk-invariant)."""
    return x[:, 0:1] * mat[:, 0] + x[:, 1:2] * mat[:, 1] + x[:, 2:3] * mat[:, 2]


class IncrementQuantizer:
    """Streaming quantiser of delta-angle or delta-velocity increments with residual carry-over.

    Each output is an integer number of LSBs; what is left over is carried into the next increment,
    so the running sum of quantised increments never departs from the true running sum by more than
    half an LSB (as in IMUs that output accumulated counts).

    Parameters
    ----------
    lsb : float
        Increment LSB (rad or m/s), > 0.
    n_axes : int
        Number of axes (columns).
    """

    def __init__(self, lsb: float, n_axes: int = 3):
        if not (math.isfinite(lsb) and lsb > 0):
            raise ValueError(f"quantiser LSB {lsb!r} must be finite and > 0")
        self.lsb = float(lsb)
        self.residual = np.zeros(n_axes)

    def __call__(self, increments):
        """Quantise increments of shape (n, n_axes).

        Returns
        -------
        counts : ndarray of int64, shape (n, n_axes)
        quantised : ndarray, shape (n, n_axes)
            ``counts * lsb``, in the unit of the increments.
        """
        inc = np.asarray(increments, dtype=float)
        if inc.ndim != 2 or inc.shape[1] != self.residual.shape[0]:
            raise ValueError(f"increments must have shape (n, {self.residual.shape[0]}), got {inc.shape}")
        if inc.shape[0] == 0:
            return np.zeros(inc.shape, dtype=np.int64), np.zeros(inc.shape)
        total = self.residual + np.cumsum(inc, axis=0)  # true running sum since the last carry
        n_total = np.rint(total / self.lsb)
        counts = np.diff(n_total, axis=0, prepend=0.0).astype(np.int64)
        self.residual = total[-1] - n_total[-1] * self.lsb
        return counts, counts * self.lsb


class OutputIncrements:
    """The IMU's output stage: per-physics-step readings to output-rate increments.

    The readings of each output interval of ``steps_per_output`` physics steps are summed and times
    ``dt`` into delta-angle and delta-velocity increments (the readings are step means, so this is
    their exact integral), then quantised with the LSBs of ``model``'s spec; an output sample is
    saturated when any of its steps was.  Stateful: the quantisers' residuals carry from one call to
    the next, so a record fed in pieces gives the same increments as one call.

    Parameters
    ----------
    steps_per_output : int
        Physics steps per output interval.
    dt : float
        Physics step, s.
    model : ImuModel or None
        Whose spec's LSBs quantise the increments (:meth:`ImuModel.quantizers`); None: not quantised.
    """

    def __init__(self, steps_per_output: int, dt: float, model: ImuModel | None = None):
        self.steps_per_output = int(steps_per_output)
        self.dt = float(dt)
        self.quantizers = model.quantizers() if model is not None else (None, None)

    def __call__(self, w_b, f_b, saturated):
        """Increments of ``n = m * steps_per_output`` physics steps.

        Parameters
        ----------
        w_b, f_b : ndarray, shape (n, 3)
            Per-step angular rate (rad/s) and specific force (m/s^2), IMU axes.
        saturated : ndarray of bool, shape (n,)
            Per-step saturation flags.

        Returns
        -------
        dtheta : ndarray, shape (m, 3)
            Delta angles, rad.
        dvel : ndarray, shape (m, 3)
            Delta velocities, m/s.
        saturated : ndarray of bool, shape (m,)
            True where any step of the interval saturated.
        """
        spo = self.steps_per_output
        m = w_b.shape[0] // spo
        dtheta = _interval_sums(w_b, m, spo) * self.dt
        dvel = _interval_sums(f_b, m, spo) * self.dt
        sat = saturated.reshape(m, spo).any(axis=1)
        q_gyro, q_accel = self.quantizers
        if q_gyro is not None:
            dtheta = q_gyro(dtheta)[1]
        if q_accel is not None:
            dvel = q_accel(dvel)[1]
        return dtheta, dvel, sat


def _interval_sums(x: np.ndarray, m: int, spo: int) -> np.ndarray:
    """Sums (m, 3) of ``x`` (m * spo, 3) over each run of ``spo`` rows, added in row order: the bits of
    ``x.reshape(m, spo, 3).sum(axis=1)``, in a third of its time on the run loop's strided sensor columns."""
    rows = x.reshape(m, spo, 3)
    out = rows[:, 0].copy() if spo == 1 else rows[:, 0] + rows[:, 1]
    for k in range(2, spo):
        out += rows[:, k]
    return out
