"""``ins-testbed align --method``: what ran and why is in the table and the JSON; a method the window cannot
take is one line and exit 2, before anything is simulated; the sway presets are listed."""

import subprocess
import sys
from pathlib import Path

import pytest

from ins_testbed.cli import main
from ins_testbed.envs.testbed.experiment import Experiment
from tests.helpers import strict_json as json

EXE = str(Path(sys.executable).with_name("ins-testbed"))


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--method", "wahba"], "invalid choice: 'wahba'"),
        (["--method", "i0", "--window", "shoe"], "method 'i0' integrates every increment of the window"),
        (["--log", "tests/data/sample_rates.csv", "--imu", "no-such-imu"], "no-such-imu"),
    ],
)
def test_a_method_the_window_cannot_take_is_one_line_and_exit_2(argv, needle):
    p = subprocess.run([EXE, "align", *argv], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    assert needle in p.stderr and p.stderr.count("\n") == 1 and "Traceback" not in p.stderr


def test_experiment_refuses_an_unknown_method():
    known = "auto, coarse, i0, i0-nolat, kf, smooth"
    with pytest.raises(ValueError, match=rf"^alignment method 'kalman' is not one of {known}$"):
        Experiment(method="kalman")
    assert Experiment().method == "coarse"  # the library's default: the montecarlo and the gym env stay static


def test_auto_on_a_calm_ideal_run_is_coarse_and_on_settling_a_sway_method(capsys):
    assert main(["align", "--duration", "5", "--settle", "2", "--json"]) == 0
    m = json.loads(capsys.readouterr().out)["method"]
    assert m["asked"] == "auto" and m["ran"] == "coarse" and m["reason"].startswith("auto: still window")
    assert m["attitude_epoch"] == "window mean" and m["latitude_source"] == "formula (4)"
    argv = ["align", "--scenario", "settling", "--imu", "navigation", "--duration", "40", "--settle", "10"]
    assert main([*argv, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    m = out["method"]
    assert m["ran"] in ("i0", "i0-nolat") and m["reason"].startswith("auto: swaying window")
    assert m["attitude_epoch"] == "window end" and m["attitude_epoch_s"] == pytest.approx(40.0)
    sigma = out["predicted_sigma"]["azimuth_arcsec"]  # the sway method's own 1-sigma (found 616", error -862")
    assert sigma > 0 and abs(out["error"]["azimuth_arcsec"]) < 3 * sigma
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert f"method {m['ran']} (asked auto): attitude at the window end (40 s)" in text


def test_the_sway_presets_are_listed(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    assert "rocking:" in out and "settling:" in out
    assert "body rocking 0.5-2 Hz" in out and "70 kg passenger shifting between seats rl and rr" in out


@pytest.mark.slow
def test_coarse_says_it_cannot_predict_its_azimuth_on_a_swaying_run_as_compare_does(capsys):
    """``align --method coarse`` withholds the still-base 1-sigma of latitude and azimuth (and the longitude it
    gives) where ``auto``'s still test finds the window swaying, in the JSON (null and a note) and the table
    (n/a and the reason); roll and pitch keep theirs, and a calm run keeps every number."""
    argv = ["align", "--method", "coarse", "--imu", "navigation", "--duration", "30", "--settle", "5"]
    argv += ["--timestep", "0.01", "--imu-rate", "100"]
    assert main([*argv, "--scenario", "rocking", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    sigma, note = out["predicted_sigma"], out["method"]["sigma_note"]
    assert note.startswith("window not still (static azimuth bias of the net rotation")
    for q in ("latitude", "azimuth", "longitude"):
        assert sigma[f"{q}_arcsec"] is None and sigma[f"{q}_arcsec_note"] == note
    assert sigma["roll_arcsec"] > 0 and sigma["pitch_arcsec"] > 0
    # the note is due: the still base's 1-sigma is some hundred arcsec, coarse errs degrees on the rocking base
    assert abs(out["error"]["azimuth_arcsec"]) > 3600.0
    assert main([*argv, "--scenario", "rocking"]) == 0
    text = capsys.readouterr().out
    assert f"1-sigma: {note}" in text
    rows = {line.split()[0]: line.split() for line in text.splitlines() if line.split()}
    assert rows["azimuth"][-1] == "n/a" and rows["latitude"][-1] == "n/a" and rows["roll"][-1] != "n/a"
    assert main([*argv, "--json"]) == 0  # calm: still, every 1-sigma printed
    calm = json.loads(capsys.readouterr().out)
    assert "sigma_note" not in calm["method"] and calm["predicted_sigma"]["azimuth_arcsec"] > 0
