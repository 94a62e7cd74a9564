"""``ins-testbed record``: simulate a scenario and write the IMU stream and its truth to a folder other programs read.

The folder (``--out DIR``, written whole: into a temporary folder beside it, renamed into place)::

    DIR/record.json   what the folder holds: {"format", "imu" (the IMU file or bag folder, relative to DIR),
                      "imu_spec" (the IMU's error spec, "imu.toml"; null for the ideal IMU),
                      "truth": "truth.csv", "events": "events.csv", "lat_deg", "lon_deg", "height_m",
                      "azimuth_deg", "pitch_deg", "roll_deg" (the IMU frame at the first sample), "rate_hz",
                      "package_version", "command", "axes" (the IMU file's body axes: "flu", or "rfu" for PSINS)}
    DIR/truth.csv     the truth per sample (attitude, position, stillness labels)
    DIR/events.csv    the scenario's events
    DIR/imu.toml      the IMU's error spec (the file --imu reads), unless the IMU is ideal
    DIR/<imu>         csv: imu.csv; psins: imu.imu; euroc: mav0/imu0/data.csv (+ ground truth); rosbag2: bag/

The options of a simulation are ``align``'s (copied from its parser, so both take the same values the same
way).  ``align --log DIR`` aligns the folder back to the estimate the simulation gives (docs/formats.md).
"""

from __future__ import annotations

import argparse
import json
import shlex

from ins_testbed.cli import align_cmd
from ins_testbed.cli._args import check_run

#: The formats ``--format`` takes, and the IMU file (or folder) each writes, relative to DIR.
FORMATS = {"csv": "imu.csv", "psins": "imu.imu", "euroc": "mav0/imu0/data.csv", "rosbag2": "bag"}
#: The IMU's error spec in the folder (a TOML file ``--imu FILE`` reads), written unless the IMU is ideal.
IMU_SPEC_FILE = "imu.toml"
#: The options of ``align`` that configure a simulation, which ``record`` takes the same way.
SIMULATION_DESTS = (
    "lat",
    "lon",
    "azimuth",
    "slope_pitch",
    "slope_roll",
    "lever_arm",
    "mount",
    "vehicle",
    "duration",
    "settle",
    "timestep",
    "imu_rate",
    "imu",
    "seed",
    "scenario",
)
_HELP = {
    "duration": "recorded time after settling, s (default 60)",
    "settle": "settling time before it, simulated and not recorded, s (default 10)",
    "imu": "IMU: ideal, a preset (see `ins-testbed imus`) or a TOML file (default ideal)",
}


def add_parser(sub) -> None:
    p = sub.add_parser(
        "record",
        help="simulate a scenario and write the IMU stream and truth (csv, psins, euroc, rosbag2)",
        description="Simulate the parked vehicle as `align` does and write what its IMU outputs after settling "
        "(at the IMU's rate, with its errors) and the truth (attitude, position, stillness labels, the "
        "scenario's events) into the folder --out, in the format --format: the testbed's CSV log, PSINS .imu "
        "(RFU body axes), the EuRoC / TUM-VI mav0/imu0/data.csv layout, or a ROS 2 bag (sensor_msgs/msg/Imu on "
        "/imu0).  `align --log DIR` reads the folder back.  Prints the simulation's own estimate.",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="the folder to write (replaced if it holds a record)")
    p.add_argument("--format", required=True, choices=tuple(FORMATS), help="the IMU file's format")
    p.add_argument("--json", action="store_true", help="print one JSON object (the folder, the estimate)")
    g = p.add_argument_group("simulation (as for align)")
    for action in _align_actions():
        if action.dest in SIMULATION_DESTS:
            g.add_argument(
                *action.option_strings,
                dest=action.dest,
                type=action.type,
                nargs=action.nargs,
                default=action.default,
                choices=action.choices,
                metavar=action.metavar,
                help=_HELP.get(action.dest, action.help),
            )
    p.set_defaults(func=run)


def _align_actions():
    """The actions of ``align``'s parser (built apart, to copy its simulation options)."""
    sub = argparse.ArgumentParser(add_help=False).add_subparsers()
    align_cmd.add_parser(sub)
    return sub.choices["align"]._actions


