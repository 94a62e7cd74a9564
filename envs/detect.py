"""Stillness detectors scored against the simulation's truth labels (``ins-testbed detect``)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ins_testbed import align

from .experiment import DETECT_WINDOW_S, FALSE_ALARM_P, run_detector
from .sim import ImuRecord

#: The score fields of each detector in :func:`score_detectors`'s result (besides its statistic and
#: decisions), in the order the tables, CSV files and recordings give them.
SCORE_KEYS = (
    "threshold",
    "precision",
    "recall",
    "f1",
    "false_still_fraction",
    "latency_mean_s",
    "latency_max_s",
    "n_transitions",
    "n_missed",
)


def score_detectors(rec: ImuRecord, spec=None, window_s: float = DETECT_WINDOW_S, p: float = FALSE_ALARM_P) -> dict:
    """Run every detector on a record and score it against ``rec.extras["still"]``.

    Returns
    -------
    dict
        Per detector name: ``threshold``, ``statistic`` (n,), ``still`` (n,) and the fields of
        :func:`align.score` (precision, recall, f1, latency_mean_s, latency_max_s, ...).
    """
    truth = rec.extras["still"]
    out = {}
    for name in align.DETECTORS:
        stat, still, gamma = run_detector(rec, name, spec, window_s, p)
        out[name] = {"threshold": gamma, "statistic": stat, "still": still, **align.score(still, truth, rec.dt_out)}
    return out


def summary_rows(scores: dict) -> list[dict]:
    """JSON/CSV-ready rows: detector, threshold, precision, recall, f1, latency mean/max (s), missed."""
    rows = []
    for name, s in scores.items():
        row = {"detector": name}
        for k in SCORE_KEYS:
            v = s[k]
            row[k] = None if isinstance(v, float) and math.isnan(v) else v
        rows.append(row)
    return rows


def write_csv(rows: list[dict], path: Path) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def plot_detectors(rec: ImuRecord, scores: dict, events, path: Path, title: str) -> None:
    """One panel per detector: the statistic (log scale) and its threshold over the truth labels."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 2.2 * len(scores) + 1), constrained_layout=True)
    axes = fig.subplots(len(scores), 1, sharex=True)
    t = rec.t
    still = rec.extras["still"]
    for ax, (name, s) in zip(np.atleast_1d(axes), scores.items()):
        ax.fill_between(
            t,
            0,
            1,
            where=still,
            transform=ax.get_xaxis_transform(),
            color="tab:green",
            alpha=0.15,
            step="mid",
            label="truth: still",
        )
        ax.fill_between(
            t,
            0,
            1,
            where=s["still"],
            transform=ax.get_xaxis_transform(),
            color="tab:blue",
            alpha=0.15,
            step="mid",
            label="declared still",
        )
        stat = np.where(np.isfinite(s["statistic"]), s["statistic"], np.nan)
        ax.semilogy(t, np.maximum(stat, 1e-3), lw=0.7, color="k", label="statistic")
        ax.axhline(s["threshold"], color="tab:red", lw=1, ls="--", label=f"threshold {s['threshold']:.3g}")
        for t0, _, _text in events:
            if t[0] <= t0 <= t[-1]:
                ax.axvline(t0, color="tab:orange", lw=0.6, alpha=0.7)
        prec, rec_ = s["precision"], s["recall"]
        ax.set_ylabel(f"{name.upper()} statistic [-]")
        ax.set_title(
            f"{name.upper()}: precision {prec:.3f}, recall {rec_:.3f}, latency {s['latency_mean_s']:.2f} s mean",
            fontsize=9,
            loc="left",
        )
        ax.legend(loc="upper right", fontsize=7, ncol=4)
    np.atleast_1d(axes)[-1].set_xlabel("simulated time [s]  (orange lines: disturbance events)")
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
