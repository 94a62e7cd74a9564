"""Every text table the command line prints, made from the numbers the computations return.

Each function returns the table as one string (lines joined by newlines, no trailing newline), ready
for ``print``; angles are in the units named in the column heads.
"""

from __future__ import annotations

import math
import textwrap

from ins_testbed.align import paper
from ins_testbed.report.units import ALLAN_UNITS


def alignment_table(result: dict) -> str:
    """``ins-testbed align``: the run, then truth (deg), estimate (deg), error and predicted 1-sigma (arcsec).

    ``result`` is the ``align --json`` object (:func:`ins_testbed.envs.testbed.experiment.run_experiment`).
    """
    sc = result["scenario"]
    lines = [
        f"site lat {sc['site']['lat_deg']:g} deg, lon {sc['site']['lon_deg']:g} deg, vehicle azimuth "
        f"{sc['site']['azimuth_deg']:g} deg, slope "
        f"{sc['site']['slope_pitch_deg']:g}/{sc['site']['slope_roll_deg']:g} deg; "
        f"IMU {sc['imu']}, {sc['duration']:g} s averaged after {sc['settle']:g} s settling",
        f"reference point lat {sc['ref_lat_deg']:.6f} deg, lon {sc['ref_lon_deg']:.6f} deg, "
        f"rhumb formula {sc['rhumb']}",
    ]
    w = result.get("window")
    if w and (sc.get("scenario", "calm") != "calm" or w["method"] != "all"):
        still = f", truly still {100 * w['truth_still_fraction']:.1f} %" if "truth_still_fraction" in w else ""
        lines.append(
            f"scenario {sc.get('scenario')}: aligned on {w['samples']} samples "
            f"({100 * w['accepted_fraction']:.1f} % accepted by window {w['method']}{still})"
        )
    if w and w.get("saturated_samples"):
        lines.append(
            f"warning: {w['saturated_samples']} of the aligned samples saturated the IMU (clipped at its range)"
        )
    m = result.get("method")
    if m and (m["asked"] != "coarse" or m["ran"] != "coarse"):
        from ins_testbed.align.logs.alignment import method_line

        lines.append(method_line(m))
    sigma = result["predicted_sigma"]
    note = next((sigma[k] for k in sigma if k.endswith("_note")), None)  # a 1-sigma the method cannot predict
    lines += [
        *([f"1-sigma: {note}"] if note else []),
        "",
        f"{'':10s} {'truth [deg]':>15s} {'estimate [deg]':>15s} {'error [arcsec]':>15s} {'1-sigma [arcsec]':>17s}",
    ]
    for k in (key.removesuffix("_arcsec") for key in result["error"]):
        s = sigma[k + "_arcsec"]
        s_text = "n/a" if s is None or not math.isfinite(s) else f"{s:.4f}"
        lines.append(
            f"{k:10s} {result['truth'][k + '_deg']:15.7f} {result['estimate'][k + '_deg']:15.7f} "
            f"{result['error'][k + '_arcsec']:15.4f} {s_text:>17s}"
        )
    return "\n".join(lines)


def monte_carlo_table(mc, stats: dict, failed: tuple = ()) -> str:
    """``ins-testbed montecarlo``: the study, then per quantity the error statistics (arcsec) beside the model.

    ``mc`` is the :class:`ins_testbed.studies.montecarlo.MonteCarlo`, ``stats`` its
    :func:`ins_testbed.studies.montecarlo.statistics` over the runs that finished; ``failed``: the indices of the
    runs that failed (the header then counts the finished ones: ``14 of 16 runs (2 failed: runs 3, 12)``).
    """
    failed = sorted(failed)
    runs = f"{mc.runs} runs"
    if failed:
        which = f"run{'s' if len(failed) > 1 else ''} {', '.join(map(str, failed))}"
        runs = f"{mc.runs - len(failed)} of {runs} ({len(failed)} failed: {which})"
    lines = [
        f"IMU {mc.imu}: {runs}, {mc.duration:g} s averaging after {mc.settle:g} s settling, latitude "
        f"{mc.lat_range_deg[0]:g}..{mc.lat_range_deg[1]:g} deg, slopes within +-{mc.max_slope_deg:g} deg",
        f"{'error [arcsec]':16s} {'mean':>12s} {'std':>12s} {'model 1-sigma':>14s} {'std/model':>10s} "
        f"{'std(err/sigma)':>15s}",
    ]
    for k, s in stats.items():
        sigma = s["predicted_sigma"]  # None, or of some runs only (predicted_sigma_note), where it was withheld
        whole = s["std"] is not None and sigma is not None and sigma > 0 and "predicted_sigma_note" not in s
        ratio = s["std"] / sigma if whole else None
        std = "n/a" if s["std"] is None else f"{s['std']:.4g}"
        model = "n/a" if sigma is None else f"{sigma:.4g}"
        lines.append(
            f"{k.replace('_arcsec', ''):16s} {s['mean']:12.4g} {std:>12s} {model:>14s} "
            f"{_ratio(ratio):>10s} {_ratio(s['normalized_std']):>15s}"
        )
    notes = {
        f"std(err/sigma){' n/a' if s['normalized_std'] is None else ''}: {s['normalized_std_note']}"
        for s in stats.values()
        if s.get("normalized_std_note")
    }
    lines += sorted(notes)
    return "\n".join(lines)


