"""Models saved whole or not at all: ``save_model`` writes the zip stable-baselines3 writes, and a save that
fails part-way leaves the model that was there, with no temporary file behind."""

import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402

from ins_testbed.rl.policies import PRETRAINED_FOLDER, save_model  # noqa: E402


@pytest.fixture(scope="module")
def model():
    return PPO.load(PRETRAINED_FOLDER / "ppo-pretrained.zip", device="cpu")


def test_saved_model_loads_with_the_same_weights(model, tmp_path):
    path = tmp_path / "model.zip"
    save_model(model, path)
    again = PPO.load(path, device="cpu")
    for (name, a), b in zip(model.policy.state_dict().items(), again.policy.state_dict().values()):
        assert (a == b).all(), name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.zip"]


def test_a_save_that_fails_leaves_the_old_model(model, tmp_path, monkeypatch):
    path = tmp_path / "model.zip"
    path.write_bytes(b"old")

    def broken(fh, *args, **kwargs):
        fh.write(b"half a zip")
        raise KeyboardInterrupt

    monkeypatch.setattr(model, "save", broken)
    with pytest.raises(KeyboardInterrupt):
        save_model(model, path)
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.zip"]


def test_the_normalizer_is_saved_beside_the_model_and_loads_with_its_statistics(model, tmp_path):
    """``save_model(..., normalizer)`` writes the pickle ``VecNormalize.load`` reads, beside the zip
    (:func:`normalizer_path`), with its running mean and variance as they were."""
    import gymnasium as gym
    import numpy as np
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from ins_testbed.rl.policies import normalizer_path

    def venv():
        return DummyVecEnv([lambda: gym.make("CartPole-v1")])

    norm = VecNormalize(venv())
    norm.reset()
    for _ in range(20):
        norm.step(np.array([norm.action_space.sample()]))
    path = tmp_path / "model.zip"
    save_model(model, path, norm)
    again = VecNormalize.load(str(normalizer_path(path)), venv())
    np.testing.assert_array_equal(again.obs_rms.mean, norm.obs_rms.mean)
    np.testing.assert_array_equal(again.obs_rms.var, norm.obs_rms.var)
    assert again.obs_rms.count == norm.obs_rms.count > 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.zip", normalizer_path(path).name]
