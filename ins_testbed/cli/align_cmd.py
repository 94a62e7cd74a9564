"""``ins-testbed align``: simulate the parked vehicle in MuJoCo and align, or align a recorded log."""

from __future__ import annotations

import functools
import sys

from ins_testbed.cli._args import (
    add_log_reading_options,
    add_vehicle_option,
    angle_deg,
    check_run,
    default_first,
    duration_s,
    finite_float,
    given,
    rate_hz,
    read_log_option,
    recorded_imu,
    seed,
    settle_s,
    sight_error_arcsec,
    timestep_s,
)
from ins_testbed.cli._choices import ALIGN_METHODS, RHUMB_METHODS, WINDOWS
from ins_testbed.cli._json import dumps
from ins_testbed.cli._paths import out_file
from ins_testbed.cli._scenario_note import say_left_out

#: The options that apply to a recorded log (``--log``); every other option configures a simulation and
#: is refused with ``--log``, whatever its value, rather than ignored.
LOG_OPTIONS = (
    "log",
    "log_rate",
    "log_units",
    "log_format",
    "topic",
    "log_axes",
    "allow_gaps",
    "settle",
    "duration",
    "json",
    "method",
    "imu",
    "rrd",
    "lat",
)
#: The options that apply to a recorded log only.
_LOG_ONLY = ("log_rate", "log_units", "log_format", "topic", "log_axes", "allow_gaps")


def add_parser(sub) -> None:
    p = sub.add_parser(
        "align",
        help="simulate the parked vehicle and find latitude, azimuth, tilt and longitude",
        description="Simulate the parked vehicle in MuJoCo (or read a recorded IMU log) and run the "
        "paper's autonomous alignment: latitude by formula (4), azimuth by analytic gyrocompassing, "
        "longitude along a rhumb line from a reference point.  Angles in degrees.",
    )
    # one declaration per option, in the groups and order `--help` shows them
    _add_scenario_options(p)
    _add_run_options(p)
    _add_longitude_options(p)
    _add_output_options(p)
    p.set_defaults(func=run)


def _add_scenario_options(p) -> None:
    """The "scenario" group: where the vehicle stands, on what ground, and how the IMU is mounted, deg and m."""
    g = p.add_argument_group("scenario")
    g.add_argument(
        "--lat",
        type=finite_float,
        default=50.0,
        help="latitude, deg (default 50); with --log, a latitude prior for i0, kf and auto (default: the log's "
        "header latitude, if any)",
    )
    g.add_argument("--lon", type=angle_deg, default=30.0, help="longitude, deg (default 30)")
    g.add_argument(
        "--azimuth", type=angle_deg, default=37.0, help="vehicle heading, deg clockwise from true north (default 37)"
    )
    g.add_argument(
        "--slope-pitch",
        type=finite_float,
        default=0.0,
        help="ground grade along the heading, deg, nose up positive (default 0)",
    )
    g.add_argument(
        "--slope-roll",
        type=finite_float,
        default=0.0,
        help="ground grade across the heading, deg, right side down positive (default 0)",
    )
    g.add_argument(
        "--lever-arm",
        type=finite_float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        default=(0.0, 0.0, 0.6),
        help="IMU position in the chassis frame (FLU), m (default 0 0 0.6)",
    )
    g.add_argument(
        "--mount",
        type=angle_deg,
        nargs=3,
        metavar=("ROLL", "PITCH", "YAW"),
        default=(0.0, 0.0, 0.0),
        help="IMU mounting angles on the chassis, deg (default 0 0 0)",
    )
    add_vehicle_option(g)


