"""``ins-testbed rl``: evaluate, tune and train policies of the AlignTiming gymnasium environment.

* ``rl evaluate``: policies on held-out seeds (>= 1000000), paired against a reference policy
  (:mod:`ins_testbed.cli._rl_evaluate`);
* ``rl tune``: the baselines' parameters on training seeds (< 1000000; :mod:`ins_testbed.cli._rl_tune`);
* ``rl train``: PPO (stable-baselines3, the optional ``rl`` extra) on training seeds
  (:mod:`ins_testbed.cli._rl_train`);
* ``rl days``: days simulated once into a day bank on disk (:mod:`ins_testbed.cli._rl_days`);
* ``rl report``: IQM, mean and the probability of improvement with bootstrap intervals, and performance
  profiles, of ``rl evaluate`` outputs (:mod:`ins_testbed.cli._rl_report`);
* ``rl dataset``: the episodes of policies on a day bank as Minari datasets, for offline RL
  (:mod:`ins_testbed.cli._rl_dataset`).

This module builds the parser of the actions; ``--env`` and ``--env-arg`` are read by
:mod:`ins_testbed.cli._rl_env`.
"""

from __future__ import annotations

from ins_testbed.cli._args import (
    StoreGiven,
    add_log_reading_options,
    episode_count,
    kept_days,
    nonnegative_int,
    positive_float,
    positive_int,
    seed,
    validation_days,
)
from ins_testbed.cli._choices import SHAPINGS
from ins_testbed.cli._cluster import add_jobs_option, add_ray_option
from ins_testbed.cli._rl_dataset import add_dataset_parser
from ins_testbed.cli._rl_days import add_days_parser, run_days
from ins_testbed.cli._rl_evaluate import ALL, format_table, run_evaluate
from ins_testbed.cli._rl_report import add_report_parser
from ins_testbed.cli._rl_train import run_train
from ins_testbed.cli._rl_tune import run_tune

__all__ = ["ALL", "add_parser", "format_table", "run_days", "run_evaluate", "run_train", "run_tune"]


def add_parser(sub) -> None:
    p = sub.add_parser(
        "rl",
        help="evaluate, tune or train policies of the AlignTiming gymnasium environment",
        description="Evaluate policies of InsTestbed/AlignTiming on held-out seeds, tune the baselines on "
        "training seeds, or train PPO (needs the rl extra: pip install -e '.[rl]').  Training and tuning "
        "seeds are [0, 1000000); evaluation seeds start at 1000000.",
    )
    rl = p.add_subparsers(dest="rl_command", metavar="ACTION")
    p.set_defaults(func=lambda a: _missing(p))
    _add_evaluate_parser(rl)
    _add_tune_parser(rl)
    _add_train_parser(rl)
    add_days_parser(rl, _add_env_options)
    add_report_parser(rl)
    add_dataset_parser(rl)


def _missing(p) -> int:
    p.print_help()
    return 2


def _add_env_options(p) -> None:
    """``--env`` and ``--env-arg``, which every action takes."""
    p.add_argument(
        "--env", default="InsTestbed/AlignTiming-v1", help="environment id (default InsTestbed/AlignTiming-v1)"
    )
    p.add_argument(
        "--env-arg",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an argument of the environment, e.g. imu=tactical-fog or max_time_s=60 (repeatable)",
    )