def _ratio(v) -> str:
    """A ratio to 3 decimals, or ``n/a`` where it is undefined (None)."""
    return "n/a" if v is None else f"{v:.3f}"


def angle(arcsec: float) -> str:
    """An angle given in arcsec, written in the unit that reads best: arcsec, arcmin or deg."""
    if arcsec != arcsec:
        return "n/a"
    if arcsec > 180 * 3600:
        return "(nonlinear)"  # a first-order model past 180 deg says only: far beyond linear
    if arcsec < 60:
        return f'{arcsec:.2g}"'
    if arcsec < 3600:
        return f"{arcsec / 60:.3g}'"
    return f"{arcsec / 3600:.3g} deg"


def grades_table(grades: dict, lat_deg: float, runs: int) -> str:
    """``ins-testbed montecarlo --imu all``: RMS latitude and azimuth error per IMU grade and averaging time,
    the error model's 1-sigma in brackets, and the verdict on latitude.

    ``grades`` is :func:`ins_testbed.studies.montecarlo.grade_comparison`'s result (``runs`` runs per grade
    at ``lat_deg`` deg).
    """
    times = next(iter(grades.values()))["times_s"]
    head = "".join(f"{f'{t:g} s':>22s}" for t in times)

    def cells(g, rms, sigma):
        return "".join(f"{angle(g[rms][i]):>11s} ({angle(g[sigma][i])})".rjust(22) for i in range(len(times)))

    lines = [
        f"IMU grades at latitude {lat_deg:g} deg, {runs} runs each: RMS error (error model in brackets)",
        f"{'latitude':14s}{head}   verdict after {times[-1]:g} s",
    ]
    lines += [f"{name:14s}{cells(g, 'lat_rms', 'lat_sigma')}   {g['verdict']}" for name, g in grades.items()]
    lines.append(f"{'azimuth':14s}{head}")
    lines += [f"{name:14s}{cells(g, 'az_rms', 'az_sigma')}" for name, g in grades.items()]
    return "\n".join(lines)


def detectors_table(
    rows: list[dict],
    *,
    scenario,
    imu: str,
    duration_s: float,
    settle_s: float,
    still_fraction: float,
    window_s: float,
    false_alarm_p: float,
) -> str:
    """``ins-testbed detect``: the run, then per stillness detector its threshold, precision, recall, F1,
    latency (s) and the transitions it missed.

    ``rows`` are :func:`ins_testbed.envs.testbed.detect.summary_rows` (None: not defined), ``scenario`` the
    :class:`ins_testbed.envs.testbed.scenarios.Scenario`, ``still_fraction`` the truly still share of samples.
    """

    def f(v, fmt):
        return format(v, fmt) if v is not None else "n/a"

    lines = [
        f"scenario {scenario.name} ({scenario.description or 'no description'})",
        f"IMU {imu}; {duration_s:g} s scored after {settle_s:g} s settling; truly still "
        f"{100 * still_fraction:.1f} % of samples; window {window_s:g} s, false-alarm p {false_alarm_p:g}",
        f"{'detector':9s} {'threshold':>10s} {'precision':>10s} {'recall':>8s} {'f1':>7s} "
        f"{'latency mean [s]':>17s} {'max [s]':>8s} {'missed':>7s}",
    ]
    for r in rows:
        lines.append(
            f"{r['detector']:9s} {f(r['threshold'], '10.3g')} {f(r['precision'], '10.3f')} {f(r['recall'], '8.3f')} "
            f"{f(r['f1'], '7.3f')} {f(r['latency_mean_s'], '17.2f')} {f(r['latency_max_s'], '8.2f')} "
            f"{r['n_missed']:>4d}/{r['n_transitions']}"
        )
    return "\n".join(lines)


def _cell(v: float) -> str:
    return f"{'not resolved':>14}" if not math.isfinite(v) else f"{v:14.5g}"


