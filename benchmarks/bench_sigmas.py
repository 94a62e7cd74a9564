"""Benchmark: are the predicted 1-sigmas honest?  Each method's predicted 1-sigma against its Monte Carlo RMS.

For each scenario (``calm``, ``rocking``, ``settling``), ``--runs`` seeded simulations of ``--duration`` s with
the ``--imu`` IMU, every method of :data:`ins_testbed.studies.compare_run.METHODS` on each, exactly as
``ins-testbed compare --scenario S --imu IMU --runs N --seed-start K --duration D`` runs them
(:func:`ins_testbed.studies.compare.run_comparison`: ``i0`` and ``kf`` given the true latitude; ``coarse``,
``i0-nolat`` and ``smooth`` estimating it), and at each averaging time of ``--times`` (growing windows of the
same runs):

* the Monte Carlo RMS of the error, with its standard error (:func:`ins_testbed.studies.compare.error_stats`, the
  statistic of ``compare``'s tables), over the runs where the method gave a 1-sigma;
* the RMS over those runs of the method's own predicted 1-sigma;
* their ratio, 1-sigma / RMS, for latitude, azimuth, roll and pitch.  Acceptance: 0.8-1.25.  A cell is ``ok``
  within it, ``~`` outside it but within two standard errors of it (the ratio's relative standard error is the
  RMS's, about ``1 / sqrt(2 runs)`` for Gaussian errors: 0.10 for 50 runs), ``OFF`` beyond.

Where a method's output says it cannot predict its error there (``coarse`` on a window that ``auto``'s still
test finds swaying; ``i0-nolat`` where its hemisphere is uncertain), the runs it said so in are left out of the
ratio, and the cell says so instead of a number when it said so in every run.  It prints a Markdown table
(docs/results/methods.md holds one) and, with ``--figures DIR``, draws ``compare``'s error-against-averaging-time
figure (:func:`ins_testbed.report.plots.compare_figure`, the bound as a grey line) of each scenario to
``DIR/sigmas_<scenario>.png``.  ``--from-json`` reads a file written before a method joined
:data:`~ins_testbed.studies.compare_run.METHODS`: the table and figures then hold the methods it has.

    python benchmarks/bench_sigmas.py [--runs 50] [--duration 300] [--times 60 120 300] [--imu navigation]
        [--scenarios calm rocking settling] [--jobs 0] [--seed-start 2000] [--json FILE] [--figures DIR]
    python benchmarks/bench_sigmas.py --from-json FILE [--figures DIR]     (the table, with the run's wall time,
                                                                            and figures again)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ins_testbed.studies.compare import Comparison, compare_statistics, error_stats, run_comparison
from ins_testbed.studies.compare_run import COMPARE_QUANTITIES, LATITUDE_GIVEN, METHODS

LOW, HIGH = 0.8, 1.25


def _flag(ratio: float, rel_se: float) -> str:
    """``ok`` within [LOW, HIGH], ``~`` within two relative standard errors of it, ``OFF`` beyond."""
    if LOW <= ratio <= HIGH:
        return "ok"
    if LOW * (1 - 2 * rel_se) <= ratio <= HIGH * (1 + 2 * rel_se):
        return "~"
    return "OFF"


def _reason(note: str) -> str:
    """The short form of a method's note: what comes before its first colon ("window not still (...)" ->
    "window not still")."""
    head = note.split(":")[0]
    return head.split(" (")[0]


def cell_stats(results: list[dict], method: str, quantity: str, j: int) -> dict:
    """One cell: ``{"runs", "withheld", "reason", "rms", "rms_se", "sigma", "ratio", "flag"}`` (arcsec) of
    ``method``'s ``quantity`` at curve time index ``j`` over ``results`` (:func:`run_comparison`'s)."""
    key = f"{quantity}_arcsec"
    rows = [r["methods"][method] for r in results]
    e = np.array([r["curve_error"][key][j] for r in rows], dtype=float)
    s = np.array([r["curve_sigma"][key][j] for r in rows], dtype=float)
    notes = [(r.get("curve_sigma_note") or [None] * (j + 1))[j] for r in rows]
    withheld = [n for n, ee, ss in zip(notes, e, s) if n is not None and math.isfinite(ee) and not math.isfinite(ss)]
    st = error_stats(np.where(np.isfinite(s), e, np.nan), s, np.zeros(len(rows)))  # the runs that gave a 1-sigma
    out = {"runs": st["runs"], "withheld": len(withheld), "reason": _reason(withheld[0]) if withheld else None}
    out.update(rms=st["rms"], rms_se=st["rms_se"], sigma=st["predicted_sigma"], ratio=None, flag=None)
    if st["rms"] and st["predicted_sigma"] is not None:
        out["ratio"] = st["predicted_sigma"] / st["rms"]
        out["flag"] = _flag(out["ratio"], (st["rms_se"] or 0.0) / st["rms"])
    return out


def _fmt(x: float) -> str:
    return f"{x:.3g}" if x < 100 else f"{x:.0f}"


def cell_text(c: dict, total: int) -> str:
    """The table's entry of one cell (see :func:`markdown`)."""
    if c["runs"] == 0 and c["withheld"]:
        return f"cannot predict ({c['reason']})"
    if c["ratio"] is None:
        return "-"
    text = f"{_fmt(c['rms'])} ± {_fmt(c['rms_se'] or 0.0)} / {_fmt(c['sigma'])}: **{c['ratio']:.2f}** {c['flag']}"
    if c["withheld"]:
        text += f" ({c['reason']} in {c['withheld']} of {total})"
    return text


