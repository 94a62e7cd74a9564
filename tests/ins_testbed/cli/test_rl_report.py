"""``ins-testbed rl report``: the statistics of rl evaluate outputs, against numpy and scipy on the same files."""

import csv
import json

import numpy as np
import pytest
from scipy import stats as sps

from ins_testbed.cli import main
from ins_testbed.cli._rl_evaluate import _write_evaluation
from ins_testbed.rl.evaluation import EPISODE_COLUMNS, summarize
from tests.helpers import strict_json
from tests.helpers.cli import refused

SHORT = ["--env", "InsTestbed/AlignTiming-calm-v1", "--env-arg", "max_time_s=2", "--env-arg", "settle_s=1"]
FAST = ["--resamples", "200"]


@pytest.fixture(autouse=True)
def _no_returns_figure(monkeypatch):
    """The evaluator's writer without its returns.png (matplotlib's seconds; the report does not read it)."""
    monkeypatch.setattr("ins_testbed.report.plots.evaluation_figure", lambda summary: None)
    monkeypatch.setattr("ins_testbed.report.plots.save", lambda fig, path: None)


def _evaluation(path, returns: dict, seed_start=1_000_000, env_kwargs=None, reference=None, truth=()) -> None:
    """An evaluation folder as ``rl evaluate --out`` writes it (its own writer), of the returns given
    ``{policy: [return per day]}`` on days ``seed_start ..``."""
    rows = {}
    for name, values in returns.items():
        rows[name] = []
        for i, ret in enumerate(values):
            row = dict.fromkeys(EPISODE_COLUMNS, 0.0)
            row.update(policy=name, seed=seed_start + i, ended="finish", steps=1, failed=bool(ret < -3))
            row.update({"return": float(ret), "azimuth_error_arcsec": 1.0, "latitude_error_arcsec": 1.0})
            rows[name].append(row)
    reference = reference or next(iter(returns))
    n = len(next(iter(returns.values())))
    summary = {
        "env": "InsTestbed/AlignTiming-v1",
        "env_kwargs": env_kwargs or {},
        "seeds": [seed_start, seed_start + n - 1],
        "reference": reference,
        "policies": {
            k: {**summarize(r, rows[reference]), "params": {}, "reads_truth": k in truth} for k, r in rows.items()
        },
    }
    _write_evaluation(path, rows, summary)


def _report(capsys, *argv) -> dict:
    assert main(["rl", "report", *argv, *FAST, "--json"]) == 0
    return strict_json.loads(capsys.readouterr().out)


