"""The run loop's driver (envs/pipeline.py): MuJoCo really runs beside the caller, and looking ahead
changes no number."""

import threading
import time

import mujoco
import numpy as np
import pytest

from ins_testbed.envs import disturbances as D
from ins_testbed.envs import pipeline
from ins_testbed.envs.sim import ImuRecord, ParkedVehicle, SimulationUnstable
from ins_testbed.models.scene import Site

from .test_batch import _same, _vehicles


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
    (t0, t1), ticks = spans[0], np.array(ticks)
    inside = ticks[(ticks > t0) & (ticks < t1)]
    gaps = np.diff(np.concatenate([[t0], inside, [t1]]))
    assert gaps.max() < 0.5 * (t1 - t0), (gaps.max(), t1 - t0)


def test_looking_ahead_over_segments_gives_the_chunks_of_one_stream_per_segment():
    sizes = [300, 400, 0, 100, 500]  # output intervals (200 Hz); the busy vehicle changes mass mid-run
    for k in (0, 1):
        v = _vehicles()[k]
        want = [c for n in sizes for c in v.stream(n * v.dt_out)]
        v2 = _vehicles()[k]
        got = [rec for (rec,) in pipeline.rounds([v2], [sizes], nthread=1, ahead=True)]
        assert [len(c) for c in got] == [len(c) for c in want]
        for a, b in zip(got, want):
            _same(a, b)
        # no chunk crosses a segment's end
        ends = set(np.cumsum(sizes).tolist())
        assert ends <= set(np.cumsum([len(c) for c in got]).tolist())
    assert len({len(c) for c in want}) > 1


def test_closing_a_stream_that_looks_ahead_waits_for_its_rollout_and_restores_the_handler():
    mine = []
    mujoco.set_mju_user_warning(mine.append)
    try:
        v = _vehicles()[1]
        stream = pipeline.rounds([v], [[400] * 3], nthread=1, ahead=True)
        next(stream)
        assert v._inflight is not None
        stream.close()
        assert v._inflight.done()
        assert mujoco.get_mju_user_warning() == mine.append and mine == []
        v.wait()  # nothing left running: returns at once
        rec = ImuRecord.concatenate(list(v.stream(1.0)))  # the vehicle goes on as usual
        assert len(rec) == 200
    finally:
        mujoco.set_mju_user_warning(None)


def test_an_unstable_chunk_rolled_out_ahead_raises_naming_the_time_and_prints_nothing(capfd):
    v = ParkedVehicle(Site(), disturbances=[D.Slam(time_s=2.5, where="door_fl", impulse_n_s=1e9)])
    handler = mujoco.get_mju_user_warning()
    got = []
    with pytest.raises(SimulationUnstable, match=r"at sim time [0-9.]+ s, in the chunk 2\.000-4\.000 s"):
        for (rec,) in pipeline.rounds([v], [[400, 400, 400]], nthread=1, ahead=True):
            got.append(rec)
    assert len(got) == 1  # the first chunk came out; the second, rolled out ahead, went unstable
    assert capfd.readouterr() == ("", "")
    assert mujoco.get_mju_user_warning() == handler
