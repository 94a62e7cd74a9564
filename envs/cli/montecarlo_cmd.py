"""``ins-testbed montecarlo``: seeded alignments in the MuJoCo scene against the error models."""

from __future__ import annotations

import json
from pathlib import Path

from ._args import finite_float, nonneg_float, positive_float, positive_int, seed


def add_parser(sub) -> None:
    p = sub.add_parser(
        "montecarlo",
        help="many seeded alignments against the error models of align/ (or --imu all: the grade table)",
        description="Run N seeded alignments of the parked vehicle at random latitudes, azimuths and "
        "slopes, on all cores, and compare the error statistics of latitude, azimuth, roll, pitch and "
        "longitude with the predictions of the error models.  With --imu all, compare the IMU grades: "
        "latitude and azimuth accuracy against averaging time.",
    )
    p.add_argument("--imu", default="navigation", help="IMU preset, TOML file, or 'all' for the grade comparison")
    p.add_argument("--runs", type=positive_int, default=100, help="number of runs (default 100; 20 per grade with all)")
    p.add_argument("--duration", type=positive_float, default=60.0, help="averaging time per run, s (default 60)")
    p.add_argument("--settle", type=nonneg_float, default=10.0, help="settling time, s (default 10)")
    p.add_argument("--timestep", type=positive_float, default=2.5e-3, help="physics timestep, s (default 0.0025)")
    p.add_argument(
        "--lat-range",
        type=finite_float,
        nargs=2,
        default=None,
        metavar=("LO", "HI"),
        help="latitude range, deg (default -70 70; with --imu all the first value is the latitude, default 50)",
    )
    p.add_argument(
        "--azimuth-range",
        type=finite_float,
        nargs=2,
        default=(0.0, 360.0),
        metavar=("LO", "HI"),
        help="vehicle azimuth range, deg (default 0 360)",
    )
    p.add_argument("--max-slope", type=nonneg_float, default=5.0, help="ground slope pitch and roll within +-this, deg")
    p.add_argument("--scenario", default="calm", help="disturbance scenario (default calm)")
    p.add_argument(
        "--window",
        default="all",
        choices=("all", "auto", "shoe", "mv", "mag", "are"),
        help="alignment window (default all)",
    )
    p.add_argument("--jobs", type=int, default=0, help="worker processes (default 0: one per core)")
    p.add_argument("--seed", type=seed, default=0, help="base seed (default 0)")
    p.add_argument("--out", default="out/montecarlo", help="folder for the CSV and PNG files (default out/montecarlo)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    p.add_argument(
        "--rrd",
        default=None,
        metavar="PATH",
        help="after the Monte Carlo, run one of its runs again alone and write its Rerun recording "
        "(as `align --rrd`); the Monte Carlo's results are the same with or without it",
    )
    p.add_argument(
        "--rrd-run", type=int, default=None, metavar="K", help="which run --rrd records, 0 .. runs-1 (default 0)"
    )
    p.set_defaults(func=run)


def run(args) -> int:
    if args.jobs < 0:
        raise ValueError(f"--jobs {args.jobs} must be >= 0 (0: one per core)")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} exists and is not a folder")
    if args.rrd_run is not None and not args.rrd:
        raise ValueError(f"--rrd-run {args.rrd_run} chooses the run --rrd records: give --rrd PATH as well")
    if args.rrd:
        if args.imu == "all":
            raise ValueError(
                "--rrd records one run of a Monte Carlo and cannot be combined with --imu all (the grade comparison)"
            )
        k = 0 if args.rrd_run is None else args.rrd_run
        if not 0 <= k < args.runs:
            raise ValueError(f"--rrd-run {k} is not a run of this Monte Carlo (allowed: 0 to {args.runs - 1})")
        _check_rrd_path(Path(args.rrd))  # before the runs, not after them
    if args.imu == "all":
        return _grades(args, out)
    from ..montecarlo import MonteCarlo, plot_errors, run_monte_carlo, statistics, write_runs_csv
    from ..progress import progress_bar

    mc = MonteCarlo(
        imu=args.imu,
        runs=args.runs,
        duration=args.duration,
        settle=args.settle,
        timestep=args.timestep,
        lat_range_deg=tuple(args.lat_range or (-70.0, 70.0)),
        azimuth_range_deg=tuple(args.azimuth_range),
        max_slope_deg=args.max_slope,
        seed=args.seed,
        scenario=args.scenario,
        window=args.window,
    )
    mc.experiment(0)  # validates the IMU, scenario and window before any worker starts
    from ins_testbed.models.imu import resolve_imu

    resolve_imu(args.imu)
    with progress_bar(mc.runs, "runs", disable=args.json, unit="run") as bar:
        results = run_monte_carlo(mc, jobs=args.jobs, progress=bar)
    stats = statistics(results)
    out.mkdir(parents=True, exist_ok=True)
    write_runs_csv(results, out / "runs.csv")
    _write_stats_csv(stats, out / "stats.csv")
    plot_errors(
        results, stats, out / "errors.png", f"Monte Carlo: {mc.runs} runs, IMU {mc.imu}, {mc.duration:g} s averaging"
    )
    if args.rrd:
        # Run K again, alone and recorded: each run depends only on (seed, K), so this is the run the
        # Monte Carlo made, and the results above do not depend on it.
        from ..recording import record_experiment

        k = 0 if args.rrd_run is None else args.rrd_run
        exp = mc.experiment(k)
        with progress_bar(exp.settle + exp.duration, f"recording run {k}", disable=args.json) as bar:
            record_experiment(exp, args.rrd, progress=bar)
    if args.json:
        print(json.dumps({"imu": mc.imu, "runs": mc.runs, "stats": stats}, indent=2))
        return 0
    print(
        f"IMU {mc.imu}: {mc.runs} runs, {mc.duration:g} s averaging after {mc.settle:g} s settling, latitude "
        f"{mc.lat_range_deg[0]:g}..{mc.lat_range_deg[1]:g} deg, slopes within +-{mc.max_slope_deg:g} deg"
    )
    print(
        f"{'error [arcsec]':16s} {'mean':>12s} {'std':>12s} {'model 1-sigma':>14s} {'std/model':>10s} "
        f"{'std(err/sigma)':>15s}"
    )
    for k, s in stats.items():
        ratio = s["std"] / s["predicted_sigma"] if s["predicted_sigma"] > 0 else float("nan")
        print(
            f"{k.replace('_arcsec', ''):16s} {s['mean']:12.4g} {s['std']:12.4g} {s['predicted_sigma']:14.4g} "
            f"{ratio:10.3f} "
            f"{s['normalized_std']:15.3f}"
        )
    for name in ("runs.csv", "stats.csv", "errors.png"):
        print(f"wrote {out / name}")
    if args.rrd:
        print(f"wrote {args.rrd} (run {0 if args.rrd_run is None else args.rrd_run})")
    return 0


