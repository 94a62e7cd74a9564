"""The leaderboard file that ``ins-testbed rl evaluate --leaderboard FILE`` keeps: one entry per policy and setting.

An entry is identified by the environment id, its keyword arguments, the seed range and the policy name; a new
evaluation of the same identity replaces the old entry, any other adds one. Entries are sorted by environment and
then by mean return, best first, so the file reads as a ranking per environment. Policies that read the truth (the
oracle) stay in the file, marked ``reads_truth``: a reference, not a competitor. The file is JSON::

    {"format": "ins-testbed leaderboard 1", "entries": [{"env": ..., "policy": ..., "mean_return": ...}, ...]}

:func:`update_leaderboard` adds an evaluation to the file: it reads, merges and writes under an exclusive lock
(``fcntl.flock`` on ``FILE.lock`` beside it, left in place), and writes through a temporary file renamed onto
``FILE``, so that evaluations finishing at the same time each add their entries and a reader never sees half a
file.
"""

from __future__ import annotations

import contextlib
import json
import math
from pathlib import Path

FORMAT = "ins-testbed leaderboard 1"

#: The fields each entry copies from a policy's evaluation summary.
FIGURES = (
    "episodes",
    "mean_return",
    "se_return",
    "paired_difference",
    "paired_se",
    "median_azimuth_error_arcsec",
    "p95_azimuth_error_arcsec",
    "median_latitude_error_arcsec",
    "p95_latitude_error_arcsec",
    "mean_time_s",
    "failure_rate",
)


def read_leaderboard(path: Path) -> list[dict]:
    """The entries of the leaderboard at ``path`` (none if the file does not exist)."""
    if not path.exists():
        return []
    try:
        board = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"--leaderboard {path}: not readable as JSON ({exc})") from None
    if not isinstance(board, dict) or board.get("format") != FORMAT or not isinstance(board.get("entries"), list):
        raise ValueError(f"--leaderboard {path}: not an ins-testbed leaderboard (no format {FORMAT!r} with entries)")
    return board["entries"]


def lock_path(path: Path) -> Path:
    """The lock file of the leaderboard at ``path``: ``FILE.lock`` beside it."""
    path = Path(path)
    return path.with_name(path.name + ".lock")


@contextlib.contextmanager
def locked(path: Path):
    """Hold the exclusive lock of the leaderboard at ``path`` (:func:`lock_path`) for the block; waits for it."""
    import fcntl  # POSIX

    with open(lock_path(path), "a", encoding="utf-8") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def update_leaderboard(path: Path, summary: dict, version: str, dumps=None) -> dict:
    """Add every policy of one ``rl evaluate`` ``summary`` to the leaderboard at ``path`` and return it.

    The file is read, merged (:func:`merged_leaderboard`) and written (through a temporary file renamed onto
    it) under :func:`locked`, so that two evaluations updating one file at once both keep their entries.
    ``dumps(board) -> str``: the JSON text (default: indented, a non-finite number written ``null``).
    ``ValueError`` for a file that is not a leaderboard (:func:`read_leaderboard`), which is left as it is.
    """
    from ins_testbed.report.files import write_text_atomic  # numpy: only when a file is written

    path = Path(path)
    with locked(path):
        board = merged_leaderboard(read_leaderboard(path), summary, version)
        write_text_atomic(path, (dumps or _strict_json)(board) + "\n")
    return board


def _strict_json(obj) -> str:
    return json.dumps(_finite(obj), indent=2, allow_nan=False)


def _finite(obj):
    """``obj`` with every non-finite float as None (JSON has no NaN or infinity)."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return None if isinstance(obj, float) and not math.isfinite(obj) else obj


def _identity(entry: dict) -> tuple:
    return entry["env"], json.dumps(entry["env_kwargs"], sort_keys=True), tuple(entry["seeds"]), entry["policy"]


def merged_leaderboard(entries: list[dict], summary: dict, version: str) -> dict:
    """The leaderboard after adding every policy of one ``rl evaluate`` ``summary`` to ``entries``."""
    new = [
        {
            "env": summary["env"],
            "env_kwargs": summary["env_kwargs"],
            "seeds": summary["seeds"],
            "policy": name,
            "reads_truth": bool(s.get("reads_truth")),
            "params": s.get("params", {}),
            "reference": summary["reference"],
            **{k: s.get(k) for k in FIGURES},
            "version": version,
        }
        for name, s in summary["policies"].items()
    ]
    replaced = {_identity(e) for e in new}
    kept = [e for e in entries if _identity(e) not in replaced]
    ranked = sorted(kept + new, key=lambda e: (e["env"], -_number(e.get("mean_return"))))
    return {"format": FORMAT, "entries": ranked}


def _number(x) -> float:
    return float(x) if isinstance(x, int | float) and math.isfinite(x) else -math.inf
