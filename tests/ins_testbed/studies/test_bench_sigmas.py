"""``benchmarks/bench_sigmas.py``: the table of predicted 1-sigma against Monte Carlo RMS, and its ``--from-json``
on a file written before a method joined the comparison (no KeyError; the table and the figure hold the methods
the file has)."""

import importlib.util
import json
import math
from pathlib import Path

import pytest

from ins_testbed.studies.compare_run import COMPARE_QUANTITIES, METHODS

BENCH = Path(__file__).resolve().parents[3] / "benchmarks" / "bench_sigmas.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_sigmas", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _run(i: int, err: float, sigma: float, methods) -> dict:
    times = [60.0, 120.0]
    q_err = {f"{q}_arcsec": err for q in COMPARE_QUANTITIES}
    q_sig = {f"{q}_arcsec": sigma for q in COMPARE_QUANTITIES}
    entry = {
        "error": q_err,
        "predicted_sigma": q_sig,
        "curve_error": {k: [v] * len(times) for k, v in q_err.items()},
        "curve_sigma": {k: [v] * len(times) for k, v in q_sig.items()},
    }
    bound = {"final": dict(q_sig), "curve": {k: [v] * len(times) for k, v in q_sig.items()}}
    return {"run": i, "methods": {m: entry for m in methods}, "bound": bound}


def test_from_json_takes_a_file_without_a_later_method(tmp_path, capsys):
    old = [m for m in METHODS if m != "smooth"]  # a file written before smooth was compared
    results = [_run(0, 3.0, 5.0, old), _run(1, -4.0, 5.0, old)]
    doc = {"runs": 2, "imu": "navigation", "times_s": [60.0, 120.0], "wall_s": 1234.4}
    doc["raw"] = {"calm": {"times_s": [60.0, 120.0], "results": results}}
    path = tmp_path / "old.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    assert _bench().main(["--from-json", str(path), "--figures", str(tmp_path / "img")]) == 0
    text = capsys.readouterr().out
    assert (tmp_path / "img" / "sigmas_calm.png").stat().st_size > 0
    rows = [line for line in text.splitlines() if line.startswith("| calm |")]
    assert {r.split("|")[2].strip() for r in rows} == set(old)  # smooth absent, not a KeyError
    rms = math.sqrt((9.0 + 16.0) / 2.0)
    az = next(r for r in rows if r.split("|")[2].strip() == "i0" and r.split("|")[3].strip() == "azimuth")
    assert f"**{5.0 / rms:.2f}**" in az  # 1-sigma / RMS: 5 / 3.54 = 1.41, beyond 1.25
    assert "OFF" not in az and "~" in az  # within two standard errors of the band (the RMS's SE here: 14 %)
    assert text.rstrip().endswith("; 1234 s wall.")  # the run's own wall time, from the file


@pytest.mark.parametrize("method", ["smooth"])
def test_the_table_takes_every_compared_method(method):
    """The methods come from compare's list: smooth is in the table of a file that has it."""
    bench = _bench()
    results = [_run(0, 3.0, 5.0, METHODS), _run(1, -4.0, 5.0, METHODS)]
    cells = bench.scenario_cells(results, [60.0, 120.0], [60.0, 120.0])
    assert method in cells and set(cells[method]) == set(COMPARE_QUANTITIES)
