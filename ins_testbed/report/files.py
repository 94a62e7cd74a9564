"""The CSV files the commands write, and the paper's set of outputs.

Each ``write_*_csv(data, path)`` writes one table of numbers; the columns carry their units in their
names (``_deg``, ``_arcsec``, ``_s``, ``_deg_h``, ``_ug``).  Every file is written whole or not at all
(:mod:`ins_testbed.report.atomic`).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ins_testbed.align import paper
from ins_testbed.report.atomic import atomic_output
from ins_testbed.report.atomic import write_text_atomic as write_text_atomic  # its home is report.atomic


def write_runs_csv(results: list[dict], path: Path, runs=None) -> None:
    """Monte Carlo: one row per run, its place and seed, its errors and predicted 1-sigmas (arcsec); ``runs``:
    the run index of each result (default 0, 1, ...; some are missing after an interruption)."""
    quantities = [key.removesuffix("_arcsec") for key in results[0]["error"]]
    fields = ["run", "lat_deg", "azimuth_deg", "slope_pitch_deg", "slope_roll_deg", "seed"]
    fields += [f"error_{q}_arcsec" for q in quantities] + [f"sigma_{q}_arcsec" for q in quantities]
    with atomic_output(path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(fields)
        for i, r in zip(range(len(results)) if runs is None else runs, results):
            s = r["scenario"]
            w.writerow(
                [
                    i,
                    s["site"]["lat_deg"],
                    s["site"]["azimuth_deg"],
                    s["site"]["slope_pitch_deg"],
                    s["site"]["slope_roll_deg"],
                    s["seed"],
                ]
                + [r["error"][f"{q}_arcsec"] for q in quantities]
                + [_csv_number(r["predicted_sigma"][f"{q}_arcsec"]) for q in quantities]  # withheld: empty
            )


def write_stats_csv(stats: dict, path: Path) -> None:
    """Monte Carlo: per quantity the mean and standard deviation of its error and the model's 1-sigma, arcsec;
    an empty cell where one is undefined (None or NaN: the standard deviation of one run)."""
    with atomic_output(path) as fh:
        fh.write("quantity,mean_arcsec,std_arcsec,predicted_sigma_arcsec\n")
        for k, s in stats.items():
            cells = ",".join(_cell(s[c]) for c in ("mean", "std", "predicted_sigma"))
            fh.write(f"{k.replace('_arcsec', '')},{cells}\n")


def write_grades_csv(grades: dict, path: Path) -> None:
    """Grade comparison: per IMU and averaging time (s), RMS latitude and azimuth errors and the model's, arcsec."""
    with atomic_output(path) as fh:
        fh.write("imu,averaging_time_s,lat_rms_arcsec,lat_model_arcsec,az_rms_arcsec,az_model_arcsec\n")
        for name, g in grades.items():
            for i, t in enumerate(g["times_s"]):
                fh.write(
                    f"{name},{t:g},{g['lat_rms'][i]!r},{g['lat_sigma'][i]!r},{g['az_rms'][i]!r},{g['az_sigma'][i]!r}\n"
                )


