"""Training an agent on the AlignTiming environment with stable-baselines3 (the optional ``rl`` extra).

``pip install -e ".[rl]"`` installs stable-baselines3 and a CPU torch.  :func:`train` runs PPO on
training seeds only (episode ``i`` of a run with seed ``K`` resets with seed
``(K * 100003 + i) mod VALIDATION_SEED_START``, see :mod:`ins_testbed.rl.seeds`), checks the
deterministic policy every ``eval_every`` steps on the validation seeds (``VALIDATION_SEED_START`` on,
training split, never an evaluation seed) and keeps the best as ``model_best.zip``, saves checkpoints and
the final model, and writes a learning curve.  :func:`train_seeds` trains several seeds, each a run of an
executor (local processes or Ray, :mod:`ins_testbed.studies.executors`).  The policy of a saved model
(:class:`~ins_testbed.rl.policies.ModelPolicy`) is in :mod:`ins_testbed.rl.policies`.
"""

from __future__ import annotations

import csv
import functools
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from ins_testbed.envs.align_timing.registration import register as register_envs
from ins_testbed.report.files import write_text_atomic
from ins_testbed.rl.learning_curve import curve_callback, curve_row
from ins_testbed.rl.policies import ModelPolicy, require_sb3, run_episode, save_model
from ins_testbed.rl.seeds import VALIDATION_SEED_START
from ins_testbed.rl.wrappers import SHAPINGS, TrainingSeeds, TruthShaping, check_days

#: Algorithms :func:`train` knows.
ALGOS = ("ppo",)
#: PPO's discount factor, and the shaping's.
GAMMA = 0.999


def validate(model, env, seeds, normalizer=None) -> tuple[float, float]:
    """Mean return of ``model``'s deterministic policy over ``seeds`` on ``env``, and its standard error."""
    policy = ModelPolicy.of(model, "validation", normalizer)
    r = np.array([run_episode(env, policy, s)["return"] for s in seeds])
    return float(r.mean()), float(r.std(ddof=1) / math.sqrt(len(r))) if len(r) > 1 else math.nan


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
    eval_every: int = 9_600,
    eval_episodes: int = 24,
    normalize_obs: bool = False,
    shaping: str = "none",
    num_envs: int = 1,
    days: int | None = None,
) -> dict:
    """Train ``algo`` on ``env_id`` for ``steps`` environment steps; write into ``out``:

    ``model.zip`` (the final model), ``model_best.zip`` (the one with the best validation return),
    ``checkpoints/model_<steps>_steps.zip``, ``learning_curve.csv`` (per rollout of ``n_steps``: the mean
    return of the training episodes finished in it, and at each validation the deterministic policy's mean
    return on the validation seeds with its SE) and ``train.json`` (``steps_done``: the steps reached, fewer
    than ``steps`` when ``max_wall_s`` stopped it; ``best_steps`` and ``best_validation_return``).

    ``max_wall_s``: stop at the end of the first rollout after this wall-clock time, s (a training
    budget such as "30 minutes on 2 cores"); None: no limit.  ``eval_every``: steps between validations
    (rounded up to whole rollouts; the final model is validated too); ``eval_episodes``: validation seeds
    ``VALIDATION_SEED_START, ...`` (0: no validation, ``model_best.zip`` is the final model).
    ``normalize_obs``: the policy sees observations normalised by their running mean and variance
    (stable-baselines3's ``VecNormalize``, rewards left as they are); the statistics are saved beside every
    model (:func:`normalizer_path`), and :class:`ModelPolicy` applies them.
    ``days``: train on a bank of this many training days, revisited in turn (:class:`TrainingSeeds`), whose
    simulations every environment keeps (``keep_days``), so that a day revisited is replayed; None: a new
    day every episode.  The validation environment keeps its validation days either way (the same
    numbers as simulating them anew, each validation after the first far faster).
    """
    sb3 = require_sb3()
    import torch

    torch.set_num_threads(1)  # the network is small: more threads only fight the simulation for cores
    options = TrainingOptions(
        env_id, steps, seed, algo, env_kwargs or {}, checkpoint_every, n_steps, max_wall_s, eval_every,
        eval_episodes, normalize_obs, shaping, num_envs, days,
    )  # fmt: skip
    options.check()
    register_envs()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "train.json").unlink(missing_ok=True)  # written at the end: present means this training finished
    run = _Training(sb3, options, out)
    run.learn(progress)
    meta = run.finish()
    write_text_atomic(out / "train.json", json.dumps(meta, indent=2, allow_nan=False) + "\n")
    run.env.close()
    return meta


