"""The run loop of the parked vehicle: one chunk of physics steps, from its controls to its IMU record.

MuJoCo is stepped in C with :mod:`mujoco.rollout`, one chunk of physics steps per call, and every
physics step's ``gyro`` and ``accelerometer`` readings are kept: the IMU output increments are the
integrals of those readings over each output interval (delta-angle and delta-velocity, as a real
strapdown IMU delivers them), not every Nth reading sampled.

Per physics step the loop prescribes (through rollout's per-step controls):

* the Earth body's orientation, turned by ``OMEGA_IE * t`` about the polar axis (a mocap body:
  infinitely heavy, so its rate is exact and the vehicle cannot change it);
* gravity correction forces (:mod:`.gravity_correction`): ``opt.gravity`` is set once per chunk to the gravity
  at the chunk's mid-time, and every massive body gets ``m (g(t) - g_mid)`` at its centre of mass at every step,
  so the dynamics feel gravity turning smoothly with the Earth;
* MuJoCo's accelerometer subtracts
  ``opt.gravity``; the loop adds back ``R_ws^T (g_mid - g(t))`` (at most ``g OMEGA_IE T / 2`` for a
  chunk of ``T`` s: 73 ug for the vehicle's default 2 s chunk, 365 ug for the commands' 10 s ones,
  :data:`~ins_testbed.envs.testbed.experiment.RUN_CHUNK_S`; rotated with the IMU attitude at mid-chunk:
  the neglected term is that difference times the attitude change within the chunk) so that the
  reading is the one MuJoCo would give with gravity updated at every step;
* the Earth body's pose (and a ground motion's offset);
* the disturbance forces of :mod:`ins_testbed.envs.testbed.disturbances` (when given).

A chunk has four parts (:class:`RunLoop`, run by :mod:`.pipeline`): ``_begin`` (the disturbances' model
changes, the per-step controls), ``_roll`` (MuJoCo's rollout), ``_end`` (MuJoCo's warning counters,
:mod:`.unstable`) and ``_finish`` (the IMU output and the truth).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from ins_testbed.envs.testbed import gravity_correction, pipeline
from ins_testbed.envs.testbed.imu_record import ImuRecord
from ins_testbed.envs.testbed.products import YZX, ZXY, rows_product
from ins_testbed.envs.testbed.unstable import raise_unstable
from ins_testbed.models import earth, frames

#: MuJoCo's state at the start of a chunk, and rollout's per-step controls (in mjtState's bit order): where nothing
#: disturbs, the gravity correction as a generalized force and the Earth body's pose; where disturbances act, the
#: body forces (theirs and the correction's) and the Earth body's pose (:mod:`.gravity_correction`).
FULL_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS
_MOCAP = int(mujoco.mjtState.mjSTATE_MOCAP_POS) | int(mujoco.mjtState.mjSTATE_MOCAP_QUAT)
CONTROL_SPEC = int(mujoco.mjtState.mjSTATE_QFRC_APPLIED) | _MOCAP
DISTURBED_CONTROL_SPEC = int(mujoco.mjtState.mjSTATE_XFRC_APPLIED) | _MOCAP

#: Stillness truth thresholds: the chassis counts as still when no disturbance acts and its motion
#: relative to the ground is below both (smaller than a navigation-grade IMU's per-sample noise).
STILL_RATE_RAD_S = 1e-5
STILL_SPEED_M_S = 1e-4

#: The first simulated seconds after a reset, while the vehicle sinks onto its suspension, and the longest chunk in
#: them, s: an undisturbed run's gravity correction takes the Jacobian at each chunk's start
#: (:func:`.gravity_correction.generalized_force`), and a 10 s first chunk held the pose the vehicle dropped from
#: (an ideal IMU's latitude 2.3" off on a 10 deg slope after 10 s of settling, 0.0" in 2 s chunks).
SETTLING_S = 10.0
SETTLING_CHUNK_S = 2.0


@dataclass(frozen=True)
class _Tables:
    """What a chunk of ``n`` physics steps needs that depends on ``n`` (and the vehicle) alone, made once per
    chunk length: with ``phi_k = OMEGA_IE (t_k - t_mid) = OMEGA_IE dt (k - n/2)``, the Earth's turn at step
    ``k`` from the chunk's mid-time, rad."""

    offsets: np.ndarray  # (n,) dt * arange(n): the steps' start times from the chunk's start, s
    d_e: np.ndarray  # (n, 3) g_n turned by -phi, less g_n, m/s^2, Earth (ENU) frame: the accelerometer's correction
    last: np.ndarray  # (n_out,) the index of each output interval's last step


