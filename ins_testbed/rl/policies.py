"""Policies of the AlignTiming environment, and one episode of a policy.

:class:`ModelPolicy` plays a saved stable-baselines3 model (the optional ``rl`` extra) with the baselines'
interface (:mod:`ins_testbed.envs.align_timing.baselines`), for ``ins-testbed rl evaluate --policy FILE``
and for the validation of a model being trained; :func:`make_named_policy` makes the policy a ``--policy``
names, among them the trained policies shipped in the package (:data:`PRETRAINED`, in
``ins_testbed/rl/pretrained/``: each zip with the ``train.json`` of its training, recipe and seed).
:func:`run_episode` plays one episode of a policy and reports its figures (one row of the per-episode table of
:mod:`ins_testbed.rl.evaluation`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: ``z2`` past which an episode counts as failed (an error beyond 10 reference sigmas).
FAILURE_Z2 = 100.0
#: The trained policies shipped in the package: ``--policy NAME`` plays ``pretrained/NAME.zip``.
PRETRAINED = ("ppo-pretrained",)
#: The folder of the shipped policies (``NAME.zip`` and ``NAME.json``: how it was trained).
PRETRAINED_FOLDER = Path(__file__).parent / "pretrained"
#: The algorithms a saved model may be of, by the module of its policy class (stable-baselines3's zip).
_ALGO_OF_POLICY_MODULE = {"stable_baselines3.common.policies": "ppo", "stable_baselines3.dqn.policies": "dqn"}


def require_sb3():
    """Import stable-baselines3, or one clear line saying how to install it."""
    try:
        import stable_baselines3
    except ImportError:
        raise ValueError(
            'stable-baselines3 is not installed: pip install -e ".[rl]" (stable-baselines3 and torch 2.13.0 CPU)'
        ) from None
    return stable_baselines3


def normalizer_path(model_path) -> Path:
    """Where the observation statistics of a model trained with ``normalize_obs`` lie: ``<stem>_vecnormalize.pkl``
    beside the ``.zip`` (copy both to move a model)."""
    model_path = Path(model_path)
    return model_path.with_name(model_path.stem + "_vecnormalize.pkl")


def save_model(model, path, normalizer=None) -> None:
    """A stable-baselines3 ``model`` into the ``.zip`` at ``path``, whole or not at all (a temporary file renamed
    onto it: an interrupted or concurrent save leaves the old model or the new one, never half a zip), and the
    observation statistics ``normalizer`` (a ``VecNormalize``, or None) beside it the same way
    (:func:`normalizer_path`; the pickle ``VecNormalize.save`` writes)."""
    import pickle

    from ins_testbed.report.atomic import atomic_output

    with atomic_output(path, binary=True) as fh:
        model.save(fh)
    if normalizer is not None:
        with atomic_output(normalizer_path(path), binary=True) as fh:
            pickle.dump(normalizer, fh)


class ModelPolicy:
    """A saved stable-baselines3 model (``.zip``) playing with the baselines' interface (deterministic)."""

    reads_truth = False

    def __init__(self, path, algo: str | None = None, name: str | None = None):
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"policy file {path} does not exist")
        sb3 = require_sb3()
        algo = algo or model_algo(path)
        cls = {"ppo": sb3.PPO, "dqn": sb3.DQN}[algo]
        try:
            self.model = cls.load(str(path), device="cpu")
        except Exception as exc:  # a zip that is not a model of this algorithm
            raise ValueError(f"policy file {path} is not a saved {algo.upper()} model: {exc}") from None
        self.name = name or path.stem
        # a model trained with normalised observations: the running statistics saved beside it
        stats = normalizer_path(path)
        self.normalizer = None
        if stats.is_file():
            import pickle

            with open(stats, "rb") as fh:
                self.normalizer = pickle.load(fh)

    @classmethod
    def of(cls, model, name: str, normalizer=None) -> ModelPolicy:
        """A model in memory (one being trained) with this interface; ``normalizer``: its VecNormalize."""
        policy = cls.__new__(cls)
        policy.model, policy.name, policy.normalizer = model, name, normalizer
        return policy

    def reset(self, env, seed=None):
        shape = env.observation_space.shape
        if self.model.observation_space.shape != shape:
            raise ValueError(
                f"policy {self.name} was trained on observations of shape {self.model.observation_space.shape}, "
                f"the environment gives {shape}"
            )

    def act(self, obs, info):
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(np.asarray(obs, dtype=np.float32))
        return int(self.model.predict(obs, deterministic=True)[0])

    def params(self):
        return {"file": self.name}


