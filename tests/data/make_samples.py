"""Write the sample IMU logs of ``tests/data/``: one of each format that ``ins-testbed align --log`` reads.

    python tests/data/make_samples.py [OUTDIR]        # default: the folder of this script

Each sample is a synthetic IMU at rest on the WGS-84 Earth: ``f_b = dcm_nb.T @ (0, 0, g)`` with
normal gravity and ``w_b = dcm_nb.T @ earth_rate_n(lat)``, plus white noise of a fixed seed.

* ``sample_rates.csv``: mean rates in deg/h and g, with ``t``; IMU frame at azimuth 37 deg, pitch
  1.5 deg, roll -2 deg (:mod:`models.frames` convention), recorded in the header.
* ``sample_increments.csv``: angle and velocity increments in rad and m/s, no ``t``, rate from the
  header; same attitude.
* ``sample.imu``: PSINS text format, integer counts in the RFU body frame, PSINS attitude
  pitch 1.5 deg, roll -2 deg, yaw -37 deg (forward axis heading 37 deg clockwise from north).

All three are at latitude 50 deg, longitude 30 deg, height 120 m, 300 samples at 100 Hz.  The writers
here are the ones the tests use to build logs in a temporary folder; they convert units on their own
(not through :mod:`align.logs`), so a reader mistake cannot cancel out.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from ins_testbed.models.earth import earth_rate_n, normal_gravity
from ins_testbed.models.frames import dcm_from_euler, rot_x, rot_y, rot_z

LAT_DEG, LON_DEG, HEIGHT_M = 50.0, 30.0, 120.0
AZIMUTH_DEG, PITCH_DEG, ROLL_DEG = 37.0, 1.5, -2.0  # CSV samples, models.frames convention
PSINS_ATT_DEG = (1.5, -2.0, -37.0)  # sample.imu: PSINS pitch, roll, yaw
RATE_HZ, SAMPLES, SEED = 100.0, 300, 2024
GYRO_NOISE = math.radians(0.01) / 3600.0  # per-sample white noise, rad/s (0.01 deg/h)
ACCEL_NOISE = 1e-5  # per-sample white noise, m/s^2 (about 1 ug)
GYRO_SF_ARCSEC, ACCEL_SF_UGS = 0.001, 1.0  # PSINS scale factors of sample.imu
PSINS_G0 = 9.7803267714  # PSINS glv.g0, the g its files record

DEG = math.pi / 180.0
UNIT_SI = {
    "rad/s": 1.0,
    "deg/s": DEG,
    "deg/h": DEG / 3600.0,
    "m/s^2": 1.0,
    "g": 9.80665,
    "rad": 1.0,
    "deg": DEG,
    "m/s": 1.0,
}


def psins_cnb(pitch, roll, yaw):
    """PSINS a2mat: body (RFU) to ENU DCM ``Rz(yaw) Rx(pitch) Ry(roll)``, angles in rad."""
    return rot_z(yaw) @ rot_x(pitch) @ rot_y(roll)


def rest_imu(dcm_nb, lat_rad, n, rng=None, gyro_noise=0.0, accel_noise=0.0):
    """Samples of an IMU at rest: ``(w_b, f_b)``, shapes (n, 3), rad/s and m/s^2, body frame of ``dcm_nb``."""
    w = np.asarray(dcm_nb).T @ earth_rate_n(lat_rad)
    f = np.asarray(dcm_nb).T @ np.array([0.0, 0.0, normal_gravity(lat_rad)])
    w_b, f_b = np.tile(w, (n, 1)), np.tile(f, (n, 1))
    if rng is not None:
        w_b = w_b + gyro_noise * rng.standard_normal((n, 3))
        f_b = f_b + accel_noise * rng.standard_normal((n, 3))
    return w_b, f_b


def write_csv(
    path,
    w_b,
    f_b,
    dt,
    *,
    increments=False,
    with_t=True,
    gyro_units=None,
    accel_units=None,
    headers=None,
    comments=(),
    units_in_header=True,
    t0=0.0,
):
    """Write a CSV log of rates (``wx..fz``) or increments (``dthx..dvz``) over intervals ``dt`` s.

    ``headers`` (dict) are written as ``# key: value`` lines; the units are written as headers too
    unless ``units_in_header`` is False.  Returns the path.
    """
    gyro_units = gyro_units or ("rad" if increments else "rad/s")
    accel_units = accel_units or ("m/s" if increments else "m/s^2")
    n = len(w_b)
    dts = np.broadcast_to(np.asarray(dt, dtype=float), (n,))
    scale = dts[:, None] if increments else 1.0
    gyro = np.asarray(w_b) * scale / UNIT_SI[gyro_units]
    accel = np.asarray(f_b) * scale / UNIT_SI[accel_units]
    lines = [f"# {c}" for c in comments]
    hdr = dict(headers or {})
    if units_in_header:
        hdr = {"gyro_units": gyro_units, "accel_units": accel_units} | hdr
    lines += [f"# {k}: {v}" for k, v in hdr.items()]
    names = ["dthx", "dthy", "dthz", "dvx", "dvy", "dvz"] if increments else ["wx", "wy", "wz", "fx", "fy", "fz"]
    lines.append(",".join((["t"] if with_t else []) + names))
    t = t0 + np.cumsum(dts)
    for k in range(n):
        vals = [f"{v:.10g}" for v in (*gyro[k], *accel[k])]
        lines.append(",".join(([f"{t[k]:.6f}"] if with_t else []) + vals))
    Path(path).write_text("\n".join(lines) + "\n")
    return path


def psins_counts(increments, scale):
    """PSINS imufile quantisation: counts = diff(fix(cumsum(increments / scale))), so the error of any
    running sum stays below one count."""
    return np.diff(
        np.vstack([np.zeros((1, increments.shape[1])), np.trunc(np.cumsum(increments / scale, axis=0))]), axis=0
    ).astype(np.int64)


def write_psins(
    path,
    w_b,
    f_b,
    ts,
    *,
    att_deg=(0.0, 0.0, 0.0),
    vel=(0.0, 0.0, 0.0),
    pos=(LAT_DEG, LON_DEG, HEIGHT_M),
    t0=0.0,
    g=PSINS_G0,
    gyro_sf=GYRO_SF_ARCSEC,
    accel_sf=ACCEL_SF_UGS,
    offsets_s=None,
    info="synthetic rest record, tests/data/make_samples.py",
):
    """Write a PSINS text ``.imu`` file the way PSINS ``imufile.m`` does.

    ``w_b, f_b`` (n, 3) are mean rates (rad/s, m/s^2) in the RFU body frame over the sample intervals;
    ``ts`` the nominal interval, s; ``offsets_s`` (n,), optional, the offsets of the actual sample
    times from ``t0 + k ts``, written as the 7th (dither, microseconds) column.  Returns the path.
    """
    n = len(w_b)
    t_nominal = t0 + ts * np.arange(1, n + 1)
    t = t_nominal if offsets_s is None else t_nominal + np.asarray(offsets_s)
    intervals = np.diff(t, prepend=t0)
    arcsec = DEG / 3600.0
    g_counts = psins_counts(np.asarray(w_b) * intervals[:, None], gyro_sf * arcsec)
    g = float(f"{g:f}")  # the g the file records is what a reader scales by
    a_counts = psins_counts(np.asarray(f_b) * intervals[:, None], accel_sf * 1e-6 * g)
    cols = np.hstack([g_counts, a_counts])
    pad = ""
    if offsets_s is not None:
        dither = np.diff(np.concatenate([[0], np.round(np.asarray(offsets_s) * 1e6)])).astype(np.int64)
        cols = np.hstack([cols, dither[:, None]])
        pad = " 0"
    sf = [gyro_sf] * 3 if np.isscalar(gyro_sf) else list(gyro_sf)
    af = [accel_sf] * 3 if np.isscalar(accel_sf) else list(accel_sf)
    lines = [
        "% PSINS-format SIMU log file. (DO NOT MODIFY!)",
        f"% {info}",
        "% 1st line of the data header includes(maybe inaccurate):",
        "%   [pitch0(deg), roll0(deg), yaw0(deg), VE0(m/s), VN0(m/s), VU0(m/s)].",
        "% 2nd line of the data includes:",
        "%   [latitude0(deg), longitude0(deg), height0(m), t0(s), sampling-interval(ms), g(m/s^2)].",
        "% 3rd line of the data header includes:",
        "%   [gf_x, gf_y, gf_z, af_x, af_y, af_z]",
        "%   where gf_* is gyro scale factor in arcsec, af_* is acc scale factor in ug*s.",
        "% SIMU data columns include:",
        "%   [g_x, g_y, g_z, a_x, a_y, a_z, dt]",
        "%   where dt, if exists, is sampling time dither in microseconds.",
        '%   Conventionally, SIMU is mounted on vehicle with "x-Right,y-Forward,z-Up" orientations.',
        "",
        "{:f} {:f} {:f} {:f} {:f} {:f}".format(*att_deg, *vel) + pad,
        "{:.8f} {:.8f} {:.3f} {:.8f} {:.8f} {:f}".format(*pos, t0, ts * 1000.0, g) + pad,
        "{:f} {:f} {:f} {:.3f} {:.3f} {:.3f}".format(*sf, *af) + pad,
        "",
    ]
    lines += [" ".join(str(int(v)) for v in row) for row in cols]
    Path(path).write_text("\n".join(lines) + "\n")
    return path


def main(outdir=None) -> list[Path]:
    """Write the three samples into ``outdir`` (default: this folder); return their paths."""
    out = Path(outdir) if outdir is not None else Path(__file__).resolve().parent
    out.mkdir(parents=True, exist_ok=True)
    lat = math.radians(LAT_DEG)
    dt = 1.0 / RATE_HZ
    truth = (
        f"synthetic IMU at rest, WGS-84, latitude {LAT_DEG:g} deg, azimuth {AZIMUTH_DEG:g} deg, "
        f"pitch {PITCH_DEG:g} deg, roll {ROLL_DEG:g} deg; white noise 0.01 deg/h and 1e-5 m/s^2 per sample"
    )
    site = {
        "lat_deg": LAT_DEG,
        "lon_deg": LON_DEG,
        "height_m": HEIGHT_M,
        "azimuth_deg": AZIMUTH_DEG,
        "pitch_deg": PITCH_DEG,
        "roll_deg": ROLL_DEG,
    }
    dcm = dcm_from_euler(math.radians(AZIMUTH_DEG), math.radians(PITCH_DEG), math.radians(ROLL_DEG))
    rng = np.random.default_rng(SEED)
    w_b, f_b = rest_imu(dcm, lat, SAMPLES, rng, GYRO_NOISE, ACCEL_NOISE)
    paths = [
        write_csv(
            out / "sample_rates.csv",
            w_b,
            f_b,
            dt,
            gyro_units="deg/h",
            accel_units="g",
            headers={"rate_hz": f"{RATE_HZ:g}"} | site,
            comments=(
                "ins-testbed IMU log, CSV rates (format: align/logs/csv_log.py)",
                truth,
                "written by tests/data/make_samples.py",
            ),
        ),
        write_csv(
            out / "sample_increments.csv",
            w_b,
            f_b,
            dt,
            increments=True,
            with_t=False,
            headers={"rate_hz": f"{RATE_HZ:g}"} | site,
            comments=(
                "ins-testbed IMU log, CSV increments (format: align/logs/csv_log.py)",
                truth,
                "written by tests/data/make_samples.py",
            ),
        ),
    ]
    cnb = psins_cnb(*np.radians(PSINS_ATT_DEG))
    w_b, f_b = rest_imu(cnb, lat, SAMPLES, rng, GYRO_NOISE, ACCEL_NOISE)
    paths.append(
        write_psins(
            out / "sample.imu",
            w_b,
            f_b,
            dt,
            att_deg=PSINS_ATT_DEG,
            info="synthetic rest record (RFU, PSINS att 1.5 -2 -37 deg), tests/data/make_samples.py",
        )
    )
    return [Path(p) for p in paths]


if __name__ == "__main__":
    for p in main(sys.argv[1] if len(sys.argv) > 1 else None):
        print(p)
