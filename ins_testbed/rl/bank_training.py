"""Training on a day bank (``ins-testbed rl train --bank``): a recipe's PPO or DQN on the bank's days, stepped as
NumPy arrays, its models chosen on a validation bank.

A day bank (``ins-testbed rl days``, :mod:`ins_testbed.envs.align_timing.bank`) holds days simulated once; the
bank's vector env (:class:`~ins_testbed.envs.align_timing.bank_vector.BankVectorEnv`) replays hundreds of them
side by side with no MuJoCo at step time.  :func:`bank_training_env` gives it to stable-baselines3 as a
``VecEnv`` (same-step restarts, the truth shaping vectorised), :func:`play_bank` plays a model's deterministic
policy on every day of a bank at once (the validation), and :func:`train_bank` trains a recipe
(:mod:`ins_testbed.rl.recipes`) and writes the models, the learning curve and ``train.json``.  stable-baselines3
and torch (the ``rl`` extra) are imported when a training starts.
"""

from __future__ import annotations

import csv
import functools
import json
import math
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from ins_testbed.envs.align_timing.bank import Bank
from ins_testbed.envs.align_timing.bank_vector import BankVectorEnv
from ins_testbed.envs.align_timing.registration import register as register_envs
from ins_testbed.report.files import write_text_atomic
from ins_testbed.rl.learning_curve import CURVE_COLUMNS, curve_row
from ins_testbed.rl.policies import FAILURE_Z2, require_sb3, save_model
from ins_testbed.rl.seeds import EVAL_SEED_START, VALIDATION_SEED_START
from ins_testbed.rl.training import GAMMA


class SameStepBank(BankVectorEnv):
    """The bank's vector env with a same-step restart, as stable-baselines3's ``VecEnv`` resets: :meth:`restart`
    begins the next days in turn in the sub-environments whose episodes just ended, instead of at their next
    step (``NEXT_STEP``, gymnasium's default)."""

    def restart(self, envs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """New episodes in sub-environments ``envs`` now; the observations of all sub-environments and their
        ``truth_expected_z2`` (as the reset's info gives it)."""
        self._begin(envs, [None] * len(envs))
        return self._observe(), self._expected_z2(self._rot, self._n)


def potentials(expected_z2: np.ndarray) -> np.ndarray:
    """:func:`ins_testbed.rl.wrappers.potential` of every sub-environment: ``-0.5 ln(1 + E[z2])``."""
    return -0.5 * np.log1p(np.asarray(expected_z2, dtype=np.float64))


def bank_vector_env(
    env_id: str, bank, num_envs: int, env_kwargs: dict | None = None, cls: type = SameStepBank
) -> SameStepBank:
    """``num_envs`` sub-environments of ``bank`` (a folder or an open ``Bank``) as ``gym.make_vec`` of
    ``env_id``'s vector id gives them (the id's own arguments and step limit, ``env_kwargs`` over them); ``cls``:
    the vector env's class (a subclass of :class:`SameStepBank`, e.g. with other observations)."""
    register_envs()
    spec = gym.spec(env_id)
    kwargs = {**spec.kwargs, **(env_kwargs or {})}
    return cls(num_envs=num_envs, bank=bank, max_episode_steps=spec.max_episode_steps, **kwargs)


class BankLanes:
    """``num_envs`` episodes of a day bank as a stable-baselines3 ``VecEnv`` (the methods; the class is
    :func:`bank_training_env`'s, with ``VecEnv`` as its base), stepped as arrays.

    Sub-environment ``i`` starts on the bank's day ``(o + i) mod D`` (``o`` drawn from ``seed``), and each
    episode that ends is followed at once by the bank's next day in turn (the ``info`` of its last step holds
    ``terminal_observation``, ``TimeLimit.truncated`` and ``episode``: its return and length, the environment's
    own reward).  ``shaping="truth"``: the reward learnt from adds the potential-based shaping of
    :class:`~ins_testbed.rl.wrappers.TruthShaping` (``gamma Phi' - Phi``, ``Phi' = 0`` at the end) and a
    truncation is passed on as a termination, as that wrapper does.  :meth:`take_finished` hands over the
    episodes ended since its last call (return, accuracy reward, collected s).
    """

    def __init__(self, env_id, bank, num_envs, seed, shaping, gamma, env_kwargs=None):
        self.venv = bank_vector_env(env_id, bank, num_envs, env_kwargs)
        self.render_mode = None  # arrays: nothing to render
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self.shaping, self.gamma = shaping, float(gamma)
        days = self.venv.seeds
        start = int(np.random.default_rng(int(seed)).integers(len(days)))
        self.first_days = days[(start + np.arange(num_envs)) % len(days)]
        self._actions = np.zeros(num_envs, dtype=np.int64)
        self._ret, self._len = np.zeros(num_envs), np.zeros(num_envs, dtype=np.int64)
        self._phi = np.zeros(num_envs)
        self._finished: list[np.ndarray] = []

    def reset(self):
        obs, info = self.venv.reset(seed=[int(s) for s in self.first_days])
        self._phi = potentials(info["truth_expected_z2"])
        self._ret[:], self._len[:] = 0.0, 0
        return obs

    def step_async(self, actions):
        self._actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)

    def step_wait(self):
        obs, reward, term, trunc, info = self.venv.step(self._actions)
        self._ret += reward
        self._len += 1
        learnt = reward
        if self.shaping == "truth":
            ended = term | trunc
            phi = np.where(ended, 0.0, potentials(info["truth_expected_z2"]))
            learnt = reward + self.gamma * phi - self._phi
            self._phi = phi
            term, trunc = ended, np.zeros_like(trunc)
        dones = term | trunc
        infos = [{} for _ in range(self.num_envs)]
        ended = np.flatnonzero(dones)
        if len(ended):
            obs = self._restart(ended, obs, info, term, trunc, infos)
        return obs, learnt.astype(np.float32), dones, infos

    def _restart(self, ended, obs, info, term, trunc, infos) -> np.ndarray:
        """The ends of the episodes of sub-environments ``ended`` said in ``infos``, their next days begun; the
        observations of all sub-environments."""
        acc, col = info["reward_accuracy"][ended], info["collected_s"][ended]
        self._finished.append(np.stack([self._ret[ended], acc, col], axis=1))
        for e in ended.tolist():
            infos[e] = {
                "terminal_observation": obs[e],
                "TimeLimit.truncated": bool(trunc[e] and not term[e]),
                "episode": {"r": float(self._ret[e]), "l": int(self._len[e])},
            }
        obs, z2 = self.venv.restart(ended)
        if self.shaping == "truth":
            self._phi[ended] = potentials(z2[ended])
        self._ret[ended], self._len[ended] = 0.0, 0
        return obs

    def take_finished(self) -> np.ndarray:
        """(n, 3): return, accuracy reward and collected s of the episodes ended since the last call."""
        out = np.concatenate(self._finished) if self._finished else np.zeros((0, 3))
        self._finished = []
        return out

    def close(self):
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name, value, indices=None):
        setattr(self, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        raise NotImplementedError("a bank's sub-environments are arrays: there is no environment to call")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._indices(indices))

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else list(indices)


