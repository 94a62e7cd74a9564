"""The parked vehicle stepped in MuJoCo, sensed as a strapdown IMU: the testbed's simulation.

:class:`ParkedVehicle` builds the scene (the vehicle parked on the rotating Earth), holds its MuJoCo model
and data, its IMUs and disturbances, and runs: chunk by chunk through the run loop
(:mod:`ins_testbed.envs.testbed.run_loop`, which says what is prescribed per physics step), driven by
:mod:`ins_testbed.envs.testbed.pipeline`.  The names the loop yields and raises are re-exported here:
:class:`ImuRecord` (:mod:`.imu_record`), :class:`ImuChain` and :func:`steps_per_output`
(:mod:`.imu_chain`), :class:`SimulationUnstable` (:mod:`.unstable`).

Memory is bounded: :meth:`ParkedVehicle.stream` yields the run chunk by chunk, so hours of simulated time
never sit in memory unless the caller keeps them, and run and chunk sizes are bounded (:mod:`envs.limits`).

A run that goes wrong in MuJoCo stops: after each chunk the loop reads MuJoCo's warning counters (NaN,
Inf or huge values, a full contact or constraint buffer), where rollout stopped stepping and repeated the
last reading to the chunk's end, and raises :class:`SimulationUnstable` naming what and when; MuJoCo's
own warning line is captured, not printed.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import mujoco
import numpy as np
from mujoco import rollout

from ins_testbed.envs.testbed import pipeline, seeds
from ins_testbed.envs.testbed.disturbances import check_vehicle_has
from ins_testbed.envs.testbed.imu_chain import ImuChain, steps_per_output
from ins_testbed.envs.testbed.imu_record import ImuRecord
from ins_testbed.envs.testbed.limits import MAX_CHUNK_STEPS, check_run_length, check_steps
from ins_testbed.envs.testbed.run_loop import CONTROL_SPEC, FULL_STATE, STILL_RATE_RAD_S, STILL_SPEED_M_S, RunLoop
from ins_testbed.envs.testbed.unstable import SimulationUnstable
from ins_testbed.models.imu import resolve_imu
from ins_testbed.models.scene import ImuMount, Scene, Site, build_scene

__all__ = [
    "CONTROL_SPEC",
    "FULL_STATE",
    "STILL_RATE_RAD_S",
    "STILL_SPEED_M_S",
    "ImuChain",
    "ImuRecord",
    "ParkedVehicle",
    "SimulationUnstable",
    "steps_per_output",
]

#: The sensors the run loop reads (:meth:`~ins_testbed.models.scene.Scene.sensor_slice`).
_SENSORS = (
    "imu_gyro",
    "imu_accel",
    "imu_quat_n",
    "chassis_quat_n",
    "chassis_pos_n",
    "chassis_linvel_n",
    "chassis_angvel_n",
)


class ParkedVehicle(RunLoop):
    """The parked vehicle on the rotating Earth, producing a strapdown IMU stream and its truth.

    Parameters
    ----------
    site : Site
        Latitude, longitude, vehicle azimuth and ground slope.
    mount : ImuMount
        IMU lever arm and mounting orientation on the chassis.
    imu : str, ImuSpec or None
        IMU error model: ``"ideal"`` / None (MuJoCo's readings as they are), a preset name, a TOML
        file path, or an :class:`models.imu.ImuSpec`.
    timestep : float
        Physics timestep, s (default 1 ms).
    imu_rate_hz : float
        IMU output rate, Hz (default 200); the physics rate must be an integer multiple of it.
    chunk_s : float
        Simulated seconds per rollout call (gravity is re-set once per chunk), s; at most
        :data:`envs.limits.MAX_CHUNK_STEPS` physics steps (a longer chunk is cut to that).  Chunks also
        end where a disturbance changes the model (``next_break``), and in the first
        :data:`~ins_testbed.envs.testbed.run_loop.SETTLING_S` after a reset they are at most
        :data:`~ins_testbed.envs.testbed.run_loop.SETTLING_CHUNK_S` (2 s) long, while the vehicle sinks onto its
        suspension (:mod:`ins_testbed.envs.testbed.gravity_correction`).
    seed : int
        Seed of the IMU error model and of random disturbances.
    disturbances : sequence, optional
        Objects with ``apply(t_steps, xfrc, testbed)`` adding forces (N, nbody, 6) in world
        coordinates at the bodies' centres of mass, ``before_chunk(t0, t1, testbed)`` for mass
        changes, and optionally ``next_break(t)`` (the next model change after t, s),
        ``active(t_steps)`` (bool, for the stillness truth), ``base_offset_n(t_steps)`` (ground
        displacement, m, ENU) and ``reset(testbed, rng)`` (see :mod:`ins_testbed.envs.testbed.disturbances`).
    also_imus : sequence, optional
        Further IMUs on the same mount (each as ``imu``): the physics is simulated once and each record's
        ``others`` holds what they output, each equal to a run with that IMU alone (the grade comparison
        runs every grade on one trajectory).
    vehicle : str, Path or None
        The vehicle parked: a shipped name (``sedan``, ``truck``) or an MJCF file that meets the contract of
        :mod:`ins_testbed.models.vehicles`; None: the sedan.  A disturbance whose site or body it lacks is
        refused (``ValueError``).
    """

    def __init__(
        self,
        site: Site | None = None,
        mount: ImuMount | None = None,
        imu=None,
        timestep: float = 1e-3,
        imu_rate_hz: float = 200.0,
        chunk_s: float = 2.0,
        seed: int = 0,
        disturbances: Sequence = (),
        also_imus: Sequence = (),
        vehicle=None,
    ):
        self.scene: Scene = build_scene(site, mount, timestep, vehicle)
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        self.dt = float(self.model.opt.timestep)
        self.steps_per_output = steps_per_output(self.dt, imu_rate_hz)
        self.dt_out = self.steps_per_output * self.dt
        if not math.isfinite(chunk_s) or chunk_s <= 0:
            raise ValueError(f"chunk length {chunk_s!r} s must be > 0")
        # a chunk's memory is bounded: at most MAX_CHUNK_STEPS physics steps, whatever chunk_s asks for
        outputs = min(chunk_s / self.dt_out, MAX_CHUNK_STEPS // self.steps_per_output)
        self.outputs_per_chunk = max(1, int(round(outputs)))
        self.steps_per_chunk = self.outputs_per_chunk * self.steps_per_output
        self.seed = int(seed)
        self.imu_spec = resolve_imu(imu)
        if isinstance(also_imus, (str, bytes)) or not isinstance(also_imus, Sequence):
            raise ValueError(f"also_imus {also_imus!r} must be a sequence of IMUs (a list or tuple), not one IMU")
        #: The specs of the further IMUs (None: ideal), see ``also_imus``.
        self.also_specs = tuple(resolve_imu(x) for x in also_imus)
        self.disturbances = list(disturbances)
        check_vehicle_has(self.scene.vehicle, self.disturbances)

        m = self.model
        self._sl = {n: self.scene.sensor_slice(n) for n in _SENSORS}
        self._mocap = self.scene.earth_mocap_id
        self._body_mass = m.body_mass  # a view: mass changes made by disturbances show up here
        self._chassis = int(m.body("chassis").id)
        #: Bodies riding rigidly on the chassis (payload: seats, boot), the sprung mass.
        self.sprung_bodies = np.nonzero(m.body_weldid == m.body_weldid[self._chassis])[0]
        #: The other massive bodies that move (the wheels, loose objects): each gets its own gravity correction.
        # (a mask, not np.setdiff1d: its np.unique loads numpy.ma, 17 ms of every start)
        moving = np.ones(m.nbody, dtype=bool)
        moving[0] = moving[self.sprung_bodies] = False  # the world body, the sprung ones
        others = np.flatnonzero(moving)
        self._unsprung = others[(m.body_mocapid[others] < 0) & (m.body_mass[others] > 0)]
        self._chassis_inertia = m.body_inertia[self._chassis].copy()
        self._mass0, self._inertia0 = m.body_mass.copy(), m.body_inertia.copy()  # payload empty
        self._nstate = mujoco.mj_stateSize(m, FULL_STATE)
        self._rollout = rollout.Rollout(nthread=0)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, seed: int | None = None) -> None:
        """Back to the parked pose at t = 0, with a fresh IMU error model."""
        if seed is not None:
            self.seed = int(seed)
        self.model.body_mass[:], self.model.body_inertia[:] = self._mass0, self._inertia0
        self.scene.initial_state(self.data)
        self.data.warning.number[:] = 0
        self._park_pos = self.data.sensordata[self._sl["chassis_pos_n"]].copy()
        #: Each IMU's error model and output stage (increments, quantised with residual carry as real IMUs do),
        #: the primary one first: :class:`ImuChain`, fresh at every reset.
        self.imus = [ImuChain(s, self.dt, self.steps_per_output, self.seed) for s in (self.imu_spec, *self.also_specs)]
        for d in self.disturbances:
            if hasattr(d, "reset"):
                d.reset(self, seeds.stream(self.seed, seeds.DISTURBANCES))

    @property
    def imu_model(self):
        """The primary IMU's error model (:class:`~ins_testbed.models.imu.ImuModel`: its drawn errors), None
        for the ideal IMU."""
        return self.imus[0].model

    @property
    def time(self) -> float:
        """Simulated time since the start of the run, s."""
        return float(self.data.time)

    # ------------------------------------------------------------------ running
    def stream(self, duration: float, progress=None) -> Iterator[ImuRecord]:
        """Simulate ``duration`` seconds (rounded to whole output intervals), chunk by chunk.

        Yields
        ------
        ImuRecord
            One chunk of IMU output and truth (at most ``chunk_s`` long).  MuJoCo has by then simulated the
            next chunk of the same call too (:mod:`.pipeline`), so while a chunk is handled the vehicle's
            ``time`` and ``data`` may be one chunk ahead of it; at the end of the call they are at its end.

        Raises
        ------
        ValueError
            At once (before anything is simulated or allocated): a duration that is negative, not finite,
            beyond :data:`envs.limits.MAX_RUN_S` or more than :data:`envs.limits.MAX_PHYSICS_STEPS` steps.
        SimulationUnstable
            While streaming: MuJoCo went unstable in a chunk (see :class:`SimulationUnstable`).
        """
        duration = self._checked_length("duration", duration)
        return self._stream(int(round(duration / self.dt_out)), progress)

    def _checked_length(self, name: str, seconds: float) -> float:
        """``seconds`` as a float, refused (naming ``name``) past the run-length and step-count limits."""
        seconds = check_run_length(name, seconds)
        check_steps(seconds, self.dt)
        return seconds

    def _stream(self, n_out: int, progress) -> Iterator[ImuRecord]:
        for (rec,) in pipeline.rounds([self], [n_out], nthread=1, progress=progress):
            yield rec

    def run(self, duration: float, settle: float = 0.0, progress=None) -> ImuRecord:
        """Simulate ``settle + duration`` seconds and return the last ``duration`` seconds as one record.

        The settling part lets the suspension come to rest; it is simulated but not kept.
        """
        settle = self._checked_length("settle time", settle)
        self._checked_length("settle + duration", settle + self._checked_length("duration", duration))
        for _ in self.stream(settle, progress):
            pass
        return ImuRecord.concatenate(list(self.stream(duration, progress)))
