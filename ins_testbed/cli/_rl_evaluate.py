"""``ins-testbed rl evaluate``: policies on held-out seeds (>= 1000000), paired against a reference policy;
the summary as a table or JSON, its files, a leaderboard entry and Rerun recordings.  With ``--log``, the
policies on episodes cut from a recorded IMU log (:class:`ins_testbed.envs.align_timing.log_env.LogEnv`), in
the same table and files."""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

from ins_testbed.cli._args import given, read_log_option, recorded_imu
from ins_testbed.cli._cluster import check_jobs, executor
from ins_testbed.cli._json import dumps as strict_json
from ins_testbed.cli._paths import out_file, out_folder
from ins_testbed.cli._rl_env import env_kwargs, make_env

#: ``--policy all``: every baseline, in the order the table lists them.
ALL = "all"


def run_evaluate(args) -> int:
    from ins_testbed.report.leaderboard import read_leaderboard, update_leaderboard
    from ins_testbed.rl.evaluation import Evaluation
    from ins_testbed.rl.seeds import check_seeds

    if args.log is not None:
        return run_log_evaluate(args)
    log_only = {"--log-format": args.log_format, "--log-axes": args.log_axes, "--imu": args.imu, "--lat": args.lat}
    log_only |= {"--log-rate": args.log_rate, "--log-units": args.log_units, "--topic": args.topic}
    log_only["--log-stride"] = True if "log_stride" in given(args) else None
    log_only["--allow-gaps"] = True if args.allow_gaps else None
    for option, value in log_only.items():
        if value is not None:
            raise ValueError(f"{option} describes a recorded log: give --log FILE as well, or leave it out")
    seeds = check_seeds(args.seed_start, args.episodes, "eval")
    check_jobs(args)
    out, board = _check_outputs(args)
    names, keys, policies = _named_policies(args)
    ref_name = keys[args.reference]
    if board is not None:  # a file that is not a leaderboard is refused before any episode
        read_leaderboard(board)
    if args.ray is not None:
        from ins_testbed.studies.executors import require_ray

        require_ray()
    env, kwargs = make_env(args)  # refuses a bad id or argument before any episode
    env.close()
    ev = Evaluation.of(args.env, kwargs, {keys[n]: n for n in names}, seeds)
    summary_of = functools.partial(_summary, args, kwargs, seeds, ref_name, policies)
    rows, failures = _play(args, ev, seeds, names, summary_of, out)
    for failure, seed_of_run in failures:
        print(f"ins-testbed rl evaluate: {failure.describe(seed_of_run)}", file=sys.stderr)
    if not rows[ref_name]:
        raise ValueError(f"all {len(seeds)} seeds failed")
    summary = summary_of(rows)
    if out is not None:
        _write_evaluation(out, rows, summary)
    if board is not None:  # read, merged and written under its lock: a concurrent evaluation keeps its entries
        import ins_testbed

        update_leaderboard(board, summary, ins_testbed.version(), dumps=strict_json)
    if args.rrd is not None and not failures:
        _record_episodes(args, policies, rows, seeds.start + (args.rrd_episode or 0))
    if args.json:
        print(strict_json(summary))
    else:
        print(format_table(summary))
    if failures:
        print(f"ins-testbed rl evaluate: {len(failures)} of {len(seeds)} seeds failed", file=sys.stderr)
    return 1 if failures else 0


#: The options of ``rl evaluate`` that a recorded log does not take: ``{dest: why}``.
_NOT_WITH_LOG = {
    "seed_start": "a log's episodes are its start offsets, not seeds",
    "leaderboard": "the leaderboard ranks policies on simulated held-out days",
    "rrd": "a log has no scene to record",
    "jobs": "a log's episodes are played in this process (no simulation to fan out)",
    "ray": "a log's episodes are played in this process (no simulation to fan out)",
}


