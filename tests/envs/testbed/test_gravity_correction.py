"""The gravity correction's two forms are the same forces: the generalized force of an undisturbed chunk is what
MuJoCo makes of the body forces (``mj_applyFT`` at each body's centre of mass), at the chunk's start and, through
the Earth's turn, at its end."""

import mujoco
import numpy as np
import pytest

from ins_testbed.envs.testbed import gravity_correction as gc
from ins_testbed.envs.testbed.disturbance_base import Disturbance
from ins_testbed.envs.testbed.sim import ParkedVehicle
from ins_testbed.models.scene import Site


def _applied(tb, xfrc_row: np.ndarray) -> np.ndarray:
    """The generalized force (nv,) MuJoCo makes of one step's body forces (nbody, 6) at the data's pose."""
    m, d = tb.model, tb.data
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    q = np.zeros(m.nv)
    for b in range(m.nbody):
        if xfrc_row[b].any():
            mujoco.mj_applyFT(m, d, xfrc_row[b, :3].copy(), xfrc_row[b, 3:].copy(), d.xipos[b].copy(), b, q)
    return q


def _both_forms(tb, t_k: np.ndarray):
    """The two forms for the steps starting at ``t_k`` (s), the pose of ``tb``'s data: (qfrc, xfrc, dg)."""
    n = t_k.shape[0]
    g_mid = tb.scene.gravity_world(t_k[0] + 0.5 * n * tb.dt)
    dg = tb.scene.gravity_world(t_k) - g_mid
    xfrc = np.zeros((n, tb.model.nbody, 6))
    gc.body_forces(tb, dg, xfrc)
    qfrc = np.empty((n, tb.model.nv))
    gc.generalized_force(tb, dg, gc.turned_back(tb._tables(n).d_e, tb.scene.earth_quat(t_k[0])), qfrc)
    return qfrc, xfrc, dg


def test_the_generalized_force_is_the_body_forces_at_the_chunks_start_and_through_the_earths_turn_at_its_end():
    tb = ParkedVehicle(Site(lat_deg=50.0, azimuth_deg=180.0, slope_roll_deg=10.0), chunk_s=10.0)
    tb.run(12.0)  # settled: the vehicle turns with the Earth, nothing else moves it
    n = tb.steps_per_chunk
    t_k = tb.data.time + tb.dt * np.arange(n)
    qfrc, xfrc, dg = _both_forms(tb, t_k)
    held = dg[-1] @ gc.gravity_jacobian(tb)  # the last step's force through the Jacobian at the start, unturned
    scale = np.abs(qfrc).max()
    assert scale > 1.0  # N or N m: 365 ug on some 1500 kg at the chunk's ends
    np.testing.assert_allclose(qfrc[0], _applied(tb, xfrc[0]), rtol=0, atol=1e-12 * scale)
    # The last step's forces at the pose 10 s later (the vehicle simulated there), against the Jacobian taken
    # 10 s before and turned with the Earth: a Jacobian held fixed would be 7e-4 (the turn) off.
    tb.run(10.0 - tb.dt)
    exact = _applied(tb, xfrc[-1])
    err = np.abs(qfrc[-1] - exact).max()
    assert err < 1e-7 * scale  # seen: 3e-8 of the largest force (the suspension's own creep); held fixed: 3e-4
    assert np.abs(held - exact).max() > 100 * err  # the turn matters, and the turned form has it


def test_free_linear_dofs_are_the_chassis_free_joints_first_three():
    tb = ParkedVehicle(Site())
    m = tb.model
    j = m.joint("chassis_free").id
    assert gc.free_linear_dofs(m).tolist() == [m.jnt_dofadr[j] + i for i in range(3)]


def _settled_run(vehicle: str, body_forces: bool):
    """20 s of a calm, ideal-IMU run after 10 s of settling on a 10 deg slope in 10 s chunks; with
    ``body_forces`` a disturbance that does nothing is added, so the run loop takes the body-force form."""
    extra = [Disturbance()] if body_forces else []
    tb = ParkedVehicle(Site(lat_deg=50.0, slope_roll_deg=10.0), chunk_s=10.0, disturbances=extra, vehicle=vehicle)
    return tb.run(20.0, settle=10.0)


@pytest.mark.parametrize("vehicle", ["sedan", "truck"])
def test_a_settled_run_reads_the_same_through_either_form(vehicle):
    """The whole run loop (its chunk tables, the Earth's pose at each chunk's start, the control columns) through
    the generalized force and through MuJoCo's own body forces: the same increments to 1e-12 rad and 1e-11 m/s
    once settled (seen: sedan 2e-14 rad and 2.4e-12 m/s; the truck, whose suspension still creeps 10 s after the
    reset, 3.2e-13 rad in its first recorded 2 s, 1e-14 after; before settling, while a vehicle still sinks onto
    its suspension, 2e-10 rad: the Jacobian at a chunk's start lags the pose, the reason for ``SETTLING_S``)."""
    qfrc, xfrc = _settled_run(vehicle, False), _settled_run(vehicle, True)
    np.testing.assert_allclose(qfrc.dtheta, xfrc.dtheta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(qfrc.dvel, xfrc.dvel, rtol=0, atol=1e-11)
    assert np.abs(qfrc.dtheta - xfrc.dtheta).max() > 0  # two forms, two roundings: the comparison is real