@pytest.mark.slow
def test_report_of_an_rl_evaluate_folder(tmp_path, capsys):
    ev, out = tmp_path / "ev", tmp_path / "report"
    argv = ["rl", "evaluate", *SHORT, "--policy", "finish-immediately", "--policy", "clock", "--policy", "oracle"]
    assert main([*argv, "--reference", "clock", "--episodes", "6", "--out", str(ev)]) == 0
    capsys.readouterr()
    report = _report(capsys, str(ev), "--out", str(out))
    with open(ev / "episodes.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    ret = {n: np.array([float(r["return"]) for r in rows if r["policy"] == n]) for n in ("clock", "oracle")}
    assert report["reference"] == "clock" and report["tasks"][0]["env"] == "InsTestbed/AlignTiming-calm-v1"
    assert report["tasks"][0]["seeds"] == [1_000_000, 1_000_005] and report["tasks"][0]["days"] == 6
    oracle = report["policies"]["oracle"]
    assert (oracle["runs"], oracle["episodes"], oracle["reads_truth"]) == (1, 6, True)
    assert oracle["mean"]["value"] == pytest.approx(ret["oracle"].mean())
    assert oracle["iqm"]["value"] == pytest.approx(sps.trim_mean(ret["oracle"], 0.25))
    assert oracle["mean_difference"]["value"] == pytest.approx((ret["oracle"] - ret["clock"]).mean())
    wins = (ret["oracle"] > ret["clock"]) + 0.5 * (ret["oracle"] == ret["clock"])
    assert oracle["probability_of_improvement"]["value"] == pytest.approx(wins.mean())
    assert report["policies"]["clock"]["probability_of_improvement"] is None
    assert json.loads((out / "report.json").read_text(encoding="utf-8")) == report
    with open(out / "report.csv", encoding="utf-8") as fh:
        table = {r["policy"]: r for r in csv.DictReader(fh)}
    assert set(table) == {"finish-immediately", "clock", "oracle"}
    assert float(table["oracle"]["iqm_low"]) == pytest.approx(oracle["iqm"]["low"])
    assert table["clock"]["mean_difference"] == ""
    assert (out / "profiles.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no temporary file left
    assert main(["rl", "report", str(ev), *FAST]) == 0
    printed = capsys.readouterr().out
    assert "| oracle (reads the truth) | 1 | 6 |" in printed and "P(> clock)" in printed


def test_runs_grouped_over_tasks_stratified(tmp_path, capsys):
    """Two tasks (other env arguments), two training seeds grouped as one policy: runs x days pooled."""
    rng = np.random.default_rng(0)
    a = {"mag": rng.normal(-2, 1, 8), "seed1/model": rng.normal(-1, 1, 8), "seed2/model": rng.normal(-1.5, 1, 8)}
    b = {k: rng.normal(-3, 1, 5) for k in a}
    _evaluation(tmp_path / "a", a, reference="mag")
    _evaluation(tmp_path / "b", b, reference="mag", env_kwargs={"imu": "tactical-fog"}, seed_start=1_000_100)
    report = _report(capsys, str(tmp_path / "a"), str(tmp_path / "b"), "--group", "ppo=seed*/model")
    assert [t["days"] for t in report["tasks"]] == [8, 5] and report["tasks"][1]["env_kwargs"] == {
        "imu": "tactical-fog"
    }
    ppo = report["policies"]["ppo"]
    assert set(report["policies"]) == {"mag", "ppo"}
    assert (ppo["runs"], ppo["days"], ppo["episodes"]) == (2, 13, 26)
    assert ppo["run_names"] == ["seed1/model", "seed2/model"]
    pooled = np.r_[a["seed1/model"], b["seed1/model"], a["seed2/model"], b["seed2/model"]]
    assert ppo["mean"]["value"] == pytest.approx(pooled.mean())
    assert ppo["median"]["value"] == pytest.approx(np.median(pooled))
    ref = np.r_[a["mag"], b["mag"]]
    runs = np.r_[[np.r_[a[k], b[k]] for k in ("seed1/model", "seed2/model")]]
    wins = (runs > ref) + 0.5 * (runs == ref)
    assert ppo["probability_of_improvement"]["value"] == pytest.approx(wins.mean())
    text = main(["rl", "report", str(tmp_path / "a"), str(tmp_path / "b"), "--group", "ppo=seed*/model", *FAST])
    assert text == 0 and "within each task" in capsys.readouterr().out


def test_one_evaluation_read_twice_and_policies_from_several_folders(tmp_path, capsys):
    rng = np.random.default_rng(1)
    days = {"mag": rng.normal(size=10), "oracle": rng.normal(size=10)}
    _evaluation(tmp_path / "base", days, reference="mag")
    once = _report(capsys, str(tmp_path / "base"))
    twice = _report(capsys, str(tmp_path / "base"), str(tmp_path / "base"))
    assert once["policies"] == twice["policies"]
    # a model evaluated in a folder of its own, with the reference on the same days: one report of three
    _evaluation(tmp_path / "model", {"mag": days["mag"], "ppo": rng.normal(size=10)}, reference="mag")
    three = _report(capsys, str(tmp_path / "base"), str(tmp_path / "model"))
    assert list(three["policies"]) == ["mag", "oracle", "ppo"]
    assert three["policies"]["oracle"] == once["policies"]["oracle"] | {
        "profile": three["policies"]["oracle"]["profile"]
    }


def _refused(capsys, argv) -> str:
    return refused(capsys, ["rl", "report", *argv])


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    rng = np.random.default_rng(2)
    _evaluation(tmp_path / "ok", {"mag": rng.normal(size=6), "mv": rng.normal(size=6)}, reference="mag")
    ok = str(tmp_path / "ok")
    (tmp_path / "empty").mkdir()
    assert "EVAL_DIR" in _refused(capsys, [str(tmp_path / "none")]) and "is not a folder" in _refused(
        capsys, [str(tmp_path / "none")]
    )
    assert "is not an rl evaluate output: it has no summary.json" in _refused(capsys, [str(tmp_path / "empty")])
    bad = tmp_path / "bad"
    _evaluation(bad, {"mag": rng.normal(size=6)})
    (bad / "summary.json").write_text("{not json", encoding="utf-8")
    assert "summary.json is not JSON" in _refused(capsys, [str(bad)])
    _evaluation(bad, {"mag": rng.normal(size=6)})
    text = (bad / "episodes.csv").read_text(encoding="utf-8").replace("return,", "score,", 1)
    (bad / "episodes.csv").write_text(text, encoding="utf-8")
    assert "episodes.csv has no column return" in _refused(capsys, [str(bad)])
    # the same policy name with other returns on the same days: two policies, not one
    _evaluation(tmp_path / "other", {"mag": rng.normal(size=6), "mv": rng.normal(size=6)}, reference="mag")
    assert "two policies of one name" in _refused(capsys, [ok, str(tmp_path / "other")])
    # a policy on days the reference lacks: no pairing
    _evaluation(tmp_path / "later", {"are": rng.normal(size=6)}, seed_start=1_000_050)
    err = _refused(capsys, [ok, str(tmp_path / "later"), "--reference", "mag"])
    assert "policy are lacks seed 1000000 of task 1, which the reference mag has" in err
    assert "--reference 'nope' is not among the policies (mag, mv)" in _refused(capsys, [ok, "--reference", "nope"])
    assert "paired against mag and are: give --reference" in _refused(capsys, [ok, str(tmp_path / "later")])
    assert "--group 'ppo': give NAME=PATTERN" in _refused(capsys, [ok, "--group", "ppo"])
    assert "--group ppo=seed* matches no policy" in _refused(capsys, [ok, "--group", "ppo=seed*"])
    assert "--resamples 50 is too few" in _refused(capsys, [ok, "--resamples", "50"])
    assert "--out /proc/x: cannot create" in _refused(capsys, [ok, "--out", "/proc/x"])