@functools.lru_cache(maxsize=1)
def _lanes_class():
    """:class:`BankLanes` on stable-baselines3's ``VecEnv`` (imported when a training starts)."""
    from stable_baselines3.common.vec_env import VecEnv

    return type("BankTrainingEnv", (BankLanes, VecEnv), {"__doc__": BankLanes.__doc__})


def bank_training_env(env_id: str, bank, num_envs: int, seed: int, shaping: str, gamma: float, env_kwargs=None):
    """The stable-baselines3 ``VecEnv`` of a training on ``bank``: ``num_envs`` lanes (:class:`BankLanes`)."""
    return _lanes_class()(env_id, bank, num_envs, seed, shaping, gamma, env_kwargs)


def play_bank(model, env_id: str, bank, env_kwargs: dict | None = None) -> dict:
    """Every day of ``bank`` played once by ``model``'s deterministic policy, all days side by side in one
    vector env: ``{"seed", "return", "z2", "failed"}`` arrays in the bank's day order (the returns of
    :func:`~ins_testbed.rl.policies.run_episode` on each day, the failures by its rule)."""
    venv = bank_vector_env(env_id, bank, len(_bank_of(bank).seeds), env_kwargs)
    seeds = venv.seeds
    obs, info = venv.reset(seed=[int(s) for s in seeds])
    total, z2 = np.zeros(len(seeds)), np.full(len(seeds), np.nan)
    alive, collected = np.ones(len(seeds), dtype=bool), np.zeros(len(seeds))
    while alive.any():
        obs, reward, term, trunc, info = venv.step(model.predict(obs, deterministic=True)[0])
        total += np.where(alive, reward, 0.0)
        ending = alive & (term | trunc)
        if ending.any():
            z2[ending] = info["truth_z2"][ending]
            collected[ending] = info["collected_s"][ending]
        alive &= ~ending
    venv.close()
    failed = (collected <= 0) | ~(z2 <= FAILURE_Z2)
    return {"seed": seeds.copy(), "return": total, "z2": z2, "failed": failed}


