"""One grammar for the options of every command: each option a parser accepts is in the table below, as
honoured in every mode of its command or refused (one line, exit 2) in the modes that do not use it; one name
per concept (``--seed`` a seed, ``--seed-start`` the first of a range, ``--lat`` a latitude, ``--lat-range``
a range, ``--imu-rate`` the IMU's output rate, ``--jobs`` with default 0, one per core); the former spellings
hidden from ``--help``, still taken, and said to be deprecated."""

import argparse
from pathlib import Path

import pytest

from ins_testbed.cli import build_parser, main
from tests.helpers.cli import refused

SAMPLE = str(Path(__file__).parents[2] / "data" / "sample_rates.csv")

#: Every mode of a command uses the option.
ALL = "all"
#: ``align``: the options of a simulation (refused with ``--log``) and those of a recorded log (refused without).
SIM, LOG = "simulation", "log"
#: ``montecarlo``: the options of the Monte Carlo runs only (refused with ``--imu all``, the grade comparison).
RUNS = "runs"
#: An option that only chooses what another option does (refused without it).
NEEDS_RRD = "needs --rrd"

#: {command: {option: where it is honoured}}, the former spellings included (their own table below).
TABLE = {
    "align": {
        **dict.fromkeys(
            ["--lon", "--azimuth", "--slope-pitch", "--slope-roll", "--lever-arm", "--mount", "--timestep"],
            SIM,
        ),
        **dict.fromkeys(["--imu-rate", "--seed", "--scenario", "--window", "--vehicle"], SIM),
        **dict.fromkeys(["--ref-lat", "--ref-lon", "--sight-error", "--rhumb"], SIM),
        **dict.fromkeys(["--log", "--log-rate", "--log-units", "--allow-gaps", "--log-format", "--topic"], LOG),
        "--log-axes": LOG,
        # --lat: the site's latitude of a simulation, the latitude prior of i0, kf and auto on a log
        **dict.fromkeys(["--lat", "--duration", "--settle", "--imu", "--method", "--json", "--rrd"], ALL),
    },
    "paper": {"--out": ALL},
    # imus: each option belongs to the modes --from-kalibr, --from-datasheet, --to-kalibr (refused in the others:
    # tests/models/test_kalibr.py)
    "imus": dict.fromkeys(
        ["--from-kalibr", "--from-datasheet", "--to-kalibr", "--out", "--name", "--description", "--source"]
        + ["--imu-rate", "--rostopic", "--bias-corr-time", "--arw", "--gyro-bias-instability", "--gyro-bias"]
        + ["--gyro-rrw", "--gyro-range", "--gyro-scale", "--gyro-misalign", "--vrw", "--accel-bias-instability"]
        + ["--accel-bias", "--accel-rrw", "--accel-range", "--accel-scale", "--accel-misalign"],
        ALL,
    ),
    "scenarios": {"--duration": ALL, "--seed": ALL},
    "allan": dict.fromkeys(["--imu", "--duration", "--imu-rate", "--rate", "--out", "--seed", "--vehicle"], ALL),
    "montecarlo": {
        **dict.fromkeys(["--imu", "--runs", "--timestep", "--lat", "--lat-range", "--seed", "--jobs", "--ray"], ALL),
        **dict.fromkeys(["--out", "--json"], ALL),
        **dict.fromkeys(["--duration", "--settle", "--azimuth-range", "--max-slope", "--scenario", "--window"], RUNS),
        "--vehicle": RUNS,
        "--rrd": RUNS,
        "--rrd-run": NEEDS_RRD,
    },
    "compare": dict.fromkeys(
        ["--scenario", "--imu", "--runs", "--duration", "--settle", "--timestep", "--imu-rate", "--lat", "--lat-range"]
        + ["--azimuth-range", "--max-slope", "--zupt-sigma", "--jobs", "--ray", "--seed-start", "--out", "--json"]
        + ["--rrd", "--rrd-run", "--vehicle"],
        ALL,
    ),
    "bound": dict.fromkeys(["--imu", "--lat", "--duration", "--json"], ALL),
    "detect": dict.fromkeys(
        ["--scenario", "--imu", "--duration", "--settle", "--lat", "--azimuth", "--window-s", "--false-alarm"]
        + ["--seed", "--out", "--json", "--rrd", "--vehicle"],
        ALL,
    ),
    "record": dict.fromkeys(
        ["--out", "--format", "--json", "--lat", "--lon", "--azimuth", "--slope-pitch", "--slope-roll", "--lever-arm"]
        + ["--mount", "--vehicle", "--duration", "--settle", "--timestep", "--imu-rate", "--imu", "--seed"]
        + ["--scenario"],
        ALL,
    ),
    "review": {"--open": ALL},
    # rl evaluate: simulated held-out days, or a recorded log (--log; tests/ins_testbed/cli/test_rl_evaluate_log.py)
    "rl evaluate": {
        **dict.fromkeys(["--env", "--env-arg", "--policy", "--reference", "--episodes", "--json", "--out"], ALL),
        **dict.fromkeys(["--seed-start", "--leaderboard", "--rrd", "--jobs", "--ray"], SIM),
        **dict.fromkeys(["--log", "--log-format", "--log-axes", "--imu", "--lat", "--log-stride"], LOG),
        **dict.fromkeys(["--log-rate", "--log-units", "--topic", "--allow-gaps"], LOG),
        "--rrd-episode": NEEDS_RRD,
    },
    "rl tune": dict.fromkeys(["--env", "--env-arg", "--policy", "--episodes", "--seed-start", "--out"], ALL),
    "rl report": dict.fromkeys(["--reference", "--group", "--resamples", "--seed", "--json", "--out"], ALL),
    "rl days": dict.fromkeys(["--env", "--env-arg", "--seeds", "--out", "--samples", "--jobs", "--ray"], ALL),
    "rl dataset": dict.fromkeys(["--bank", "--policy", "--out", "--days", "--env-arg"], ALL),
    # rl train: a live training's options refused with --bank, a bank training's without it (both tested in
    # tests/ins_testbed/rl/test_train_bank.py)
    "rl train": {
        **dict.fromkeys(["--env", "--env-arg", "--algo", "--steps", "--seed", "--max-wall-s", "--eval-every"], ALL),
        **dict.fromkeys(["--out"], ALL),
        **dict.fromkeys(["--checkpoint-every", "--n-steps", "--eval-episodes", "--normalize-obs", "--shaping"], "live"),
        **dict.fromkeys(["--num-envs", "--days", "--jobs", "--ray"], "live"),
        **dict.fromkeys(["--bank", "--recipe", "--validation-bank"], "bank"),
    },
}
#: The former spellings: {(command, old): new}, hidden from --help and kept for one release.
ALIASES = {("allan", "--rate"): "--imu-rate"}
#: A value each option takes where its default is none (or not a value of its own).
VALUES = {
    "--ref-lat": ["40"],
    "--ref-lon": ["30"],
    "--log-rate": ["100"],
    "--log-units": ["deg/h,g"],
    "--log": [SAMPLE],
    "--log-format": ["csv"],
    "--log-axes": ["flu"],
    "--topic": ["/imu0"],
    "--imu": ["navigation"],
    "--rrd-run": ["0"],
    "--rrd-episode": ["0"],
    "--lat": ["40"],
    "--lat-range": ["30", "40"],
}


