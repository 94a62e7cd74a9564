"""Learning curves of ``ins-testbed rl train`` runs as one PNG, beside the baselines' held-out returns.

Each ``learning_curve.csv`` row is one PPO rollout: the mean return of the training episodes that
ended in it (stochastic policy, training seeds), and at each validation the deterministic policy's mean
return on the validation seeds with its SE (the last row: the final model's).  The training returns are
drawn smoothed over ``--smooth`` rollouts, the validations as points with 1-SE bars, against the
environment steps; ``--baseline NAME=RETURN`` adds a horizontal line (e.g. a baseline's mean
return on the held-out seeds, from ``rl evaluate``).  The x axis is steps; the legend gives each run's
steps and wall time.

Usage::

    python tools/learning_curves.py out/ppo/seed0/learning_curve.csv ... --out docs/img/ppo_learning_curves.png
                                    [--baseline mag=-2.35 --baseline oracle=-1.18] [--smooth 5]
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np


def read_curve(path: Path) -> dict:
    """The columns of a learning_curve.csv as float arrays."""
    with open(path, encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) if r[k] != "" else np.nan for r in rows]) for k in rows[0]}


def smooth(x: np.ndarray, k: int) -> np.ndarray:
    """Trailing mean over ``k`` points (fewer at the start), NaN-aware."""
    out = np.empty_like(x)
    for i in range(len(x)):
        out[i] = np.nanmean(x[max(0, i - k + 1) : i + 1])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("curves", nargs="+", type=Path, help="learning_curve.csv files (label: their folder's name)")
    ap.add_argument("--out", type=Path, required=True, help="PNG to write")
    ap.add_argument("--baseline", action="append", default=[], metavar="NAME=RETURN")
    ap.add_argument("--smooth", type=int, default=5, help="rollouts averaged (default 5)")
    ap.add_argument(
        "--title",
        default="PPO on AlignTiming-v1 (rl train, default hyperparameters; training seeds, stochastic policy)",
        help="the figure's title",
    )
    a = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
    for path in a.curves:
        c = read_curve(path)
        label = f"{path.parent.name}: {int(c['timesteps'][-1])} steps, {c['wall_s'][-1] / 60:.0f} min"
        train = np.isfinite(c["mean_return"])
        (line,) = ax.plot(c["timesteps"][train], smooth(c["mean_return"][train], a.smooth), label=label)
        if "validation_return" in c:
            v = np.isfinite(c["validation_return"])
            ax.errorbar(
                c["timesteps"][v],
                c["validation_return"][v],
                yerr=c["validation_se"][v],
                fmt="o",
                color=line.get_color(),
                markersize=4,
                capsize=2,
                label=f"{path.parent.name}: validation (deterministic, 1 SE)",
            )
    styles = iter(["--", ":", "-.", (0, (5, 1))])
    for item in a.baseline:
        name, _, value = item.partition("=")
        ax.axhline(float(value), color="k", linestyle=next(styles, "--"), linewidth=1, label=name)
    ax.set_xlabel("environment steps")
    ax.set_ylabel(f"return (training: mean per rollout, smoothed over {a.smooth})")
    ax.set_title(a.title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out)
    print(a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
