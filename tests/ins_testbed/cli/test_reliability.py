"""The reliability of the command line: what it cannot do is refused at once, in one line, before any simulation;
a negative number in any float syntax is a value; SIGTERM ends a run as Ctrl-C does; ``--json`` is JSON.

Every refusal is checked for what the CLI promises: exit 2, one line on stderr naming the option, the
value and the limit, no traceback.  The ``no_simulation`` fixture makes any simulation fail the test,
so "refused before simulating" is asserted, not assumed.
"""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ins_testbed.cli import build_parser, main
from ins_testbed.envs.testbed import experiment
from ins_testbed.envs.testbed.limits import MAX_RUN_S, MAX_RUNS
from ins_testbed.studies import montecarlo
from tests.helpers import strict_json
from tests.helpers.cli import refused

EXE = str(Path(sys.executable).with_name("ins-testbed"))
SAMPLE = str(Path(__file__).parents[2] / "data" / "sample_rates.csv")  # 300 samples at 100 Hz: 3 s


def _simulated(*args, **kwargs):
    raise AssertionError("simulated: the input should have been refused first")


@pytest.fixture
def no_simulation(monkeypatch):
    """Any simulation (one run, a Monte Carlo's pool, allan's record) fails the test."""
    monkeypatch.setattr(experiment.Simulation, "run", _simulated)
    monkeypatch.setattr(montecarlo, "_collect", _simulated)


# ---- 1. huge and tiny values: bounded in the option types, naming the value and the limit ------------------

LIMIT = f"{MAX_RUN_S:g}"  # 172800 s
BOUNDS = [
    (["align", "--duration", "1e308"], ["--duration", "'1e308'", LIMIT]),
    (["align", "--settle", "1e308"], ["--settle", "'1e308'", LIMIT]),
    (["montecarlo", "--duration", "1e308"], ["--duration", "'1e308'", LIMIT]),
    (["montecarlo", "--settle", "1e308"], ["--settle", "'1e308'", LIMIT]),
    (["detect", "--duration", "1e308"], ["--duration", "'1e308'", LIMIT]),
    (["detect", "--settle", "1e308"], ["--settle", "'1e308'", LIMIT]),
    (["allan", "--imu", "navigation", "--duration", "1e308"], ["--duration", "'1e308'", LIMIT]),
    (["allan", "--imu", "navigation", "--duration", "10", "--rate", "1e308"], ["--rate", "'1e308'", "100000 Hz"]),
    (["allan", "--imu", "navigation", "--duration", f"{MAX_RUN_S}"], ["--duration", "settling", LIMIT]),
    (["detect", "--window-s", "1e308"], ["--window-s", "'1e308'", LIMIT]),
    (["detect", "--window-s", "100", "--duration", "60"], ["--window-s 100 s", "--duration 60 s"]),
    (["scenarios", "--duration", "1e12"], ["--duration", "'1e12'", LIMIT]),
    (["align", "--timestep", "1e-300"], ["--timestep", "'1e-300'", "1e-05", "0.02"]),
    (["align", "--timestep", "0.5"], ["--timestep", "'0.5'", "1e-05", "0.02"]),
    (["montecarlo", "--timestep", "1e-300"], ["--timestep", "'1e-300'", "1e-05"]),
    (["align", "--timestep", "1e-5", "--duration", "36000"], ["--timestep 1e-05 s", "physics steps", "2e+08"]),
    (["align", "--settle", "100000", "--duration", "100000"], ["--settle + --duration", "200000 s", LIMIT]),
    (["montecarlo", "--settle", "100000", "--duration", "100000"], ["--settle + --duration", LIMIT]),
    (["detect", "--settle", "100000", "--duration", "100000"], ["--settle + --duration", LIMIT]),
    (["align", "--imu-rate", "1e308"], ["--imu-rate", "'1e308'", "100000 Hz"]),
    (["montecarlo", "--runs", "1e9"], ["--runs", "'1e9'", f"{MAX_RUNS}"]),
    (["montecarlo", "--runs", "1000000"], ["--runs", "'1000000'", f"{MAX_RUNS}"]),
    (["montecarlo", "--runs", "2.5"], ["--runs", "'2.5'", "integer"]),
    (["montecarlo", "--jobs", "100000000"], ["--jobs", "'100000000'", "256"]),
    (["montecarlo", "--jobs", "-1"], ["--jobs -1", ">= 0"]),
    (["align", "--azimuth", "1e308"], ["--azimuth", "'1e308'", "360"]),
    (["align", "--lon", "1e308"], ["--lon", "'1e308'", "360"]),
    (["align", "--mount", "1e308", "0", "0"], ["--mount", "'1e308'", "360"]),
    (["align", "--ref-lat", "40", "--ref-lon", "1e308"], ["--ref-lon", "'1e308'", "360"]),
    (["align", "--sight-error", "1e308"], ["--sight-error", "'1e308'", "648000"]),
    (["montecarlo", "--azimuth-range", "0", "1e308"], ["--azimuth-range", "'1e308'", "360"]),
    (["align", "--log", SAMPLE, "--log-rate", "1e308"], ["--log-rate", "'1e308'", "100000 Hz"]),
]


