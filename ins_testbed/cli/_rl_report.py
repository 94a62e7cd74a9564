"""``ins-testbed rl report``: the statistics of :mod:`ins_testbed.rl.statistics` (IQM, mean and median with
95% stratified bootstrap intervals, the probability of improvement over a reference, performance profiles)
from folders that ``rl evaluate --out`` wrote.

An evaluation folder holds ``summary.json`` (the environment, its arguments, the reference, the policies) and
``episodes.csv`` (a row per policy and day: its ``seed``, ``return`` and ``failed``, the columns of
:data:`ins_testbed.rl.evaluation.EPISODE_COLUMNS`).  Several folders are read as one report:

* a task is an environment with its arguments; the days of each task are a stratum of the bootstrap;
* a policy may come from several folders (other days, or other tasks); the same day twice must give the same
  return (the same evaluation read twice), otherwise the two are different policies of one name: refused;
* ``--group NAME=PATTERN``: the policies whose names match the shell-style PATTERN are the runs of one
  policy NAME (one agent per training seed), drawn whole by the bootstrap;
* every run of every policy must be on the reference's days, so that the comparison is paired: refused
  otherwise, naming a day that one has and the other lacks.
"""

from __future__ import annotations

import math
from pathlib import Path

from ins_testbed.cli._json import dumps as strict_json
from ins_testbed.cli._paths import out_folder

#: Columns of ``report.csv``: a row per policy; each statistic with its interval's ends (``_low``, ``_high``).
STATISTICS = ("mean", "iqm", "median", "mean_difference", "probability_of_improvement")
REPORT_COLUMNS = ("policy", "runs", "days", "episodes", "reads_truth", "failure_rate") + tuple(
    f"{s}{end}" for s in STATISTICS for end in ("", "_low", "_high")
)
#: The fewest bootstrap resamples ``--resamples`` takes: fewer leave the 2.5% ends to a handful of draws.
MIN_RESAMPLES = 100
#: The columns of ``episodes.csv`` the report reads.
_NEEDED = ("policy", "seed", "return", "failed")
#: Keys of ``summary.json`` that are not the task (what is played, not where).
_NOT_TASK = ("policies", "reference", "seeds", "finished_seeds")


def add_report_parser(rl) -> None:
    from ins_testbed.cli._args import nonnegative_int, positive_int

    r = rl.add_parser(
        "report",
        help="IQM, mean, P(improvement) with bootstrap intervals and performance profiles of rl evaluate outputs",
        description="Read the folders rl evaluate --out wrote and print, per policy, the mean, interquartile mean "
        "(IQM) and median return with 95% percentile intervals of a stratified bootstrap over runs x days (days "
        "drawn again within each task, the same days for every policy; a policy's runs drawn whole), the paired "
        "difference of means and the probability of improvement over the reference (Agarwal et al. 2021); write "
        "report.csv, report.json and profiles.png (the fraction of episodes above each return) with --out.",
    )
    r.add_argument("eval_dir", nargs="+", metavar="EVAL_DIR", help="a folder rl evaluate --out wrote")
    r.add_argument(
        "--reference",
        default=None,
        help="policy the differences and improvements are against (default: the evaluations' own reference)",
    )
    r.add_argument(
        "--group",
        action="append",
        default=[],
        metavar="NAME=PATTERN",
        help="the policies whose names match PATTERN (shell-style, e.g. 'seed1[3-5]/model_best') are the runs "
        "of one policy NAME, one per training seed (repeatable)",
    )
    r.add_argument(
        "--resamples", type=positive_int, default=5000, help=f"bootstrap resamples, >= {MIN_RESAMPLES} (default 5000)"
    )
    r.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the bootstrap's draws (default 0)")
    r.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    r.add_argument("--out", default=None, metavar="DIR", help="write report.csv, report.json and profiles.png there")
    r.set_defaults(func=run_report)