def _parsers() -> dict:
    """{command: its parser}, ``rl``'s actions as ``rl ACTION``."""
    out = {}

    def walk(parser, prefix):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    if any(isinstance(a, argparse._SubParsersAction) for a in sub._actions):
                        walk(sub, f"{prefix}{name} ")
                    else:
                        out[f"{prefix}{name}"] = sub

    walk(build_parser(), "")
    return out


def _options(parser) -> dict:
    """{option string: action} of ``parser``, ``--help`` left out; each option by its first spelling."""
    return {a.option_strings[0]: a for a in parser._actions if a.option_strings and a.dest != "help"}


def _argv(action, tmp_path) -> list[str]:
    """The option with a valid value (paths inside ``tmp_path``)."""
    option = action.option_strings[0]
    if action.nargs == 0:
        return [option]
    if option in VALUES:
        return [option, *VALUES[option]]
    if option in ("--out", "--rrd", "--leaderboard"):
        return [option, str(tmp_path / ("x.rrd" if option == "--rrd" else "x"))]
    default = action.default
    values = list(default) if isinstance(default, list | tuple) else [default]
    return [option, *map(str, values)]


def test_every_option_of_every_command_is_in_the_table():
    parsers = _parsers()
    assert set(parsers) == set(TABLE)
    for command, parser in parsers.items():
        assert set(_options(parser)) == set(TABLE[command]), command


