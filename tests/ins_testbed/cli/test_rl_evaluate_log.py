"""``ins-testbed rl evaluate --log``: policies on episodes cut from a recorded IMU log, in PSINS ``.imu`` format.

The quick tests write a synthetic parked navigation-grade log of 180 s (``tests/envs/align_timing/test_log_env.py``'s, a
0.1 deg pitch turn at 40 s) as PSINS ``.imu`` with its attitude and site in the header.  The slow test records
two days of the live env with ``ins-testbed record --format psins`` and checks that the policies score on the
log as they do in the live env on the same day.
"""

import csv
import json
import math
from pathlib import Path

import gymnasium as gym
import pytest

import ins_testbed
from ins_testbed.align.logs import align_log, writers
from ins_testbed.cli import main
from ins_testbed.envs.align_timing.baselines import make_policy
from ins_testbed.formats import read_any_log
from ins_testbed.models import frames
from ins_testbed.models.imu import load_imu
from ins_testbed.models.imu.kalibr import spec_toml
from ins_testbed.rl.policies import run_episode
from tests.envs.align_timing.test_log_env import ATTITUDE_DEG, LAT_DEG, synthetic_log
from tests.helpers import strict_json
from tests.helpers.cli import refused

SHORT_LOG = str(Path(__file__).parents[2] / "data" / "sample.imu")  # 1.5 s of PSINS samples


@pytest.fixture(scope="module")
def psins_log(tmp_path_factory) -> str:
    """A synthetic 180 s log with its turn, as PSINS ``.imu`` (RFU body, attitude and site in its header)."""
    log = synthetic_log(seconds=180.0, turn=True)
    path = tmp_path_factory.mktemp("log") / "parked.imu"
    dcm = frames.dcm_from_euler(*(math.radians(a) for a in ATTITUDE_DEG))
    writers.write_psins(path, log.t, log.w_b, log.f_b, LAT_DEG, 30.0, dcm_ns=dcm)
    return str(path)


def test_the_summary_and_table_of_a_log(psins_log, capsys):
    argv = ["rl", "evaluate", "--log", psins_log, "--imu", "navigation", "--policy", "mag"]
    assert main([*argv, "--json", "--episodes", "2"]) == 0  # of the log's 3
    summary = strict_json.loads(capsys.readouterr().out)
    lg = summary["log"]
    assert lg["format"] == "psins-imu" and lg["episodes"] == 2 and lg["offsets_s"] == [0.0, 30.0]
    assert lg["episode_s"] == 120.0 and lg["stride_s"] == 30.0 and lg["rate_hz"] == pytest.approx(200.0)
    truth = lg["truth"]
    assert truth["heading_source"] == truth["latitude_source"] == "the log's header" and not truth["estimated"]
    assert truth["latitude_deg"] == pytest.approx(LAT_DEG, abs=1e-9)
    assert set(summary["policies"]) == {"mag", "collect-everything"}
    assert summary["seeds"] == [0, 1] and summary["policies"]["mag"]["episodes"] == 2
    # collect-everything on episodes 0 and 1 aligns on the file's samples 0..120 s and 30..150 s, as align --log
    # does (the median of two is their mean)
    log = read_any_log(psins_log)
    window = [align_log(log, settle_s=s, duration_s=120.0)["difference"] for s in (0.0, 30.0)]
    everything = summary["policies"]["collect-everything"]
    for key in ("azimuth", "latitude"):
        want = sum(abs(w[f"{key}_arcsec"]) for w in window) / 2
        assert everything[f"median_{key}_error_arcsec"] == pytest.approx(want, abs=1e-6)
    # the table: the log, its episodes, the truth's sources, the same columns as for seeds
    assert main([*argv, "--reference", "mag", "--episodes", "2", "--log-stride", "60"]) == 0
    table = capsys.readouterr().out
    assert "on the log " in table and "2 episodes of 120 s per policy, starting 0..60 s every 60 s" in table
    assert "(overlapping: the SEs take them as independent and are too small)" in table
    # the heading of the file's x axis (PSINS's RFU: x to the right, about 30 + 90 deg at a tilt of 1-2 deg)
    rfu = frames.dcm_from_euler(*(math.radians(a) for a in ATTITUDE_DEG)) @ writers.FLU_TO_RFU.T
    heading = math.degrees(frames.euler_from_dcm(rfu)[0]) % 360.0
    assert abs(heading - 120.0) < 0.1 and f"heading {heading:.6f} deg from the log's header" in table
    assert "| mag |" in table and "| policy | return (mean +- SE) |" in table


