"""The run loop's gravity correction: the dynamics feel gravity turn with the Earth at every physics step.

MuJoCo's ``opt.gravity`` is one vector per rollout; the run loop sets it once per chunk to the gravity at the
chunk's mid-time ``g_mid`` and adds, at every step, the difference ``dg(t) = g(t) - g_mid`` (m/s^2, world; at
most ``g OMEGA_IE T / 2`` for a chunk of ``T`` s: 73 ug at 2 s, 365 ug at 10 s) times each massive body's mass
at its centre of mass: the sprung mass (chassis, seated people and cargo, welded to it) as one body at its
centre of mass on the chassis, and each other massive body (the wheels) on its own.  Without the wheels' share
the gravity they feel steps at every chunk boundary: in 2 s chunks a 0.3-1 ug step in the specific force and a
kinetic-energy spike of about 4e-12 J every chunk, in 10 s chunks 5.7 ug and 1e-10 J (``tools/chunk_boundary.py``).

Two forms of the same forces, picked by whether anything disturbs the vehicle:

* :func:`body_forces`, where disturbances act: ``xfrc_applied`` rows (the disturbances add theirs to the same
  rows), which MuJoCo applies through the bodies' Jacobians at every step's own pose: the vehicle rocks
  within a chunk, and the forces follow it.
* :func:`generalized_force`, where nothing disturbs: one ``qfrc_applied`` row per step, ``J^T dg'(t)``, with
  ``J = sum_b m_b J_b`` the bodies' mass-weighted translational Jacobians (3, nv) taken once at the chunk's
  start (:func:`gravity_jacobian`).  A parked vehicle moves within a chunk only as the Earth turns it, rigidly
  (7e-4 rad in 10 s); every axis of its degrees of freedom turns with it but the free joints' three linear
  ones, which are the world's.  So those take ``dg(t)`` and the others ``dg(t)`` turned back by the Earth's turn
  since the chunk's start: exact for the rigid turn (a Jacobian held fixed instead read 4e-10 rad an increment
  off at a 10 s chunk's end).  MuJoCo's Jacobians of the sedan's five massive bodies at every step cost 4 % of
  a step's CPU time (``xfrc_applied``: 7.14 against 6.87 us a step at 1 ms); this form costs nothing per step.
  The vehicle's own motion within a chunk is left out: while it sinks onto its suspension after a reset it moves
  far more than the Earth turns it (2e-10 rad an increment off the body forces' reading, harmless beside any
  IMU's noise but not rounding), so the run loop keeps the first
  :data:`~ins_testbed.envs.testbed.run_loop.SETTLING_S` in short chunks; settled, the two forms read the same to
  2e-14 rad an increment (the truck, whose suspension still creeps at 10 s, 3e-13 rad in the next 2 s).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ins_testbed.envs.testbed.products import YZX, ZXY, rows_product
from ins_testbed.models import frames


def body_forces(tb, dg: np.ndarray, xfrc: np.ndarray) -> None:
    """Write the correction's ``xfrc_applied`` rows into ``xfrc`` (n, nbody, 6), world frame, for the
    gravity differences ``dg`` (n, 3), m/s^2, on the vehicle ``tb`` (a
    :class:`~ins_testbed.envs.testbed.sim.ParkedVehicle`) at the pose of its MuJoCo data."""
    d = tb.data
    masses = tb._body_mass[tb.sprung_bodies]
    m_sprung = masses.sum()
    com = (masses[:, None] * d.xipos[tb.sprung_bodies]).sum(axis=0) / m_sprung
    force = np.multiply(m_sprung, dg, out=xfrc[:, tb._chassis, :3])
    arm = com - d.xipos[tb._chassis]
    # arm x force, written out: np.cross's own products and differences, without its overhead
    xfrc[:, tb._chassis, 3:] = arm[YZX] * force[:, ZXY] - arm[ZXY] * force[:, YZX]
    # (body by body: numpy broadcasts a (n, bodies, 3) product several times slower than it writes it)
    for body, mass in zip(tb._unsprung, tb._body_mass[tb._unsprung]):
        np.multiply(mass, dg, out=xfrc[:, body, :3])


def gravity_jacobian(tb) -> np.ndarray:
    """``J = sum_b m_b J_b`` (3, nv), kg: the translational Jacobians of the vehicle ``tb``'s massive bodies at
    their centres of mass (the sprung mass as one body), weighted by their masses, at the pose of its MuJoCo
    data (whose kinematics are computed here).  ``J^T dg`` is the generalized force of a gravity difference
    ``dg`` (m/s^2, world) on them."""
    m, d = tb.model, tb.data
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    jac, one = np.zeros((3, m.nv)), np.empty((3, m.nv))
    masses = tb._body_mass[tb.sprung_bodies]
    com = (masses[:, None] * d.xipos[tb.sprung_bodies]).sum(axis=0) / masses.sum()
    mujoco.mj_jac(m, d, one, None, com, tb._chassis)
    jac += masses.sum() * one
    for body, mass in zip(tb._unsprung, tb._body_mass[tb._unsprung]):
        mujoco.mj_jacBodyCom(m, d, one, None, int(body))
        jac += mass * one
    return jac


def free_linear_dofs(model: mujoco.MjModel) -> np.ndarray:
    """The degrees of freedom whose axes are the world's (the first three of each free joint): indices."""
    free = np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE)
    return (model.jnt_dofadr[free][:, None] + np.arange(3)).ravel()


def generalized_force(tb, dg: np.ndarray, turned: np.ndarray, qfrc: np.ndarray) -> None:
    """Write the correction's ``qfrc_applied`` rows into ``qfrc`` (n, nv) for the gravity differences ``dg``
    (n, 3), m/s^2, world, on the parked vehicle ``tb``; ``turned`` (n, 3) is ``dg`` turned back by the Earth's
    turn since the chunk's start, ``R(t)^T dg(t)``.  The Jacobian is the one at the chunk's start."""
    jac = gravity_jacobian(tb)
    lin = free_linear_dofs(tb.model)
    rows_product(turned, jac, out=qfrc)
    qfrc[:, lin] = rows_product(dg, jac[:, lin])


def turned_back(d_e: np.ndarray, q_earth0: np.ndarray) -> np.ndarray:
    """``R(t)^T dg(t)`` (n, 3), m/s^2: the gravity differences turned back by the Earth's turn ``R(t)`` since the
    chunk's start, from the chunk's table ``d_e`` (n, 3: ``R_we(t)^T g_mid - g_n``, Earth frame) and the Earth
    body's attitude quaternion at the start ``q_earth0`` (4,).  With ``dg(t) = R_we(t) g_n - g_mid = -R_we(t) d_e``
    and ``R(t) = R_we(t) R_we(t0)^T``, it is ``-R_we(t0) d_e``."""
    return rows_product(d_e, -frames.quat_to_dcm(q_earth0).T)
