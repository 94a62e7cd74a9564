"""What the run loop's pipeline (envs/pipeline.py) rests on: ``ParkedVehicle._roll`` (MuJoCo's
``Rollout(nthread=0)``) releases the GIL, so the calling thread's Python goes on beside it."""

import threading
import time

import numpy as np

from ins_testbed.envs.sim import ParkedVehicle
from ins_testbed.models.scene import Site


def test_a_rollout_releases_the_gil_so_the_caller_runs_beside_it():
    # What the pipeline rests on: while a worker thread rolls MuJoCo out, the calling thread's Python
    # goes on (a rollout that held the GIL would stop it for the rollout's whole length).
    v = ParkedVehicle(Site(), timestep=1e-3)
    job = v._begin(v.outputs_per_chunk)  # 2000 physics steps
    spans = []

    def roll():
        t0 = time.perf_counter()
        v._roll(job)
        spans.append((t0, time.perf_counter()))

    worker = threading.Thread(target=roll)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    worker.join()
    v._end(job)
    assert spans, "the rollout raised on the worker thread"
    (t0, t1), ticks = spans[0], np.array(ticks)
    inside = ticks[(ticks > t0) & (ticks < t1)]
    gaps = np.diff(np.concatenate([[t0], inside, [t1]]))
    assert gaps.max() < 0.5 * (t1 - t0), (gaps.max(), t1 - t0)