def allan_table(
    spec,
    curves: dict,
    fits: dict,
    *,
    duration_s: float,
    rate_hz: float,
    seed: int,
    physics_dt_s: float,
    saturated_samples: int,
) -> str:
    """``ins-testbed allan``: per sensor, the white noise, bias instability and rate random walk fitted to
    each axis and to the three pooled, beside the configured figures, in datasheet units (:data:`ALLAN_UNITS`).

    ``curves`` maps ``"gyro"`` and ``"accel"`` to ``(taus, adev, SI error figures)``; ``fits`` maps them to
    ``(per-axis NoiseFits, pooled NoiseFit)`` of :func:`ins_testbed.align.allan.fit_noise_terms`.
    """
    lines = [
        f"IMU {spec.name}: {spec.description}",
        f"static record {duration_s:g} s at {rate_hz:g} Hz (physics step {physics_dt_s * 1e3:g} ms), "
        f"seed {seed}" + (f"; {saturated_samples} saturated samples" if saturated_samples else ""),
    ]
    for key, (_, _, si) in curves.items():
        u = ALLAN_UNITS[key]
        per_axis, pooled = fits[key]
        rows = [  # label, configured, fitted getter, size of the datasheet unit
            (u.white, si.white / u.si, lambda f: f.white, u.white_size),
            (f"bias instability [{u.unit}]", si.bias_instability / u.si, lambda f: f.bias_instability, 1.0),
            (u.rrw, si.rrw / u.si, lambda f: f.rrw, u.rrw_size),
        ]
        lines.append(f"\n{key:<6}{'term':<30}{'configured':>14}{'x':>14}{'y':>14}{'z':>14}{'xyz pooled':>14}  error")
        for label, cfg, get, size in rows:
            pool = get(pooled) / size
            cfg = cfg / size
            err = f"{(pool / cfg - 1) * 100:+6.1f}%" if cfg > 0 and math.isfinite(pool) else ""
            lines.append(
                f"{'':<6}{label:<30}{cfg:14.5g}"
                + "".join(_cell(get(f) / size) for f in per_axis)
                + _cell(pool)
                + "  "
                + err
            )
    lines.append(
        "\n(not resolved: the term never carries half the fitted Allan variance within a twentieth of the record,"
        "\n the record pins it to no better than 5 %, or the curve dips under it: the record does not reach it)"
    )
    return "\n".join(lines)


def paper_table(rows, sphere: dict, fig3_max: dict) -> str:
    """``ins-testbed paper``: Table 1 recomputed beside the paper's values (arcmin), the Table-1 case on
    the sphere and the ellipsoid, and the largest error of each Fig. 3 formula per latitude (arcmin).

    ``rows`` are :func:`ins_testbed.align.paper.table1`, ``sphere``
    :func:`ins_testbed.align.paper.sphere_vs_ellipsoid`, ``fig3_max`` maps each Fig. 3 method to
    :func:`ins_testbed.align.paper.fig3_max_error`.
    """
    c = paper.PAPER_TABLE1_CASE
    lines = [
        f"Table 1: lambda0 = {c['lon0_deg']:g} deg, phi0 = {c['lat0_deg']:g} deg, phi = {c['lat_deg']:g} deg, "
        f"A = {c['azimuth_deg']:g} deg; arc minutes, formula (11)",
        f"{'dA':>6} {'dphi':>6} {'paper dlambda':>14} {'(11) dlambda':>13} {'diff':>8}",
    ]
    lines += [f"{r.d_azimuth:6g} {r.d_lat:6g} {r.paper_d_lon:14.2f} {r.d_lon:13.4f} {r.diff:+8.4f}" for r in rows]
    lines += [
        f"max |diff| = {max(abs(r.diff) for r in rows):.4f} arcmin",
        f"longitude difference of the Table-1 case: sphere (7) {sphere['sphere_deg']:.5f} deg, "
        f"WGS-84 ellipsoid {sphere['ellipsoid_deg']:.5f} deg ({sphere['diff_arcmin']:.3f} arcmin apart)",
    ]
    for method, worst in fig3_max.items():
        per_lat = ", ".join(f"phi {lat:g} deg {v:.3f}" for lat, v in zip(paper.FIG3_LATS_DEG, worst))
        lines.append(f"Fig. 3 {method}: max |error| over |A| <= 85 deg, arcmin: {per_lat}")
    return "\n".join(lines)


