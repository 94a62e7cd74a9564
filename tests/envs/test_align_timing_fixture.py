"""The AlignTiming observations, rewards and info are those recorded before the batched features (issue 12),
bit for bit, alone and in the vector environment.

The fixture ``tests/data/align_timing_episodes.npz`` was written by ``tests/data/make_align_timing_fixture.py``
with the per-stretch features of commit 34fc472; PPO models trained and evaluated on that code must see the
same numbers from every later version.
"""

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from tests.data.make_align_timing_fixture import CASES, FIRST, SECOND, flatten, play

FIXTURE = Path(__file__).parents[1] / "data" / "align_timing_episodes.npz"


@pytest.fixture(scope="module")
def recorded():
    with np.load(FIXTURE) as d:
        return dict(d)


def _same(recorded, got: dict, prefix: str) -> None:
    want = {k: v for k, v in recorded.items() if k.startswith(prefix)}
    assert sorted(got) == sorted(want)
    for k, v in want.items():
        assert got[k].dtype == v.dtype and np.array_equal(got[k], v, equal_nan=True), k


@pytest.mark.parametrize("name", sorted(CASES))
def test_single_env_reproduces_the_recorded_episodes_bit_for_bit(recorded, name):
    env_id, kwargs, max_steps, seeds = CASES[name]
    for seed in seeds:
        _same(recorded, flatten(name, seed, play(env_id, kwargs, max_steps, seed)), f"{name}/{seed}/")


@pytest.mark.parametrize("name", ["busy", "odd-stretch"])
def test_vector_env_reproduces_the_recorded_episodes_bit_for_bit(recorded, name):
    env_id, kwargs, max_steps, seeds = CASES[name]
    vec_id = env_id.replace("/AlignTiming-", "/AlignTimingVec-")
    envs = gym.make_vec(
        vec_id, num_envs=len(seeds), vectorization_mode="vector_entry_point", max_episode_steps=max_steps, **kwargs
    )
    obs, _ = envs.reset(seed=list(seeds))
    rows, rewards = [obs], [np.zeros(len(seeds))]
    # the fixture's actions; the step after the finish is the autoreset (its action is not used)
    actions = list(FIRST) + [0]
    while True:
        a = actions[len(rows) - 1] if len(rows) - 1 < len(actions) else SECOND[(len(rows) - 1 - len(actions)) % 4]
        obs, r, term, trunc, _ = envs.step(np.full(len(seeds), a))
        rows.append(obs)
        rewards.append(r)
        if trunc.all():
            break
    envs.close()
    for i, seed in enumerate(seeds):
        want_obs = recorded[f"{name}/{seed}/obs"]
        got = np.stack([o[i] for o in rows])
        assert got.shape == want_obs.shape and np.array_equal(got, want_obs), seed
        assert np.array_equal(np.array([r[i] for r in rewards]), recorded[f"{name}/{seed}/reward"]), seed