def run(args) -> int:
    from ins_testbed.cli._paths import out_folder

    out = out_folder("--out", args.out)
    _check_replaceable(out)
    check_run(args.settle, args.duration, args.timestep)
    from ins_testbed.cli._scenario_note import say_left_out
    from ins_testbed.envs.testbed.experiment_spec import Experiment
    from ins_testbed.envs.testbed.export import export_run
    from ins_testbed.studies.progress import progress_bar

    exp = Experiment(**align_cmd.simulation_options(args))
    if args.format == "rosbag2":
        _bag_writer()  # refused before the run when the writer is missing
    say_left_out("record", args.scenario, exp.settle + exp.duration)
    with progress_bar(exp.settle + exp.duration, "simulating", disable=args.json) as bar:
        run_ = export_run(exp, progress=bar)
    manifest = write_record(out, run_, args.format, _command(args))
    est = run_.result["estimate"]
    est_imu = imu_frame_estimate(est, exp.mount.dcm_bs)
    if args.json:
        print(json.dumps({"out": str(out), "record": manifest, "estimate": est, "estimate_imu": est_imu}))
    else:
        n = len(run_.record)
        print(
            f"wrote {out}: {n} samples at {run_.rate_hz:g} Hz ({n / run_.rate_hz:g} s), "
            f"{args.format} ({manifest['imu']})"
        )
        print(
            "the simulation aligns to latitude {latitude_deg:.7f}, azimuth {azimuth_deg:.7f}, roll {roll_deg:.7f}, "
            "pitch {pitch_deg:.7f} deg (coarse, all samples; the chassis)".format(**est)
        )
        if est_imu != {k: est[k] for k in est_imu}:
            print(
                "its IMU frame (--mount), which align --log DIR gives back: azimuth {azimuth_deg:.7f}, roll "
                "{roll_deg:.7f}, pitch {pitch_deg:.7f} deg".format(**est_imu)
            )
    return 0


def imu_frame_estimate(est: dict, dcm_bs) -> dict:
    """``azimuth_deg``, ``pitch_deg``, ``roll_deg`` of the IMU frame from the simulation's estimate ``est`` of the
    chassis (deg) and the mounting ``dcm_bs`` (IMU to chassis): the attitude a log of the IMU's stream aligns to.
    The chassis's own angles where the IMU is mounted without a rotation."""
    import math

    import numpy as np

    from ins_testbed.models import frames

    keys = ("azimuth_deg", "pitch_deg", "roll_deg")
    if np.array_equal(np.asarray(dcm_bs), np.eye(3)):
        return {k: est[k] for k in keys}
    dcm_nb = frames.dcm_from_euler(*(math.radians(est[k]) for k in keys))
    return {k: math.degrees(float(a)) for k, a in zip(keys, frames.euler_from_dcm(dcm_nb @ np.asarray(dcm_bs)))}


def _write_imu_spec(folder, imu: str) -> str | None:
    """Write the error spec of the IMU ``imu`` (a preset name or a TOML file) into ``folder`` as ``imu.toml``
    (the schema ``--imu FILE`` reads), so that ``align --log DIR`` and ``rl evaluate --log DIR`` know the IMU
    that recorded it.  Returns the file's name, or None for the ideal IMU (no errors, no file)."""
    from ins_testbed.models.imu import resolve_imu
    from ins_testbed.models.imu.kalibr import spec_toml

    spec = resolve_imu(imu)
    if spec is None:
        return None
    (folder / IMU_SPEC_FILE).write_text(
        spec_toml(spec, header=f"The error spec of the IMU that recorded this folder (--imu {imu})."),
        encoding="utf-8",
    )
    return IMU_SPEC_FILE


def _check_replaceable(out) -> None:
    """Refuse an ``--out`` folder that holds files but no ``record.json``: it is not a record to replace."""
    if out.is_dir() and any(out.iterdir()) and not (out / "record.json").is_file():
        raise ValueError(f"--out {out} is a folder that holds other files (no record.json): give a new folder")


def _bag_writer():
    """``write_bag`` of :mod:`ins_testbed.formats.rosbag`, or a one-line refusal naming what is missing."""
    try:
        from ins_testbed.formats.rosbag import write_bag
    except ImportError as exc:
        raise ValueError(
            f"--format rosbag2 needs the rosbags package (pip install 'ins-testbed[ros]'): {exc}"
        ) from None
    return write_bag


def _command(args) -> str:
    """The command that writes this folder again: every simulation option with its value."""
    words = ["ins-testbed", "record", "--out", str(args.out), "--format", args.format]
    for dest in SIMULATION_DESTS:
        if not hasattr(args, dest):
            continue
        v = getattr(args, dest)
        if v is None:
            continue
        words.append("--" + dest.replace("_", "-"))
        words += [repr(x) if isinstance(x, float) else str(x) for x in (v if isinstance(v, (list, tuple)) else [v])]
    return shlex.join(words)


