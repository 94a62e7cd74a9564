"""Monte Carlo in the MuJoCo scene against the first-order error models of align/.

200 seeded runs per preset (navigation and tactical FOG) at random latitudes, azimuths and slopes:
each error's spread must match the model's 1-sigma within 15% (latitude, azimuth, roll, pitch, and
longitude through formula (11)), both pooled (sample std against the RMS predicted sigma) and run
by run (the std of error / predicted sigma against 1).  The relative standard error of a
200-sample standard deviation of normal errors is 5%, so 15% is a 3-sigma band for the run-by-run
check; the pooled std of longitude mixes runs whose sigma differs tenfold (sec^2 of latitude), so
its own sampling error is wider and it gets 20%.  A white-noise-only IMU rides on the same runs for the
closed form of the azimuth's white-noise bound.
"""

import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from ins_testbed.cli import main
from ins_testbed.models import earth
from ins_testbed.models.imu import load_imu
from ins_testbed.studies.montecarlo import MonteCarlo, grade_comparison, run_monte_carlo, statistics
from tests.helpers import strict_json


@pytest.mark.slow
def test_error_statistics_match_the_error_models(tmp_path):
    """Both presets on the same 200 runs (simulated once: the tests of each preset alone, with the same seed,
    had the same runs, and ``also_imus`` gives each preset's results to the bit).  A third IMU on the same
    runs, the navigation grade with every error but white noise off, checks the closed form of the
    azimuth's white-noise bound, ``N / (Omega cos(lat) sqrt(T))``, run by run: the azimuth errors over
    each run's bound have a standard deviation of 1."""
    white = tmp_path / "white.toml"
    white.write_text(_toml(_white_noise_only(load_imu("navigation"))))
    mc = MonteCarlo(imu="navigation", runs=200, seed=11)
    results = run_monte_carlo(mc, jobs=2, also_imus=("tactical-fog", str(white)))
    for imu, runs in (("navigation", results), ("tactical-fog", [r["others"][0] for r in results])):
        for key, s in statistics(runs).items():
            # coarse withholds its 1-sigma where auto's still test finds the window swaying: on these calm runs
            # the tactical FOG's test judges 1 of the 200 so (8.5 deg latitude); the spread is then over the 199
            withheld = re.search(r"withheld in (\d+) of", s.get("normalized_std_note", ""))
            assert withheld is None or int(withheld.group(1)) <= 2, (imu, key, s)
            assert s["normalized_std"] == pytest.approx(1.0, rel=0.15), (imu, key, s)
            rel = 0.2 if key == "longitude_arcsec" else 0.15
            assert s["std"] == pytest.approx(s["predicted_sigma"], rel=rel), (imu, key, s)
    n = load_imu("navigation").gyro.arw_deg_rth * math.radians(1) / 60.0  # deg/sqrt(h) -> rad/sqrt(s)
    lat = np.radians([r["truth"]["latitude_deg"] for r in results])
    bound = np.degrees(n / (earth.OMEGA_IE * np.cos(lat) * math.sqrt(mc.duration))) * 3600  # arcsec
    white_runs = [r["others"][1] for r in results]
    az = np.array([r["error"]["azimuth_arcsec"] for r in white_runs])
    assert np.std(az / bound, ddof=1) == pytest.approx(1.0, rel=0.15)
    # The error model's own 1-sigma is the closed form, run by run, whatever the latitude and the tilt (within
    # 1 %, found 0.6 %: the alignment method gives its first-order sigma at the geometry it has, and the
    # accelerometers' noise has a small share).
    predicted = np.array([r["predicted_sigma"]["azimuth_arcsec"] for r in white_runs])
    np.testing.assert_allclose(predicted, bound, rtol=1e-2)


def test_further_imus_on_a_monte_carlos_runs_give_their_own_monte_carlos():
    """``also_imus``: each run's ``others`` are the results of each IMU's own Monte Carlo, to the bit (the
    JSON objects compared as text), on a busy scenario; refused as a single string."""
    kw = {"runs": 2, "duration": 40.0, "settle": 5.0, "scenario": "busy", "timestep": 5e-3, "seed": 3}
    imus = ("navigation", "tactical-fog", "ideal", str(Path(__file__).parents[2] / "data" / "tiny_range_imu.toml"))
    shared = run_monte_carlo(MonteCarlo(imu=imus[0], **kw), also_imus=imus[1:])
    assert all(len(r["others"]) == len(imus) - 1 for r in shared)
    for j, imu in enumerate(imus):
        got = [{k: v for k, v in r.items() if k != "others"} if j == 0 else r["others"][j - 1] for r in shared]
        alone = run_monte_carlo(MonteCarlo(imu=imu, **kw))
        assert json.dumps(got, sort_keys=True) == json.dumps(alone, sort_keys=True), imu
    assert shared[0]["error"] != shared[0]["others"][0]["error"]
    with pytest.raises(ValueError, match="sequence of IMU names"):
        run_monte_carlo(MonteCarlo(imu="navigation", **kw), also_imus="tactical-fog")