@pytest.mark.parametrize("option", [o for o, w in TABLE["align"].items() if w == SIM])
def test_align_refuses_an_option_of_a_simulation_with_log(option, tmp_path, capsys):
    action = _options(_parsers()["align"])[option]
    line = refused(capsys, ["align", "--log", SAMPLE, *_argv(action, tmp_path)])
    assert option in line and "--log" in line


@pytest.mark.parametrize("option", [o for o, w in TABLE["align"].items() if w == LOG and o != "--log"])
def test_align_refuses_an_option_of_a_log_without_log(option, tmp_path, capsys):
    action = _options(_parsers()["align"])[option]
    line = refused(capsys, ["align", *_argv(action, tmp_path)])
    assert option in line and "give --log FILE" in line


@pytest.mark.parametrize("option", [o for o, w in TABLE["montecarlo"].items() if w == RUNS])
def test_the_grade_comparison_refuses_the_options_of_the_runs(option, tmp_path, capsys):
    """``montecarlo --imu all --duration 60`` ran the grade comparison at its own times without a word."""
    action = _options(_parsers()["montecarlo"])[option]
    line = refused(capsys, ["montecarlo", "--imu", "all", "--out", str(tmp_path / "o"), *_argv(action, tmp_path)])
    assert option in line and "--imu all" in line


@pytest.mark.parametrize("command", [c for c, opts in TABLE.items() if NEEDS_RRD in opts.values()])
def test_an_option_choosing_what_rrd_records_is_refused_without_it(command, tmp_path, capsys):
    option = next(o for o, w in TABLE[command].items() if w == NEEDS_RRD)
    action = _options(_parsers()[command])[option]
    line = refused(capsys, [*command.split(), *_argv(action, tmp_path), "--out", str(tmp_path / "o")])
    assert option in line and "--rrd" in line


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["montecarlo", "--lat", "40", "--lat-range", "30", "40"], "--lat and --lat-range both set the latitude"),
        (["compare", "--lat", "40", "--lat-range", "30", "40"], "--lat and --lat-range both set the latitude"),
        (["rl", "train", "--eval-episodes", "0", "--eval-every", "100"], "--eval-episodes 0 validates never"),
    ],
)
def test_two_options_setting_one_thing_arerefused(argv, needle, tmp_path, capsys):
    assert needle in refused(capsys, [*argv, "--out", str(tmp_path / "o")])


def test_jobs_means_one_thing_with_one_default_everywhere():
    for command, parser in _parsers().items():
        jobs = _options(parser).get("--jobs")
        if jobs is not None:
            assert jobs.default == 0 and "default 0: one per core" in jobs.help, command


def test_one_name_per_concept():
    """A latitude is --lat, a range of them --lat-range, a seed --seed, the first of a range --seed-start (with a
    count), a range given by its first and last seed --seeds, the IMU's output rate --imu-rate: no command spells
    one of them otherwise."""
    seeds = ("--seed", "--seed-start", "--seeds")
    concepts = {"latitude": ("--lat", "--lat-range"), "seed": seeds, "rate": ("--imu-rate",)}
    for command, parser in _parsers().items():
        for option, action in _options(parser).items():
            if (command, option) in ALIASES or action.help == argparse.SUPPRESS:
                continue
            words = (action.help or "").lower()
            if words.startswith(("latitude", "latitude range")):
                assert option in concepts["latitude"], (command, option)
            if option.startswith("--seed"):
                assert option in concepts["seed"], (command, option)
            if "imu output rate" in words:
                assert option in concepts["rate"], (command, option)