def _add_run_options(p) -> None:
    """The "run" group: the timing of the simulation, the IMU, the disturbances, the window and the method."""
    g = p.add_argument_group("run")
    g.add_argument(
        "--duration",
        type=duration_s,
        default=60.0,
        help="averaging time, s (default 60; with --log, the rest of the log)",
    )
    g.add_argument(
        "--settle",
        type=settle_s,
        default=10.0,
        help="settling time before it, s (default 10; with --log, the seconds skipped at its start, default 0)",
    )
    g.add_argument(
        "--timestep", type=timestep_s, default=1e-3, help="physics timestep, s, 1e-05 to 0.02 (default 0.001)"
    )
    g.add_argument("--imu-rate", type=rate_hz, default=200.0, help="IMU output rate, Hz (default 200)")
    g.add_argument(
        "--imu",
        default="ideal",
        help="IMU: ideal, a preset (see `ins-testbed imus`) or a TOML file; with --log, the error spec of the "
        "IMU that recorded it (for the 1-sigma and the auto rule; default: a record folder's imu.toml, else none)",
    )
    g.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    g.add_argument(
        "--scenario",
        default="calm",
        help="disturbances: calm, engine-idle, windy, busy, mixed, rocking, settling, or a scenario TOML file "
        "(default calm)",
    )
    g.add_argument(
        "--window",
        default="all",
        choices=WINDOWS,
        help="samples to align on: all after settling (default), auto (the best detector), "
        "or those one stillness detector accepts",
    )
    g.add_argument(
        "--method",
        default="auto",
        choices=ALIGN_METHODS,
        help="alignment method: coarse (static: mean f and w), i0 / i0-nolat (inertial frame, tracks sway; "
        "i0 takes i0-nolat's latitude), kf (Kalman fine alignment started from i0-nolat; its zero-velocity sigma "
        "is the sway's lever-arm speed, max(1 mm/s, 0.28 m x the RMS of the body rate about its mean / sqrt(2)) per "
        "axis, for a sedan's IMU 0.28 m from the sway's pivot, a --log of another vehicle's too: align/zupt.py), "
        "smooth (the whole "
        "window solved at once with the sway's lever arm, for short windows), or auto (default: "
        "coarse on a still or scattered window, else i0-nolat, or kf where it predicts better; the rule is in "
        "align/methods.py)",
    )


def _add_longitude_options(p) -> None:
    """The "longitude" group: the reference point, its sighting error and the rhumb-line formula."""
    g = p.add_argument_group("longitude")
    g.add_argument("--ref-lat", type=finite_float, default=None, help="reference point latitude, deg")
    g.add_argument("--ref-lon", type=angle_deg, default=None, help="reference point longitude, deg")
    g.add_argument(
        "--sight-error",
        type=sight_error_arcsec,
        default=0.0,
        help="1-sigma error of sighting the reference point's bearing, arcsec (default 0)",
    )
    g.add_argument(
        "--rhumb",
        default="ellipsoid",
        choices=default_first(RHUMB_METHODS, "ellipsoid"),
        help="rhumb formula: WGS-84 ellipsoid, or the paper's (7) exact, (8) taylor, (9) mean",
    )


def _add_output_options(p) -> None:
    """The "output" group: JSON, a recorded log to align instead of a simulation, a Rerun recording."""
    g = p.add_argument_group("output")
    g.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    g.add_argument(
        "--log",
        default=None,
        metavar="PATH",
        help="align a recorded IMU log instead of simulating: a CSV or PSINS .imu file, a ROS 1 .bag or ROS 2 bag "
        "(folder, .db3, .mcap), a EuRoC / TUM-VI imu0/data.csv (or its dataset folder), a gnss-ins-sim output "
        "folder, or a folder `ins-testbed record` wrote; its axes as recorded, z up at rest (the testbed's body "
        "frame is FLU: x forward, y left, z up; a CSV log must use it or name its own with --log-axes); takes "
        "--settle, --duration, --lat, --log-rate, --log-units, --log-format, --topic, --log-axes, --allow-gaps, "
        "--method, --imu, --rrd and --json, and refuses the options of a simulation",
    )
    add_log_reading_options(g)
    g.add_argument(
        "--rrd",
        default=None,
        metavar="PATH",
        help="write a Rerun recording of the simulated run (scene, IMU, truth, estimates, events); "
        "review it with `ins-testbed review PATH`",
    )


def simulation_options(args) -> dict:
    """The :class:`~ins_testbed.envs.testbed.experiment_spec.Experiment` arguments of the "scenario" and run
    options (site, mount, IMU, times, seed, scenario, vehicle), as ``align`` and ``record`` take them."""
    from ins_testbed.models.scene import ImuMount, Site

    return {
        "site": Site(args.lat, args.lon, args.azimuth, args.slope_pitch, args.slope_roll),
        "mount": ImuMount(tuple(args.lever_arm), tuple(args.mount)),
        "imu": args.imu,
        "duration": args.duration,
        "settle": args.settle,
        "timestep": args.timestep,
        "imu_rate_hz": args.imu_rate,
        "seed": args.seed,
        "scenario": args.scenario,
        "vehicle": args.vehicle,
    }


