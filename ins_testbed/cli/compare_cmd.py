"""``ins-testbed compare``: every alignment method on the same seeded simulations, side by side."""

from __future__ import annotations

import sys
from pathlib import Path

from ins_testbed.cli._args import (
    add_attitude_range_options,
    add_vehicle_option,
    check_run,
    duration_s,
    finite_float,
    positive_float,
    rate_hz,
    run_count,
    seed,
    settle_s,
    timestep_s,
)
from ins_testbed.cli._cluster import add_jobs_option, add_ray_option, check_jobs, executor
from ins_testbed.cli._json import dumps
from ins_testbed.cli._paths import out_file, out_folder
from ins_testbed.cli._scenario_note import say_left_out


def add_parser(sub) -> None:
    p = sub.add_parser(
        "compare",
        help="coarse, i0, i0-nolat and kf alignment on the same seeded simulations: errors against their 1-sigma",
        description="Simulate N seeded runs of the parked vehicle and align each with every method: coarse "
        "(the paper's static alignment), i0 (inertial frame, the true latitude given), i0-nolat (inertial "
        "frame, latitude estimated) and kf (Kalman fine alignment started from i0 on the first minute). "
        "Prints the RMS and 95th percentile of the latitude, azimuth, roll and pitch errors beside each "
        "method's predicted 1-sigma, the bound (the limit of a still-base alignment, as `ins-testbed bound` "
        "computes it) and the method's efficiency (bound^2 / MSE), and writes runs.csv, stats.csv, curves.csv "
        "and compare.png (error against averaging time, the bound a line).  Results do not depend on --jobs.",
    )
    p.add_argument("--scenario", default="calm", help="disturbance scenario, a preset or a TOML file (default calm)")
    p.add_argument("--imu", default="navigation", help="IMU: ideal, a preset or a TOML file (default navigation)")
    p.add_argument("--runs", type=run_count, default=20, help="number of runs (default 20)")
    p.add_argument("--duration", type=duration_s, default=300.0, help="alignment window, s (default 300)")
    p.add_argument("--settle", type=settle_s, default=10.0, help="settling time before it, s (default 10)")
    p.add_argument(
        "--timestep", type=timestep_s, default=2.5e-3, help="physics timestep, s, 1e-05 to 0.02 (default 0.0025)"
    )
    p.add_argument("--imu-rate", type=rate_hz, default=200.0, help="IMU output rate, Hz (default 200)")
    add_vehicle_option(p)
    _add_latitude_options(p)
    add_attitude_range_options(p)
    p.add_argument(
        "--zupt-sigma",
        type=positive_float,
        default=None,
        help="kf: 1-sigma of the IMU's velocity about zero, m/s (default: the sway's lever-arm speed, as align's)",
    )
    add_jobs_option(p)
    add_ray_option(p)
    p.add_argument(
        "--seed-start",
        type=seed,
        default=0,
        help="index of the first run (default 0): runs K..K+N-1, each the same whatever N and --jobs",
    )
    p.add_argument("--out", default="out/compare", help="folder for the CSV and PNG files (default out/compare)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    _add_recording_options(p)
    p.set_defaults(func=run)


def _add_recording_options(p) -> None:
    """A Rerun recording of one run."""
    p.add_argument(
        "--rrd",
        default=None,
        metavar="PATH",
        help="after the comparison, run one of its runs again alone and write its Rerun recording, every "
        "method on it; the comparison's results are the same with or without it",
    )
    p.add_argument(
        "--rrd-run",
        type=int,
        default=None,
        metavar="K",
        help="which run --rrd records, --seed-start .. --seed-start + runs - 1 (default the first)",
    )


def _rrd_run(args) -> int:
    """The run ``--rrd`` records."""
    return args.seed_start if args.rrd_run is None else args.rrd_run


def _add_latitude_options(p) -> None:
    """``--lat DEG`` (every run there) and ``--lat-range LO HI`` (drawn uniformly per run), deg."""
    p.add_argument(
        "--lat",
        type=finite_float,
        nargs="+",  # one value; two, the former spelling of --lat-range, are still taken (deprecated)
        default=None,
        metavar="DEG",
        help="latitude of every run, deg (default 45)",
    )
    p.add_argument(
        "--lat-range",
        type=finite_float,
        nargs=2,
        default=None,
        metavar=("LO", "HI"),
        help="latitude range, deg, drawn uniformly per run (instead of --lat)",
    )


def run(args) -> int:
    study = _study(args)
    out = out_folder("--out", args.out)
    from ins_testbed.report.tables import compare_table
    from ins_testbed.studies.compare import compare_statistics, run_comparison
    from ins_testbed.studies.progress import progress_bar

    if args.ray is not None:
        from ins_testbed.studies.executors import require_ray

        require_ray()
    say_left_out("compare", args.scenario, study.settle + study.duration)
    with executor(args) as where, progress_bar(study.runs, "runs", disable=args.json, unit="run") as bar:
        results = run_comparison(study, progress=bar, executor=where)
    stats = compare_statistics(results)
    written = _write_files(out, study, results, stats)
    if args.rrd is not None:
        from ins_testbed.studies.compare import record_compare_run

        k = _rrd_run(args)
        with progress_bar(study.settle + study.duration, f"recording run {k}", disable=args.json) as bar:
            record_compare_run(study, k, args.rrd, progress=bar)
        written = [*written, f"{args.rrd} (run {k})"]
    if args.json:
        print(dumps(_json(study, results, stats)))
        return 0
    print(compare_table(study, stats["final"]))
    print("\n".join(f"wrote {path}" for path in written))
    return 0


def _study(args):
    """The study the options describe, refused (one line naming the value) before any run starts."""
    from ins_testbed.envs.testbed.sim import steps_per_output
    from ins_testbed.studies.compare import Comparison

    check_jobs(args)
    lat = _latitudes(args)
    check_run(args.settle, args.duration, args.timestep)
    steps_per_output(args.timestep, args.imu_rate)  # once here, not in every run
    from ins_testbed.align.fine import check_zupt_sigma

    if args.zupt_sigma is not None:
        check_zupt_sigma(args.zupt_sigma, "--zupt-sigma")  # once here, not in every run
    if args.duration < 6.0:
        raise ValueError(f"--duration {args.duration:g} s is too short: kf needs 3 s of i0 and 3 s of its own")
    study = Comparison(
        scenario=args.scenario,
        imu=args.imu,
        runs=args.runs,
        seed_start=args.seed_start,
        duration=args.duration,
        settle=args.settle,
        timestep=args.timestep,
        imu_rate_hz=args.imu_rate,
        lat_range_deg=lat,
        azimuth_range_deg=tuple(args.azimuth_range),
        max_slope_deg=args.max_slope,
        zupt_sigma=args.zupt_sigma,
        vehicle=args.vehicle,
    )
    study.monte_carlo().experiment(study.seed_start)  # validates the IMU and scenario before any worker starts
    from ins_testbed.models.imu import resolve_imu

    resolve_imu(args.imu)
    _check_recording(args)
    return study


def _check_recording(args) -> None:
    """``--rrd`` and ``--rrd-run``, refused before any run starts."""
    if args.rrd_run is not None and args.rrd is None:
        raise ValueError(f"--rrd-run {args.rrd_run} chooses the run --rrd records: give --rrd PATH as well")
    if args.rrd is not None:
        k, first, last = _rrd_run(args), args.seed_start, args.seed_start + args.runs - 1
        if not first <= k <= last:
            raise ValueError(f"--rrd-run {k} is not a run of this comparison (allowed: {first} to {last})")
        out_file("--rrd", args.rrd, "recording")  # before the runs; Rerun is not imported here


def _latitudes(args) -> tuple[float, float]:
    """The latitude range of the runs, deg: ``--lat DEG`` (one latitude), ``--lat-range LO HI``, or 45.

    ``--lat LO HI`` is the former spelling of ``--lat-range LO HI``: taken, and said to be deprecated.
    """
    if args.lat is not None and args.lat_range is not None:
        raise ValueError("--lat and --lat-range both set the latitude: give one of them")
    if args.lat_range is not None:
        return tuple(args.lat_range)
    if args.lat is None:
        return 45.0, 45.0
    if len(args.lat) > 2:
        raise ValueError(f"--lat takes one latitude, deg (a range: --lat-range LO HI); got {len(args.lat)} values")
    if len(args.lat) == 2:
        print("ins-testbed compare: --lat LO HI is deprecated: use --lat-range LO HI", file=sys.stderr)
    return args.lat[0], args.lat[-1]


def _json(study, results: list[dict], stats: dict) -> dict:
    return {
        "scenario": study.scenario,
        "imu": study.imu,
        "runs": study.runs,
        "seed_start": study.seed_start,
        "duration_s": study.duration,
        "zupt_sigma_m_s": study.zupt_sigma,
        "times_s": study.times_s.tolist(),
        "stats": stats["final"],
        "curves": stats["curves"],
        "bound_curve": stats["bound"],
        "results": results,
    }


def _write_files(out: Path, study, results: list[dict], stats: dict) -> tuple[Path, ...]:
    """runs.csv, stats.csv, curves.csv and compare.png in ``out`` (created)."""
    from ins_testbed.report import files, plots

    out.mkdir(parents=True, exist_ok=True)
    paths = tuple(out / name for name in ("runs.csv", "stats.csv", "curves.csv", "compare.png"))
    files.write_compare_runs_csv(results, paths[0])
    files.write_compare_stats_csv(stats, paths[1])
    files.write_compare_curves_csv(stats, study.times_s, paths[2])
    title = (
        f"compare: scenario {study.scenario}, IMU {study.imu}, {study.runs} runs, "
        f"{study.duration:g} s window (RMS over runs)"
    )
    plots.save(plots.compare_figure(stats["curves"], study.times_s, title, stats["bound"]), paths[3])
    return paths