def imu_presets_table(specs: dict) -> str:
    """``ins-testbed imus``: each IMU preset's key figures in datasheet units (1-sigma) and its source.

    ``specs`` maps preset names to :class:`ins_testbed.models.imu.ImuSpec`.
    """
    head = f"{'name':<14} {'gyro bias':>10} {'gyro BI':>9} {'ARW':>8} {'acc bias':>9} {'acc BI':>7} {'VRW':>7}  source"
    units = f"{'':<14} {'deg/h':>10} {'deg/h':>9} {'deg/rt-h':>8} {'ug':>9} {'ug':>7} {'ug/rtHz':>7}"
    lines = [head, units]
    for name, s in specs.items():
        g, a = s.gyro, s.accel
        lines.append(
            f"{name:<14} {g.bias_deg_h:>10.4g} {g.bias_instability_deg_h:>9.4g} {g.arw_deg_rth:>8.4g} "
            f"{a.bias_ug:>9.4g} {a.bias_instability_ug:>7.4g} {a.vrw_ug_rthz:>7.4g}  {s.source}"
        )
    return "\n".join(lines)


def scenarios_table(scenarios: dict, duration_s: float) -> str:
    """``ins-testbed scenarios``: each scenario's description and the events (s) it schedules in a run of
    ``duration_s`` s.

    ``scenarios`` maps preset names to :class:`ins_testbed.envs.testbed.scenarios.Scenario`.
    """
    lines = []
    for name, sc in scenarios.items():
        lines.append(f"{name}:")
        lines.append(textwrap.indent(textwrap.fill(sc.description or "(no description)", 96), "    "))
        for t0, t1, text in sc.events():
            end = "end of run" if t1 == float("inf") or t1 >= duration_s else f"{t1:.2f} s"
            lines.append(f"      {t0:7.2f} s .. {end:>10s}  {text}")
    return "\n".join(lines)


def compare_table(study, stats: dict) -> str:
    """``ins-testbed compare``: per quantity and method, the RMS (with its standard error) and 95th percentile
    of the errors beside the RMS of the method's own predicted 1-sigma and the bound, arcsec, and the
    method's efficiency (bound^2 / MSE).

    ``study`` is the :class:`ins_testbed.studies.compare.Comparison`, ``stats`` the ``"final"`` part of
    :func:`ins_testbed.studies.compare.compare_statistics`.
    """
    lo, hi = study.lat_range_deg
    lat = f"{lo:g}" if lo == hi else f"{lo:g}..{hi:g}"
    lines = [
        f"scenario {study.scenario}, IMU {study.imu}: runs {study.seed_start}..{study.seed_start + study.runs - 1}, "
        f"{study.duration:g} s window after {study.settle:g} s settling, latitude {lat} deg",
        f"{'[arcsec]':10s} {'method':9s} {'RMS':>11s} {'+-se':>9s} {'95th pct':>11s} {'1-sigma':>11s} "
        f"{'RMS/sigma':>10s} {'bound':>11s} {'efficiency':>10s} {'runs':>5s}",
    ]
    for q in ("latitude", "azimuth", "roll", "pitch"):
        for m, per in stats.items():
            s = per[q]
            if s["rms"] is None:
                why = "given" if q == "latitude" and "given" in s.get("note", "") else "n/a"
                lines.append(f"{q:10s} {m:9s} {why:>11s}")
                continue
            sigma = s["predicted_sigma"]
            ratio = s["rms"] / sigma if sigma is not None and sigma > 0 else None
            sigma_text = "n/a" if sigma is None else f"{sigma:.4g}"
            bound = "n/a" if s.get("bound") is None else f"{s['bound']:.4g}"
            lines.append(
                f"{q:10s} {m:9s} {s['rms']:11.4g} {_se(s['rms_se']):>9s} {s['p95']:11.4g} "
                f"{sigma_text:>11s} {_ratio(ratio):>10s} {bound:>11s} {_ratio(s.get('efficiency')):>10s} "
                f"{s['runs']:5d}"
            )
            if "predicted_sigma_note" in s:
                lines.append(f"{'':10s} {m:9s} 1-sigma: {s['predicted_sigma_note']}")
    lines.append("1-sigma: RMS over runs of the method's own prediction (coarse's: the still-vehicle bound);")
    lines.append("bound: the limit of a still-base alignment on the same runs (white-noise Cramer-Rao bound and")
    lines.append("bias floor, as `ins-testbed bound` prints it); efficiency: bound^2 / MSE, 1 for an efficient method;")
    lines.append("runs: those where the method gave a number (it refuses data it cannot align: see runs.csv)")
    return "\n".join(lines)


def _se(v) -> str:
    """A standard error as the compare table prints it; n/a where it is undefined (one run)."""
    return "n/a" if v is None else f"{v:.2g}"