@dataclass(frozen=True)
class TrainingOptions:
    """What :func:`train` is asked for: its arguments, as it documents them (``env_kwargs`` a dict)."""

    env_id: str
    steps: int
    seed: int
    algo: str
    env_kwargs: dict
    checkpoint_every: int
    n_steps: int
    max_wall_s: float | None
    eval_every: int
    eval_episodes: int
    normalize_obs: bool
    shaping: str
    num_envs: int
    days: int | None

    def check(self) -> None:
        """Refuse an argument out of its range, with one line naming it."""
        if self.algo not in ALGOS:
            raise ValueError(f"algorithm {self.algo!r} is not one of {', '.join(ALGOS)}")
        if self.steps < 1:
            raise ValueError(f"steps {self.steps!r} must be >= 1")
        wall = self.max_wall_s
        if wall is not None and not (math.isfinite(wall) and wall > 0):
            raise ValueError(f"max_wall_s {wall!r} must be finite and > 0")
        if self.shaping not in SHAPINGS:
            raise ValueError(f"shaping {self.shaping!r} is not one of {', '.join(SHAPINGS)}")
        lanes = self.num_envs
        if isinstance(lanes, bool) or not isinstance(lanes, int) or lanes < 1:
            raise ValueError(f"num_envs {lanes!r} must be a whole number >= 1")
        check_days(self.days)
        if "keep_days" in self.env_kwargs:
            raise ValueError("env argument keep_days is set by training: --days (training) and --eval-episodes")
        if self.eval_every < 1 or self.eval_episodes < 0:
            raise ValueError(
                f"eval_every {self.eval_every!r} must be >= 1 and eval_episodes {self.eval_episodes!r} >= 0"
            )

    @property
    def lane_steps(self) -> int:
        """Steps of each environment per rollout (PPO's ``n_steps``)."""
        return max(2, min(int(self.n_steps), int(self.steps)) // self.num_envs)

    @property
    def rollout(self) -> int:
        """Steps of a rollout, all environments together."""
        return self.lane_steps * self.num_envs

    @property
    def validation_seeds(self) -> range:
        return range(VALIDATION_SEED_START, VALIDATION_SEED_START + int(self.eval_episodes))


def _training_envs(options: TrainingOptions):
    """The environment PPO learns on (one, or ``num_envs`` in their own processes; normalised observations
    with ``normalize_obs``) and its ``VecNormalize`` (None without)."""
    o = options
    make = functools.partial(training_env, o.env_id, o.env_kwargs, o.seed, o.num_envs, o.shaping, GAMMA, o.days)
    if o.num_envs == 1:
        env = make(0)
    else:
        from stable_baselines3.common.vec_env import SubprocVecEnv

        # forkserver: torch is loaded here, and a forked copy of its threads can hang
        env = SubprocVecEnv([functools.partial(make, i) for i in range(o.num_envs)], start_method="forkserver")
    normalizer = None
    if o.normalize_obs:
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        inner = env if o.num_envs > 1 else DummyVecEnv([lambda: env])
        env = normalizer = VecNormalize(inner, norm_obs=True, norm_reward=False, gamma=GAMMA)
    return env, normalizer


class _Training:
    """One training of :func:`train` under way: its environments and model, and the best validation so far
    (``best``: its steps, mean return and SE), kept as ``model_best.zip``."""

    def __init__(self, sb3, options: TrainingOptions, out: Path):
        o = self.options = options
        self.out = out
        self.env, self.normalizer = _training_envs(o)
        self.val_env = gym.make(o.env_id, **o.env_kwargs, keep_days=int(o.eval_episodes)) if o.eval_episodes else None
        self.model = sb3.PPO(
            "MlpPolicy",
            self.env,
            n_steps=o.lane_steps,
            batch_size=min(120, o.rollout),
            learning_rate=3e-4,
            gamma=GAMMA,
            gae_lambda=0.95,
            ent_coef=0.01,
            seed=int(o.seed),
            device="cpu",
            verbose=0,
        )
        self.curve_path = out / "learning_curve.csv"
        self.best_path = out / "model_best.zip"
        self.t0 = time.time()
        self.best = {"steps": None, "return": -math.inf, "se": math.nan}

    def save(self, path: Path) -> None:
        """The model into ``path``, its observation statistics beside it."""
        save_model(self.model, path, self.normalizer)

    def check(self, num_timesteps) -> tuple[float, float]:
        """Validate the current policy; keep it as ``model_best.zip`` if it is the best so far."""
        if self.val_env is None:
            return math.nan, math.nan
        mean, se = validate(self.model, self.val_env, self.options.validation_seeds, self.normalizer)
        if mean > self.best["return"]:
            self.best.update(steps=int(num_timesteps), **{"return": mean, "se": se})
            self.save(self.best_path)
        return mean, se

    def learn(self, progress=None) -> None:
        """PPO's training, with the learning curve and the checkpoints written as it goes."""
        from stable_baselines3.common.callbacks import CallbackList

        o = self.options
        ckpt = checkpoint_callback(self, max(1, int(o.checkpoint_every) // o.num_envs))  # in vector-env steps
        callbacks = CallbackList([curve_callback(self, progress), ckpt])
        self.model.learn(total_timesteps=int(o.steps), callback=callbacks, progress_bar=False)

    def finish(self) -> dict:
        """Save the final model, validate it (the last row of the learning curve) and say what was done: the
        ``train.json`` object."""
        model = self.model
        self.save(self.out / "model.zip")
        final = self.check(model.num_timesteps)
        if self.val_env is None:
            self.save(self.best_path)
            self.best["steps"] = int(model.num_timesteps)
        else:
            with open(self.curve_path, "a", newline="", encoding="utf-8") as fh:  # the final model's validation
                row = [model.num_timesteps, "", "", "", "", *final, time.time() - self.t0]
                csv.writer(fh).writerow(curve_row(row))
            self.val_env.close()
        return self.metadata(final)

    def metadata(self, final: tuple[float, float]) -> dict:
        """The ``train.json`` object, ``final`` the final model's validation (mean return, SE)."""
        o, best, val_seeds = self.options, self.best, self.options.validation_seeds
        return {
            "env": o.env_id,
            "env_kwargs": o.env_kwargs,
            "algo": o.algo,
            "steps": int(o.steps),
            "steps_done": int(self.model.num_timesteps),
            "max_wall_s": o.max_wall_s,
            "seed": int(o.seed),
            "n_steps": o.lane_steps,
            "num_envs": o.num_envs,
            "normalize_obs": bool(o.normalize_obs),
            "shaping": o.shaping,
            "days": o.days,
            "training_seeds": TrainingSeeds.formula(o.days),
            "validation_seeds": f"{val_seeds.start}..{val_seeds.stop - 1}" if o.eval_episodes else None,
            "final_validation_return": None if math.isnan(final[0]) else final[0],
            "best_steps": best["steps"],
            "best_validation_return": None if not math.isfinite(best["return"]) else best["return"],
            "best_validation_se": None if not math.isfinite(best["se"]) else best["se"],
            "wall_s": time.time() - self.t0,
            "model": str(self.out / "model.zip"),
            "model_best": str(self.best_path),
        }


@dataclass(frozen=True)
class TrainingJob:
    """Several training seeds of one configuration, to fan out over an executor: run ``i`` trains
    ``seeds[i]`` into ``out/seed<K>`` (what every run needs goes to the workers once)."""

    env_id: str
    steps: int
    seeds: tuple
    out: str
    algo: str = "ppo"
    env_kwargs: tuple = ()
    checkpoint_every: int = 10_000
    n_steps: int = 480
    max_wall_s: float | None = None
    eval_every: int = 9_600
    eval_episodes: int = 24
    normalize_obs: bool = False
    shaping: str = "none"
    num_envs: int = 1
    days: int | None = None

    def folder(self, i: int) -> Path:
        return Path(self.out) / f"seed{self.seeds[i]}"


def checkpoint_callback(trainer, every: int):
    """A callback that saves ``trainer``'s model every ``every`` calls (steps of the vector env) as
    ``checkpoints/model_<steps>_steps.zip`` by its ``save`` (:func:`~ins_testbed.rl.policies.save_model`): whole
    or not at all (a training killed while it writes leaves the checkpoints before), and its observation
    statistics, if any, where :func:`~ins_testbed.rl.policies.normalizer_path` looks for them, so that ``rl
    evaluate`` plays a checkpoint as it was trained.  (stable-baselines3's ``CheckpointCallback`` writes the zip
    in place and names the statistics ``model_vecnormalize_<steps>_steps.pkl``, which a model's loader does not
    find.)"""
    from stable_baselines3.common.callbacks import BaseCallback

    folder = trainer.out / "checkpoints"

    class Checkpoints(BaseCallback):
        def _init_callback(self) -> None:
            folder.mkdir(parents=True, exist_ok=True)

        def _on_step(self) -> bool:
            if self.n_calls % every == 0:
                trainer.save(folder / f"model_{self.num_timesteps}_steps.zip")
            return True

    return Checkpoints()


def training_env(
    env_id: str, env_kwargs: dict, seed: int, lanes: int, shaping: str, gamma: float, days: int | None, lane: int
):
    """Lane ``lane`` of ``lanes`` training environments of seed ``seed``, on a bank of ``days`` days or a new
    day every episode (a module function: it is sent to the environment processes)."""
    register_envs()
    env = gym.make(env_id, **env_kwargs, keep_days=TrainingSeeds.days_met(lanes, days))
    env = TrainingSeeds(env, seed, lane, lanes, days)
    return TruthShaping(env, gamma) if shaping == "truth" else env


def _train_one(job: TrainingJob, i: int) -> dict:
    return train(
        job.env_id,
        job.steps,
        job.seeds[i],
        job.folder(i),
        job.algo,
        dict(job.env_kwargs),
        job.checkpoint_every,
        job.n_steps,
        max_wall_s=job.max_wall_s,
        eval_every=job.eval_every,
        eval_episodes=job.eval_episodes,
        normalize_obs=job.normalize_obs,
        shaping=job.shaping,
        num_envs=job.num_envs,
        days=job.days,
    )


def train_seeds(executor, job: TrainingJob, progress=None) -> list[dict]:
    """Every seed of ``job`` trained on ``executor`` (one run per seed); the ``train.json`` of each, in seed
    order.  A seed whose training raised is reported by :class:`~ins_testbed.studies.runs.RunsFailed`
    (by run index and seed) after the others have finished; each seed writes its own folder as it goes, so an
    interrupted run keeps every checkpoint and learning curve written so far.  ``progress(1)`` per seed done."""
    from ins_testbed.studies.executors import collect, in_order

    outcomes = {}
    collect(executor, _train_one, job, range(len(job.seeds)), outcomes, progress)
    return in_order(outcomes, len(job.seeds), lambda i: job.seeds[i])