def write_detectors_csv(rows: list[dict], path: Path) -> None:
    """Stillness detectors: the rows of :func:`ins_testbed.envs.testbed.detect.summary_rows`, one per detector;
    an undefined figure (None) is an empty cell, and the ``KEY_note`` entries that say why are left to the JSON."""
    fields = list(dict.fromkeys(k for r in rows for k in r if not k.endswith("_note")))
    with atomic_output(path, newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


def write_allan_csv(curves: dict, path: Path) -> None:
    """Allan deviation per averaging time (s): gyro axes in deg/h, accelerometer axes in ug.

    ``curves`` maps ``"gyro"`` and ``"accel"`` to ``(taus, adev (m, 3), ...)`` on the same taus.
    """
    g_taus, g_adev, _ = curves["gyro"]
    _, a_adev, _ = curves["accel"]
    header = "tau_s,gyro_x_deg_h,gyro_y_deg_h,gyro_z_deg_h,accel_x_ug,accel_y_ug,accel_z_ug"
    with atomic_output(path) as fh:
        np.savetxt(fh, np.column_stack([g_taus, g_adev, a_adev]), delimiter=",", header=header, comments="", fmt="%.8g")


def write_table1_csv(rows, path: Path) -> None:
    """The paper's Table 1 recomputed (:func:`ins_testbed.align.paper.table1`), arcmin."""
    with atomic_output(path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["d_azimuth_arcmin", "d_lat_arcmin", "paper_d_lon_arcmin", "d_lon_arcmin", "diff_arcmin"])
        for r in rows:
            w.writerow([f"{r.d_azimuth:g}", f"{r.d_lat:g}", f"{r.paper_d_lon:.2f}", f"{r.d_lon:.4f}", f"{r.diff:+.4f}"])


def write_paper_outputs(out_dir) -> tuple[Path, Path, Path]:
    """Write ``table1.csv``, ``fig3_taylor.png`` and ``fig3_mean.png`` into ``out_dir`` (created).

    Returns
    -------
    tuple of Path
        The three files, in that order.

    Raises
    ------
    ValueError
        ``out_dir`` exists and is not a directory.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output directory {str(out)!r} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    from ins_testbed.report import plots  # matplotlib, only for the figures

    figures = [out / f"fig3_{method}.png" for method in paper.FIG3_FORMULAS]
    write_table1_csv(paper.table1(), out / "table1.csv")
    for method, path in zip(paper.FIG3_FORMULAS, figures):
        plots.save(plots.fig3_figure(method), path)
    return (out / "table1.csv", *figures)


def write_compare_runs_csv(results: list[dict], path: Path) -> None:
    """Method comparison: one row per run and method, its place and seed, errors and predicted 1-sigmas (arcsec)."""
    quantities = ("latitude", "azimuth", "roll", "pitch")
    fields = ["run", "method", "lat_deg", "azimuth_deg", "slope_pitch_deg", "slope_roll_deg", "seed"]
    fields += [f"error_{q}_arcsec" for q in quantities] + [f"sigma_{q}_arcsec" for q in quantities] + ["note"]
    with atomic_output(path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(fields)
        for r in results:
            site = r["scenario"]["site"]
            head = [r["run"], None, site["lat_deg"], site["azimuth_deg"], site["slope_pitch_deg"]]
            head += [site["slope_roll_deg"], r["scenario"]["seed"]]
            for m, v in r["methods"].items():
                head[1] = m
                w.writerow(
                    head
                    + [_csv_number(v["error"][f"{q}_arcsec"]) for q in quantities]
                    + [_csv_number(v["predicted_sigma"][f"{q}_arcsec"]) for q in quantities]
                    + [v.get("note", "")]
                )


def write_compare_stats_csv(stats: dict, path: Path) -> None:
    """Method comparison: per method and quantity the RMS, its standard error, the 95th percentile of the
    errors' size, the RMS predicted 1-sigma and the bound (arcsec), and the efficiency (bound^2 / MSE); empty
    where none (a latitude given)."""
    keys = ("runs", "rms", "rms_se", "p95", "mean", "predicted_sigma", "bound")
    with atomic_output(path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["method", "quantity", "runs"] + [f"{k}_arcsec" for k in keys[1:]] + ["efficiency"])
        for m, per in stats["final"].items():
            for q, s in per.items():
                w.writerow([m, q] + [_csv_number(s.get(k)) for k in keys] + [_csv_number(s.get("efficiency"))])


def write_compare_curves_csv(stats: dict, times_s, path: Path) -> None:
    """Method comparison: per method, quantity and averaging time (s) the RMS error, RMS predicted 1-sigma and
    the bound (the same for every method: RMS over the runs of their still-base limit)."""
    with atomic_output(path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["method", "quantity", "averaging_time_s", "rms_arcsec", "predicted_sigma_arcsec", "bound_arcsec"])
        for m, per in stats["curves"].items():
            for q, c in per.items():
                bound = stats.get("bound", {}).get(q, [None] * len(c["rms"]))
                for t, e, s, b in zip(times_s, c["rms"], c["predicted_sigma"], bound):
                    w.writerow([m, q, f"{t:g}", _csv_number(e), _csv_number(s), _csv_number(b)])


def _cell(v) -> str:
    """A number as a CSV cell, to the last digit (``repr``); empty for None or NaN."""
    v = _csv_number(v)
    return v if v == "" else repr(float(v))


def _csv_number(v):
    """A number for a CSV cell: empty for None or NaN (not a number here: e.g. a latitude given)."""
    return "" if v is None or (isinstance(v, float) and not np.isfinite(v)) else v