def write_record(out, run, fmt: str, command: str) -> dict:
    """Write the folder ``out`` (module docstring) for the :class:`~ins_testbed.envs.testbed.export.ExportedRun`
    ``run`` in ``fmt``, whole: into a temporary folder beside it, renamed into place (a previous record there
    is replaced).  Returns the ``record.json`` mapping."""
    import os
    import secrets
    import shutil

    from ins_testbed import version

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.{secrets.token_hex(4)}.part")
    tmp.mkdir()
    try:
        _write_imu(tmp, run, fmt)
        _write_truth(tmp, run)
        imu_spec = _write_imu_spec(tmp, run.experiment.imu)
        site = run.experiment.site
        manifest = {
            "format": fmt,
            "imu": FORMATS[fmt],
            "imu_spec": imu_spec,
            "truth": "truth.csv",
            "events": "events.csv",
            "lat_deg": site.lat_deg,
            "lon_deg": site.lon_deg,
            "height_m": 0.0,
            **_first_attitude(run),
            "rate_hz": run.rate_hz,
            "package_version": version(),
            "command": command,
            "axes": "rfu" if fmt == "psins" else "flu",
        }
        (tmp / "record.json").write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
        old = None
        if out.exists():
            old = out.with_name(f".{out.name}.{os.getpid()}.{secrets.token_hex(4)}.old")
            os.replace(out, old)
        os.replace(tmp, out)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return manifest


def _first_attitude(run) -> dict:
    """``azimuth_deg``, ``pitch_deg``, ``roll_deg`` of the IMU frame (its own axes, x forward, y left, z up at zero
    mount) at the first sample: the attitude a reader gives a file that records none."""
    import math

    from ins_testbed.models import frames

    angles = frames.euler_from_dcm(frames.quat_to_dcm(run.record.q_ns[0]))
    return {k: math.degrees(float(a)) for k, a in zip(("azimuth_deg", "pitch_deg", "roll_deg"), angles)}


def _write_imu(folder, run, fmt: str) -> None:
    """The IMU file of ``fmt`` in ``folder``."""
    from ins_testbed.align.logs import writers
    from ins_testbed.models import frames

    site, rec = run.experiment.site, run.record
    dcm_ns0 = frames.quat_to_dcm(rec.q_ns[0])
    t, w, f = run.t_s, run.w_b, run.f_b
    if fmt == "csv":
        notes = ["ins-testbed record: simulated IMU, testbed IMU frame (x forward, y left, z up at zero mount)"]
        writers.write_csv(folder / FORMATS[fmt], t, w, f, site.lat_deg, site.lon_deg, 0.0, dcm_ns0, notes, run.rate_hz)
    elif fmt == "psins":
        g, a = (0.0, 0.0) if run.spec is None else (run.spec.gyro.quant_rad, run.spec.accel.quant_m_s)
        writers.write_psins(folder / FORMATS[fmt], t, w, f, site.lat_deg, site.lon_deg, 0.0, dcm_ns0, g, a)
    elif fmt == "euroc":
        sensor = None
        if run.spec is not None:
            from dataclasses import asdict

            from ins_testbed.models.imu.kalibr import kalibr_from_spec

            k = asdict(kalibr_from_spec(run.spec, run.rate_hz))
            sensor = {key: k[key] for key in ("gyroscope_noise_density", "gyroscope_random_walk")}
            sensor |= {key: k[key] for key in ("accelerometer_noise_density", "accelerometer_random_walk")}
        truth = {"p_m": run.imu_position_n(), "q_ns": rec.q_ns}
        writers.write_euroc(folder, t, w, f, truth=truth, rate_hz=run.rate_hz, sensor=sensor)
    else:
        _bag_writer()(folder / FORMATS[fmt], t, w, f, topic="/imu0", frame_id="imu", version=2)


def _write_truth(folder, run) -> None:
    """``truth.csv`` and ``events.csv`` in ``folder``."""
    from ins_testbed.align.logs import writers

    site, rec = run.experiment.site, run.record
    notes = [
        f"lat_deg: {site.lat_deg!r}",
        f"lon_deg: {site.lon_deg!r}",
        "truth of each IMU sample: t_s at the end of its interval (s from the start of the run, settling "
        "included); attitudes of the chassis (q_nb, FLU) and the IMU (q_ns) to local ENU, quaternions w x y z, "
        "and as azimuth (clockwise from north), pitch, roll in deg; chassis position in ENU from where it was "
        "parked, m; still, disturbed, saturated: 0 / 1",
    ]
    writers.write_truth(folder / "truth.csv", rec.t, rec.q_nb, rec.q_ns, rec.pos_n, run.labels(), notes)
    writers.write_events(folder / "events.csv", run.events)