def scenario_cells(results: list[dict], times_s, times_wanted) -> dict:
    """``{method: {quantity: {t: cell}}}`` of one scenario's runs (a latitude given is left out)."""
    idx = [int(np.argmin(np.abs(np.asarray(times_s) - t))) for t in times_wanted]
    out = {}
    for m in (m for m in METHODS if m in results[0]["methods"]):
        out[m] = {}
        for q in COMPARE_QUANTITIES:
            if q == "latitude" and m in LATITUDE_GIVEN:
                continue
            out[m][q] = {f"{t:g}": cell_stats(results, m, q, i) for t, i in zip(times_wanted, idx)}
    return out


def markdown(cells: dict, times_wanted, runs: int, imu: str, wall_s: float | None) -> str:
    """The Markdown table: a row per scenario, method and quantity, a column per averaging time; each entry
    ``RMS ± SE / 1-sigma: ratio flag`` (arcsec)."""
    head = "| scenario | method | quantity | " + " | ".join(f"{t:g} s" for t in times_wanted) + " |"
    lines = [head, "|" + "---|" * (3 + len(times_wanted))]
    counts = {"ok": 0, "~": 0, "OFF": 0, "cannot predict": 0}
    for sc, tab in cells.items():
        for m, qs in tab.items():
            for q, by_t in qs.items():
                texts = [cell_text(by_t[f"{t:g}"], runs) for t in times_wanted]
                for c in by_t.values():
                    key = c["flag"] or ("cannot predict" if c["withheld"] else None)
                    if key:
                        counts[key] += 1
                lines.append(f"| {sc} | {m} | {q} | " + " | ".join(texts) + " |")
    lines.append("")
    wall = "" if wall_s is None else f"; {wall_s:.0f} s wall"
    lines.append(
        f"Arcsec, RMS ± its standard error / RMS predicted 1-sigma over the runs that gave one: **1-sigma / RMS** "
        f"(ok: 0.8-1.25; ~: within two standard errors of it; OFF: beyond). {runs} runs a scenario, {imu} IMU. "
        f"Cells: {counts['ok']} ok, {counts['~']} ~, {counts['OFF']} OFF, {counts['cannot predict']} cannot "
        f"predict{wall}."
    )
    return "\n".join(lines)