@pytest.mark.slow
def test_the_files_of_a_log(psins_log, tmp_path, capsys):
    out = tmp_path / "eval"
    argv = ["rl", "evaluate", "--log", psins_log, "--imu", "navigation", "--policy", "mag", "--episodes", "3"]
    assert main([*argv, "--json", "--out", str(out)]) == 0
    summary = strict_json.loads(capsys.readouterr().out)
    # collect-everything on episode 2 (from 60 s) aligns on the file's samples 60..180 s, as align --log does
    with open(out / "episodes.csv", encoding="utf-8") as fh:
        rows = [r for r in csv.DictReader(fh) if r["policy"] == "collect-everything"]
    assert [r["seed"] for r in rows] == ["0", "1", "2"]
    ref = align_log(read_any_log(psins_log), settle_s=60.0, duration_s=120.0)["difference"]
    assert float(rows[2]["azimuth_error_arcsec"]) == pytest.approx(ref["azimuth_arcsec"], abs=1e-6)
    assert float(rows[2]["latitude_error_arcsec"]) == pytest.approx(ref["latitude_arcsec"], abs=1e-6)
    assert json.loads((out / "summary.json").read_text(encoding="utf-8")) == summary
    assert (out / "returns.png").stat().st_size > 1000


def test_a_log_without_a_reference_says_the_estimate(tmp_path, capsys):
    log = synthetic_log(seconds=130.0, seed=2)
    path = tmp_path / "bare.imu"
    writers.write_psins(path, log.t, log.w_b, log.f_b, 0.0, 0.0)  # no attitude: PSINS's zeros
    assert main(["rl", "evaluate", "--log", str(path), "--imu", "navigation", "--policy", "mag", "--lat", "40"]) == 0
    table = capsys.readouterr().out
    assert "latitude 40.000000 deg from given" in table
    assert "from the whole-log i0 estimate (130 s) (an estimate from the log itself" in table


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--log", SHORT_LOG, "--imu", "navigation"], "shorter than one episode of 120 s"),
        (["--imu", "navigation", "--policy", "no-such"], "policy 'no-such' is not one of"),
        (["--imu", "navigation", "--policy", "oracle"], "policy oracle reads the truth of each stretch"),
        ([], "--log needs --imu SPEC"),
        (["--imu", "ideal"], "ideal"),
        (["--imu", "navigation", "--env-arg", "disturbances=calm"], "disturbances configures a simulation"),
        (["--imu", "navigation", "--env-arg", "imu=tactical-fog"], "give the log's IMU as --imu"),
        (["--imu", "navigation", "--env-arg", "decision_s=0.3"], None),  # a whole number of 5 ms samples: taken
        (["--imu", "navigation", "--lat", "95"], "within [-90, 90]"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(psins_log, extra, needle, tmp_path, capsys):
    out = tmp_path / "eval"
    argv = ["rl", "evaluate", "--log", psins_log, *extra, "--out", str(out)]
    if needle is None:
        assert main([*argv, "--policy", "mag", "--episodes", "1"]) == 0
        return
    assert needle in refused(capsys, argv)
    assert not out.exists()


@pytest.mark.parametrize(
    "option",
    [["--seed-start", "1000000"], ["--leaderboard", "board.json"], ["--rrd", "x.rrd"], ["--jobs", "2"], ["--ray"]],
)
def test_the_options_of_simulated_days_are_refused_with_log(psins_log, option, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    line = refused(capsys, ["rl", "evaluate", "--log", psins_log, "--imu", "navigation", *option])
    assert option[0] in line and "cannot be combined with --log" in line


@pytest.mark.parametrize(
    "option",
    [["--imu", "navigation"], ["--lat", "40"], ["--log-format", "psins"], ["--log-axes", "flu"]]
    + [["--log-stride", "60"], ["--log-rate", "200"], ["--log-units", "deg/h,g"], ["--topic", "/imu0"]]
    + [["--allow-gaps"]],
)
def test_the_options_of_a_log_are_refused_without_it(option, capsys):
    line = refused(capsys, ["rl", "evaluate", *option, "--episodes", "1"])
    assert option[0] in line and "give --log FILE" in line


#: The same-day comparison's tolerance on each policy's return.  The log is the live day's IMU output but for
#: four things: the first stretch's detector window has no settling data before it on the log; PSINS counts
#: round the samples (1e-8 arcsec, 1e-6 ug s); the record's run of the day drifts from the env's in the last
#: bits (2e-13 relative in the first seconds, 5e-8 after 40 s of the busy scenario), which moves a detector
#: statistic by some 1e-4 in log10; and the truth is the log's IMU attitude at its first sample where the live
#: env takes the chassis's mean attitude over the collected samples.  Measured on 8 held-out days x 6
#: policies: 47 within 0.036; in the 48th (are, day 1000004) a statistic at its threshold (0.49999 live,
#: 0.50016 on the log) flipped one decision and the return by 0.50.  The days tested here have no such flip.
SAME_DAY_RETURN_TOL = 0.05


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1_000_000, 1_000_003])
def test_a_recorded_day_scores_as_the_live_env_on_that_day(seed, tmp_path, capsys):
    """The live env (the busy scenario) on one held-out day, recorded as PSINS by ``ins-testbed record`` with its
    site, seed and times, and played back by ``rl evaluate --log``: every deterministic policy's return within
    :data:`SAME_DAY_RETURN_TOL`, and the same time to finish to within one decision."""
    ins_testbed.register_envs()
    env = gym.make("InsTestbed/AlignTiming-v1", scenario="busy")
    env.reset(seed=seed)
    site, run_seed = env.unwrapped._episode.key
    names = ["collect-everything", "clock", "shoe", "mv", "mag", "are"]
    live = {n: run_episode(env, make_policy(n, "InsTestbed/AlignTiming-v1"), seed) for n in names}
    env.close()
    rec = tmp_path / "day"
    record = ["record", "--out", str(rec), "--format", "psins", "--scenario", "busy", "--imu", "navigation"]
    record += ["--lat", repr(site.lat_deg), "--lon", repr(site.lon_deg), "--azimuth", repr(site.azimuth_deg)]
    record += ["--slope-pitch", repr(site.slope_pitch_deg), "--slope-roll", repr(site.slope_roll_deg)]
    record += ["--seed", str(run_seed), "--settle", "5", "--duration", "121", "--timestep", "0.0025"]
    assert main(record) == 0
    capsys.readouterr()
    argv = ["rl", "evaluate", "--log", str(rec), "--imu", "navigation", "--json", "--out", str(tmp_path / "e")]
    assert main([*argv, *(a for n in names[1:] for a in ("--policy", n))]) == 0
    summary = strict_json.loads(capsys.readouterr().out)
    assert summary["log"]["episodes"] == 1 and summary["log"]["truth"]["heading_source"] == "the log's header"
    for n in names:
        got = summary["policies"][n]
        assert got["mean_return"] == pytest.approx(live[n]["return"], abs=SAME_DAY_RETURN_TOL), n
        assert abs(got["mean_time_s"] - live[n]["time_s"]) <= 0.5, n


