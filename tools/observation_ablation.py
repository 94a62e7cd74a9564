"""What the AlignTiming observation lacks: train and play `ppo-bank-long` with two more observation entries.

The oracle (``envs/align_timing/baselines.py``) decides on two figures: the expected ``z2`` of the collected
stretches' turns, and its change if the stretch in hand is collected.  This experiment gives a PPO agent those two
figures as entries 19 and 20 of its observation (``log10(1 + E[z2])`` now and its change if collected), computed

* ``--turns true``: from the bank's true turns (the oracle's own figures; not IMU-only: privileged), or
* ``--turns tilt``: from the accelerometers' measured tilt turns (:func:`ins_testbed.rl.turns.tilt_turns`, a window
  of 50 samples, their noise expected as ``play_greedy(..., run_noise=)`` does; the truth geometry, the error
  Jacobian and sigmas, as the oracle's rule uses it: needs banks made with ``rl days --samples``), or
* ``--turns none``: no entries added (the recipe as it is, for a run beside the others),

on the bank's vector env (a subclass of :class:`ins_testbed.rl.bank_training.SameStepBank`), through
``rl train --bank``'s own training (:func:`ins_testbed.rl.bank_training.train_bank`).  An experiment, not a
variant of the environment::

    python tools/observation_ablation.py train --turns true --seed 0 --bank banks/train \\
        --validation-bank banks/val --steps 2000000 --out out/ablation/true0
    python tools/observation_ablation.py play --turns true --model out/ablation/true0/model.zip --bank banks/eval

``play`` prints the mean return +- SE and the failures over every day of the bank, and writes the returns by
day beside the model (``returns-<bank>.npy``) for paired differences.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ins_testbed.envs.align_timing.interface import OBS_BOUND
from ins_testbed.rl import bank_training as bt
from ins_testbed.rl.turns import added_run_noise, expected_z2, horizontal_jacobian, tilt_noise, tilt_turns

#: Samples of each end window of a measured tilt turn.
WINDOW = 50


def extra_env(turns: str):
    """The bank vector env class whose observations carry the two figures computed from ``turns``."""
    from gymnasium import spaces
    from gymnasium.vector.utils import batch_space

    class Extra(bt.SameStepBank):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            n = self.single_observation_space.shape[0] + 2
            self.single_observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(n,), dtype=np.float32)
            self.observation_space = batch_space(self.single_observation_space, self.num_envs)
            if turns == "tilt":
                b = self.rp.bank
                self._tilts, self._run_noise = tilt_turns(b, WINDOW), tilt_noise(b, WINDOW)
                self._jpj = horizontal_jacobian(b)
            self._sum, self._var = np.zeros((self.num_envs, 3)), np.zeros(self.num_envs)
            self._last_collected = np.full(self.num_envs, -2)

        def _begin(self, envs, rows):
            super()._begin(envs, rows)
            if hasattr(self, "_sum"):  # (the base class begins every episode in its own __init__ too)
                self._sum[envs], self._var[envs], self._last_collected[envs] = 0.0, 0.0, -2

        def _var_if_collected(self, rows, i):
            return added_run_noise(self._var, self._last_collected, i, self._run_noise[rows])

        def _collect(self, e):
            if len(e) and turns == "tilt":
                rows, i = self._row[e], self._step[e]
                self._var[e] = added_run_noise(self._var[e], self._last_collected[e], i, self._run_noise[rows])
                self._sum[e] += self._tilts[rows, i]
                self._last_collected[e] = i
            super()._collect(e)

        def _observe(self):
            obs = super()._observe()
            a, rows, k = self.rp.a, self._row, self.rp.k
            i = np.minimum(self._step, self.rp.S - 1)
            if turns == "true":
                now = self._expected_z2(self._rot, self._n)
                later = self._expected_z2(self._rot + a["rotation"][rows, i], self._n + k)
            else:
                j, jpj = self._n // k, self._jpj[rows]
                now = expected_z2(a, rows, self._sum, j, self.rp.t_col, (self._var, jpj))
                cand = self._sum + self._tilts[rows, i]
                later = expected_z2(a, rows, cand, j + 1, self.rp.t_col, (self._var_if_collected(rows, i), jpj))
            f = np.stack([np.log10(1 + now), np.log10(1 + later) - np.log10(1 + now)], axis=1)
            return np.concatenate([obs, np.clip(f, -OBS_BOUND, OBS_BOUND).astype(np.float32)], axis=1)

    return Extra


def use(turns: str) -> None:
    """Make the bank training and its validation (``bt.bank_vector_env``) use the env of ``turns``."""
    if turns == "none":
        return
    cls, made = extra_env(turns), bt.bank_vector_env

    def vector_env(env_id, bank, num_envs, env_kwargs=None):
        return made(env_id, bank, num_envs, env_kwargs, cls=cls)

    bt.bank_vector_env = vector_env


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=("train", "play"))
    p.add_argument("--turns", choices=("true", "tilt", "none"), required=True)
    p.add_argument("--bank", required=True, help="train: the training bank; play: the bank whose days are played")
    p.add_argument("--validation-bank", help="train: the validation bank")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=2_000_000)
    p.add_argument("--out", help="train: the training's folder")
    p.add_argument("--model", help="play: the model's zip")
    a = p.parse_args(argv)
    use(a.turns)
    if a.what == "train":
        if not a.out:
            p.error("train needs --out")
        bt.train_bank(
            a.bank, a.steps, a.seed, a.out, "ppo-bank-long", validation_bank=a.validation_bank, eval_every=500_000
        )
        return 0
    if not a.model:
        p.error("play needs --model")
    from stable_baselines3 import PPO

    r = bt.play_bank(PPO.load(a.model, device="cpu"), "InsTestbed/AlignTiming-v1", a.bank)
    ret = r["return"]
    print(f"{a.model}: {ret.mean():.3f} +- {ret.std(ddof=1) / np.sqrt(len(ret)):.3f}, failed {r['failed'].mean():.1%}")
    np.save(Path(a.model).with_name(f"returns-{Path(a.bank).name}.npy"), ret)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
