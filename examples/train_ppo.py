"""Train a PPO agent (stable-baselines3) to decide when the parked car is still enough to align.

    pip install -e ".[rl]"
    python examples/train_ppo.py [--steps 20000] [--imu navigation] [--scenario busy] [--episodes 10]

Prints the mean episode return and the median azimuth error of the trained policy beside two
scripted baselines (collect everything; collect where SHOE says still), on the same seeds.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ins_testbed.envs.align_timing import COLLECT, SKIP, AlignTimingEnv


def evaluate(env, policy, seeds):
    returns, errors = [], []
    for s in seeds:
        obs, _ = env.reset(seed=int(s))
        done, total, info = False, 0.0, {}
        while not done:
            obs, r, term, trunc, info = env.step(policy(obs))
            total += r
            done = term or trunc
        returns.append(total)
        errors.append(abs(info.get("azimuth_error_arcsec", np.nan)))
    return float(np.mean(returns)), float(np.nanmedian(errors))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000, help="PPO training steps (default 20000)")
    p.add_argument("--imu", default="navigation")
    p.add_argument("--scenario", default="busy")
    p.add_argument("--episodes", type=int, default=10, help="evaluation episodes (default 10)")
    a = p.parse_args(argv)
    try:
        from stable_baselines3 import PPO
    except ImportError:
        print('train_ppo: error: stable-baselines3 is not installed (pip install -e ".[rl]")', file=sys.stderr)
        return 2
    kw = dict(imu=a.imu, scenario=a.scenario, max_time_s=60.0, settle_s=10.0)
    model = PPO("MlpPolicy", AlignTimingEnv(**kw), n_steps=512, batch_size=128, seed=0, verbose=0)
    model.learn(total_timesteps=a.steps, progress_bar=False)
    env = AlignTimingEnv(**kw)
    seeds = np.arange(1000, 1000 + a.episodes)
    shoe_threshold = np.log10(8.3)
    rows = {
        "collect everything": evaluate(env, lambda o: COLLECT, seeds),
        "collect where SHOE is still": evaluate(env, lambda o: COLLECT if o[0] < shoe_threshold else SKIP, seeds),
        f"PPO ({a.steps} steps)": evaluate(env, lambda o: int(model.predict(o, deterministic=True)[0]), seeds),
    }
    print(f"{'policy':32s} {'mean return':>12s} {'median |azimuth error| [arcsec]':>32s}")
    for name, (ret, err) in rows.items():
        print(f"{name:32s} {ret:12.3f} {err:32.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