@pytest.mark.parametrize("argv, needles", BOUNDS, ids=[" ".join(a) for a, _ in BOUNDS])
def test_huge_and_tiny_values_are_refused_naming_value_and_limit(no_simulation, tmp_path, capsys, argv, needles):
    out = ["--out", str(tmp_path / "out")] if argv[0] in ("montecarlo", "detect", "allan") else []
    err = refused(capsys, argv + out)
    assert err.startswith(f"ins-testbed {argv[0]}: error: ")
    for needle in needles:
        assert needle in err


# ---- 2. negative numbers in any float syntax are values, on every parser ----------------------------------


@pytest.mark.parametrize("text", ["-inf", "-Infinity", "-nan", "-NaN"])
def test_negative_non_finite_reaches_the_finite_check(capsys, text):
    err = refused(capsys, ["align", "--lat", text])
    assert f"argument --lat: {text!r} is not finite" in err and "expected one argument" not in err


def test_negative_huge_latitude_is_refused_by_the_latitude_check(no_simulation, capsys):
    assert "latitude -1e+308 deg is outside [-90, 90] deg" in refused(capsys, ["align", "--lat", "-1e308"])


def test_negative_numbers_in_any_float_syntax_parse_on_every_subparser(capsys):
    parser = build_parser()
    a = parser.parse_args(["align", "--lat", "-4.5e1", "--mount", "-1e-1", "-2E1", "-.5", "--slope-roll", "-1_0"])
    assert a.lat == -45.0 and tuple(a.mount) == (-0.1, -20.0, -0.5) and a.slope_roll == -10.0
    m = parser.parse_args(["montecarlo", "--lat-range", "-6e1", "-1e1", "--azimuth-range", "-3.6e2", "-0.0"])
    assert tuple(m.lat_range) == (-60.0, -10.0) and tuple(m.azimuth_range) == (-360.0, 0.0)
    d = parser.parse_args(["detect", "--lat", "-3e1", "--azimuth", "-1E2"])
    assert (d.lat, d.azimuth) == (-30.0, -100.0)
    # the top parser reads it as a value too (a command name here), not as an unknown option
    with pytest.raises(SystemExit):
        parser.parse_args(["-1e3"])
    assert "invalid choice: '-1e3'" in capsys.readouterr().err


# ---- 3. output paths checked before any simulation, and before Rerun is touched ---------------------------