def run_report(args) -> int:
    from ins_testbed.rl.statistics import CONFIDENCE, aggregate

    if args.resamples < MIN_RESAMPLES:
        raise ValueError(f"--resamples {args.resamples} is too few for a 95% interval: give at least {MIN_RESAMPLES}")
    out = out_folder("--out", args.out) if args.out is not None else None
    groups = _groups(args.group)
    evaluations = [read_evaluation(p) for p in args.eval_dir]
    tasks, policies, reads_truth = _merged(evaluations)
    runs = _runs(policies, groups)
    reference = _reference(args.reference, evaluations, runs)
    days = _paired_days(runs, reference)
    scores, failed = _arrays(runs, days)
    stats = aggregate(
        scores, strata=[d[0] for d in days], reference=reference, resamples=args.resamples, seed=args.seed
    )
    report = {
        "eval_dirs": [str(p) for p in args.eval_dir],
        "tasks": [_task_entry(task, [d[1] for d in days if d[0] == i]) for i, task in enumerate(tasks)],
        "reference": reference,
        "confidence": CONFIDENCE,
        "resamples": args.resamples,
        "seed": args.seed,
        "taus": stats["taus"],
        "policies": {
            name: {
                **stats["policies"][name],
                "runs": len(runs[name]),
                "run_names": list(runs[name]),
                "episodes": int(failed[name].size),
                "reads_truth": any(reads_truth[k] for k in runs[name]),
                "failure_rate": float(failed[name].mean()),
            }
            for name in runs
        },
    }
    if out is not None:
        write_report(out, report)
    print(strict_json(report) if args.json else format_report(report))
    return 0


def read_evaluation(path) -> dict:
    """The ``summary.json`` and ``episodes.csv`` of an ``rl evaluate --out`` folder: ``{"path", "task",
    "reference", "reads_truth": {policy: bool}, "rows": {policy: {seed: (return, failed)}}}``.  Raises
    ValueError, one line naming the folder and what is wrong, for anything else."""
    import csv
    import json

    p = Path(path)
    if not p.is_dir():
        raise ValueError(f"EVAL_DIR {p} is not a folder")
    for name in ("summary.json", "episodes.csv"):
        if not (p / name).is_file():
            raise ValueError(f"EVAL_DIR {p} is not an rl evaluate output: it has no {name}")
    try:
        summary = json.loads((p / "summary.json").read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"EVAL_DIR {p}: summary.json is not JSON ({exc})") from None
    if not (isinstance(summary, dict) and isinstance(summary.get("policies"), dict) and "env" in summary):
        raise ValueError(f"EVAL_DIR {p}: summary.json is not an rl evaluate summary (no env or policies)")
    rows: dict = {}
    try:
        with open(p / "episodes.csv", encoding="utf-8", newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in _NEEDED if c not in (reader.fieldnames or ())]
            if missing:
                raise ValueError(f"EVAL_DIR {p}: episodes.csv has no column {missing[0]}")
            for line, row in enumerate(reader, start=2):
                name, seed, ret, failed = _row(p, line, row)
                if name not in summary["policies"]:
                    raise ValueError(f"EVAL_DIR {p}: episodes.csv line {line}: policy {name!r} is not in summary.json")
                if seed in rows.setdefault(name, {}):
                    raise ValueError(f"EVAL_DIR {p}: episodes.csv line {line}: {name} on seed {seed} a second time")
                rows[name][seed] = (ret, failed)
    except UnicodeDecodeError as exc:
        raise ValueError(f"EVAL_DIR {p}: episodes.csv is not text ({exc.reason})") from None
    absent = [n for n in summary["policies"] if n not in rows]
    if absent:
        raise ValueError(f"EVAL_DIR {p}: episodes.csv has no episode of {absent[0]}")
    task = {k: v for k, v in summary.items() if k not in _NOT_TASK}
    pol = summary["policies"]
    return {
        "path": p,
        "task": task,
        "reference": summary.get("reference"),
        "reads_truth": {n: bool(isinstance(pol[n], dict) and pol[n].get("reads_truth")) for n in rows},
        "rows": rows,
    }


