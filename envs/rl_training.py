"""Training an agent on the AlignTiming environment with stable-baselines3 (the optional ``rl`` extra).

``pip install -e ".[rl]"`` installs stable-baselines3 and a CPU torch.  :func:`train` runs PPO on
training seeds only (episode ``i`` of a run with seed ``K`` resets with seed
``(K * 100003 + i) mod TRAIN_SEED_END``, see :mod:`ins_testbed.envs.rl_evaluation`), saves
checkpoints and the final model, and writes a learning curve; :class:`ModelPolicy` plays a saved model
with the baselines' interface, for ``ins-testbed rl evaluate --policy FILE``.
"""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import ins_testbed

from .rl_evaluation import TRAIN_SEED_END

#: Algorithms :func:`train` knows.
ALGOS = ("ppo",)
#: Columns of ``learning_curve.csv``.
CURVE_COLUMNS = ("timesteps", "episodes", "mean_return", "mean_reward_accuracy", "mean_collected_s", "wall_s")


def require_sb3():
    """Import stable-baselines3, or one clear line saying how to install it."""
    try:
        import stable_baselines3
    except ImportError:
        raise ValueError(
            'stable-baselines3 is not installed: pip install -e ".[rl]" (stable-baselines3 and torch 2.13.0 CPU)'
        ) from None
    return stable_baselines3


class TrainingSeeds(gym.Wrapper):
    """Reset every episode of a training run with the next seed of the training split."""

    def __init__(self, env, seed: int):
        super().__init__(env)
        self.base, self.episode = int(seed) * 100003, 0

    def reset(self, *, seed=None, options=None):
        s = (self.base + self.episode) % TRAIN_SEED_END
        self.episode += 1
        return self.env.reset(seed=s, options=options)


class ModelPolicy:
    """A saved stable-baselines3 model (``.zip``) playing with the baselines' interface (deterministic)."""

    reads_truth = False

    def __init__(self, path, algo: str = "ppo"):
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"policy file {path} does not exist")
        sb3 = require_sb3()
        cls = {"ppo": sb3.PPO}[algo]
        try:
            self.model = cls.load(str(path), device="cpu")
        except Exception as exc:  # a zip that is not a model of this algorithm
            raise ValueError(f"policy file {path} is not a saved {algo.upper()} model: {exc}") from None
        self.name = path.stem

    def reset(self, env, seed=None):
        shape = env.observation_space.shape
        if self.model.observation_space.shape != shape:
            raise ValueError(
                f"policy {self.name} was trained on observations of shape {self.model.observation_space.shape}, "
                f"the environment gives {shape}"
            )

    def act(self, obs, info):
        return int(self.model.predict(obs, deterministic=True)[0])

    def params(self):
        return {"file": self.name}


def train(
    env_id: str,
    steps: int,
    seed: int,
    out,
    algo: str = "ppo",
    env_kwargs: dict | None = None,
    checkpoint_every: int = 10_000,
    n_steps: int = 480,
    progress=None,
    max_wall_s: float | None = None,
) -> dict:
    """Train ``algo`` on ``env_id`` for ``steps`` environment steps; write into ``out``:

    ``model.zip`` (the final model), ``checkpoints/model_<steps>_steps.zip``, ``learning_curve.csv``
    (per rollout of ``n_steps``: the mean return of the episodes finished in it) and ``train.json``
    (``steps_done``: the steps reached, fewer than ``steps`` when ``max_wall_s`` stopped it).

    ``max_wall_s``: stop at the end of the first rollout after this wall-clock time, s (a training
    budget such as "30 minutes on 2 cores"); None: no limit.
    """
    sb3 = require_sb3()
    import torch
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback

    torch.set_num_threads(1)  # the network is small: more threads only fight the simulation for cores
    if algo not in ALGOS:
        raise ValueError(f"algorithm {algo!r} is not one of {', '.join(ALGOS)}")
    if steps < 1:
        raise ValueError(f"steps {steps!r} must be >= 1")
    if max_wall_s is not None and not (math.isfinite(max_wall_s) and max_wall_s > 0):
        raise ValueError(f"max_wall_s {max_wall_s!r} must be finite and > 0")
    ins_testbed.register_envs()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env = TrainingSeeds(gym.make(env_id, **(env_kwargs or {})), seed)
    n_steps = max(2, min(int(n_steps), int(steps)))
    model = sb3.PPO(
        "MlpPolicy",
        env,
        n_steps=n_steps,
        batch_size=min(120, n_steps),
        learning_rate=3e-4,
        gamma=0.999,
        gae_lambda=0.95,
        ent_coef=0.01,
        seed=int(seed),
        device="cpu",
        verbose=0,
    )
    curve_path = out / "learning_curve.csv"
    t0 = time.time()

    class Curve(BaseCallback):
        def _on_training_start(self):
            self.rows, self.done, self.episodes = [], [], 0
            self.file = open(curve_path, "w", newline="", encoding="utf-8")
            self.writer = csv.writer(self.file)
            self.writer.writerow(CURVE_COLUMNS)
            self.ret = 0.0

        def _on_step(self):
            self.ret += float(self.locals["rewards"][0])
            if self.locals["dones"][0]:
                info = self.locals["infos"][0]
                self.done.append((self.ret, float(info.get("reward_accuracy", math.nan)), float(info["collected_s"])))
                self.episodes += 1
                self.ret = 0.0
            # The budget is checked on a rollout's last step: past it, the rollout is not learnt from.
            return self.num_timesteps % n_steps != 0 or max_wall_s is None or time.time() - t0 < max_wall_s

        def _on_rollout_end(self):
            d = np.array(self.done) if self.done else np.full((1, 3), math.nan)
            row = [self.num_timesteps, self.episodes, *(float(x) for x in d.mean(axis=0)), time.time() - t0]
            self.writer.writerow([f"{x:.6g}" if isinstance(x, float) else x for x in row])
            self.file.flush()
            self.done = []
            if progress is not None:
                progress(self.num_timesteps)

        def _on_training_end(self):
            self.file.close()

    ckpt = CheckpointCallback(
        save_freq=max(1, int(checkpoint_every)), save_path=str(out / "checkpoints"), name_prefix="model"
    )
    model.learn(total_timesteps=int(steps), callback=CallbackList([Curve(), ckpt]), progress_bar=False)
    model.save(str(out / "model.zip"))
    meta = {
        "env": env_id,
        "env_kwargs": env_kwargs or {},
        "algo": algo,
        "steps": int(steps),
        "steps_done": int(model.num_timesteps),
        "max_wall_s": max_wall_s,
        "seed": int(seed),
        "n_steps": n_steps,
        "training_seeds": f"(seed * 100003 + episode) mod {TRAIN_SEED_END}",
        "wall_s": time.time() - t0,
        "model": str(out / "model.zip"),
    }
    (out / "train.json").write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    env.close()
    return meta