def model_algo(path) -> str:
    """The algorithm of a stable-baselines3 zip (``"ppo"`` or ``"dqn"``), read from the policy class it names;
    a file that is not such a zip is refused in one line."""
    import json
    import zipfile

    try:
        with zipfile.ZipFile(path) as z:
            module = json.loads(z.read("data"))["policy_class"]["__module__"]
    except Exception:  # noqa: BLE001 - not a zip, no data, not JSON: not a saved model
        raise ValueError(f"policy file {path} is not a saved stable-baselines3 model") from None
    if module not in _ALGO_OF_POLICY_MODULE:
        raise ValueError(f"policy file {path} is a model of policy module {module}, not PPO or DQN")
    return _ALGO_OF_POLICY_MODULE[module]


def pretrained_path(name: str) -> Path:
    """The zip of the shipped policy ``name`` (one of :data:`PRETRAINED`; another ``*-pretrained`` is refused)."""
    if name not in PRETRAINED:
        raise ValueError(f"pretrained policy {name!r} is not one of {', '.join(PRETRAINED)}")
    return PRETRAINED_FOLDER / f"{name}.zip"


def is_pretrained(name: str) -> bool:
    """Whether a ``--policy`` names a shipped policy (``NAME-pretrained``)."""
    return name.endswith("-pretrained") and not Path(name).is_file()


def is_model_file(name: str) -> bool:
    """Whether a ``--policy`` names a saved model (a ``.zip``, an existing file or a shipped policy) rather
    than a baseline."""
    return name.endswith(".zip") or Path(name).is_file() or is_pretrained(name)


def make_named_policy(name: str, env_id: str):
    """The policy a ``--policy`` names: a shipped policy, a saved model file, or a baseline with its tuned
    parameters for ``env_id``."""
    if is_pretrained(name):
        return ModelPolicy(pretrained_path(name), name=name)
    if is_model_file(name):
        return ModelPolicy(name)
    from ins_testbed.envs.align_timing.baselines import make_policy

    return make_policy(name, env_id)


def run_episode(env, policy, seed: int) -> dict:
    """One episode of ``policy`` on ``env`` (a made or bare environment) from ``reset(seed=seed)``."""
    obs, info = env.reset(seed=int(seed))
    policy.reset(env.unwrapped, int(seed))
    total, steps, terminated, truncated = 0.0, 0, False, False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(policy.act(obs, info))
        total += float(reward)
        steps += 1
    z2 = float(info["truth_z2"]) if "truth_z2" in info else math.nan
    return {
        "policy": policy.name,
        "seed": int(seed),
        "return": total,
        "reward_accuracy": float(info["reward_accuracy"]),
        "reward_time": total - float(info["reward_accuracy"]),
        "azimuth_error_arcsec": float(info.get("truth_azimuth_error_arcsec", math.nan)),
        "latitude_error_arcsec": float(info.get("truth_latitude_error_arcsec", math.nan)),
        "z2": z2,
        "time_s": float(info["time_s"]),
        "collected_s": float(info["collected_s"]),
        "steps": steps,
        "ended": "finish" if terminated else "limit",
        "failed": bool(info["collected_s"] <= 0 or not z2 <= FAILURE_Z2),
    }