def _bank_of(bank) -> Bank:
    """An open ``Bank`` of ``bank`` (a folder is opened and its days read; an open one is itself)."""
    return bank if isinstance(bank, Bank) else Bank.open(bank)


def open_banks(bank, validation_bank, env_id: str) -> tuple[Bank, Bank | None]:
    """The training bank and the validation bank (or None), refused in one line where one is a bank of another
    environment id or its days leave their split: training days below ``VALIDATION_SEED_START``, validation
    days from there to the evaluation seeds."""
    out = []
    for folder, what, lo, hi in (
        (bank, "--bank", 0, VALIDATION_SEED_START),
        (validation_bank, "--validation-bank", VALIDATION_SEED_START, EVAL_SEED_START),
    ):
        if folder is None:
            out.append(None)
            continue
        b = _bank_of(folder)
        if b.manifest.get("env_id") != env_id:
            raise ValueError(f"{what} {folder} is a bank of {b.manifest.get('env_id')}, not of {env_id}")
        first, last = int(b.seeds.min()), int(b.seeds.max())
        if what == "--bank" and last >= hi:
            raise ValueError(f"--bank {folder}: its days reach seed {last}, training days are < {hi}")
        if what != "--bank" and (first < lo or last >= hi):
            raise ValueError(f"{what} {folder}: its days {first}..{last} leave the validation seeds [{lo}, {hi})")
        out.append(b)
    return out[0], out[1]


def train_bank(
    bank,
    steps: int,
    seed: int,
    out,
    recipe: str = "ppo-bank",
    validation_bank=None,
    env_id: str = "InsTestbed/AlignTiming-v1",
    env_kwargs: dict | None = None,
    max_wall_s: float | None = None,
    eval_every: int = 1_000_000,
    progress=None,
) -> dict:
    """Train recipe ``recipe`` (:mod:`ins_testbed.rl.recipes`: a name or a ``.toml``) on the day bank ``bank``
    (training seeds) for ``steps`` environment steps; write into ``out``:

    ``model.zip`` (the final model), ``model_best.zip`` (the best on ``validation_bank``: the mean return of the
    deterministic policy over all its days, every ``eval_every`` steps and at the end; without a validation bank
    the final model), ``learning_curve.csv`` (the columns of :mod:`ins_testbed.rl.learning_curve`, a row per
    validation) and ``train.json`` (the recipe and its text, the seed, the banks, steps done, steps/s, the
    validations).  ``env_kwargs``: the environment's arguments (those that make a day must be the bank's).
    ``max_wall_s``: stop at the first step past this wall-clock time, s (the rollout under way is not learnt
    from); ``progress(steps)`` after each rollout.
    """
    sb3 = require_sb3()
    import torch

    from ins_testbed.rl import recipes

    torch.set_num_threads(1)  # a small network: one thread, the other core left to whatever shares the machine
    r = recipes.load(recipe)
    if steps < 1 or eval_every < 1:
        raise ValueError(f"steps {steps!r} and eval_every {eval_every!r} must be >= 1")
    if max_wall_s is not None and not (math.isfinite(max_wall_s) and max_wall_s > 0):
        raise ValueError(f"max_wall_s {max_wall_s!r} must be finite and > 0")
    train_days, val_days = open_banks(bank, validation_bank, env_id)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "train.json").unlink(missing_ok=True)  # written at the end: present means this training finished
    hp = dict(r["hyperparams"])
    env = bank_training_env(env_id, train_days, r["n_envs"], seed, r["shaping"], hp.get("gamma", GAMMA), env_kwargs)
    cls = {"ppo": sb3.PPO, "dqn": sb3.DQN}[r["algo"]]
    try:
        model = cls("MlpPolicy", env, **hp, policy_kwargs=r["policy_kwargs"] or None, seed=int(seed), device="cpu")
    except TypeError as exc:
        raise ValueError(f"recipe {r['name']}: {exc}") from None
    run = _BankTraining(model, env, out, val_days, env_id, env_kwargs, steps, eval_every, max_wall_s)
    model.learn(total_timesteps=int(steps), callback=run.callback(progress), progress_bar=False)
    meta = run.finish(r, seed, train_days, val_days)
    write_text_atomic(out / "train.json", json.dumps(meta, indent=2, allow_nan=False) + "\n")
    env.close()
    return meta


