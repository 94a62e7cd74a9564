"""``ins-testbed record``: the folder it writes in every format, read back by ``align --log DIR`` to the estimate
the simulation gave; the truth and events beside it; the files read by parsers written here from the formats'
specifications; bad input refused in one line with nothing written."""

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ins_testbed.align.logs import writers
from ins_testbed.cli import main
from ins_testbed.cli.record_cmd import FORMATS, write_record
from ins_testbed.envs.testbed.experiment_spec import Experiment
from ins_testbed.envs.testbed.export import export_run
from ins_testbed.models import frames
from ins_testbed.models.imu import load_imu
from ins_testbed.models.imu.kalibr import read_kalibr
from ins_testbed.models.units import ARCSEC, ARCSEC_PER_RAD, G_N

SCENARIO = """\
description = "one door slam in a short run"
[[slam]]
time_s = 2.0
where = "door_fl"
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A 4 s run after 1 s of settling of the tactical MEMS IMU (it quantises), a door slam at 2 s."""
    scenario = tmp_path_factory.mktemp("scenario") / "slam.toml"
    scenario.write_text(SCENARIO)
    exp = Experiment(imu="tactical-mems", duration=4.0, settle=1.0, seed=7, scenario=str(scenario))
    return export_run(exp)


@pytest.fixture(scope="module")
def folders(run, tmp_path_factory):
    """{format: the folder record writes for ``run``}; rosbag2 only where the rosbags package is installed."""
    base = tmp_path_factory.mktemp("records")
    out = {}
    for fmt in FORMATS:
        if fmt == "rosbag2":
            try:
                import rosbags  # noqa: F401
            except ImportError:
                continue
        out[fmt] = base / fmt
        write_record(out[fmt], run, fmt, f"ins-testbed record --format {fmt}")
    return out


def _align_log(folder, capsys) -> dict:
    assert main(["align", "--log", str(folder), "--method", "coarse", "--json"]) == 0
    return json.loads(capsys.readouterr().out)["estimate"]


def _dcm(est: dict):
    return frames.dcm_from_euler(*(math.radians(est[f"{k}_deg"]) for k in ("azimuth", "pitch", "roll")))


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_align_log_of_the_folder_gives_the_simulations_estimate(fmt, run, folders, capsys):
    """Every format holds the stream to float64 precision (17 digits in text; PSINS in counts of the IMU's own
    LSB, which the stream already is a whole number of; a bag in binary doubles): the estimate read back differs
    from the simulation's only by the order of the sums, 1e-15 relative, far inside 1e-6 arcsec.  The PSINS
    file is in RFU axes: its attitude is compared as the rotation of the IMU's own axes."""
    if fmt not in folders:
        pytest.skip("rosbags is not installed")
    sim = run.result["estimate"]
    got = _align_log(folders[fmt], capsys)
    assert abs(got["latitude_deg"] - sim["latitude_deg"]) * 3600 < 1e-6
    dcm = _dcm(got) @ writers.FLU_TO_RFU if fmt == "psins" else _dcm(got)
    angle = np.linalg.norm(dcm - _dcm(sim)) / math.sqrt(2)  # small rotation angle between the two, rad
    assert angle * ARCSEC_PER_RAD < 1e-6, fmt


def test_the_folder_says_what_it_holds(run, folders):
    for fmt, folder in folders.items():
        meta = json.loads((folder / "record.json").read_text())
        assert meta["format"] == fmt and (folder / meta["imu"]).exists()
        assert meta["truth"] == "truth.csv" and meta["events"] == "events.csv"
        assert (meta["lat_deg"], meta["lon_deg"], meta["rate_hz"]) == (50.0, 30.0, 200.0)
        assert meta["axes"] == ("rfu" if fmt == "psins" else "flu") and meta["command"].startswith("ins-testbed")
        assert not [p.name for p in folder.parent.iterdir() if p.name.startswith(".")]  # no temporary left