@pytest.mark.slow
def test_a_saved_model_plays_a_log(psins_log, tmp_path, capsys):
    """A stable-baselines3 model file (untrained here: any policy with the agent's interface) on the log's
    episodes, as ModelPolicy plays it on the LogEnv directly."""
    sb3 = pytest.importorskip("stable_baselines3")
    from ins_testbed.envs.align_timing.log_env import LogEnv
    from ins_testbed.rl.policies import ModelPolicy

    env = LogEnv(read_any_log(psins_log), "navigation")
    path = tmp_path / "untrained.zip"
    sb3.PPO("MlpPolicy", env, seed=0, device="cpu").save(str(path))
    argv = ["rl", "evaluate", "--log", psins_log, "--imu", "navigation", "--policy", str(path), "--episodes", "2"]
    assert main([*argv, "--json"]) == 0
    got = strict_json.loads(capsys.readouterr().out)["policies"]["untrained"]
    want = [run_episode(env, ModelPolicy(path), j)["return"] for j in range(2)]
    assert got["episodes"] == 2 and got["mean_return"] == pytest.approx(sum(want) / 2, rel=1e-12)


def _csv_log(path, log, gyro_scale=1.0, units=True, t=None) -> str:
    """``log`` as the testbed's CSV (its header's units dropped with ``units=False``; rates times ``gyro_scale``)."""
    writers.write_csv(path, log.t if t is None else t, log.w_b * gyro_scale, log.f_b, lat_deg=LAT_DEG)
    if not units:
        lines = path.read_text().splitlines(keepends=True)
        path.write_text("".join(ln for ln in lines if not ln.startswith(("# gyro_units", "# accel_units"))))
    return str(path)


