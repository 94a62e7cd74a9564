"""A recorded-style test: a simulated parked car that rocks and settles into new tilts, with the navigation
IMU, written to the testbed's CSV log format, read back with ``align --log`` and aligned by every method on
windows of 60, 120 and 300 s (``--settle`` and ``--duration``).

The heading errors of ``i0`` and ``kf`` stay within 3 of their own predicted 1-sigma (the still-vehicle
bound: white noise and biases), which shrinks with the window; ``coarse`` withholds its still-base 1-sigma
on these swaying windows and is off by many times it.
The truth is the IMU's attitude at the epoch each method reports (window end, or the window's mean).
"""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from ins_testbed.cli import main
from ins_testbed.envs.testbed.experiment import Experiment, Simulation
from ins_testbed.models import frames
from ins_testbed.models.scene import Site
from ins_testbed.models.units import wrap_pi

DATA = Path(__file__).parents[2] / "data"
_spec = importlib.util.spec_from_file_location("make_samples", DATA / "make_samples.py")
ms = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ms)

SWAY = """description = "rocking and a passenger shifting on the bench"
[rocking]
[shift]
"""
WINDOWS = (60.0, 120.0, 300.0)
SKIP_S = 10.0


@pytest.fixture(scope="module")
def swaying_log(tmp_path_factory):
    """(path, record): 310 s of the rocking and settling car, written as a CSV log of increments."""
    tmp = tmp_path_factory.mktemp("log")
    (tmp / "sway.toml").write_text(SWAY)
    exp = Experiment(
        site=Site(lat_deg=50.0, lon_deg=30.0, azimuth_deg=37.0),
        imu="navigation",
        duration=SKIP_S + max(WINDOWS),
        settle=10.0,
        scenario=str(tmp / "sway.toml"),
        seed=4,
    )
    sim = Simulation.of(exp)
    rec = sim.run()
    assert len(sim.vehicle.disturbances[1].times) >= 15  # tilt steps through the window
    headers = {"rate_hz": 200, "lat_deg": 50.0, "lon_deg": 30.0}
    path = ms.write_csv(tmp / "sway.csv", rec.rate, rec.specific_force, rec.dt_out, increments=True, headers=headers)
    return str(path), rec


def _heading_truth(rec, out, duration):
    m = out["method"]
    if m["attitude_epoch"] == "window mean":
        sl = slice(int(round(SKIP_S / rec.dt_out)), int(round((SKIP_S + duration) / rec.dt_out)))
        dcm = frames.mean_dcm(frames.quat_to_dcm(rec.q_ns[sl]).sum(axis=0))
    else:
        dcm = frames.quat_to_dcm(rec.q_ns[int(round((SKIP_S + m["attitude_epoch_s"]) / rec.dt_out)) - 1])
    return float(frames.euler_from_dcm(dcm)[0])


@pytest.mark.slow
def test_log_windows_every_method(swaying_log, capsys):
    path, rec = swaying_log
    rows = {}
    for method in ("coarse", "i0", "i0-nolat", "kf", "auto"):
        for duration in WINDOWS:
            args = ["align", "--log", path, "--settle", f"{SKIP_S:g}", "--duration", f"{duration:g}"]
            assert main([*args, "--method", method, "--imu", "navigation", "--json"]) == 0
            out = json.loads(capsys.readouterr().out)
            assert out["method"]["asked"] == method and out["window"]["duration_s"] == duration
            err = float(wrap_pi(np.deg2rad(out["estimate"]["azimuth_deg"]) - _heading_truth(rec, out, duration)))
            lat_err = (out["estimate"]["latitude_deg"] - 50.0) * 3600
            rows[method, duration] = (out["method"]["ran"], np.rad2deg(err) * 3600, lat_err, out["predicted_sigma"])
    with capsys.disabled():
        print("\nmethod    window  ran       azimuth error (1-sigma)   latitude error (1-sigma), arcsec")
        for (method, duration), (ran, err, lat_err, sig) in rows.items():
            az, lat = (_sigma_text(sig[f"{q}_arcsec"]) for q in ("azimuth", "latitude"))  # withheld: n/a
            print(f"{method:9s} {duration:5.0f} s  {ran:9s} {err:10.1f} ({az})  {lat_err:10.1f} ({lat})")
    for method in ("i0", "kf"):
        sig = [rows[method, d][3]["azimuth_arcsec"] for d in WINDOWS]
        err = [abs(rows[method, d][1]) for d in WINDOWS]
        assert sig[0] > sig[1] > sig[2] and err[0] > err[1] > err[2], method  # both shrink with the window
        assert all(e < 3 * s for e, s in zip(err, sig)), method  # within the still-vehicle bound
    for d in WINDOWS:
        _, err, _, sig = rows["coarse", d]
        # the static method withholds its still-base 1-sigma on this swaying window, and is far off: 10 times
        # i0's 1-sigma, which on a still base is about twice the one coarse withheld (20 times that, as before)
        assert sig["azimuth_arcsec"] is None and "window not still" in sig["azimuth_arcsec_note"]
        assert abs(err) > 10 * rows["i0", d][3]["azimuth_arcsec"]
        assert rows["auto", d][0] in ("i0", "i0-nolat", "kf")  # auto sees the sway
        assert abs(rows["auto", d][1]) < 3 * rows["auto", d][3]["azimuth_arcsec"]
    for d in WINDOWS[1:]:  # i0-nolat's latitude, its hemisphere settled
        _, _, lat_err, sig = rows["i0-nolat", d]
        assert abs(lat_err) < 3 * sig["latitude_arcsec"]


def _sigma_text(v) -> str:
    """A 1-sigma (arcsec) for the printed table; ``n/a`` where the method withheld it (JSON null)."""
    return "   n/a" if v is None else f"{v:6.1f}"
