"""The batched testbed: vehicle k of a batch is the vehicle run alone, to the last bit."""

from pathlib import Path

import numpy as np
import pytest

from ins_testbed.envs.testbed import disturbances as D
from ins_testbed.envs.testbed.batch import VehicleBatch
from ins_testbed.envs.testbed.experiment import Experiment, Simulation
from ins_testbed.envs.testbed.random_scenarios import LEVELS
from ins_testbed.envs.testbed.run_loop import SETTLING_CHUNK_S
from ins_testbed.envs.testbed.sim import ImuRecord, ParkedVehicle, SimulationUnstable
from ins_testbed.models.scene import Site

_FIELDS = ("t", "dtheta", "dvel", "saturated", "q_ns", "q_nb", "pos_n", "vel_n", "angvel_n")
DURATION = 6.0


def _vehicles():
    """Three different vehicles: site, slope, IMU, scenario (masses changing mid-run) and seed."""
    out = []
    for i, (imu, lat, level) in enumerate(
        (("tactical-fog", 50.0, "busy"), ("navigation", -20.0, "windy"), ("ideal", 10.0, "calm"))
    ):
        exp = Experiment(
            site=Site(lat, 30.0, 40.0 * i, 1.0 - i, 0.5 * i),
            imu=imu,
            duration=DURATION,
            settle=0.0,
            timestep=2.5e-3,
            seed=11 + i,
        )
        sc = LEVELS[level].draw(DURATION, np.random.default_rng(100 + i))
        out.append(Simulation.of(exp, scenario=sc).vehicle)
    return out


def _bits(x: np.ndarray, y: np.ndarray, what: str) -> None:
    """The same array to the bit (the sign of a zero and a NaN's payload included)."""
    assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), what


def _same(a: ImuRecord, b: ImuRecord) -> None:
    for k in _FIELDS:
        _bits(getattr(a, k), getattr(b, k), k)
    assert a.extras.keys() == b.extras.keys()
    for k in a.extras:
        _bits(a.extras[k], b.extras[k], k)


def test_vehicle_k_of_a_batch_equals_it_alone():
    alone = [ImuRecord.concatenate(list(v.stream(DURATION))) for v in _vehicles()]
    for nthread in (0, 2):
        batch = VehicleBatch(_vehicles(), nthread=nthread)
        for k, rec in enumerate(batch.run(DURATION)):
            _same(rec, alone[k])
    # some vehicle changed mass mid-run, so the vehicles' chunks were not all alike
    assert len({len(c) for v in _vehicles() for c in v.stream(DURATION)}) > 1


def test_batch_of_one_equals_parked_vehicle_and_durations_per_vehicle():
    (v,) = _vehicles()[:1]
    chunks = list(v.stream(DURATION))
    v2 = _vehicles()[0]
    got = [c[0] for c in VehicleBatch([v2], nthread=1).stream(DURATION)]
    assert len(got) == len(chunks)
    for a, b in zip(got, chunks):
        _same(a, b)
    # per-vehicle durations: a vehicle given 0 s is left as it is, the others run their own time
    vs = _vehicles()
    recs = VehicleBatch(vs, nthread=2).run([2.0, 0.0, 1.0])
    assert recs[1] is None and vs[1].time == 0.0
    assert len(recs[0]) == 400 and len(recs[2]) == 200
    _same(recs[0], ImuRecord.concatenate(list(_vehicles()[0].stream(2.0))))


def test_batch_refuses_bad_input():
    with pytest.raises(ValueError, match="at least one vehicle"):
        VehicleBatch([])
    batch = VehicleBatch(_vehicles()[:2], nthread=1)
    with pytest.raises(ValueError, match="2 durations for 2|durations for 2 vehicles"):
        batch.run([1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="duration"):
        batch.run([1.0, -1.0])


def test_unstable_vehicle_in_a_batch_raises():
    vs = _vehicles()[:2]
    vs[1].model.body_mass[vs[1].model.body("chassis").id] = 1e-12  # no mass: MuJoCo warns
    vs[1].model.body_inertia[vs[1].model.body("chassis").id] = 1e-12
    with pytest.raises(SimulationUnstable, match="MuJoCo: the simulation"):
        VehicleBatch(vs, nthread=2).run(1.0)


def test_the_warning_handler_is_mujocos_own_between_chunks_and_restored():
    import mujoco

    mine = []
    mujoco.set_mju_user_warning(mine.append)
    try:
        v = _vehicles()[2]
        seen = []
        # three chunks, whatever their length (in the first SETTLING_S, SETTLING_CHUNK_S long at most)
        for _ in v.stream(2.5 * min(v.outputs_per_chunk * v.dt_out, SETTLING_CHUNK_S)):
            seen.append(mujoco.get_mju_user_warning() is not None)
            # the caller's code between chunks sees its own handler, not the run loop's
            assert mujoco.get_mju_user_warning() == mine.append
        assert len(seen) == 3
        assert mujoco.get_mju_user_warning() == mine.append
    finally:
        mujoco.set_mju_user_warning(None)


def test_every_imu_on_one_trajectory_outputs_what_it_outputs_alone():
    """One simulated trajectory, several IMUs (``also_imus``): each record's ``others`` are what the same
    vehicle gives with each IMU alone, to the bit, on a disturbed run (a person boarding: the masses change
    mid-run; a door slam that a gyro of 0.5 deg/s range clips; wind), through slicing and joining; the
    primary IMU's record is unchanged."""
    tiny = str(Path(__file__).parents[2] / "data" / "tiny_range_imu.toml")
    imus = ("navigation", "tactical-fog", "ideal", tiny, "consumer-mems")

    def run(imu, also=()):
        disturbances = [D.Boarding(time_s=1.0, leave_s=4.0), D.Slam(time_s=2.5), D.Wind(mean_speed_m_s=8.0)]
        tb = ParkedVehicle(
            Site(35.0, 30.0, 200.0, 2.0, -1.0),
            imu=imu,
            timestep=2.5e-3,
            seed=5,
            disturbances=disturbances,
            also_imus=also,
        )
        return tb.run(DURATION)

    shared = run(imus[0], imus[1:])
    assert len(shared.others) == len(imus) - 1 and all(o.others == () for o in shared.others)
    for got, imu in zip((shared, *shared.others), imus):
        _same(got, run(imu))
    assert shared.others[2].saturated.any(), "the test must reach the tiny gyro's range"
    assert not np.array_equal(shared.dtheta, shared.others[0].dtheta)
    part = shared.slice(slice(100, 300))
    _same(part.others[1], shared.others[1].slice(slice(100, 300)))
    joined = ImuRecord.concatenate([shared.slice(slice(0, 500)), shared.slice(slice(500, None))])
    for a, b in zip(joined.others, shared.others):
        _same(a, b)
        assert a.q_ns is joined.q_ns and a.extras is joined.extras  # the truth joined once, for every IMU
    with pytest.raises(ValueError, match="different numbers of further IMUs"):
        ImuRecord.concatenate([shared.slice(slice(0, 10)), run(imus[0]).slice(slice(10, 20))])
    with pytest.raises(ValueError, match="sequence of IMUs"):
        ParkedVehicle(imu="navigation", also_imus="tactical-fog")
