"""The commands' chunk length: 10 s where nothing disturbs, 2 s with disturbances, the same readings."""

import numpy as np

from ins_testbed.envs.testbed.experiment import DISTURBED_CHUNK_S, RUN_CHUNK_S, Experiment, Simulation
from ins_testbed.envs.testbed.run_loop import SETTLING_S


def test_an_undisturbed_run_is_simulated_in_long_chunks_a_disturbed_one_in_short():
    assert Simulation.of(Experiment(scenario="calm")).vehicle.outputs_per_chunk == round(RUN_CHUNK_S * 200)
    assert Simulation.of(Experiment(scenario="busy")).vehicle.outputs_per_chunk == round(DISTURBED_CHUNK_S * 200)
    assert Simulation.of(Experiment(), chunk_s=0.5).vehicle.outputs_per_chunk == 100


def test_long_chunks_give_the_readings_of_short_ones_to_rounding():
    """Gravity is set once per chunk and corrected at every step: 10 s chunks read as 2 s ones do, far below any
    IMU's noise (the navigation grade's white noise is 4e-8 rad and 3.5e-6 m/s an increment at 200 Hz).

    The first :data:`SETTLING_S` after a reset run in chunks of at most 2 s either way: the undisturbed gravity
    correction takes the bodies' Jacobian at each chunk's start, and a 10 s chunk from the reset, while the vehicle
    sinks onto its suspension, read up to 1.1e-11 rad an increment off the 2 s chunks by its end."""
    exp = Experiment(duration=24.0, settle=2.0)
    long, short = (Simulation.of(exp, chunk_s=c).run() for c in (RUN_CHUNK_S, DISTURBED_CHUNK_S))
    assert len(long) == len(short) == 24 * 200  # the record after settling
    np.testing.assert_allclose(long.dtheta, short.dtheta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(long.dvel, short.dvel, rtol=0, atol=1e-10)
    np.testing.assert_allclose(long.q_nb, short.q_nb, rtol=0, atol=1e-11)
    assert np.abs(long.dtheta - short.dtheta).max() > 0  # the two runs did differ in their chunking
    settling = long.t <= SETTLING_S  # both in 2 s chunks: the same steps, bit for bit
    assert settling.sum() > 1000 and np.array_equal(long.dtheta[settling], short.dtheta[settling])