def _add_evaluate_parser(rl) -> None:
    e = rl.add_parser(
        "evaluate",
        help="policies on held-out seeds: return +- SE, errors, time, failures, paired differences",
        description="Run each policy on the same held-out seeds (seed by seed, so the comparison is paired) "
        "and print mean return +- standard error, median and 95th-percentile azimuth and latitude errors, "
        "mean time to finish, failure rate and the paired difference (and its SE) against the reference.  "
        "With --log, the same on episodes cut from a recorded IMU log.",
    )
    _add_env_options(e)
    e.add_argument(
        "--policy",
        action="append",
        metavar="NAME|FILE",
        help="a baseline (random, collect-everything, finish-immediately, clock, shoe, mv, mag, are, oracle), "
        "'all' of them, a saved model .zip, or ppo-pretrained (the trained policy the package ships); repeat for "
        "several (default all)",
    )
    e.add_argument("--reference", default="collect-everything", help="policy the paired differences are against")
    e.add_argument(
        "--episodes",
        type=episode_count,
        default=100,
        action=StoreGiven,
        help="episodes per policy (default 100; with --log, at most this many of its start offsets, default all)",
    )
    e.add_argument(
        "--seed-start",
        type=seed,
        default=1_000_000,
        action=StoreGiven,
        help="first seed, >= 1000000 (default 1000000)",
    )
    e.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    e.add_argument("--out", default=None, metavar="DIR", help="write episodes.csv, summary.json and returns.png there")
    e.add_argument(
        "--leaderboard",
        default=None,
        metavar="FILE",
        help="JSON leaderboard to add these results to (an entry per policy, env, env args and seeds; "
        "the same evaluation again replaces its entry)",
    )
    e.add_argument(
        "--rrd",
        default=None,
        metavar="FILE",
        help="record one evaluated episode of each policy for Rerun (FILE, or FILE-POLICY.rrd for several)",
    )
    e.add_argument(
        "--rrd-episode", type=nonnegative_int, default=None, help="which episode --rrd records, from 0 (default 0)"
    )
    add_jobs_option(e, "worker processes playing whole seeds")
    add_ray_option(e)
    _add_log_options(e)
    e.set_defaults(func=run_evaluate)


def _add_log_options(e) -> None:
    """``rl evaluate --log``: the policies on episodes cut from a recorded IMU log instead of simulated days."""
    g = e.add_argument_group("recorded log (--log)")
    g.add_argument(
        "--log",
        default=None,
        metavar="PATH",
        help="play the policies on a recorded IMU log instead of simulated days (any log align --log reads): "
        "episodes of the env's length starting every --log-stride s, scored against the log's reference "
        "latitude and heading (where it has none, the whole-log i0 / i0-nolat estimate, said so); needs --imu; "
        "refuses --seed-start, --leaderboard, --rrd, --jobs and --ray",
    )
    add_log_reading_options(g)
    g.add_argument(
        "--imu",
        default=None,
        help="the IMU that recorded --log: a preset (see `ins-testbed imus`) or a TOML file; its noise sets the "
        "observation's scales and the reward's sigma (required with --log, but for a folder `ins-testbed record` "
        "wrote: its imu.toml)",
    )
    g.add_argument(
        "--lat",
        type=float,
        default=None,
        help="latitude of --log, deg, where its header has none (or to override it; default: the header's, "
        "else the whole-log i0-nolat estimate)",
    )
    g.add_argument(
        "--log-stride",
        type=positive_float,
        default=30.0,
        action=StoreGiven,
        metavar="S",
        help="seconds between the starts of the log's episodes (default 30; below the episode's length they "
        "overlap, and the SE, which takes episodes as independent, is too small)",
    )


def _add_tune_parser(rl) -> None:
    t = rl.add_parser(
        "tune",
        help="the baselines' parameters on training seeds",
        description="Grid-search the parameters of the clock, detector and oracle baselines on training "
        "seeds and print the best (the values ins_testbed.envs.align_timing.baselines.TUNED holds).",
    )
    _add_env_options(t)
    t.add_argument("--policy", action="append", metavar="NAME", help="baselines to tune (default all tunable)")
    t.add_argument("--episodes", type=episode_count, default=16, help="training episodes (default 16)")
    t.add_argument("--seed-start", type=seed, default=0, help="first seed, < 1000000 (default 0)")
    t.add_argument("--out", default=None, metavar="FILE", help="write the result as JSON there")
    t.set_defaults(func=run_tune)


def _add_train_parser(rl) -> None:
    r = rl.add_parser(
        "train",
        help="train PPO (stable-baselines3) on training seeds, or PPO or DQN on a day bank (--bank)",
        description="Train an agent with stable-baselines3 on training seeds; writes model.zip, checkpoints/, "
        "learning_curve.csv and train.json into --out.  With --bank, train a recipe on the days of a day bank "
        "(ins-testbed rl days), stepped as NumPy arrays, choosing model_best.zip on --validation-bank.",
    )
    _add_env_options(r)
    _add_training_options(r)
    _add_training_env_options(r)
    _add_bank_training_options(r)
    add_jobs_option(r, "worker processes, a training seed each")
    add_ray_option(r)
    r.add_argument("--out", default="out/rl", metavar="DIR", help="output folder (default out/rl)")
    r.set_defaults(func=run_train)