def _write_atomic(path: Path, write) -> None:
    """Write ``path`` through a temporary file in its folder, renamed onto it when complete."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # a file's usual mode, not mkstemp's private 0600
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _with_every_method(results: list[dict], n_times: int) -> list[dict]:
    """``results`` with an all-NaN entry for each method of :data:`METHODS` they lack (a file written before the
    method was compared), so that :func:`compare_statistics` takes them; the figure leaves those out."""
    nan_q = {f"{q}_arcsec": math.nan for q in COMPARE_QUANTITIES}
    curve = {f"{q}_arcsec": [math.nan] * n_times for q in COMPARE_QUANTITIES}
    blank = {"error": nan_q, "predicted_sigma": nan_q, "curve_error": curve, "curve_sigma": curve}
    return [r | {"methods": {m: r["methods"].get(m, blank) for m in METHODS}} for r in results]


def figures(raw: dict, out_dir: Path, runs: int, imu: str) -> list[Path]:
    """``compare``'s figure of each scenario's runs: ``out_dir/sigmas_<scenario>.png``."""
    from ins_testbed.report import plots

    paths = []
    for sc, (times_s, results) in raw.items():
        stats = compare_statistics(_with_every_method(results, len(times_s)))
        present = results[0]["methods"] if results else {}
        stats["curves"] = {m: c for m, c in stats["curves"].items() if m in present}
        title = f"{sc}: RMS error and predicted 1-sigma against averaging time, {runs} runs, {imu} IMU"
        path = out_dir / f"sigmas_{sc}.png"
        fig = plots.compare_figure(stats["curves"], times_s, title, stats["bound"])
        _write_atomic(path, lambda tmp, fig=fig: plots.save(fig, tmp))
        paths.append(path)
    return paths


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=int, default=50)
    p.add_argument("--duration", type=float, default=300.0)
    p.add_argument("--times", type=float, nargs="+", default=[60.0, 120.0, 300.0])
    p.add_argument("--imu", default="navigation")
    p.add_argument("--scenarios", nargs="+", default=["calm", "rocking", "settling"])
    p.add_argument("--jobs", type=int, default=0)
    p.add_argument("--seed-start", type=int, default=2000)
    p.add_argument("--json", default=None, help="also write the cells and every run's result to this file")
    p.add_argument("--from-json", default=None, help="the table (and --figures) from a --json file, no runs")
    p.add_argument("--figures", default=None, help="folder for sigmas_<scenario>.png")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    if args.from_json:
        with open(args.from_json, encoding="utf-8") as fh:
            doc = json.load(fh)
        args.runs, args.imu, args.times = doc["runs"], doc["imu"], doc["times_s"]
        raw = {sc: (np.asarray(v["times_s"]), v["results"]) for sc, v in doc["raw"].items()}
    else:
        if max(args.times) > args.duration:
            p.error(f"--times {max(args.times):g} s exceeds --duration {args.duration:g} s")
        raw = {}
        for sc in args.scenarios:
            study = Comparison(
                scenario=sc, imu=args.imu, runs=args.runs, seed_start=args.seed_start, duration=args.duration
            )
            raw[sc] = (study.times_s, run_comparison(study, jobs=args.jobs))
            print(f"{sc}: {args.runs} runs done at {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    cells = {sc: scenario_cells(results, times_s, args.times) for sc, (times_s, results) in raw.items()}
    wall = doc.get("wall_s") if args.from_json else time.perf_counter() - t0  # the run's own wall time
    print(markdown(cells, args.times, args.runs, args.imu, wall))
    if args.json and not args.from_json:
        doc = {"runs": args.runs, "imu": args.imu, "times_s": list(args.times), "wall_s": wall, "cells": cells}
        doc["raw"] = {sc: {"times_s": list(map(float, t)), "results": r} for sc, (t, r) in raw.items()}
        _write_atomic(Path(args.json), lambda tmp: Path(tmp).write_text(json.dumps(doc, default=float), "utf-8"))
    if args.figures:
        for path in figures(raw, Path(args.figures), args.runs, args.imu):
            print(f"wrote {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