@pytest.mark.parametrize("command, old", list(ALIASES))
def test_a_former_spelling_is_hidden_taken_and_said_deprecated(command, old, capsys):
    parser = _parsers()[command]
    options = _options(parser)
    new = options[ALIASES[command, old]]
    alias = options[old]
    assert alias.help == argparse.SUPPRESS and alias.dest == new.dest and old not in parser.format_help()
    argv = [*command.split(), old, "100", *(["--imu", "navigation", "--duration", "10"] if command == "allan" else [])]
    args = build_parser().parse_args(argv)
    assert getattr(args, new.dest) == 100.0
    assert f"{old} is deprecated: use {new.option_strings[0]}" in capsys.readouterr().err


def _stopped_at(monkeypatch, module, name: str, argv: list) -> object:
    """The first argument ``ins-testbed ARGV`` passes to ``module.name``, which is stopped there (exit 2)."""
    seen = []

    def stop(first, *args, **kwargs):
        seen.append(first)
        raise ValueError("stop")

    monkeypatch.setattr(module, name, stop)
    assert main(argv) == 2
    return seen[0]


def test_the_former_two_value_lat_of_compare_is_taken_and_said_deprecated(monkeypatch, tmp_path, capsys):
    """``compare --lat LO HI`` is the former spelling of ``--lat-range LO HI``: the same study, and a note."""
    from ins_testbed.studies import compare

    out = ["--out", str(tmp_path), "--jobs", "1", "--runs", "1"]
    old = _stopped_at(monkeypatch, compare, "run_comparison", ["compare", "--lat", "30", "40", *out])
    assert capsys.readouterr().err.count("--lat LO HI is deprecated: use --lat-range LO HI") == 1
    new = _stopped_at(monkeypatch, compare, "run_comparison", ["compare", "--lat-range", "30", "40", *out])
    assert "deprecated" not in capsys.readouterr().err
    assert old.lat_range_deg == new.lat_range_deg == (30.0, 40.0)


def test_the_grade_comparison_honours_runs_lat_and_timestep(monkeypatch, tmp_path, capsys):
    """``--runs 100`` given is 100 runs (it was taken for the default and made 20), ``--lat`` the latitude,
    ``--timestep`` the physics step; without them, 20 runs at 50 deg on the comparison's own step."""
    from ins_testbed.studies import montecarlo

    seen = []

    def grades(presets, runs, **kwargs):
        seen.append({"runs": runs, **kwargs})
        raise ValueError("stop")

    monkeypatch.setattr(montecarlo, "grade_comparison", grades)
    out = ["--out", str(tmp_path / "o"), "--jobs", "1"]
    argv = ["montecarlo", "--imu", "all", "--runs", "100", "--lat", "30", "--timestep", "0.001", *out]
    assert main(argv) == 2 and main(["montecarlo", "--imu", "all", *out]) == 2
    assert capsys.readouterr().err.count("error: stop") == 2  # both reached the comparison
    assert (seen[0]["runs"], seen[0]["lat_deg"], seen[0]["timestep"]) == (100, 30.0, 0.001)
    assert (seen[1]["runs"], seen[1]["lat_deg"]) == (20, 50.0) and "timestep" not in seen[1]
    argv = ["montecarlo", "--imu", "all", "--lat-range", "35", "60", *out]  # the former spelling
    assert main(argv) == 2 and seen[2]["lat_deg"] == 35.0
    assert "--lat-range with --imu all is deprecated: use --lat DEG" in capsys.readouterr().err


def test_a_fixed_latitude_for_every_monte_carlo_run(monkeypatch, tmp_path, capsys):
    from ins_testbed.studies import montecarlo

    argv = ["montecarlo", "--lat", "30", "--runs", "1", "--jobs", "1", "--out", str(tmp_path)]
    mc = _stopped_at(monkeypatch, montecarlo, "run_monte_carlo", argv)
    assert mc.lat_range_deg == (30.0, 30.0)
