"""Exact IMU increments of a body that sways on the rotating Earth: the synthetic truth of the sway tests.

The IMU is on a vehicle parked at a site of latitude ``lat``; the vehicle rocks about a pivot fixed to
the Earth.  Attitude (frames of :mod:`models.frames`; ``R(t) = Rz(yaw) Ry(pitch) Rx(roll)`` of small
sway angles, body-fixed sequence):

    C_b^n(t) = C0 R(t),   sway angles = sum of sines (rocking, 0.5-2 Hz) + smooth tilt steps

Each step rises with the quintic smootherstep ``x^3 (10 - 15 x + 6 x^2)`` over whole samples (C2, so
Gauss-Legendre quadrature inside a sample stays exact to rounding).  Kinematics, all closed form:

* body rate ``w = vee(R^T R')`` from the Euler kinematics of the sway angles, and its derivative ``w'``;
  the gyro senses ``w_ib^b = w + C_n^b w_ie^n``;
* the IMU sits at lever arm ``l`` (body frame) from the pivot: ``r^n = C0 R l``, ``v^n = C_b^n (w x l)``,
  ``a^n = C_b^n (w' x l + w x (w x l))``; the accelerometer senses
  ``f^b = C_n^b (a^n + 2 w_ie^n x v^n + g up)`` (g: WGS-84 normal gravity, the plumb-bob gravity that
  already holds the centripetal term at the pivot).

Increments are the integrals of ``w_ib^b`` and ``f^b`` over each sample, by Gauss-Legendre quadrature
with :data:`NODES` nodes (error below 1e-15 relative for sway under 2 Hz at 200 Hz).  White noise and
constant biases are added by :func:`add_errors`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ins_testbed.models.earth import earth_rate_n, normal_gravity
from ins_testbed.models.frames import dcm_from_euler, rot_x, rot_y, rot_z

D = np.deg2rad
NODES = 4


@dataclass(frozen=True)
class Sway:
    """Sway of the body: rocking sines and tilt steps on (roll, pitch, yaw), rad.

    rocking : sequence of (axis 0..2, amplitude rad, frequency Hz, phase rad)
    steps : sequence of (axis, start s, rise s, size rad)
    lever_arm_b : IMU position from the pivot in the body frame, m
    """

    rocking: tuple = ()
    steps: tuple = ()
    lever_arm_b: tuple = (0.0, 0.0, 0.0)

    def angles(self, t: np.ndarray):
        """Sway angles, their first and second derivatives: three arrays (..., 3)."""
        a, da, dda = (np.zeros(t.shape + (3,)) for _ in range(3))
        for axis, amp, f, ph in self.rocking:
            w = 2 * np.pi * f
            a[..., axis] += amp * np.sin(w * t + ph)
            da[..., axis] += amp * w * np.cos(w * t + ph)
            dda[..., axis] -= amp * w * w * np.sin(w * t + ph)
        for axis, t0, rise, size in self.steps:
            x = np.clip((t - t0) / rise, 0.0, 1.0)
            inside = (t > t0) & (t < t0 + rise)
            a[..., axis] += size * x**3 * (10 - 15 * x + 6 * x * x)
            da[..., axis] += np.where(inside, size * 30 * x * x * (1 - x) ** 2 / rise, 0.0)
            dda[..., axis] += np.where(inside, size * 60 * x * (1 - x) * (1 - 2 * x) / rise**2, 0.0)
        return a, da, dda


def _sway_dcm(sway: Sway, t: np.ndarray) -> np.ndarray:
    """Sway rotation R = Rz(yaw) Ry(pitch) Rx(roll), (..., 3, 3)."""
    r, p, y = np.moveaxis(sway.angles(t)[0], -1, 0)
    return rot_z(y) @ rot_y(p) @ rot_x(r)


def _sway_kinematics(sway: Sway, t: np.ndarray):
    """R (..., 3, 3), body rate w = vee(R^T R') and its derivative (..., 3), closed form (Euler kinematics)."""
    (r, p, y), (dr, dp, dy), (ddr, ddp, ddy) = (np.moveaxis(x, -1, 0) for x in sway.angles(t))
    sr, cr, sp, cp = np.sin(r), np.cos(r), np.sin(p), np.cos(p)
    w = np.stack([dr - dy * sp, dp * cr + dy * sr * cp, -dp * sr + dy * cr * cp], axis=-1)
    dw = np.stack(
        [
            ddr - ddy * sp - dy * dp * cp,
            ddp * cr - dp * dr * sr + ddy * sr * cp + dy * dr * cr * cp - dy * dp * sr * sp,
            -ddp * sr - dp * dr * cr + ddy * cr * cp - dy * dr * sr * cp - dy * dp * cr * sp,
        ],
        axis=-1,
    )
    return rot_z(y) @ rot_y(p) @ rot_x(r), w, dw


@dataclass(frozen=True)
class SwayRecord:
    """Exact increments of a swaying IMU and its truth.

    Attributes: ``dt`` s, ``lat`` rad, ``dtheta_b`` (n, 3) rad, ``dvel_b`` (n, 3) m/s, ``c0`` (3, 3) the
    body-to-ENU DCM without sway, ``sway``; :meth:`dcm` gives the true ``C_b^n`` at any time.
    """

    dt: float
    lat: float
    dtheta_b: np.ndarray
    dvel_b: np.ndarray
    c0: np.ndarray
    sway: Sway

    @property
    def n(self) -> int:
        return self.dtheta_b.shape[0]

    def dcm(self, t) -> np.ndarray:
        """True IMU-to-ENU DCM at time t (s from the first sample's start)."""
        return self.c0 @ _sway_dcm(self.sway, np.asarray(t, dtype=float))

    def lever_speed_max(self) -> float:
        """Largest IMU speed relative to the Earth over the record, m/s (sampled at 1 ms)."""
        t = np.arange(0.0, self.n * self.dt, 1e-3)
        _, w, _ = _sway_kinematics(self.sway, t)
        return float(np.max(np.linalg.norm(np.cross(w, np.asarray(self.sway.lever_arm_b, float)), axis=-1)))


#: Attitude of the body without sway: (azimuth, pitch, roll), rad.
EULER0 = (D(30.0), D(2.0), D(-1.5))
STILL = Sway()


def sway_record(lat, duration, *, dt=0.005, euler0=EULER0, sway=STILL, chunk=20000):
    """Exact increments (gyro, accelerometer) of an IMU on a swaying base, see the module docstring.

    Parameters
    ----------
    lat : latitude, rad.  duration : s.  dt : sample interval, s.
    euler0 : (azimuth, pitch, roll) of the body without sway, rad.
    sway : :class:`Sway`.
    """
    n = int(round(duration / dt))
    c0 = dcm_from_euler(*euler0)
    w_ie_n = earth_rate_n(lat)
    g_up = np.array([0.0, 0.0, float(normal_gravity(lat))])
    if not sway.rocking and not sway.steps:  # still: constant rate and specific force, exact increments
        dth = np.broadcast_to(c0.T @ w_ie_n * dt, (n, 3)).copy()
        return SwayRecord(float(dt), float(lat), dth, np.broadcast_to(c0.T @ g_up * dt, (n, 3)).copy(), c0, sway)
    lever = np.asarray(sway.lever_arm_b, dtype=float)
    x, w = np.polynomial.legendre.leggauss(NODES)
    dth, dvl = np.empty((n, 3)), np.empty((n, 3))
    for s in range(0, n, chunk):  # bounded memory, not per sample
        k = np.arange(s, min(n, s + chunk))
        t = (k[:, None] + 0.5 + 0.5 * x[None, :]) * dt  # (m, NODES) quadrature nodes
        R, w_nb, dw_nb = _sway_kinematics(sway, t)
        c_bn = np.swapaxes(c0 @ R, -1, -2)
        w_ib = w_nb + np.einsum("...ij,j->...i", c_bn, w_ie_n)
        # IMU at lever arm l from the pivot: v^n = C (w x l), a^n = C (w' x l + w x (w x l))
        wl = np.cross(w_nb, lever)
        v_n = np.einsum("...ij,...j->...i", c0 @ R, wl)
        f_b = np.cross(dw_nb, lever) + np.cross(w_nb, wl)
        f_b = f_b + np.einsum("...ij,...j->...i", c_bn, 2 * np.cross(w_ie_n, v_n) + g_up)
        dth[k] = 0.5 * dt * np.einsum("j,mjc->mc", w, w_ib)
        dvl[k] = 0.5 * dt * np.einsum("j,mjc->mc", w, f_b)
    return SwayRecord(float(dt), float(lat), dth, dvl, c0, sway)


@functools.lru_cache(maxsize=8)
def cached_record(lat_deg: float, duration: float, dt: float = 0.005, rocking: bool = False) -> SwayRecord:
    """:func:`sway_record` at ``lat_deg`` with the body at :data:`EULER0`, still or :data:`ROCKING`, cached."""
    return sway_record(D(lat_deg), duration, dt=dt, sway=ROCKING if rocking else STILL)


def lever_displacement_max(rec: SwayRecord) -> float:
    """Largest displacement of the IMU from where it was at t = 0, m (sampled at 1 ms)."""
    t = np.arange(0.0, rec.n * rec.dt, 1e-3)
    arm = np.asarray(rec.sway.lever_arm_b, dtype=float)
    return float(np.max(np.linalg.norm(rec.dcm(t) @ arm - rec.dcm(0.0) @ arm, axis=-1)))


def add_errors(rec: SwayRecord, rng, *, arw=0.0, vrw=0.0, gyro_bias=(0, 0, 0), accel_bias=(0, 0, 0)):
    """Increments with white noise (arw rad/sqrt(s), vrw m/s/sqrt(s)) and constant biases (rad/s, m/s^2) added."""
    n, dt = rec.n, rec.dt
    dth = rec.dtheta_b + np.asarray(gyro_bias, float) * dt
    dvl = rec.dvel_b + np.asarray(accel_bias, float) * dt
    if np.any(arw):
        dth = dth + np.asarray(arw, float) * np.sqrt(dt) * rng.standard_normal((n, 3))
    if np.any(vrw):
        dvl = dvl + np.asarray(vrw, float) * np.sqrt(dt) * rng.standard_normal((n, 3))
    return dth, dvl


def misalignment(dcm_est, dcm_true) -> np.ndarray:
    """PSINS misalignment phi_n (rad) of an estimate: ``dcm_est = (I - [phi x]) dcm_true`` to first order."""
    a = dcm_est @ dcm_true.T
    return -0.5 * np.array([a[2, 1] - a[1, 2], a[0, 2] - a[2, 0], a[1, 0] - a[0, 1]])


#: A rocking vehicle that settles into new tilts: 0.5-2 Hz rocking of 0.02-0.1 deg, three tilt steps
#: of 0.05-0.3 deg (one with a heading part) between quiet stretches, IMU 0.8 m from the pivot.
ROCKING = Sway(
    rocking=((0, D(0.08), 0.7, 0.3), (1, D(0.05), 1.3, 1.1), (2, D(0.02), 0.5, 2.0), (0, D(0.03), 1.9, 0.5)),
    steps=((0, 40.0, 1.5, D(0.3)), (1, 120.0, 2.0, D(-0.2)), (2, 200.0, 1.0, D(0.1)), (1, 250.0, 1.0, D(0.05))),
    lever_arm_b=(0.3, -0.2, 0.7),
)