def _returns(capsys, argv) -> list[float]:
    assert main(["rl", "evaluate", *argv, "--imu", "navigation", "--policy", "mag", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    return [summary["policies"]["mag"]["mean_return"], summary["log"]["gaps_closed"]]


def test_a_log_is_read_with_the_options_align_takes(tmp_path, capsys):
    """``--log-units`` and ``--allow-gaps`` read a log as ``align --log`` reads it: the rates in deg/h give the
    same return as in rad/s (to rounding), and a 100 s jump in t is refused without ``--allow-gaps``, closed up
    and counted with it."""
    log = synthetic_log(seconds=130.0, seed=3)
    rad = _returns(capsys, ["--log", _csv_log(tmp_path / "rad.csv", log), "--lat", "40"])
    deg_h = _csv_log(tmp_path / "degh.csv", log, gyro_scale=180 / math.pi * 3600, units=False)
    got = _returns(capsys, ["--log", deg_h, "--log-units", "deg/h,m/s^2", "--lat", "40"])
    assert got[0] == pytest.approx(rad[0], abs=1e-6) and got[1] == rad[1] == 0
    t = log.t + 100.0 * (log.t > 65.0)
    gapped = _csv_log(tmp_path / "gap.csv", log, t=t)
    assert "gap" in refused(capsys, ["rl", "evaluate", "--log", gapped, "--imu", "navigation", "--policy", "mag"])
    assert _returns(capsys, ["--log", gapped, "--allow-gaps", "--lat", "40"]) == [pytest.approx(rad[0], abs=1e-6), 1]


def test_a_record_folder_gives_its_imu_spec(tmp_path, capsys):
    """A folder ``ins-testbed record`` wrote holds its IMU's spec: ``--imu`` may be left out (said on stderr)."""
    log = synthetic_log(seconds=130.0, seed=3)
    folder = tmp_path / "rec"
    folder.mkdir()
    _csv_log(folder / "imu.csv", log)
    (folder / "imu.toml").write_text(spec_toml(load_imu("navigation")))
    meta = {"format": "csv", "imu": "imu.csv", "imu_spec": "imu.toml", "lat_deg": LAT_DEG}
    (folder / "record.json").write_text(json.dumps(meta))
    assert main(["rl", "evaluate", "--log", str(folder), "--policy", "mag", "--json"]) == 0
    captured = capsys.readouterr()
    assert "--imu not given: the error spec the record holds" in captured.err
    summary = json.loads(captured.out)
    assert summary["log"]["imu"] == str(folder / "imu.toml")
    explicit = _returns(capsys, ["--log", str(folder)])  # --imu navigation: the same IMU, the same return
    assert summary["policies"]["mag"]["mean_return"] == explicit[0]
