"""Record observations, rewards and info of AlignTiming episodes: ``tests/data/align_timing_episodes.npz``.

    python tests/data/make_align_timing_fixture.py [OUT]              # default: beside this script
    python tests/data/make_align_timing_fixture.py --only CASE [OUT]  # rewrite one case, keep the others

Written with version 0.1.0 of the environment as first released (before its batched features), so that
``tests/envs/align_timing/test_align_timing_fixture.py`` holds every later version of the environment to those
numbers (within the tolerance that test states, for other CPUs' floating-point paths): PPO models and
evaluations computed with that code must keep meaning the same.  One case was rewritten since (``--only
odd-stretch``): when the gravity correction of undisturbed runs became one generalized force per step (the same
forces; the increments move by 1e-13 rad), the navigation IMU's quantiser rounds a few increments of a calm
day the other way (18 of 18,000 in 30 s, by one step: 1.2e-10 rad, 2.3e-9 m/s), which moved that case's
features by up to 5e-5.  The disturbed days and every other case keep the first release's numbers.

Each case (:data:`CASES`) is an id, its arguments, a ``TimeLimit`` and seeds.  Per seed: a reset with
the seed, the fixed actions :data:`FIRST` (skips and collects, then finish), a reset without a seed
(the generator goes on), then :data:`SECOND` repeated until the ``TimeLimit`` truncates the episode
(scored by ``ScoreOnTruncation``).  Recorded per step (resets included): the observation (float32),
the reward, terminated, truncated and every info entry (NaN where a step has none).
"""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import ins_testbed  # noqa: F401  (registers the environments)

S, C, F = 0, 1, 2
FIRST = (S, S, C, C, C, S, C, C, S, S, C, C, C, C, S, C, F)
SECOND = (C, C, S, C)
#: name: (id, arguments, max_episode_steps, seeds)
CASES = {
    "random": ("InsTestbed/AlignTiming-v1", {}, 24, (0, 1, 2)),
    "busy": ("InsTestbed/AlignTiming-busy-v1", {}, 24, (3, 4, 5)),
    "window": ("InsTestbed/AlignTiming-v1", {"obs_mode": "window"}, 10, (6, 7)),
    # stretches of 70 samples: not a whole number of 50-sample detector windows
    "odd-stretch": ("InsTestbed/AlignTiming-v1", {"decision_s": 0.35}, 20, (8,)),
}


def play(env_id: str, kwargs: dict, max_steps: int, seed: int, make=gym.make) -> dict:
    """One seed's two episodes: ``obs`` (steps, n) float32, ``reward``, ``terminated``, ``truncated``
    (steps,) and ``info``, a dict of name -> list of values (None where a step has none)."""
    env = make(env_id, max_episode_steps=max_steps, **kwargs)
    rows = []
    obs, info = env.reset(seed=seed)
    rows.append((obs, 0.0, False, False, info))
    for a in FIRST:
        rows.append(env.step(a))
    obs, info = env.reset()
    rows.append((obs, 0.0, False, False, info))
    done, i = False, 0
    while not done:
        step = env.step(SECOND[i % len(SECOND)])
        rows.append(step)
        done, i = step[2] or step[3], i + 1
    env.close()
    keys = sorted({k for r in rows for k in r[4]})
    return {
        "obs": np.stack([r[0] for r in rows]),
        "reward": np.array([r[1] for r in rows], dtype=float),
        "terminated": np.array([r[2] for r in rows]),
        "truncated": np.array([r[3] for r in rows]),
        "info": {k: [r[4].get(k) for r in rows] for k in keys},
    }


def flatten(name: str, seed: int, run: dict) -> dict:
    """``run`` as npz entries ``NAME/SEED/FIELD``; info as a float array per key (NaN: absent)."""
    out = {f"{name}/{seed}/{k}": run[k] for k in ("obs", "reward", "terminated", "truncated")}
    for k, vals in run["info"].items():
        out[f"{name}/{seed}/info/{k}"] = np.array([np.nan if v is None else float(v) for v in vals])
    return out


def main(out: Path, only: str | None = None) -> None:
    """Write every case to ``out``; with ``only``, that case alone, the others' arrays kept from ``out``."""
    arrays = {}
    if only is not None:
        if only not in CASES:
            raise SystemExit(f"--only {only!r} is not a case: {', '.join(CASES)}")
        with np.load(out) as kept:
            arrays = {k: kept[k] for k in kept.files if not k.startswith(f"{only}/")}
    for name, (env_id, kwargs, max_steps, seeds) in CASES.items():
        if only is None or name == only:
            for seed in seeds:
                arrays.update(flatten(name, seed, play(env_id, kwargs, max_steps, seed)))
    np.savez_compressed(out, **arrays)
    print(f"wrote {out} ({out.stat().st_size / 1024:.0f} KiB, {len(arrays)} arrays)")


if __name__ == "__main__":
    args = sys.argv[1:]
    case = None
    if args[:1] == ["--only"]:
        case, args = args[1], args[2:]
    main(Path(args[0]) if args else Path(__file__).with_name("align_timing_episodes.npz"), case)