def _white_noise_only(spec):
    """``spec`` with biases, bias instability, random walks, scale factors, misalignments, g-sensitivity
    and quantisation off: white noise (ARW and VRW) only."""
    zero = {
        "bias_instability_deg_h": 0.0,
        "bias_deg_h": 0.0,
        "rrw_deg_h_rth": 0.0,
        "scale_ppm": 0.0,
        "misalign_arcsec": 0.0,
        "g_sens_deg_h_per_g": 0.0,
        "quant_rad": 0.0,
    }
    gyro = dataclasses.replace(spec.gyro, **zero)
    accel = dataclasses.replace(
        spec.accel,
        bias_ug=0.0,
        bias_instability_ug=0.0,
        rrw_ug_rts=0.0,
        scale_ppm=0.0,
        misalign_arcsec=0.0,
        quant_m_s=0.0,
    )
    return dataclasses.replace(spec, name="white", gyro=gyro, accel=accel)


def _toml(spec) -> str:
    lines = [f'name = "{spec.name}"', 'description = "white noise only"', 'source = "test"']
    for table in ("gyro", "accel"):
        lines.append(f"[{table}]")
        for f in dataclasses.fields(getattr(spec, table)):
            v = getattr(getattr(spec, table), f.name)
            lines.append(f"{f.name} = {float(v)!r}")
    return "\n".join(lines) + "\n"


def test_bit_identical_whatever_the_jobs():
    mc = MonteCarlo(imu="tactical-mems", runs=4, duration=5.0, settle=1.0, seed=3)
    a = run_monte_carlo(mc, jobs=1)
    b = run_monte_carlo(mc, jobs=2)
    assert json.dumps(a) == json.dumps(b)


def test_montecarlo_cli_json(tmp_path, capsys):
    rc = main(
        [
            "montecarlo",
            "--imu",
            "tactical-fog",
            "--runs",
            "3",
            "--duration",
            "5",
            "--settle",
            "1",
            "--jobs",
            "1",
            "--out",
            str(tmp_path),
            "--json",
        ]
    )
    assert rc == 0
    out = strict_json.loads(capsys.readouterr().out)
    assert out["imu"] == "tactical-fog" and out["runs"] == 3
    for key in ("latitude_arcsec", "azimuth_arcsec", "roll_arcsec", "pitch_arcsec", "longitude_arcsec"):
        assert {"mean", "std", "predicted_sigma"} <= set(out["stats"][key])
    for name in ("runs.csv", "stats.csv", "errors.png"):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.slow
def test_grade_table_shows_the_papers_conclusion():
    """10 minutes of averaging at 50 deg: navigation grade reaches arc-minutes, a tactical FOG only
    degrees (its 1 deg/h bias: ~4 deg, as the science documentation, docs/science.md, says), consumer MEMS
    nothing at all."""
    g = grade_comparison(["navigation", "tactical-fog", "consumer-mems"], runs=4, lat_deg=50.0, jobs=2)
    assert g["navigation"]["verdict"] == "better than 1 deg" and g["navigation"]["lat_rms"][-1] < 5 * 60
    assert g["tactical-fog"]["verdict"] == "worse than 1 deg"
    assert 1.5 * 3600 < g["tactical-fog"]["lat_rms"][-1] < 10 * 3600
    assert g["consumer-mems"]["verdict"] == "not at all"
    # Longer averaging never hurts the navigation grade much: its error falls with time.
    assert g["navigation"]["lat_rms"][-1] < g["navigation"]["lat_rms"][0]


def test_every_grade_rides_on_the_run_it_would_simulate_alone():
    """The grade comparison simulates each run once for all its IMUs: each IMU's errors are those of the
    Monte Carlo of that IMU alone, to the bit (the physics does not depend on the IMU)."""
    from ins_testbed.studies.montecarlo import Study, grade_one

    presets, times = ("navigation", "tactical-fog", "ideal", "consumer-mems"), (5.0, 20.0)

    def mc(imu):
        return MonteCarlo(imu=imu, runs=2, duration=20.0, settle=2.0, timestep=5e-3, lat_range_deg=(50.0, 50.0))

    together = Study.of(mc(presets[0]), times, presets[1:])
    for i in range(2):
        every = grade_one(together, i)
        assert len(every) == len(presets)
        for got, imu in zip(every, presets):
            alone = grade_one(Study.of(mc(imu), times), i)
            assert len(alone) == 1 and np.array_equal(np.array(got), np.array(alone[0]), equal_nan=True), (i, imu)
    assert all(np.isfinite(e[0][0]) for e in every[:2]) and every[0][0][0] != every[1][0][0]  # the IMUs differ


