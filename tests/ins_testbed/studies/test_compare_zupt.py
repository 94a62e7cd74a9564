"""kf's zero-velocity sigma is the IMU's swinging speed on a rocking sedan, and ``compare``'s ``kf`` and
``ins-testbed align --method kf`` take the same one (:mod:`ins_testbed.align.zupt`).

A sigma below the swing made ``compare``'s ``kf`` over-confident on 60 s rocking windows (1 mm/s: 1-sigma
0.74 of its RMS error over 200 runs), one far above it made ``align``'s under-confident (1.5 m x body rate,
16 mm/s: 2.7 on 100 runs)."""

import numpy as np
import pytest

from ins_testbed.align.methods import WindowAligner
from ins_testbed.align.zupt import MIN_ZUPT_SIGMA
from ins_testbed.envs.testbed.experiment import Simulation
from ins_testbed.models import frames
from ins_testbed.studies import compare_run
from ins_testbed.studies.compare import Comparison


@pytest.fixture(scope="module")
def rocking():
    """A 20 s rocking window of the sedan (navigation IMU), its experiment and its IMU spec."""
    exp = Comparison(scenario="rocking", runs=1, seed_start=5000, duration=20.0).monte_carlo().experiment(5000)
    sim = Simulation.of(exp)
    return exp, sim.run(), sim.vehicle.imu_spec


def _imu_swing_rms(exp, rec) -> float:
    """The truth: RMS over the east and north axes of the IMU's velocity (m/s), from its position (the chassis
    origin plus the mount's lever arm turned by the chassis attitude)."""
    pos = rec.pos_n + frames.quat_to_dcm(rec.q_nb) @ np.asarray(exp.mount.lever_arm_m, dtype=float)
    v = np.diff(pos, axis=0) / rec.dt_out
    return float(np.sqrt(np.mean(np.square(v[:, :2]))))


def _align_sigma(rec) -> float:
    aligner = WindowAligner("kf", rec.dt_out, samples=len(rec))
    aligner.update(rec.dtheta, rec.dvel)
    return aligner._zupt_sigma()


def test_zero_velocity_sigma_is_the_imus_swing_in_align_and_compare(rocking, monkeypatch):
    exp, rec, spec = rocking
    swing = _imu_swing_rms(exp, rec)
    assert swing > 1.5 * MIN_ZUPT_SIGMA  # the sway is above the still base's floor: the rule decides
    align_sigma = _align_sigma(rec)
    assert align_sigma == pytest.approx(swing, rel=0.1)  # was 7.6 times it (1.5 m x body rate)
    seen = []
    kf = compare_run._kf

    def spy(*args):
        seen.append(args[6])  # the zero-velocity sigma compare gives kf
        return kf(*args)

    monkeypatch.setattr(compare_run, "_kf", spy)
    compare_run.compare_record(rec, exp, spec, np.array([20.0]))
    assert seen == [pytest.approx(align_sigma, rel=1e-12)]  # was a fixed 1 mm/s