def run(args) -> int:
    if args.log is not None:
        return _run_log(args)
    for dest, option in _given_with_flags(args).items():
        if dest in _LOG_ONLY:
            raise ValueError(f"{option} describes a recorded log: give --log FILE as well, or leave it out")
    check_run(args.settle, args.duration, args.timestep)
    if args.rrd is not None:
        out_file("--rrd", args.rrd, "recording")  # before Rerun is touched and before the run
    from ins_testbed.envs.testbed.experiment import Experiment, run_experiment
    from ins_testbed.studies.progress import progress_bar

    exp = Experiment(
        **simulation_options(args),
        ref_lat_deg=args.ref_lat,
        ref_lon_deg=args.ref_lon,
        sight_error_arcsec=args.sight_error,
        rhumb=args.rhumb,
        window=args.window,
        method=args.method,
    )
    say_left_out("align", args.scenario, exp.settle + exp.duration)
    with progress_bar(exp.settle + exp.duration, "simulating", disable=args.json) as bar:
        if args.rrd is not None:
            from ins_testbed.envs.recording import record_experiment
            from ins_testbed.envs.recording.memory import map_large_allocations

            map_large_allocations()  # this process records one run and ends: memory flat over speed
            result, _ = record_experiment(exp, args.rrd, progress=bar)
        else:
            result, _ = run_experiment(exp, progress=bar, keep_record=False)
    if args.json:
        print(dumps(result))
    else:
        from ins_testbed.report.tables import alignment_table

        print(alignment_table(result))
    return 0


def _given_with_flags(args) -> dict[str, str]:
    """:func:`given`, and ``--allow-gaps`` where it is set (a flag is not noted by the ``store`` action)."""
    options = dict(given(args))
    if args.allow_gaps:
        options["allow_gaps"] = "--allow-gaps"
    return options


def _run_log(args) -> int:
    """Align the recorded log of ``--log`` on the window ``--settle`` and ``--duration`` choose."""
    from ins_testbed.align.logs import align_log

    if args.log == "":
        raise ValueError("--log is empty: give the path of a recorded IMU log (a file or a folder)")
    options = given(args)
    if args.rrd is not None:
        out_file("--rrd", args.rrd, "recording")  # before the log is read
    simulation = [option for dest, option in options.items() if dest not in LOG_OPTIONS]
    if simulation:
        raise ValueError(
            f"{', '.join(simulation)} {'configures' if len(simulation) == 1 else 'configure'} a simulated run "
            "and cannot be combined with --log (a log records its own IMU, place and sampling; --log takes "
            "--settle, --duration, --lat, --log-rate, --log-units, --log-format, --topic, --log-axes, --allow-gaps, "
            "--method, --imu, --rrd and --json)"
        )
    imu = args.imu if "imu" in options else recorded_imu(args.log, args.log_format, "align")
    errors_for = None
    if imu is not None and imu != "ideal":
        from ins_testbed.envs.testbed.error_spec import imu_errors
        from ins_testbed.models.imu import resolve_imu

        errors_for = functools.partial(imu_errors, resolve_imu(imu))  # (duration, f_mean, w_mean) -> errors
    log = read_log_option(args)  # every format read here, once; align_log and record_log take the log read
    window = {
        "settle_s": args.settle if "settle" in options else 0.0,
        "duration_s": args.duration if "duration" in options else None,
        "method": args.method,
    }
    latitude = args.lat if "lat" in options else None  # else the log's header latitude, if any
    if args.rrd is not None:
        from ins_testbed.envs.recording.log_run import record_log

        out = record_log(log, args.rrd, imu=imu, allow_gaps=args.allow_gaps, latitude_deg=latitude, **window)
    else:
        out = align_log(log, errors_for=errors_for, allow_gaps=args.allow_gaps, latitude_deg=latitude, **window)
    if args.json:
        print(dumps(out))
    else:
        print(out["text"], file=sys.stdout)
    return 0