def _row(p: Path, line: int, row: dict) -> tuple:
    where = f"EVAL_DIR {p}: episodes.csv line {line}"
    try:
        seed, ret = int(row["seed"]), float(row["return"])
    except (TypeError, ValueError):
        raise ValueError(f"{where}: seed {row['seed']!r} or return {row['return']!r} is not a number") from None
    if not math.isfinite(ret):
        raise ValueError(f"{where}: return {row['return']} is not finite")
    if row["failed"] not in ("True", "False"):
        raise ValueError(f"{where}: failed {row['failed']!r} is neither True nor False")
    return row["policy"], seed, ret, row["failed"] == "True"


def _merged(evaluations: list) -> tuple[list, dict, dict]:
    """The tasks (in the order met), ``{policy: {(task index, seed): (return, failed)}}`` over every folder and
    ``{policy: reads_truth}``.  The same policy and day twice must agree (one evaluation read twice)."""
    tasks: list = []
    where: dict = {}  # (policy, day) -> the folder it came from
    policies: dict = {}
    reads_truth: dict = {}
    for ev in evaluations:
        if ev["task"] not in tasks:
            tasks.append(ev["task"])
        t = tasks.index(ev["task"])
        for name, by_seed in ev["rows"].items():
            mine = policies.setdefault(name, {})
            reads_truth[name] = reads_truth.get(name, False) or ev["reads_truth"][name]
            for seed, value in by_seed.items():
                if (t, seed) in mine and mine[(t, seed)][0] != value[0]:
                    raise ValueError(
                        f"policy {name} returns {mine[(t, seed)][0]:.6g} on seed {seed} in {where[(name, t, seed)]} "
                        f"and {value[0]:.6g} in {ev['path']}: two policies of one name (evaluate them under "
                        "distinct names)"
                    )
                mine[(t, seed)] = value
                where.setdefault((name, t, seed), ev["path"])
    return tasks, policies, reads_truth


def _groups(specs: list) -> dict:
    """``--group NAME=PATTERN`` as ``{NAME: PATTERN}``."""
    groups: dict = {}
    for spec in specs:
        name, sep, pattern = spec.partition("=")
        if not sep or not name or not pattern:
            raise ValueError(f"--group {spec!r}: give NAME=PATTERN, e.g. 'ppo=seed*/model_best'")
        if name in groups:
            raise ValueError(f"--group {name} is given twice")
        groups[name] = pattern
    return groups


def _runs(policies: dict, groups: dict) -> dict:
    """``{policy: {run name: its days}}``: a policy of ``--group`` with the runs that match it, every other with
    itself as its one run."""
    from fnmatch import fnmatchcase

    runs: dict = {}
    for name, days in policies.items():
        hits = [g for g, pattern in groups.items() if fnmatchcase(name, pattern)]
        if len(hits) > 1:
            raise ValueError(f"policy {name} matches --group {hits[0]} and --group {hits[1]}")
        runs.setdefault(hits[0] if hits else name, {})[name] = days
    for g, pattern in groups.items():
        if g not in runs:
            raise ValueError(f"--group {g}={pattern} matches no policy (they are {', '.join(policies)})")
        if g in policies and list(runs[g]) != [g]:
            raise ValueError(f"--group {g} is the name of a policy of the evaluations: give the group another")
    return runs


def _reference(given: str | None, evaluations: list, runs: dict) -> str:
    """The reference policy: ``--reference`` (a policy or a group), else the one the evaluations share."""
    if given is None:
        refs = list(dict.fromkeys(ev["reference"] for ev in evaluations))
        if len(refs) > 1:
            raise ValueError(f"the evaluations are paired against {' and '.join(map(str, refs))}: give --reference")
        given = refs[0]
        member = next((g for g, r in runs.items() if given in r), given)  # a reference that went into a group
        if member not in runs:
            raise ValueError(f"the evaluations' reference {given!r} has no episodes: give --reference")
        return member
    if given not in runs:
        raise ValueError(f"--reference {given!r} is not among the policies ({', '.join(runs)})")
    return given


