"""``ins-testbed allan``: Allan deviation of a static IMU record, fitted against the configured figures."""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

import numpy as np

from ._args import positive_float, seed

#: Physics step of the static record, s.
PHYSICS_DT = 1e-3


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "allan",
        help="Allan deviation of a simulated static IMU record, fitted vs configured noise terms",
        description="Simulate the parked vehicle in MuJoCo (45 deg latitude, physics step 1 ms), sum "
        "the per-step readings into output-rate increments, and compute the overlapping Allan "
        "deviation of each gyro and accelerometer axis.  Prints the white noise, bias instability and "
        "rate random walk fitted to each axis and to the three axes pooled, against the configured "
        "figures; plots allan_<imu>.png (deg/h and ug, with the configured ARW / VRW line, "
        "bias-instability floor and RRW line) and writes allan_<imu>.csv.",
    )
    p.add_argument("--imu", required=True, help="IMU: a preset (see `ins-testbed imus`) or a TOML file")
    p.add_argument("--duration", type=positive_float, required=True, help="record length, s")
    p.add_argument(
        "--rate", type=positive_float, default=200.0, help="IMU output rate, Hz; must divide 1000 Hz (default 200)"
    )
    p.add_argument("--out", default="out/allan", metavar="DIR", help="output directory (default %(default)s)")
    p.add_argument("--seed", type=seed, default=0, help="random seed, integer >= 0 (default 0)")
    p.set_defaults(func=run)
    return p


def _display_units():
    """Per sensor: the Allan-deviation unit and its SI size, and the datasheet units of the white
    and RRW terms with their size in (display unit) sqrt(s) and (display unit) / sqrt(s)."""
    from ins_testbed.models.units import DEG_PER_H, MICRO_G

    return {
        "gyro": dict(
            unit="deg/h",
            si=DEG_PER_H,
            white="ARW [deg/rt-h]",
            white_size=60.0,
            rrw="rate random walk [deg/h/rt-h]",
            rrw_size=1.0 / 60.0,
        ),
        "accel": dict(
            unit="ug",
            si=MICRO_G,
            white="VRW [ug/rt-Hz]",
            white_size=1.0,
            rrw="rate random walk [ug/rt-s]",
            rrw_size=1.0,
        ),
    }


def _cell(v: float) -> str:
    return f"{'not resolved':>14}" if not math.isfinite(v) else f"{v:14.5g}"


def run(args) -> int:
    from ins_testbed.align.allan import allan_deviation, fit_noise_terms
    from ins_testbed.models.imu import load_imu
    from ins_testbed.models.scene import Site

    from ..experiment import Experiment, Simulation
    from ..progress import progress_bar

    spec = load_imu(args.imu)
    n_out = int(args.duration * args.rate)
    if n_out < 64:
        raise ValueError(
            f"--duration {args.duration:g} s gives {n_out} samples at {args.rate:g} Hz; "
            "at least 64 are needed for an Allan deviation"
        )
    # The parked vehicle in MuJoCo, undisturbed: the record is what the testbed's IMU delivers.
    exp = Experiment(
        site=Site(lat_deg=45.0, azimuth_deg=0.0),
        imu=args.imu,
        duration=args.duration,
        settle=5.0,
        timestep=PHYSICS_DT,
        imu_rate_hz=args.rate,
        seed=args.seed,
    )
    with progress_bar(exp.settle + exp.duration, f"simulating {spec.name}") as bar:
        rec = Simulation.of(exp).run(progress=bar)
    rec.w_b, rec.f_b = rec.rate, rec.specific_force
    units = _display_units()
    curves = {}
    for key, y, si in (("gyro", rec.w_b, spec.to_si()[0]), ("accel", rec.f_b, spec.to_si()[1])):
        taus, adev = allan_deviation(y / units[key]["si"], args.rate)
        curves[key] = (taus, adev, si)

    print(f"IMU {spec.name}: {spec.description}")
    print(
        f"static record {args.duration:g} s at {args.rate:g} Hz (physics step {PHYSICS_DT * 1e3:g} ms), "
        f"seed {args.seed}" + (f"; {int(rec.saturated.sum())} saturated samples" if rec.saturated.any() else "")
    )
    for key, (taus, adev, si) in curves.items():
        u = units[key]
        per_axis = fit_noise_terms(taus, adev, args.duration)
        pooled = fit_noise_terms(taus, np.sqrt(np.mean(adev**2, axis=1)), args.duration)
        rows = [  # label, configured, fitted getter, size of the datasheet unit
            (u["white"], si.white / u["si"], lambda f: f.white, u["white_size"]),
            (f"bias instability [{u['unit']}]", si.bias_instability / u["si"], lambda f: f.bias_instability, 1.0),
            (u["rrw"], si.rrw / u["si"], lambda f: f.rrw, u["rrw_size"]),
        ]
        print(f"\n{key:<6}{'term':<30}{'configured':>14}{'x':>14}{'y':>14}{'z':>14}{'xyz pooled':>14}  error")
        for label, cfg, get, size in rows:
            pool = get(pooled) / size
            cfg = cfg / size
            err = f"{(pool / cfg - 1) * 100:+6.1f}%" if cfg > 0 and math.isfinite(pool) else ""
            print(
                f"{'':<6}{label:<30}{cfg:14.5g}"
                + "".join(_cell(get(f) / size) for f in per_axis)
                + _cell(pool)
                + "  "
                + err
            )
    print("\n(not resolved: the term never carries half the Allan variance within a twentieth of the record)")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = "allan_" + re.sub(r"[^A-Za-z0-9_.-]+", "_", spec.name)
    png, csv = out / f"{stem}.png", out / f"{stem}.csv"
    _plot(png, spec, curves, units)
    _write_csv(csv, curves)
    print(f"wrote {png}\nwrote {csv}")
    return 0