def test_truth_and_events_are_the_simulations(run, folders):
    folder = folders["csv"]
    rows = list(csv.reader(line for line in (folder / "truth.csv").open() if not line.startswith("#")))
    head, body = rows[0], np.array(rows[1:])
    assert tuple(head) == writers.TRUTH_COLUMNS and len(body) == len(run.record) == 800
    col = {name: body[:, i] for i, name in enumerate(head)}
    np.testing.assert_allclose(col["t_s"].astype(float), run.record.t, atol=1e-9)
    q = np.column_stack([col[f"q_nb_{c}"].astype(float) for c in "wxyz"])
    np.testing.assert_allclose(q, run.record.q_nb, atol=1e-11)
    az, pitch, roll = frames.euler_from_dcm(frames.quat_to_dcm(run.record.q_nb))
    np.testing.assert_allclose(col["azimuth_deg"].astype(float), np.degrees(az), rtol=1e-11)
    assert abs(float(col["azimuth_deg"][0]) - 37.0) < 0.01  # the vehicle's heading
    # the slam at 2 s disturbs the vehicle: the labels say so after it, and it was still before
    t = col["t_s"].astype(float)
    disturbed, still = col["disturbed"].astype(int), col["still"].astype(int)
    assert disturbed[(t > 2.0) & (t < 2.025)].all() and not disturbed[t < 2.0].any()  # the slam lasts 30 ms
    assert still[t < 2.0].all() and not still[(t > 2.0) & (t < 2.5)].all()
    events = list(csv.DictReader((folder / "events.csv").open()))
    assert [e["event"] for e in events] == [text for _, _, text in run.events] and "slam" in events[0]["event"]
    assert float(events[0]["start_s"]) == 2.0


def test_euroc_files_read_by_their_specification(run, folders):
    """The ASL layout: a '#timestamp [ns],w_RS_S_x [rad s^-1],...' header, integer ns, rad/s and m/s^2."""
    if "euroc" not in folders:
        pytest.skip("no EuRoC folder")
    imu = folders["euroc"] / "mav0" / "imu0" / "data.csv"
    assert imu.read_text().splitlines()[0] == writers.EUROC_IMU_HEADER
    ns = np.loadtxt(imu, delimiter=",", comments="#", usecols=0, dtype=np.int64)
    data = np.loadtxt(imu, delimiter=",", comments="#")
    assert np.all(np.diff(ns) == 5_000_000) and ns[0] == 1_005_000_000
    np.testing.assert_array_equal(data[:, 1:4], run.w_b)  # 17 digits: the same doubles
    np.testing.assert_array_equal(data[:, 4:7], run.f_b)
    gt = np.loadtxt(folders["euroc"] / "mav0/state_groundtruth_estimate0/data.csv", delimiter=",", comments="#")
    np.testing.assert_allclose(gt[:, 4:8], run.record.q_ns, atol=1e-11)
    np.testing.assert_allclose(gt[0, 1:4], [0.0, 0.0, 0.6], atol=2e-3)  # the lever arm, parked
    # sensor.yaml gives the IMU's noise back to imus --from-kalibr (tactical MEMS: 0.09 deg/rt-h by hand)
    k = read_kalibr(folders["euroc"] / "mav0" / "imu0" / "sensor.yaml")
    assert k.update_rate == 200.0
    assert k.gyroscope_noise_density == pytest.approx(run.spec.gyro.arw_deg_rth * math.pi / 180 / 60, rel=1e-14)
    assert k.accelerometer_noise_density == pytest.approx(run.spec.accel.vrw_ug_rthz * 9.80665e-6, rel=1e-14)