def test_several_imus_on_the_same_runs_from_the_command_line(tmp_path, capsys):
    """``--imu navigation tactical-fog``: both on the same runs, each IMU's statistics those of its own
    Monte Carlo (the JSON compared as text), its files in its own folder, both tables printed."""
    common = ["--runs", "3", "--duration", "5", "--settle", "1", "--jobs", "1"]
    assert (
        main(["montecarlo", "--imu", "navigation", "tactical-fog", *common, "--out", str(tmp_path / "both"), "--json"])
        == 0
    )
    both = strict_json.loads(capsys.readouterr().out)
    assert both["imu"] == ["navigation", "tactical-fog"] and both["runs"] == 3
    for imu in ("navigation", "tactical-fog"):
        assert main(["montecarlo", "--imu", imu, *common, "--out", str(tmp_path / imu), "--json"]) == 0
        alone = strict_json.loads(capsys.readouterr().out)
        assert json.dumps(both["stats"][imu], sort_keys=True) == json.dumps(alone["stats"], sort_keys=True), imu
        for name in ("runs.csv", "stats.csv"):
            assert (tmp_path / "both" / imu / name).read_text() == (tmp_path / imu / name).read_text(), (imu, name)
        assert (tmp_path / "both" / imu / "errors.png").stat().st_size > 0
    assert main(["montecarlo", "--imu", "navigation", "tactical-fog", *common, "--out", str(tmp_path / "t")]) == 0
    table = capsys.readouterr().out
    assert "IMU navigation: 3 runs" in table and "IMU tactical-fog: 3 runs" in table


def test_an_interrupted_monte_carlo_of_two_imus_writes_each_imus_finished_runs(tmp_path, capsys):
    """After Ctrl-C with one of two runs finished: each IMU's folder gets that run's files."""
    from ins_testbed.cli.montecarlo_cmd import imu_folders, write_partial
    from ins_testbed.studies.executors import RunFailure

    mc = MonteCarlo(imu="navigation", runs=2, duration=5.0, settle=1.0)
    imus = ["navigation", "tactical-fog"]
    first = run_monte_carlo(mc, also_imus=imus[1:])[0]
    write_partial(imu_folders(tmp_path, imus), mc, imus, {0: first, 1: RunFailure(1, "KeyboardInterrupt", 1)})
    assert "1 of 2 runs finished: wrote" in capsys.readouterr().err
    for imu in imus:
        rows = (tmp_path / imu / "runs.csv").read_text().strip().splitlines()
        assert len(rows) == 2, imu  # the header and the one run
    assert (tmp_path / "navigation" / "runs.csv").read_text() != (tmp_path / "tactical-fog" / "runs.csv").read_text()