def _paired_days(runs: dict, reference: str) -> list:
    """The reference's days, sorted, once every run of every policy is found on exactly these days."""
    ref_runs = runs[reference]
    days = sorted(next(iter(ref_runs.values())))
    want = set(days)
    for name, by_run in runs.items():
        for run, have in by_run.items():
            lacks, extra = sorted(want - set(have)), sorted(set(have) - want)
            if lacks or extra:
                (t, seed), how = (lacks[0], "lacks") if lacks else (extra[0], "has")
                who = name if run == name else f"{name} (run {run})"
                ref = "the reference" if name == reference else f"the reference {reference}"
                raise ValueError(
                    f"policy {who} {how} seed {seed} of task {t + 1}, which {ref} "
                    f"{'has' if lacks else 'lacks'}: every policy must play the reference's days to be paired"
                )
    return days


def _arrays(runs: dict, days: list) -> tuple[dict, dict]:
    """``{policy: returns (runs, days)}`` and ``{policy: failed (runs, days)}`` over ``days``."""
    import numpy as np

    scores = {n: np.array([[r[d][0] for d in days] for r in by_run.values()]) for n, by_run in runs.items()}
    failed = {n: np.array([[r[d][1] for d in days] for r in by_run.values()]) for n, by_run in runs.items()}
    return scores, failed


def _task_entry(task: dict, seeds: list) -> dict:
    return {**task, "days": len(seeds), "seeds": [min(seeds), max(seeds)] if seeds else []}


def _task_label(task: dict) -> str:
    args = ", ".join(f"{k}={v}" for k, v in (task.get("env_kwargs") or {}).items())
    first, last = task["seeds"]
    span = f"seed {first}" if first == last else f"seeds {first}..{last}"
    return f"{task.get('env', '?')}{f' ({args})' if args else ''}: {task['days']} days, {span}"


def format_report(report: dict) -> str:
    """The report as a Markdown table under a line saying what was drawn."""
    from ins_testbed.rl.statistics import format_interval

    ref = report["reference"]
    tasks = "; ".join(_task_label(t) for t in report["tasks"])
    strata = " within each task" if len(report["tasks"]) > 1 else ""
    head = (
        f"{tasks}\n95% percentile intervals of {report['resamples']} bootstrap resamples (seed {report['seed']}): "
        f"days drawn with replacement{strata}, the same draw for every policy, a policy's runs drawn whole; "
        f"reference {ref}\n\n"
        f"| policy | runs | episodes | mean [95% CI] | IQM [95% CI] | median [95% CI] | mean - {ref} [95% CI] | "
        f"P(> {ref}) [95% CI] | failures |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|"
    )
    lines = [head]
    for name, s in report["policies"].items():
        label = f"{name} (reads the truth)" if s["reads_truth"] else name
        cells = [format_interval(s[k]) for k in STATISTICS]
        lines.append(
            f"| {label} | {s['runs']} | {s['episodes']} | {' | '.join(cells)} | {100 * s['failure_rate']:.0f}% |"
        )
    return "\n".join(lines)


def write_report(out: Path, report: dict) -> None:
    """report.csv, report.json and profiles.png in ``out`` (created); each file written whole or not at all."""
    import csv

    from ins_testbed.report.files import atomic_output, write_text_atomic
    from ins_testbed.report.plots import profiles_figure

    out.mkdir(parents=True, exist_ok=True)
    with atomic_output(out / "report.csv", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=REPORT_COLUMNS)
        w.writeheader()
        for name, s in report["policies"].items():
            row = {"policy": name, **{k: s[k] for k in ("runs", "days", "episodes", "reads_truth", "failure_rate")}}
            for k in STATISTICS:
                for end, key in (("", "value"), ("_low", "low"), ("_high", "high")):
                    row[f"{k}{end}"] = "" if s[k] is None else s[k][key]
            w.writerow(row)
    write_text_atomic(out / "report.json", strict_json(report) + "\n")
    fig = profiles_figure(report)
    with atomic_output(out / "profiles.png", binary=True) as fh:
        fig.savefig(fh, format="png", dpi=fig.dpi)