def run_log_evaluate(args) -> int:
    """``rl evaluate --log``: every policy on every episode of the log (its start offsets, in order), paired by
    episode against the reference; the summary as the table or JSON, and ``--out``'s files, as for seeds."""
    from ins_testbed.envs.align_timing.log_env import LogEnv
    from ins_testbed.rl.evaluation import evaluate

    if args.log == "":
        raise ValueError("--log is empty: give the path of a recorded IMU log (a file or a folder)")
    options = given(args)
    for dest, why in _NOT_WITH_LOG.items():
        if dest in options or (dest in ("leaderboard", "rrd", "ray") and getattr(args, dest) is not None):
            option = options.get(dest, "--" + dest.replace("_", "-"))
            raise ValueError(f"{option} cannot be combined with --log: {why}")
    if args.imu is None:
        args.imu = recorded_imu(args.log, args.log_format, "rl evaluate")
    if args.imu is None:
        raise ValueError("--log needs --imu SPEC: the IMU that recorded the log (a preset or a TOML file)")
    out, _ = _check_outputs(args)
    names, keys, policies = _named_policies(args, with_oracle=False)
    ref_name = keys[args.reference]
    truthful = [n for n, p in policies.items() if p.reads_truth]
    if truthful:
        raise ValueError(
            f"policy {truthful[0]} reads the truth of each stretch (its turns), which a recorded log does not have"
        )
    kwargs = _log_env_kwargs(args)
    log = read_log_option(args)
    try:
        env = LogEnv(log, args.imu, stride_s=args.log_stride, latitude_deg=args.lat, **kwargs)
    except TypeError as exc:  # an argument the constructor does not take
        raise ValueError(f"--env-arg: {exc}") from None
    n = env.episodes if "episodes" not in options else min(env.episodes, args.episodes)
    try:
        rows = evaluate(env, policies, range(n))
    finally:
        env.close()
    summary = _summary(args, kwargs, range(n), ref_name, policies, rows)
    summary["log"] = _log_entry(args, env, n)
    if out is not None:
        _write_evaluation(out, rows, summary)
    print(strict_json(summary) if args.json else format_table(summary))
    return 0


def _log_env_kwargs(args) -> dict:
    """The arguments of ``--env`` (its registered ones) and ``--env-arg`` that apply to a log's episodes."""
    import gymnasium as gym

    import ins_testbed
    from ins_testbed.envs.align_timing.log_env import SIMULATION_ARGUMENTS
    from ins_testbed.envs.align_timing.registration import ENVIRONMENTS

    ins_testbed.register_envs()
    if args.env not in ENVIRONMENTS:
        raise ValueError(f"--env {args.env!r} is not one of {', '.join(ENVIRONMENTS)}")
    given_args = env_kwargs(args.env_arg)
    for key in ("imu", *SIMULATION_ARGUMENTS):
        if key in given_args:
            raise ValueError(
                f"--env-arg {key}: with --log, "
                + (
                    "give the log's IMU as --imu"
                    if key == "imu"
                    else f"{key} configures a simulation, which the recorded log replaces"
                )
            )
    registered = {k: v for k, v in gym.spec(args.env).kwargs.items() if k not in ("imu", *SIMULATION_ARGUMENTS)}
    return {**registered, **given_args}


def _log_entry(args, env, n: int) -> dict:
    """The ``log`` entry of a log's summary: the file, its sampling, the episodes and the truth scored against."""
    log, truth = env.log, env.truth
    return {
        "path": str(log.path),
        "format": log.format,
        "samples": log.samples,
        "rate_hz": 1.0 / log.dt,
        "duration_s": log.duration,
        "gaps_closed": len(log.meta.get("gaps", [])),  # with --allow-gaps: the gaps in t closed up
        "imu": args.imu,
        "episode_s": env.max_time_s,
        "stride_s": env.stride_s,
        "episodes": n,
        "offsets_s": [env.offset_s(0), env.offset_s(n - 1)],
        "truth": {
            "latitude_deg": truth.lat_deg,
            "azimuth_deg": truth.azimuth_deg,
            "latitude_source": truth.latitude_source,
            "heading_source": truth.heading_source,
            "estimated": truth.estimated,
        },
    }


def _check_outputs(args) -> tuple[Path | None, Path | None]:
    """Refuse ``--rrd-episode`` without ``--rrd`` or past the episodes, and bad paths, before any episode;
    the ``--out`` folder and the ``--leaderboard`` file (each None when not given)."""
    if args.rrd_episode is not None and args.rrd is None:
        raise ValueError(f"--rrd-episode {args.rrd_episode} chooses the episode --rrd records: give --rrd FILE as well")
    if args.rrd is not None and (args.rrd_episode or 0) >= args.episodes:
        raise ValueError(f"--rrd-episode {args.rrd_episode} is not below --episodes {args.episodes}")
    # every path before any episode, not after them all
    out = out_folder("--out", args.out) if args.out is not None else None
    board = out_file("--leaderboard", args.leaderboard, "leaderboard") if args.leaderboard is not None else None
    if args.rrd is not None:
        out_file("--rrd", args.rrd, "recording")
    return out, board