class _BankTraining:
    """One :func:`train_bank` under way: its model, environment and validations (``best``: steps, mean, SE)."""

    def __init__(self, model, env, out, val_days, env_id, env_kwargs, steps, eval_every, max_wall_s):
        self.model, self.env, self.out, self.val_days = model, env, Path(out), val_days
        self.env_id, self.env_kwargs = env_id, env_kwargs
        self.steps, self.eval_every, self.max_wall_s = int(steps), int(eval_every), max_wall_s
        self.t0 = time.time()
        self.best = {"steps": None, "return": -math.inf, "se": math.nan}
        self.validations: list[dict] = []

    def check(self) -> tuple[float, float]:
        """Validate the current policy on every validation day; keep it as ``model_best.zip`` if the best."""
        if self.val_days is None:
            return math.nan, math.nan
        played = play_bank(self.model, self.env_id, self.val_days, self.env_kwargs)
        ret = played["return"]
        mean, se = float(ret.mean()), float(ret.std(ddof=1) / math.sqrt(len(ret))) if len(ret) > 1 else math.nan
        steps = int(self.model.num_timesteps)
        self.validations.append({"steps": steps, "return": mean, "se": se, "failures": float(played["failed"].mean())})
        if mean > self.best["return"]:
            self.best.update(steps=steps, **{"return": mean, "se": se})
            save_model(self.model, self.out / "model_best.zip")
        return mean, se

    def callback(self, progress=None):
        """The callback writing ``learning_curve.csv``, validating and stopping at ``max_wall_s``."""
        from stable_baselines3.common.callbacks import BaseCallback

        run = self

        class Curve(BaseCallback):
            def _on_training_start(self):
                self.file = open(run.out / "learning_curve.csv", "w", newline="", encoding="utf-8")
                self.writer = csv.writer(self.file)
                self.writer.writerow(CURVE_COLUMNS)
                self.next_eval, self.episodes, self.done = run.eval_every, 0, []

            def _on_step(self):
                return run.max_wall_s is None or time.time() - run.t0 < run.max_wall_s

            def _on_rollout_end(self):
                self.done.append(run.env.take_finished())
                n = self.num_timesteps
                if progress is not None:
                    progress(n)
                if n < self.next_eval or n >= run.steps:  # the final model's row: at the training's end
                    return
                self.next_eval = (n // run.eval_every + 1) * run.eval_every
                self.row(run.check())

            def row(self, val):
                d = np.concatenate(self.done)
                self.done, self.episodes = [], self.episodes + len(d)
                means = d.mean(axis=0) if len(d) else np.full(3, math.nan)
                cells = [self.num_timesteps, self.episodes, *(float(x) for x in means), *val, time.time() - run.t0]
                self.writer.writerow(curve_row(cells))
                self.file.flush()

            def _on_training_end(self):
                self.done.append(run.env.take_finished())
                self.row(run.check())  # the final model's validation, the curve's last row
                self.file.close()

        return Curve()

    def finish(self, recipe: dict, seed: int, train_days, val_days) -> dict:
        """Save the final model (and, without validation, as ``model_best.zip``); the ``train.json`` object."""
        model, wall = self.model, time.time() - self.t0
        save_model(model, self.out / "model.zip")
        if val_days is None:
            save_model(model, self.out / "model_best.zip")
            self.best["steps"] = int(model.num_timesteps)
        best = self.best
        return {
            "env": self.env_id,
            "env_kwargs": self.env_kwargs or {},
            "algo": recipe["algo"],
            "recipe": recipe["name"],
            "recipe_text": recipe["text"],
            "seed": int(seed),
            "bank": _span(train_days),
            "validation_bank": _span(val_days),
            "steps": self.steps,
            "steps_done": int(model.num_timesteps),
            "max_wall_s": self.max_wall_s,
            "wall_s": wall,
            "steps_per_s": int(model.num_timesteps) / wall,
            "final_validation": self.validations[-1] if self.validations else None,
            "best_steps": best["steps"],
            "best_validation_return": None if not math.isfinite(best["return"]) else best["return"],
            "best_validation_se": None if not math.isfinite(best["se"]) else best["se"],
            "validations": self.validations,
            "model": str(self.out / "model.zip"),
            "model_best": str(self.out / "model_best.zip"),
        }


def _span(bank: Bank | None) -> dict | None:
    """A bank as ``train.json`` names it: folder, number of days and their seeds."""
    if bank is None:
        return None
    return {"folder": str(bank.folder), "days": len(bank.seeds), "seeds": f"{bank.seeds.min()}..{bank.seeds.max()}"}
