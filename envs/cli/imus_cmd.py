"""``ins-testbed imus``: list the IMU presets with their key figures and datasheet sources."""

from __future__ import annotations

import argparse


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "imus",
        help="list the IMU presets (gyro bias, ARW, accelerometer bias, VRW, source)",
        description="List the IMU presets of models/imu/presets/ with their key figures in datasheet units "
        "(1-sigma): gyro turn-on bias and bias instability (deg/h), angle random walk (deg/rt-h), "
        "accelerometer turn-on bias and bias instability (ug), velocity random walk (ug/rt-Hz), "
        "and the datasheet each is taken from.  Any of the names, or a TOML file with the same "
        "fields, goes to --imu of the other commands.",
    )
    p.set_defaults(func=run)
    return p


def preset_lines() -> list[str]:
    """The table printed by ``ins-testbed imus``, one string per line."""
    from ins_testbed.models.imu import list_presets, load_imu

    head = f"{'name':<14} {'gyro bias':>10} {'gyro BI':>9} {'ARW':>8} {'acc bias':>9} {'acc BI':>7} {'VRW':>7}  source"
    units = f"{'':<14} {'deg/h':>10} {'deg/h':>9} {'deg/rt-h':>8} {'ug':>9} {'ug':>7} {'ug/rtHz':>7}"
    lines = [head, units]
    for name in list_presets():
        s = load_imu(name)
        g, a = s.gyro, s.accel
        lines.append(
            f"{name:<14} {g.bias_deg_h:>10.4g} {g.bias_instability_deg_h:>9.4g} {g.arw_deg_rth:>8.4g} "
            f"{a.bias_ug:>9.4g} {a.bias_instability_ug:>7.4g} {a.vrw_ug_rthz:>7.4g}  {s.source}"
        )
    return lines


def run(args) -> int:
    print("\n".join(preset_lines()))
    return 0