def _named_policies(args, with_oracle: bool = True) -> tuple[list, dict, dict]:
    """The policies ``--policy`` names (``all``: every baseline; but the oracle where not ``with_oracle``), the
    reference among them (``args.reference`` set to its name): the names, their table keys ({name: key}) and
    the policies ({key: policy})."""
    from ins_testbed.envs.align_timing.baselines import BASELINES
    from ins_testbed.rl.evaluation import policy_keys
    from ins_testbed.rl.policies import make_named_policy

    every = [b for b in BASELINES if with_oracle or b != "oracle"]
    names = []
    for n in args.policy or [ALL]:
        names += [b for b in every if b not in names] if n == ALL else [n] if n not in names else []
    by_key = {k: n for n, k in policy_keys(names).items()}  # the reference may be named as the table names it
    args.reference = by_key.get(args.reference, args.reference)
    if args.reference not in names:
        names.append(args.reference)
    keys = policy_keys(names)
    policies = {keys[n]: make_named_policy(n, args.env) for n in names}  # refuses a bad one before any episode
    return names, keys, policies


def _play(args, ev, seeds, names: list, summary_of, out: Path | None) -> tuple[dict, list]:
    """Every seed of ``ev`` on the executor ``--jobs`` and ``--ray`` choose: the rows by policy and the
    failures (those of the seeds that finished, and their failures, where some failed).  Interrupted, the
    seeds that finished are summarised (and written to ``out``) before the interruption goes on."""
    from ins_testbed.rl.evaluation import evaluate_on, rows_by_policy
    from ins_testbed.rl.policies import is_model_file
    from ins_testbed.studies.executors import RunsFailed
    from ins_testbed.studies.executors import finished as finished_runs
    from ins_testbed.studies.progress import progress_bar

    outcomes: dict = {}
    failures: list = []
    try:
        fresh = any(is_model_file(n) for n in names)  # saved policies run torch in the workers
        with (
            executor(args, fresh_workers=fresh) as where,
            progress_bar(len(seeds), "rl evaluate", unit="seeds") as advance,
        ):
            rows = evaluate_on(where, ev, outcomes, progress=advance)
    except RunsFailed as exc:  # the other seeds finished: summarised and written, the failures named
        failures, rows = exc.failures, rows_by_policy(ev, list(exc.finished.values()))
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: keep the seeds that finished, then end as interrupted
        done = finished_runs(outcomes)  # {seed index: per-seed rows}
        said = f"ins-testbed rl evaluate: {len(done)} of {len(seeds)} seeds finished"
        if done:  # the table of the seeds that finished, and their files
            rows = rows_by_policy(ev, list(done.values()))
            summary = summary_of(rows, finished=[seeds[i] for i in done])
            print(strict_json(summary) if args.json else format_table(summary))
            if out is not None:
                _write_evaluation(out, rows, summary)
                said += f": wrote {out / 'episodes.csv'}, {out / 'summary.json'}"
        print(said, file=sys.stderr)
        raise
    return rows, failures


def _summary(args, kwargs, seeds, ref_name, policies, rows, finished=None) -> dict:
    """The evaluation's summary; ``finished`` (an interrupted one): the seeds that finished, which it is of."""
    from ins_testbed.rl.evaluation import summarize

    out = {
        "env": args.env,
        "env_kwargs": kwargs,
        "seeds": [seeds.start, seeds.stop - 1],
        "reference": ref_name,
        "policies": {
            n: {**summarize(r, rows[ref_name]), "params": policies[n].params(), "reads_truth": policies[n].reads_truth}
            for n, r in rows.items()
        },
    }
    if finished is not None:
        out["finished_seeds"] = [int(x) for x in finished]
    return out