def test_psins_counts_are_the_imus_own_and_in_rfu(run, folders):
    """Read as PSINS's imufile.m does: the counts times the scale factors are the increments, RFU axes."""
    lines = [ln for ln in (folders["psins"] / "imu.imu").read_text().splitlines() if not ln.startswith("%")]
    header = np.array([[float(x) for x in ln.split()] for ln in lines[:3]])
    counts = np.array([[int(x) for x in ln.split()] for ln in lines[3:]])
    spec = load_imu("tactical-mems")
    assert header[2, 0] * ARCSEC == pytest.approx(spec.gyro.quant_rad, rel=1e-15)
    assert header[2, 3] * 1e-6 * header[1, 5] == pytest.approx(spec.accel.quant_m_s, rel=1e-15)
    assert header[1, 4] == pytest.approx(5.0, rel=1e-12) and header[1, 0] == 50.0 and header[1, 5] == G_N
    dtheta = counts[:, :3] * header[2, 0] * ARCSEC
    flu = np.column_stack([dtheta[:, 1], -dtheta[:, 0], dtheta[:, 2]])  # x_rfu = -y_flu, y_rfu = x_flu
    np.testing.assert_allclose(flu, run.record.dtheta, rtol=0, atol=1e-18)


def test_psins_counts_carry_their_rounding():
    """Without the IMU's LSBs, the counts carry the residual: the running sum stays within half a count."""
    n, dt = 2000, 0.005
    w = np.tile([1.234567e-5, -2.5e-6, 5.6e-5], (n, 1))
    counts = writers._carried_counts(w * dt / (1e-8 * ARCSEC))
    assert np.all(np.abs(np.cumsum(counts, axis=0) - np.cumsum(w * dt / (1e-8 * ARCSEC), axis=0)) <= 0.5 + 1e-6)