@dataclass
class _Chunk:
    """One chunk in flight: what :meth:`RunLoop._begin` set up, and MuJoCo's sensor rows of it."""

    n_out: int  # output intervals
    t0: float  # simulated time at its start, s
    t_k: np.ndarray  # (n,) start time of each physics step, s
    t_mid: float  # its mid-time, s (gravity is set for it)
    control: np.ndarray  # (1, n, ncontrol) rollout controls, of control_spec
    control_spec: int  # their mjtState bits
    active: np.ndarray  # (n,) bool, some disturbance acting
    state: np.ndarray  # (1, nstate) MuJoCo's full physics state at its start
    warmstart: np.ndarray  # (1, nv) the solver's warm start at its start
    sensordata: np.ndarray  # (1, n, nsensordata), filled by the rollout
    m_sprung: float  # sprung mass during the chunk, kg
    tables: _Tables  # what depends on the chunk's length alone
    caught: list = field(default_factory=list)  # MuJoCo's warning text


class RunLoop:
    """The run loop's chunk of a :class:`~ins_testbed.envs.testbed.sim.ParkedVehicle` (a base class of it):
    the parts :mod:`.pipeline` runs, on the vehicle's scene, MuJoCo model and data, disturbances and IMUs."""

    def _outputs_to_next_break(self) -> int:
        """Output samples until the next time a disturbance changes the model (a mass change), which
        must fall on a chunk boundary."""
        t0 = self.data.time
        breaks = [b for d in self.disturbances if hasattr(d, "next_break") for b in [d.next_break(t0)] if b is not None]
        if not breaks:
            return self.outputs_per_chunk
        k = int(math.ceil((min(breaks) - t0) / self.dt_out - 1e-9))
        return max(1, k)

    # ------------------------------------------------------------------ one chunk, in four parts
    # (:mod:`.pipeline` runs them: MuJoCo's part on a worker thread while the IMU and truth of the
    # chunk before are computed, for one vehicle or many)
    def _next_outputs(self, n_out: int) -> int:
        """Output intervals of the next chunk when ``n_out`` are left to simulate (at most
        :data:`SETTLING_CHUNK_S` in the first :data:`SETTLING_S` after a reset)."""
        most = self.outputs_per_chunk
        if self.data.time < SETTLING_S - 0.5 * self.dt:
            most = min(most, max(1, int(round(SETTLING_CHUNK_S / self.dt_out))))
        return min(n_out, most, self._outputs_to_next_break())

    def _begin(self, n_out: int) -> _Chunk:
        """Set up the chunk of ``n_out`` output intervals from the vehicle's current state: the
        disturbances' model changes, gravity, the per-step controls and MuJoCo's initial state."""
        n = n_out * self.steps_per_output
        tables = self._tables(n)
        t0 = self.data.time
        t_k = t0 + tables.offsets  # time at the start of each physics step
        for dist in self.disturbances:
            dist.before_chunk(t0, t0 + n * self.dt, self)
        t_mid = t0 + 0.5 * n * self.dt
        g_mid = self.scene.gravity_world(t_mid)
        self.model.opt.gravity[:] = g_mid
        control, sensordata = self._buffers(n, self._control_width())
        active = self._controls(t_k, g_mid, control)[1]
        state = np.empty((1, self._nstate))
        mujoco.mj_getState(self.model, self.data, state[0], FULL_STATE)
        return _Chunk(
            n_out=n_out,
            t0=t0,
            t_k=t_k,
            t_mid=t_mid,
            control=control,
            control_spec=self._control_spec(),
            active=active,
            state=state,
            warmstart=self.data.qacc_warmstart[None].copy(),
            sensordata=sensordata,
            m_sprung=float(self._body_mass[self.sprung_bodies].sum()),
            tables=tables,
        )

    def _tables(self, n: int) -> _Tables:
        """The :class:`_Tables` of a chunk of ``n`` physics steps (made once per chunk length; most chunks
        have the same, and a model change cuts one short now and then)."""
        cache = self.__dict__.setdefault("_tables_of", {})
        if n not in cache:
            if len(cache) > 2:
                cache.clear()
            # g_n turned by -phi, less g_n: (cos phi - 1) g_perp - sin(phi) k x g_n, cos phi - 1 as -2 sin^2(phi/2)
            phi = earth.OMEGA_IE * self.dt * (np.arange(n) - 0.5 * n)
            k, g_n = self.scene.axis_n, self.scene.gravity_turned(0.0)
            g_perp = g_n - k * (k @ g_n)  # g_n's part across the polar axis
            cos_1 = -2.0 * np.sin(0.5 * phi)[:, None] ** 2
            spo = self.steps_per_output
            cache[n] = _Tables(
                offsets=self.dt * np.arange(n),
                d_e=cos_1 * g_perp - np.sin(phi)[:, None] * np.cross(k, g_n),
                last=np.arange(spo - 1, n, spo),
            )
        return cache[n]

    def _buffers(self, n: int, ncontrol: int) -> tuple[np.ndarray, np.ndarray]:
        """A chunk's controls (1, n, ncontrol) and sensor rows (1, n, nsensordata), handed back by
        :meth:`_finish` for a later chunk of the same shape (new buffers come zeroed and unfaulted memory is
        not touched again): :meth:`_controls` writes the controls (the columns it never writes stay 0), the
        rollout every row, and the record keeps none of them."""
        spare = self.__dict__.setdefault("_spare", {})
        if spare.get((n, ncontrol)):
            return spare[(n, ncontrol)].pop()
        return np.zeros((1, n, ncontrol)), np.empty((1, n, self.model.nsensordata))

    def _control_spec(self) -> int:
        """The mjtState bits of the per-step controls: :data:`DISTURBED_CONTROL_SPEC` where disturbances act,
        else :data:`CONTROL_SPEC`."""
        return DISTURBED_CONTROL_SPEC if self.disturbances else CONTROL_SPEC

    def _force_columns(self) -> int:
        """Doubles per step of the per-step controls' forces: ``xfrc_applied`` (6 nbody) where disturbances act,
        else ``qfrc_applied`` (nv) (:meth:`_control_spec`)."""
        return 6 * self.model.nbody if self.disturbances else self.model.nv

    def _control_width(self) -> int:
        """Doubles per step of the per-step controls: the forces, then the mocap poses (7 nmocap)."""
        return self._force_columns() + 7 * self.model.nmocap

    def control_columns(self, control: np.ndarray) -> tuple:
        """Views of the per-step controls (1, n, ncontrol), in mjtState's order: ``(qfrc (n, nv), xfrc (n, nbody,
        6), mocap_pos (n, nmocap, 3), mocap_quat (n, nmocap, 4))``, ``xfrc`` None where nothing disturbs the
        vehicle and ``qfrc`` None where something does (:meth:`_control_spec`)."""
        m = self.model
        row, n, nmocap, at = control[0], control.shape[1], m.nmocap, self._force_columns()
        qfrc, xfrc = (None, row[:, :at].reshape(n, m.nbody, 6)) if self.disturbances else (row[:, :at], None)
        return (
            qfrc,
            xfrc,
            row[:, at : at + 3 * nmocap].reshape(n, nmocap, 3),
            row[:, at + 3 * nmocap :].reshape(n, nmocap, 4),
        )

    def _roll(self, job: _Chunk) -> None:
        """Step MuJoCo through the chunk's controls into its ``sensordata`` (any thread; the GIL is
        released, so vehicles roll out in parallel).  MuJoCo's warning text goes to ``job.caught``
        (see :func:`.pipeline.catching_warnings`)."""
        pipeline.catch_into(job.caught)
        try:
            # Hand the solver's warm start across chunks, as consecutive mj_step calls would.
            self._rollout.rollout(
                [self.model],
                [self.data],
                job.state,
                job.control,
                control_spec=job.control_spec,
                nstep=job.control.shape[1],
                skip_checks=True,
                initial_warmstart=job.warmstart,
                state=None,
                sensordata=job.sensordata,
            )
        finally:
            pipeline.catch_into(None)

    def _end(self, job: _Chunk) -> None:
        """After :meth:`_roll`: raise :class:`~ins_testbed.envs.testbed.unstable.SimulationUnstable` if
        MuJoCo warned in the chunk."""
        if self.data.warning.number.any():
            raise_unstable(self.data, job.t0, job.t0 + job.t_k.shape[0] * self.dt, job.caught)

    def _finish(self, job: _Chunk) -> ImuRecord:
        """The chunk's IMU output and truth.  Reads nothing of MuJoCo's model or data (the next chunk
        may be rolling out meanwhile): only ``job`` and the IMU's own state.  Hands the chunk's buffers
        back (:meth:`_buffers`): nothing may read them after this."""
        sd = job.sensordata[0]
        w, f = self._sensed(sd, job.tables)
        first, *more = (imu(w, f) for imu in self.imus)
        rec = self._record(sd, job.t0, job.active, *first, job.m_sprung)
        if more:
            rec.others = tuple(rec.with_imu(*out) for out in more)
        pool, shape = self.__dict__.setdefault("_spare", {}), job.control.shape[1:]
        if shape not in pool and len(pool) > 1:
            pool.clear()  # buffers of two chunk lengths at most (a model change cuts one short now and then)
        spare = pool.setdefault(shape, [])
        if len(spare) < 2:  # two are in use at most: one chunk finishing while the next rolls out
            spare.append((job.control, job.sensordata))
        return rec

    def _controls(self, t_k: np.ndarray, g_mid: np.ndarray, control: np.ndarray | None = None):
        """Rollout's per-step controls for the physics steps starting at ``t_k`` (s), and whether any
        disturbance acted at each step: ``(control, active)``, written into ``control`` (1, n, ncontrol)
        where given (zeros, or the controls of an earlier chunk of this vehicle: :meth:`_buffers`).

        The controls (1, n, :meth:`_control_width`) follow mjtState's bit order (:meth:`control_columns`): the
        gravity correction ``m (g(t) - g_mid)`` on every massive body (``g_mid``, m/s^2, is the gravity MuJoCo
        applies this chunk; :mod:`.gravity_correction`), as generalized forces (QFRC_APPLIED) where nothing
        disturbs the vehicle and as body forces (XFRC_APPLIED) beside the disturbances' forces where something
        does, then the Earth body's pose (MOCAP_POS, MOCAP_QUAT).  Each column is written in place, in one pass
        (numpy writes columns strided by a whole row, so a temporary copied in would cost as much again).
        """
        n = t_k.shape[0]
        if control is None:
            control = np.zeros((1, n, self._control_width()))
        elif self.disturbances:
            control.fill(0.0)  # what they added to the chunk before (without them, what is not written stays 0)
        qfrc, xfrc, mocap_pos, quat = self.control_columns(control)
        q_earth = self.scene.earth_quat(t_k)
        quat[:, self._mocap] = q_earth
        dg = self.scene.gravity_world(t_k)  # (n, 3)
        dg -= g_mid
        if xfrc is not None:
            gravity_correction.body_forces(self, dg, xfrc)
        else:
            turned = gravity_correction.turned_back(self._tables(n).d_e, q_earth[0])
            gravity_correction.generalized_force(self, dg, turned, qfrc)
        active = np.zeros(n, dtype=bool)
        r_we = None  # the Earth body's attitude at each step, once per chunk and only if the ground moves
        for dist in self.disturbances:
            dist.apply(t_k, xfrc, self)
            if hasattr(dist, "base_offset_n"):
                # Ground motion: the Earth body (and the ground) displaced, m, ENU -> world, at the steps where
                # it is (a tremor's offset underflows to exactly 0 beyond 38.6 sigma of its envelope, 6.4 times its
                # duration away; adding 0 to the position, which starts at +0.0, would change nothing, not even
                # a zero's sign).
                off_n = dist.base_offset_n(t_k)
                moved = np.flatnonzero(off_n.any(axis=1))
                if moved.size:
                    r_we = frames.quat_to_dcm(q_earth) if r_we is None else r_we
                    mocap_pos[moved, self._mocap] += np.einsum("nij,nj->ni", r_we[moved], off_n[moved])
            if hasattr(dist, "active"):
                active |= dist.active(t_k)
        return control, active

    def _sensed(self, sd: np.ndarray, tables: _Tables) -> tuple[np.ndarray, np.ndarray]:
        """The ideal per-step IMU readings: angular rate (rad/s) and specific force (m/s^2), IMU axes, (n, 3).

        MuJoCo's accelerometer is referred to the instantaneous gravity (see the module docstring):
        f = R_ws^T (a - g_k) = reading + R_es^T R_we(t_k)^T (g_mid - g_k), and in the Earth frame
        R_we(t_k)^T g_mid - g_n is g_n turned by OMEGA (t_mid - t_k), less g_n (:attr:`_Tables.d_e`).
        """
        n = sd.shape[0]
        w = sd[:, self._sl["imu_gyro"]]
        r_es_mid = frames.quat_to_dcm(sd[n // 2, self._sl["imu_quat_n"]])
        f = sd[:, self._sl["imu_accel"]] + rows_product(tables.d_e, r_es_mid)
        return w, f

    def _record(self, sd, t0: float, active, dtheta, dvel, saturated, m_sprung: float) -> ImuRecord:
        """The chunk's record: the IMU output, and the truth read at the last physics step of each
        interval from the per-step sensor rows ``sd`` (n, nsensordata), disturbance flags ``active`` (n,)
        and the sprung mass ``m_sprung`` (kg) of the chunk."""
        last = self._tables(sd.shape[0]).last
        sl = sd[last]  # a copy: the rows' buffer is reused
        extras = self._stillness_truth(sl, active.reshape(last.shape[0], -1).any(axis=1), m_sprung)
        return ImuRecord(
            t=t0 + self.dt * (last + 1),
            dt_out=self.dt_out,
            dtheta=dtheta,
            dvel=dvel,
            saturated=saturated,
            q_ns=sl[:, self._sl["imu_quat_n"]],
            q_nb=sl[:, self._sl["chassis_quat_n"]],
            pos_n=sl[:, self._sl["chassis_pos_n"]] - self._park_pos,
            vel_n=sl[:, self._sl["chassis_linvel_n"]],
            angvel_n=sl[:, self._sl["chassis_angvel_n"]],
            extras=extras,
        )

    def _stillness_truth(self, sl: np.ndarray, active: np.ndarray, m_sprung: float) -> dict:
        """Stillness truth per output sample (from the sensor rows ``sl`` of the last physics step of
        each interval): the sprung body's kinetic energy relative to the ground (J), whether any
        disturbance acted during the interval, and the stillness label."""
        # Truth velocities are inertial ones resolved in ENU (MuJoCo sees the mocap Earth as motionless):
        # remove the rigid turn with the Earth.
        w_e = earth.OMEGA_IE * self.scene.axis_n
        w_rel = sl[:, self._sl["chassis_angvel_n"]] - w_e
        pos = sl[:, self._sl["chassis_pos_n"]]
        # w_e x pos written out (products.YZX: np.cross's products and differences, without its overhead)
        v_rel = sl[:, self._sl["chassis_linvel_n"]] - (w_e[YZX] * pos[:, ZXY] - w_e[ZXY] * pos[:, YZX])
        w_b = np.einsum("nji,nj->ni", frames.quat_to_dcm(sl[:, self._sl["chassis_quat_n"]]), w_rel)
        energy = 0.5 * m_sprung * np.einsum("ni,ni->n", v_rel, v_rel) + 0.5 * (self._chassis_inertia * w_b**2).sum(
            axis=1
        )
        moving = (np.linalg.norm(w_rel, axis=1) > STILL_RATE_RAD_S) | (np.linalg.norm(v_rel, axis=1) > STILL_SPEED_M_S)
        return {"energy_j": energy, "disturbed": active, "still": ~(moving | active)}
