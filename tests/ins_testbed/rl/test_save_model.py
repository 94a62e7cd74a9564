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