def _write_csv(path: Path, curves) -> None:
    g_taus, g_adev, _ = curves["gyro"]
    _, a_adev, _ = curves["accel"]
    header = "tau_s,gyro_x_deg_h,gyro_y_deg_h,gyro_z_deg_h,accel_x_ug,accel_y_ug,accel_z_ug"
    np.savetxt(path, np.column_stack([g_taus, g_adev, a_adev]), delimiter=",", header=header, comments="", fmt="%.8g")


def _plot(path: Path, spec, curves, units) -> None:
    from matplotlib.figure import Figure

    from ins_testbed.models.units import FLICKER_FLOOR

    fig = Figure(figsize=(11, 4.6), layout="constrained")
    for ax, key in zip(fig.subplots(1, 2), ("gyro", "accel")):
        taus, adev, si = curves[key]
        u = units[key]
        for j, axis in enumerate("xyz"):
            ax.loglog(taus, adev[:, j], lw=1.2, label=f"{axis} (simulated)")
        ax.loglog(taus, si.adev(taus) / u["si"], "k--", lw=1, label="model (closed form)")
        white, b, k = si.white / u["si"], si.bias_instability / u["si"], si.rrw / u["si"]
        if white > 0:
            ax.loglog(
                taus,
                white / np.sqrt(taus),
                ":",
                color="tab:gray",
                label=f"{u['white'].split()[0]} {white / u['white_size']:.3g} {u['white'].split()[1][1:-1]}",
            )
        if b > 0:
            ax.axhline(
                FLICKER_FLOOR * b, ls="-.", color="tab:gray", lw=1, label=f"floor 0.664 B, B = {b:.3g} {u['unit']}"
            )
        if k > 0:
            ax.loglog(
                taus,
                k * np.sqrt(taus / 3.0),
                "--",
                color="tab:olive",
                lw=1,
                label=f"RRW {k / u['rrw_size']:.3g} {u['rrw'].split()[-1][1:-1]}",
            )
        lo = min(adev.min(), FLICKER_FLOOR * b if b > 0 else np.inf)
        ax.set_ylim(lo / 3, adev.max() * 3)
        ax.set_xlabel("averaging time tau, s")
        ax.set_ylabel(f"Allan deviation, {u['unit']}")
        ax.set_title("gyroscopes" if key == "gyro" else "accelerometers")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Allan deviation, static record: {spec.name} ({spec.description})", fontsize=10)
    fig.savefig(path, dpi=120)