def test_grades_cli_writes_the_table_of_every_preset(tmp_path, capsys):
    """``--imu all``: every preset on one run's trajectory, the CSV and the figure written, the JSON strict."""
    from ins_testbed.models.imu import list_presets

    rc = main(["montecarlo", "--imu", "all", "--runs", "1", "--jobs", "1", "--out", str(tmp_path), "--json"])
    assert rc == 0
    out = strict_json.loads(capsys.readouterr().out)
    assert out["imu"] == "all" and out["runs"] == 1 and sorted(out["grades"]) == sorted(list_presets())
    assert out["grades"]["navigation"]["lat_rms"] != out["grades"]["tactical-fog"]["lat_rms"]
    for name in ("grades.csv", "grades.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_an_interrupted_grade_comparison_writes_the_grades_of_the_runs_that_finished(tmp_path, capsys, monkeypatch):
    """Ctrl-C after one run of three: the count is of runs (trajectories), each done for every preset, and
    the table and files are those of the run that finished (they were lost: "nothing written")."""
    from ins_testbed.models.imu import list_presets
    from ins_testbed.studies import montecarlo

    presets = list_presets()
    errors = np.full((len(presets), len(montecarlo.GRADE_TIMES_S), 2), 1e-4)  # rad, the one finished run's

    def one_run_then_ctrl_c(presets, runs, progress=None, outcomes=None, **kwargs):
        outcomes[0] = errors
        progress(1)
        raise KeyboardInterrupt

    monkeypatch.setattr(montecarlo, "grade_comparison", one_run_then_ctrl_c)
    assert main(["montecarlo", "--imu", "all", "--runs", "3", "--out", str(tmp_path / "o")]) == 130
    out, err = capsys.readouterr()
    assert f"1 of 3 runs (each for all {len(presets)} presets) finished: wrote" in err and "from those 1 runs" in err
    assert (tmp_path / "o" / "grades.csv").stat().st_size > 0 and (tmp_path / "o" / "grades.png").stat().st_size > 0
    want = montecarlo.grade_table(presets, errors[None], 50.0)
    assert want[presets[0]]["lat_rms"][0] == pytest.approx(1e-4 * 206264.806)
    written = (tmp_path / "o" / "grades.csv").read_text().splitlines()
    written_again = tmp_path / "again.csv"
    from ins_testbed.report.files import write_grades_csv

    write_grades_csv(want, written_again)
    assert written == written_again.read_text().splitlines()  # the grades of that one run, not others
    assert "1 run" in out


def test_the_grades_of_finished_runs_are_the_grade_comparisons():
    """:func:`finished_grades` on a whole comparison's outcomes gives its table, to the bit."""
    from ins_testbed.studies.montecarlo import finished_grades

    outcomes: dict = {}
    presets, times = ["navigation", "tactical-fog"], (5.0, 10.0)
    g = grade_comparison(presets, 2, lat_deg=50.0, times=times, outcomes=outcomes)
    assert sorted(outcomes) == [0, 1]
    again, n = finished_grades(presets, outcomes, 50.0, times)
    assert n == 2 and json.dumps(again) == json.dumps(g)
    assert finished_grades(presets, {}, 50.0, times) == ({}, 0)


@pytest.mark.parametrize(
    "argv,message",
    [
        (["montecarlo", "--runs", "0"], "must be a positive integer"),
        (["montecarlo", "--jobs", "-1"], "--jobs -1"),
        (["montecarlo", "--imu", "bogus"], "bogus"),
        (["montecarlo", "--lat-range", "-95", "10"], "latitude range"),
        (["montecarlo", "--imu", "all", "navigation"], "give it alone"),
        (["montecarlo", "--imu", "navigation", "tactical-fog", "navigation"], "--imu navigation is given twice"),
        (["montecarlo", "--imu", "navigation", "bogus"], "bogus"),
        (["montecarlo", "--imu", "navigation", "x/navigation.toml"], "as another IMU's"),
        # a physics rate below the IMU's 200 Hz: refused once, not by every run in turn
        (["montecarlo", "--timestep", "0.01"], "IMU rate 200 Hz is outside [0.001, 100] Hz"),
    ],
)
def test_montecarlo_bad_input(argv, message, capsys, tmp_path):
    if "--runs" in argv:  # refused by the parser, which exits
        with pytest.raises(SystemExit) as stop:
            main(argv + ["--out", str(tmp_path / "o")])
        rc = stop.value.code
    else:
        rc = main(argv + ["--out", str(tmp_path / "o")])
    assert rc == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_statistics_say_where_a_method_withheld_its_sigma():
    """A run whose method withheld a 1-sigma (NaN with ``KEY_note``, ``coarse`` on a swaying window): the
    predicted 1-sigma and the normalised spread are over the runs that gave one (undefined under two), each with
    a note naming how many runs withheld it and why; the other quantities are as before."""
    q = ("latitude", "longitude", "azimuth", "roll", "pitch")
    why = "window not still"

    def run(err, sig):
        sigma = {f"{k}_arcsec": (sig if k == "azimuth" else 2.0) for k in q}
        if math.isnan(sig):
            sigma["azimuth_arcsec_note"] = why
        return {"error": {f"{k}_arcsec": err for k in q}, "predicted_sigma": sigma}

    st = statistics([run(3.0, 4.0), run(-1.0, math.nan), run(2.0, 3.0)])
    az = st["azimuth_arcsec"]
    assert az["predicted_sigma"] == pytest.approx(math.sqrt((16 + 9) / 2))
    assert az["normalized_std"] == pytest.approx(np.std([3.0 / 4.0, 2.0 / 3.0], ddof=1))  # the two that gave one
    assert az["normalized_std_note"] == f"over the 2 runs that gave one: withheld in 1 of 3 runs ({why})"
    assert az["predicted_sigma_note"].startswith("withheld in 1 of 3 runs")
    roll = st["roll_arcsec"]
    assert roll["predicted_sigma"] == 2.0 and roll["normalized_std"] == pytest.approx(np.std([1.5, -0.5, 1.0], ddof=1))
    none = statistics([run(1.0, math.nan), run(2.0, math.nan)])["azimuth_arcsec"]
    assert none["predicted_sigma"] is None and none["predicted_sigma_note"] == f"withheld in 2 of 2 runs ({why})"
    one = statistics([run(1.0, math.nan), run(2.0, 3.0)])["azimuth_arcsec"]
    assert one["normalized_std"] is None and one["normalized_std_note"] == f"withheld in 1 of 2 runs ({why})"