def _write_evaluation(out: Path, rows: dict, summary: dict) -> None:
    """episodes.csv, summary.json and returns.png in ``out`` (created); each file written whole or not at all."""
    import csv

    from ins_testbed.report.files import atomic_output, write_text_atomic
    from ins_testbed.report.plots import evaluation_figure, save
    from ins_testbed.rl.evaluation import EPISODE_COLUMNS

    out.mkdir(parents=True, exist_ok=True)
    with atomic_output(out / "episodes.csv", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=EPISODE_COLUMNS)
        w.writeheader()
        for r in rows.values():
            w.writerows(r)
    write_text_atomic(out / "summary.json", strict_json(summary) + "\n")
    if "log" in summary:  # the figure's title names the log and its episodes' offsets, not simulated days
        lg = summary["log"]
        where = f"{summary['env']} on {Path(lg['path']).name}, offsets {lg['offsets_s'][0]:g}..{lg['offsets_s'][1]:g} s"
        summary = {**summary, "env": where}
    save(evaluation_figure(summary), out / "returns.png")


def _record_episodes(args, policies: dict, rows: dict, seed: int) -> None:
    """Replay the episode of ``seed`` for each policy with ``render_mode="rerun"``; it must score as evaluated."""
    import gymnasium as gym

    from ins_testbed.rl.policies import run_episode

    base = Path(args.rrd)
    for name, policy in policies.items():
        path = base if len(policies) == 1 else base.with_name(f"{base.stem}-{name}{base.suffix or '.rrd'}")
        env = gym.make(args.env, **env_kwargs(args.env_arg), render_mode="rerun", rrd_path=str(path))
        row = run_episode(env, policy, seed)
        env.close()
        evaluated = next(r for r in rows[name] if r["seed"] == seed)
        if row["return"] != evaluated["return"]:
            raise RuntimeError(f"the recorded episode of {name} (seed {seed}) did not replay the evaluated one")


def format_table(summary: dict) -> str:
    """The evaluation summary as a Markdown table (the README's)."""
    ref = summary["reference"]
    n = len(range(summary["seeds"][0], summary["seeds"][1] + 1))
    done = summary.get("finished_seeds")
    episodes = f"{n} episodes per policy" if done is None else f"{len(done)} of {n} episodes per policy finished"
    where = f"{summary['env']}, seeds {summary['seeds'][0]}..{summary['seeds'][1]} ({episodes})"
    if "log" in summary:
        where = _log_heading(summary["env"], summary["log"])
    head = (
        f"{where}, paired against {ref}\n\n"
        "| policy | return (mean +- SE) | vs reference (+- SE) | median / p95 az err [arcsec] | "
        "median / p95 lat err [arcsec] | time [s] | failures |\n"
        "|---|---:|---:|---:|---:|---:|---:|"
    )
    lines = [head]
    for name, s in summary["policies"].items():
        label = f"{name} (reads the truth)" if s.get("reads_truth") else name
        diff = "-" if name == ref else f"{s['paired_difference']:+.3f} +- {s['paired_se']:.3f}"
        lines.append(
            f"| {label} | {s['mean_return']:.3f} +- {s['se_return']:.3f} | {diff} | "
            f"{_num(s['median_azimuth_error_arcsec'])} / {_num(s['p95_azimuth_error_arcsec'])} | "
            f"{_num(s['median_latitude_error_arcsec'])} / {_num(s['p95_latitude_error_arcsec'])} | "
            f"{s['mean_time_s']:.1f} | {100 * s['failure_rate']:.0f}% |"
        )
    return "\n".join(lines)


def _log_heading(env: str, lg: dict) -> str:
    """The table's first lines for a log: the file, its episodes, the truth they are scored against."""
    t = lg["truth"]
    overlap = lg["stride_s"] < lg["episode_s"] and lg["episodes"] > 1
    return (
        f"{env} on the log {lg['path']} ({lg['format']}, {lg['rate_hz']:.6g} Hz, {lg['duration_s']:.6g} s, "
        f"IMU {lg['imu']}): {lg['episodes']} episode{'s' if lg['episodes'] > 1 else ''} of {lg['episode_s']:g} s "
        "per policy, starting "
        f"{lg['offsets_s'][0]:g}..{lg['offsets_s'][1]:g} s every {lg['stride_s']:g} s"
        + (" (overlapping: the SEs take them as independent and are too small)" if overlap else "")
        + (f"; {lg['gaps_closed']} gap(s) in t closed up (--allow-gaps)" if lg.get("gaps_closed") else "")
        + f"\nscored against latitude {t['latitude_deg']:.6f} deg from {t['latitude_source']} and heading "
        f"{t['azimuth_deg']:.6f} deg from {t['heading_source']}"
        + (" (an estimate from the log itself, not an independent reference)" if t["estimated"] else "")
    )


def _num(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.0f}" if abs(x) >= 10 else f"{x:.2g}"