def test_record_on_the_command_line_and_a_second_run_replaces_the_first(tmp_path, capsys):
    out = tmp_path / "rec"
    argv = ["record", "--out", str(out), "--format", "csv", "--duration", "1", "--settle", "0.5", "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["record"]["imu"] == "imu.csv" and set(first["estimate"]) >= {"latitude_deg", "azimuth_deg"}
    assert main([*argv[:4], "psins", *argv[5:]]) == 0
    sim = json.loads(capsys.readouterr().out)["estimate"]
    got = _align_log(out, capsys)
    # the ideal IMU does not quantise: counts of 1e-8 arcsec (4.8e-14 rad) and 1e-6 ug*s with the residual carried,
    # so the 1 s mean rate is off by at most 2.4e-14 rad/s, the azimuth by that over the Earth rate's horizontal
    # 4.7e-5 rad/s at 50 deg, 5e-10 rad = 1.1e-4 arcsec (the tilt much less)
    dcm = _dcm(got) @ writers.FLU_TO_RFU
    assert np.linalg.norm(dcm - _dcm(sim)) / math.sqrt(2) * ARCSEC_PER_RAD < 1.1e-4
    assert abs(got["latitude_deg"] - sim["latitude_deg"]) * 3600 < 1.1e-4
    assert sorted(p.name for p in out.iterdir()) == ["events.csv", "imu.imu", "record.json", "truth.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rec"]


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--format", "hdf5"], "argument --format: invalid choice: 'hdf5'"),
        (["--format", "csv", "--duration", "0"], "'0' must be > 0"),
        (["--format", "csv", "--imu", "nonesuch"], "unknown IMU 'nonesuch'"),
        (["--format", "csv", "--scenario", "nonesuch"], "unknown scenario 'nonesuch'"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(extra, needle, tmp_path, capsys):
    out = tmp_path / "rec"
    try:
        code = main(["record", "--out", str(out), *extra, "--duration" if "--duration" not in extra else "--seed", "1"])
    except SystemExit as stop:
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err
    assert list(tmp_path.iterdir()) == []


def test_a_folder_of_other_files_is_not_replaced(tmp_path, capsys):
    (tmp_path / "mine.txt").write_text("keep")
    assert main(["record", "--out", str(tmp_path), "--format", "csv", "--duration", "1"]) == 2
    assert "holds other files (no record.json)" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]


def test_the_writers_refuse_what_no_reader_could_read(tmp_path):
    t = np.array([0.005, 0.010, 0.020])
    w = f = np.zeros((3, 3))
    with pytest.raises(ValueError, match="evenly spaced"):
        writers.write_psins(tmp_path / "x.imu", t, w, f, 50.0, 30.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        writers.write_csv(tmp_path / "x.csv", t[::-1], w, f)
    with pytest.raises(ValueError, match="finite"):
        writers.write_csv(tmp_path / "x.csv", t, np.full((3, 3), np.nan), f)
    assert list(Path(tmp_path).iterdir()) == []


def test_with_a_mount_the_imu_frames_estimate_is_the_one_the_folder_gives_back(tmp_path, capsys):
    """The simulation's estimate is of the chassis; a rotated IMU's stream aligns to the IMU frame, printed too."""
    out = tmp_path / "rec"
    argv = ["record", "--out", str(out), "--format", "csv", "--duration", "1", "--settle", "0.5"]
    assert main([*argv, "--mount", "1", "2", "30", "--imu", "navigation", "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    got = _align_log(out, capsys)
    assert abs(got["latitude_deg"] - printed["estimate"]["latitude_deg"]) * 3600 < 1e-6
    angle = np.linalg.norm(_dcm(got) - _dcm(printed["estimate_imu"])) / math.sqrt(2)
    assert angle * ARCSEC_PER_RAD < 1e-6
    chassis = abs((printed["estimate"]["azimuth_deg"] - got["azimuth_deg"] + 180.0) % 360.0 - 180.0)
    assert chassis == pytest.approx(30.0, abs=0.5)  # the mount's yaw, not a difference of the stream
    assert main([*argv, "--mount", "1", "2", "30"]) == 0
    assert "its IMU frame (--mount), which align --log DIR gives back: azimuth" in capsys.readouterr().out


def test_the_folder_holds_the_imus_error_spec(run, folders, tmp_path):
    """``imu.toml`` is the recorded IMU's spec, read back to the same numbers; the ideal IMU writes none."""
    for folder in folders.values():
        meta = json.loads((folder / "record.json").read_text())
        assert meta["imu_spec"] == "imu.toml"
        assert load_imu(folder / "imu.toml") == load_imu("tactical-mems")
    ideal = export_run(Experiment(duration=1.0, settle=0.5, seed=1))
    write_record(tmp_path / "ideal", ideal, "csv", "ins-testbed record --format csv")
    assert json.loads((tmp_path / "ideal" / "record.json").read_text())["imu_spec"] is None
    assert not (tmp_path / "ideal" / "imu.toml").exists()


def test_align_log_of_a_record_takes_its_imu_spec(folders, capsys):
    """Without ``--imu`` the record's own spec gives the 1-sigma (said on stderr); the same as ``--imu`` naming it,
    and ``--imu`` given wins."""
    folder = str(folders["csv"])
    assert main(["align", "--log", folder, "--method", "coarse", "--json"]) == 0
    captured = capsys.readouterr()
    assert "--imu not given: the error spec the record holds" in captured.err and "imu.toml" in captured.err
    recorded = json.loads(captured.out)["predicted_sigma"]
    assert recorded is not None and recorded["azimuth_arcsec"] > 0
    assert main(["align", "--log", folder, "--method", "coarse", "--json", "--imu", "tactical-mems"]) == 0
    assert json.loads(capsys.readouterr().out)["predicted_sigma"] == recorded
    assert main(["align", "--log", folder, "--method", "coarse", "--json", "--imu", "consumer-mems"]) == 0
    assert json.loads(capsys.readouterr().out)["predicted_sigma"]["azimuth_arcsec"] > recorded["azimuth_arcsec"]


@pytest.mark.parametrize(
    "spec, needle",
    [("../x.toml", "must be null or the name of a file inside the folder"), ("gone.toml", "no such file")],
)
def test_a_bad_imu_spec_in_record_json_is_refused(folders, spec, needle, tmp_path, capsys):
    import shutil

    folder = tmp_path / "rec"
    shutil.copytree(folders["csv"], folder)
    meta = json.loads((folder / "record.json").read_text())
    (folder / "record.json").write_text(json.dumps({**meta, "imu_spec": spec}))
    assert main(["align", "--log", str(folder)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and "imu_spec" in err