def _add_training_options(r) -> None:
    """The algorithm, its budget in steps and wall-clock time, its seeds, checkpoints and validations."""
    r.add_argument(
        "--algo", default="ppo", choices=("ppo", "dqn"), help="algorithm (default ppo; dqn only with --bank)"
    )
    r.add_argument("--steps", type=positive_int, default=50_000, help="environment steps (default 50000)")
    r.add_argument(
        "--seed",
        type=seed,
        nargs="+",
        default=[0],
        metavar="K",
        help="training seeds (default 0); several (--seed 0 1 2) train one model each, into --out/seedK",
    )
    r.add_argument(
        "--checkpoint-every", type=positive_int, default=10_000, action=StoreGiven, help="steps between checkpoints"
    )
    r.add_argument(
        "--n-steps", type=positive_int, default=480, action=StoreGiven, help="PPO rollout length (default 480)"
    )
    r.add_argument(
        "--max-wall-s",
        type=positive_float,
        default=None,
        metavar="S",
        help="stop after the rollout that passes this wall-clock time, s (default: no limit)",
    )
    r.add_argument(
        "--eval-every",
        type=positive_int,
        default=9_600,
        action=StoreGiven,
        help="steps between validations (default 9600; with --bank 1000000)",
    )
    r.add_argument(
        "--eval-episodes",
        type=validation_days,
        default=24,
        action=StoreGiven,
        help="validation seeds 900000.. (training split) per validation, kept in memory and replayed after the "
        "first (about 8 MB each); the best is model_best.zip (default 24)",
    )


def _add_training_env_options(r) -> None:
    """What the agent learns from: observations, reward shaping, environments per seed and the days."""
    r.add_argument(
        "--normalize-obs",
        action="store_true",
        help="normalise observations by their running statistics (VecNormalize; saved beside each model)",
    )
    r.add_argument(
        "--shaping",
        choices=SHAPINGS,  # a copy of ins_testbed.rl.wrappers.SHAPINGS, which loads gymnasium
        default="none",
        action=StoreGiven,
        help="truth: learn from the reward plus a potential-based shaping from the truth (scored without it)",
    )
    r.add_argument(
        "--num-envs",
        type=positive_int,
        default=1,
        action=StoreGiven,
        metavar="N",
        help="environments per training seed, each in its own process, taking the rollout's steps in turn "
        "(default 1: the environment in the training process)",
    )
    r.add_argument(
        "--days",
        type=kept_days,
        default=None,
        action=StoreGiven,
        metavar="D",
        help="train on a bank of D training days revisited in turn, their simulations kept in memory (about "
        "8 MB a day per environment) and replayed (default: a new day every episode)",
    )


def _add_bank_training_options(r) -> None:
    """``--bank``: training on a day bank, with a recipe, its models chosen on a validation bank."""
    g = r.add_argument_group("training on a day bank (--bank)")
    g.add_argument(
        "--bank",
        default=None,
        metavar="BANK",
        help="train on the days of this day bank (ins-testbed rl days; training seeds < 900000), replayed by the "
        "NumPy vector env; refuses --days, --num-envs, --n-steps, --normalize-obs, --shaping, --eval-episodes, "
        "--checkpoint-every, --jobs and --ray (the recipe sets what they set)",
    )
    g.add_argument(
        "--recipe",
        default=None,
        metavar="NAME|FILE",
        help="the algorithm and its hyperparameters: ppo-bank, dqn-bank (ins_testbed/rl/recipes/) or a TOML "
        "file of that form (default: --algo's, ALGO-bank)",
    )
    g.add_argument(
        "--validation-bank",
        default=None,
        metavar="BANK",
        help="a day bank of validation seeds (900000..999999): every --eval-every steps and at the end the "
        "deterministic policy plays all its days, and the best is model_best.zip (default: none, the final "
        "model)",
    )