def _check_rrd_path(p: Path) -> None:
    """Refuse a recording path that cannot be written (a folder, or in a missing folder), naming it.

    Checked here rather than by opening the file, which comes after the runs; and without importing
    Rerun, whose threads must not exist when the worker processes fork.
    """
    if p.is_dir():
        raise ValueError(f"--rrd {p} is a folder: give a file path, e.g. run.rrd")
    if not p.parent.is_dir():
        raise ValueError(f"cannot write the recording {p}: folder {p.parent} does not exist")


def _write_stats_csv(stats: dict, path: Path) -> None:
    with open(path, "w") as fh:
        fh.write("quantity,mean_arcsec,std_arcsec,predicted_sigma_arcsec\n")
        for k, s in stats.items():
            fh.write(f"{k.replace('_arcsec', '')},{s['mean']!r},{s['std']!r},{s['predicted_sigma']!r}\n")


def _grades(args, out: Path) -> int:
    from ins_testbed.models.imu import list_presets

    from ..montecarlo import GRADE_TIMES_S, grade_comparison, plot_grades
    from ..progress import progress_bar

    presets = list_presets()
    runs = args.runs if args.runs != 100 else 20
    lat = args.lat_range[0] if args.lat_range else 50.0
    with progress_bar(runs * len(presets), "runs", disable=args.json, unit="run") as bar:
        grades = grade_comparison(presets, runs, lat_deg=lat, jobs=args.jobs, seed=args.seed, progress=bar)
    out.mkdir(parents=True, exist_ok=True)
    plot_grades(grades, out / "grades.png", lat)
    with open(out / "grades.csv", "w") as fh:
        fh.write("imu,averaging_time_s,lat_rms_arcsec,lat_model_arcsec,az_rms_arcsec,az_model_arcsec\n")
        for name, g in grades.items():
            for i, t in enumerate(g["times_s"]):
                fh.write(
                    f"{name},{t:g},{g['lat_rms'][i]!r},{g['lat_sigma'][i]!r},{g['az_rms'][i]!r},{g['az_sigma'][i]!r}\n"
                )
    if args.json:
        print(json.dumps({"imu": "all", "runs": runs, "latitude_deg": lat, "grades": grades}, indent=2))
        return 0
    t_last = GRADE_TIMES_S[-1]
    print(f"IMU grades at latitude {lat:g} deg, {runs} runs each: RMS error (error model in brackets)")
    head = "".join(f"{f'{t:g} s':>22s}" for t in GRADE_TIMES_S)
    print(f"{'latitude':14s}{head}   verdict after {t_last:g} s")
    for name, g in grades.items():
        cells = "".join(
            f"{_ang(g['lat_rms'][i]):>11s} ({_ang(g['lat_sigma'][i])})".rjust(22) for i in range(len(GRADE_TIMES_S))
        )
        print(f"{name:14s}{cells}   {g['verdict']}")
    print(f"{'azimuth':14s}{head}")
    for name, g in grades.items():
        cells = "".join(
            f"{_ang(g['az_rms'][i]):>11s} ({_ang(g['az_sigma'][i])})".rjust(22) for i in range(len(GRADE_TIMES_S))
        )
        print(f"{name:14s}{cells}")
    print(f"wrote {out / 'grades.csv'}\nwrote {out / 'grades.png'}")
    return 0


def _ang(arcsec: float) -> str:
    """An angle in the unit that reads best: arcsec, arcmin or deg."""
    if arcsec != arcsec:
        return "n/a"
    if arcsec > 180 * 3600:
        return "(nonlinear)"  # a first-order model past 180 deg says only: far beyond linear
    if arcsec < 60:
        return f'{arcsec:.2g}"'
    if arcsec < 3600:
        return f"{arcsec / 60:.3g}'"
    return f"{arcsec / 3600:.3g} deg"
