"""Issue 14: ``--ray`` gives results identical, byte for byte, to local processes; a run that raises is
reported by its index and seed while the others finish (Ctrl-C and SIGTERM: ``test_ray_interrupt.py``).

One local Ray instance with 2 CPUs serves the tests of this module (started once: it takes 10-20 s on a
loaded machine).  The references are computed by the command in fresh processes, with ``--jobs 1`` and
``--jobs 2``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ins_testbed.envs.cli import main
from ins_testbed.envs.executors import FAIL_RUNS_ENV
from ins_testbed.envs.montecarlo import MonteCarlo

ray = pytest.importorskip("ray", reason='the cluster extra is not installed (pip install -e ".[cluster]")')
pytestmark = pytest.mark.xdist_group("ray")

EXE = str(Path(sys.executable).with_name("ins-testbed"))
RUNS = 16
MC = ["montecarlo", "--imu", "tactical-mems", "--runs", str(RUNS), "--duration", "5", "--settle", "1", "--seed", "4"]
RL = [
    "rl",
    "evaluate",
    "--env",
    "InsTestbed/AlignTiming-calm-v1",
    "--env-arg",
    "max_time_s=2",
    "--env-arg",
    "settle_s=1",
    "--policy",
    "shoe",
    "--policy",
    "random",
    "--episodes",
    "6",
]


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray instance with 2 CPUs for this module's in-process tests (the commands use it as it is)."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def _files(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.suffix in (".csv", ".json")}


def _command(argv, out: Path) -> tuple[str, dict]:
    """``ins-testbed argv --json --out out`` in a fresh process: (stdout, {csv/json file: bytes})."""
    p = subprocess.run([EXE, *argv, "--json", "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    return p.stdout, _files(out)


@pytest.fixture(scope="module")
def montecarlo_reference(tmp_path_factory):
    """The Monte Carlo's JSON and files with ``--jobs 1``, checked equal to ``--jobs 2``."""
    root = tmp_path_factory.mktemp("mc")
    one = _command([*MC, "--jobs", "1"], root / "jobs1")
    assert _command([*MC, "--jobs", "2"], root / "jobs2") == one
    return one


def test_montecarlo_on_ray_is_byte_identical_to_local_processes(local_ray, montecarlo_reference, tmp_path, capsys):
    assert main([*MC, "--ray", "--json", "--out", str(tmp_path)]) == 0
    text, files = montecarlo_reference
    assert capsys.readouterr().out == text
    assert _files(tmp_path) == files and set(files) == {"runs.csv", "stats.csv"}


def test_rl_evaluate_on_ray_is_byte_identical_to_one_and_two_processes(local_ray, tmp_path, capsys):
    one = _command([*RL, "--jobs", "1"], tmp_path / "jobs1")
    assert _command([*RL, "--jobs", "2"], tmp_path / "jobs2") == one
    assert main([*RL, "--ray", "--json", "--out", str(tmp_path / "ray")]) == 0
    assert (capsys.readouterr().out, _files(tmp_path / "ray")) == one


def test_a_failing_run_is_reported_by_seed_and_the_others_finish(
    local_ray, montecarlo_reference, tmp_path, capsys, monkeypatch
):
    monkeypatch.setenv(FAIL_RUNS_ENV, "3,12")
    assert main([*MC, "--ray", "--json", "--out", str(tmp_path)]) == 1
    out, err = capsys.readouterr()
    mc = MonteCarlo(imu="tactical-mems", runs=RUNS, duration=5.0, settle=1.0, seed=4)
    for i in (3, 12):
        line = f"ins-testbed montecarlo: run {i} (seed {mc.experiment(i).seed}) failed after 2 tries: RuntimeError:"
        assert line in err, err
    result = json.loads(out)
    assert result["finished"] == RUNS - 2 and [f["run"] for f in result["failed"]] == [3, 12]
    # the runs that finished are those of the full Monte Carlo, row for row
    rows = (tmp_path / "runs.csv").read_text().splitlines()
    full = montecarlo_reference[1]["runs.csv"].decode().splitlines()
    assert rows == [full[0]] + [full[1 + i] for i in range(RUNS) if i not in (3, 12)]


def test_compare_on_ray_is_byte_identical_to_local_processes(local_ray, tmp_path, capsys):
    """``compare`` fans out through the same executors: on Ray, runs K..K+N-1 give the bytes of ``--jobs 1``."""
    argv = ["compare", "--duration", "12", "--settle", "2", "--timestep", "5e-3", "--imu", "navigation"]
    argv += ["--runs", "3", "--seed-start", "1", "--json"]
    assert main([*argv, "--jobs", "1", "--out", str(tmp_path / "local")]) == 0
    local = capsys.readouterr().out
    assert main([*argv, "--ray", "--out", str(tmp_path / "ray")]) == 0
    assert capsys.readouterr().out == local
    assert _files(tmp_path / "ray") == _files(tmp_path / "local") and "runs.csv" in _files(tmp_path / "local")
