"""``rl train``'s checkpoints: whole zips, and the observation statistics of a normalised training beside each
under the name a model's loader looks for, so that a checkpoint plays as it was trained."""

import importlib.util

import numpy as np
import pytest


@pytest.mark.slow  # a training of 64 steps (about 10 s)
@pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None,
    reason="stable-baselines3 not installed (the optional rl extra: pip install -e '.[rl]')",
)
def test_a_normalised_trainings_checkpoints_play_with_their_statistics(tmp_path):
    from ins_testbed.rl.policies import ModelPolicy, normalizer_path
    from ins_testbed.rl.training import train

    kw = dict(env_kwargs=dict(max_time_s=3.0, settle_s=1.0), n_steps=32, eval_episodes=0, checkpoint_every=32)
    train("InsTestbed/AlignTiming-calm-v1", 64, 4, tmp_path, normalize_obs=True, **kw)
    folder = tmp_path / "checkpoints"
    names = sorted(p.name for p in folder.iterdir())
    assert names == [
        "model_32_steps.zip",
        "model_32_steps_vecnormalize.pkl",
        "model_64_steps.zip",
        "model_64_steps_vecnormalize.pkl",
    ]  # nothing else: no temporary file left, no statistics under another name
    first, last = (ModelPolicy(folder / f"model_{n}_steps.zip") for n in (32, 64))
    assert normalizer_path(folder / "model_32_steps.zip").is_file()
    assert first.normalizer is not None and last.normalizer is not None
    # each checkpoint keeps the statistics of its own step: the running mean moved between the two
    assert not np.array_equal(first.normalizer.obs_rms.mean, last.normalizer.obs_rms.mean)
    final = ModelPolicy(tmp_path / "model.zip")
    np.testing.assert_array_equal(final.normalizer.obs_rms.mean, last.normalizer.obs_rms.mean)