def _out_cases(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    return [
        (str(a_file), "is not a folder"),
        (str(a_file / "sub"), "is not a folder"),
        ("/proc/ins-testbed-out", "cannot create the folder"),
        ("", "empty"),
    ]


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc: a folder no one can write in")
@pytest.mark.parametrize(
    "argv",
    [
        ["montecarlo", "--runs", "2", "--duration", "5"],
        ["detect", "--duration", "5", "--settle", "0"],
        ["allan", "--imu", "navigation", "--duration", "10"],
    ],
    ids=lambda a: a[0],
)
def test_out_folder_is_checked_before_simulating(no_simulation, tmp_path, capsys, argv):
    for path, needle in _out_cases(tmp_path):
        err = refused(capsys, [*argv, "--out", path])
        assert "--out" in err and needle in err and (path in err or not path)


def _rrd_cases(tmp_path):
    return [
        ("/proc/ins-testbed.rrd", "cannot write the recording"),
        (str(tmp_path / "missing" / "run.rrd"), "does not exist"),
        (str(tmp_path), "is a folder"),
        ("", "empty"),
    ]


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc: a folder no one can write in")
@pytest.mark.parametrize(
    "argv",
    [
        ["align", "--duration", "2", "--settle", "0"],
        ["detect", "--duration", "2", "--settle", "0", "--scenario", "calm"],
        ["montecarlo", "--runs", "1", "--duration", "2", "--settle", "0"],
    ],
    ids=lambda a: a[0],
)
def test_rrd_path_is_checked_before_rerun_is_touched(tmp_path, argv):
    """A subprocess: Rerun, once touched, adds its own WARN line to stderr at exit; there must be one line only."""
    for path, needle in _rrd_cases(tmp_path):
        out = [] if argv[0] == "align" else ["--out", str(tmp_path / "out")]
        p = subprocess.run(
            [EXE, *argv, *out, "--rrd", path],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert p.returncode == 2, p.stderr
        assert p.stderr.count("\n") == 1, p.stderr
        assert p.stderr.startswith(f"ins-testbed {argv[0]}: error: --rrd") and needle in p.stderr, p.stderr
        assert not (tmp_path / "out").exists()  # refused before anything was written


# ---- 4. SIGTERM ends a run as Ctrl-C does ----------------------------------------------------------------


def _alive(procs) -> list:
    """The processes of ``procs`` (psutil) still running (a zombie has ended)."""
    import psutil

    alive = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                alive.append(p)
        except psutil.NoSuchProcess:
            pass
    return alive


def _recording(rrd) -> bool:
    """A recording has begun: its file, written under a hidden name beside ``rrd`` until it is closed."""
    return rrd.is_file() or any(rrd.parent.glob(f".{rrd.name}.*.part"))


@pytest.mark.parametrize(
    "argv",
    [
        ["align", "--duration", "36000", "--settle", "0", "--rrd", "{rrd}", "--json"],
        ["detect", "--duration", "36000", "--settle", "0", "--scenario", "calm", "--rrd", "{rrd}", "--json"],
        ["montecarlo", "--runs", "4", "--jobs", "2", "--duration", "36000", "--settle", "0", "--json"],
    ],
    ids=lambda a: a[0],
)
def test_sigterm_finishes_the_recording_and_ends_the_workers(tmp_path, verify_rrd, argv):
    psutil = pytest.importorskip("psutil")
    rrd = tmp_path / "run.rrd"
    argv = [a.replace("{rrd}", str(rrd)) for a in argv]
    if argv[0] != "align":
        argv += ["--out", str(tmp_path / "out")]
    p = subprocess.Popen([EXE, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        proc = psutil.Process(p.pid)
        deadline = time.monotonic() + 120
        # running: the recording has begun, or the pool's two workers are up
        while not (_recording(rrd) if "--rrd" in argv else len(proc.children(recursive=True)) >= 2):
            assert p.poll() is None and time.monotonic() < deadline, p.communicate()
            time.sleep(0.1)
        time.sleep(1.5)
        children = proc.children(recursive=True)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 143, err
    said = f"ins-testbed {argv[0]}: 0 of 4 runs finished: nothing written\n" if argv[0] == "montecarlo" else ""
    assert err == f"{said}ins-testbed {argv[0]}: terminated\n"
    assert not _alive(children), [c.pid for c in _alive(children)]
    if "--rrd" in argv:
        verify_rrd(rrd)
        from rerun.chunk import RrdReader

        assert len(RrdReader(rrd).blueprints()) == 1  # the default blueprint, written on close


@pytest.mark.slow  # 4.4-4.7 s: the CLI's start and some 3 min of simulated time
def test_sigkill_leaves_nothing_at_the_path_and_the_part_file_readable(tmp_path):
    """A run killed outright cannot close its recording: nothing at ``--rrd``'s path, the part file beside it
    readable (scanned whole) with the samples written until then, without the footer and the default
    blueprint (both go in on close)."""
    from rerun.chunk import RrdReader

    from ins_testbed.report.reader import load_recording

    rrd = tmp_path / "run.rrd"
    argv = [EXE, "align", "--duration", "36000", "--settle", "0", "--rrd", str(rrd), "--json"]
    p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        # the first 60 s columns written whole (about 2 MB), the next ones under way
        while not any(f.stat().st_size > 4 * 2**20 for f in tmp_path.glob(".run.rrd.*.part")):
            assert p.poll() is None and time.monotonic() < deadline, p.communicate()
            time.sleep(0.1)
    finally:
        p.kill()
        p.communicate(timeout=60)
    assert p.returncode == -signal.SIGKILL
    (part,) = tmp_path.iterdir()
    assert part.name.startswith(".run.rrd.") and part.suffix == ".part"
    with pytest.warns(match="no footer"):  # written on close; `rerun rrd verify` refuses the file without it
        assert RrdReader(part).blueprints() == []
        assert load_recording(part).times("imu/specific_force_m_s2")[-1] >= 59.0


def test_workers_are_ended_when_the_parent_is_interrupted(monkeypatch):
    """In-process: an interruption in the middle of a Monte Carlo ends its pool's workers at once.

    Only the processes the Monte Carlo starts count: a process that an earlier test in the same worker left
    running (a multiprocessing forkserver, say) was there before and is not the pool's."""
    psutil = pytest.importorskip("psutil")
    mc = montecarlo.MonteCarlo(imu="navigation", runs=4, duration=36000.0, settle=0.0)
    seen = []
    before = set(psutil.Process().children(recursive=True))

    def interrupt(_n):
        seen.append([c for c in psutil.Process().children(recursive=True) if c not in before])
        raise KeyboardInterrupt

    # the first run to finish interrupts: give it a short one
    monkeypatch.setattr(montecarlo, "_run_one", _short_first_run)
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        montecarlo.run_monte_carlo(mc, jobs=2, progress=interrupt)
    assert time.monotonic() - t0 < 60  # did not wait for the other 10-hour runs
    assert len(seen[0]) >= 2 and not _alive(seen[0])


def _short_first_run(study, i):
    if i == 0:
        return {}
    return montecarlo.align_simulation(study.simulation(study.mc.experiment(i)))[0]  # long: ended with the pool


# ---- 5. input that was silently ignored ------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, needles",
    [
        (["align", "--rrd", ""], ["--rrd", "empty"]),
        (["align", "--log", ""], ["--log", "empty"]),
        (["detect", "--rrd", ""], ["--rrd", "empty"]),
        (["montecarlo", "--rrd", ""], ["--rrd", "empty"]),
        (["align", "--log", SAMPLE, "--seed", "0"], ["--seed", "--log"]),  # given, though the default
        (
            ["align", "--log", SAMPLE, "--imu", "navigation", "--window", "mv", "--timestep", "0.002", "--mount"]
            + ["1", "2", "3"],
            ["--imu", "--window", "--timestep", "--mount"],
        ),
        (["align", "--log", SAMPLE, "--ref-lat", "1", "--ref-lon", "2", "--rhumb", "mean"], ["--ref-lat", "--rhumb"]),
        (["align", "--log-rate", "100"], ["--log-rate", "--log FILE"]),
        (["align", "--log-units", "deg/h,g"], ["--log-units", "--log FILE"]),
        (["align", "--log", SAMPLE, "--settle", "2.5", "--duration", "1"], ["2.5 s", "3.5 s", "3 s long"]),
        (["align", "--log", SAMPLE, "--settle", "3"], ["settle 3 s", "3 s long"]),
    ],
)
def test_ignored_input_is_refused(no_simulation, tmp_path, capsys, argv, needles):
    out = ["--out", str(tmp_path / "out")] if argv[0] in ("montecarlo", "detect") else []
    err = refused(capsys, argv + out)
    for needle in needles:
        assert needle in err


def test_settle_and_duration_select_the_window_of_a_log(capsys):
    assert main(["align", "--log", SAMPLE, "--json"]) == 0
    whole = strict_json.loads(capsys.readouterr().out)
    assert main(["align", "--log", SAMPLE, "--settle", "1", "--duration", "1.5", "--json"]) == 0
    part = strict_json.loads(capsys.readouterr().out)
    assert (whole["log"]["samples"], part["log"]["samples"]) == (300, 150)
    assert part["log"]["duration_s"] == pytest.approx(1.5)
    assert part["window"] == {"settle_s": 1.0, "duration_s": pytest.approx(1.5), "log_duration_s": pytest.approx(3.0)}
    assert main(["align", "--log", SAMPLE, "--settle", "2", "--json"]) == 0  # the rest of the log
    assert strict_json.loads(capsys.readouterr().out)["log"]["samples"] == 100


# ---- 6. --json is JSON: null where a number is undefined, and why ----------------------------------------


def test_one_run_monte_carlo_writes_null_and_the_reason(tmp_path, capsys):
    argv = ["montecarlo", "--runs", "1", "--duration", "2", "--settle", "0", "--jobs", "1", "--json"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    stats = strict_json.loads(capsys.readouterr().out)["stats"]
    for s in stats.values():
        assert s["normalized_std"] is None and s["normalized_std_note"] == "needs at least 2 runs"


def test_ideal_imu_monte_carlo_writes_null_and_the_reason(tmp_path, capsys):
    argv = ["montecarlo", "--imu", "ideal", "--runs", "2", "--duration", "2", "--settle", "0", "--jobs", "1"]
    assert main([*argv, "--json", "--out", str(tmp_path)]) == 0
    stats = strict_json.loads(capsys.readouterr().out)["stats"]
    assert stats["latitude_arcsec"]["normalized_std"] is None
    assert "predicted 1-sigma is 0" in stats["latitude_arcsec"]["normalized_std_note"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    assert "n/a" in capsys.readouterr().out  # the table says so too


def test_json_writer_never_writes_nan_or_infinity():
    from ins_testbed.cli._json import dumps

    text = dumps({"a": math.nan, "b": [1.0, math.inf], "c": {"d": -math.inf, "e": 2}, "f": None})
    out = strict_json.loads(text)
    assert out["a"] is None and out["a_note"] == "not a finite number (nan)"
    assert out["b"] == [1.0, None] and out["b_note"] == "null where not a finite number"
    assert out["c"] == {"d": None, "d_note": "not a finite number (-inf)", "e": 2} and out["f"] is None
    assert dumps({"x": 1.5, "y": [1, 2]}) == '{\n  "x": 1.5,\n  "y": [\n    1,\n    2\n  ]\n}'
