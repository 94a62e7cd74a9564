"""Every figure of the testbed, drawn with matplotlib's object API on an Agg canvas (no pyplot).

Each ``*_figure`` function takes the numbers a computation returned and gives back a
:class:`matplotlib.figure.Figure`; :func:`save` writes it as a PNG at the resolution it was drawn for.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ins_testbed.align import paper
from ins_testbed.models.units import FLICKER_FLOOR
from ins_testbed.report.atomic import atomic_output
from ins_testbed.report.ticks import ANGLE_SYMBOLS, angle_unit, finish, linear_axis, plain_number
from ins_testbed.report.units import ALLAN_UNITS

#: Angles past this (180 deg, arcsec) are beyond what a first-order error model describes.
NONLINEAR_ARCSEC = 180.0 * 3600.0
#: Line colours of the grade comparison, one per IMU preset in order.
GRADE_COLORS = ("tab:green", "tab:blue", "tab:orange", "tab:red", "tab:purple")


def _figure(figsize: tuple[float, float], dpi: float) -> Figure:
    # Figure + Agg canvas directly: no pyplot, so no global backend switch for the caller.
    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: Path) -> None:
    """Write ``fig`` as a PNG to ``path`` at the resolution (dpi) it was drawn for, whole or not at all
    (:func:`~ins_testbed.report.atomic.atomic_output`)."""
    with atomic_output(path, binary=True) as fh:
        fig.savefig(fh, format="png", dpi=fig.dpi)


def errors_figure(results: list[dict], stats: dict, title: str) -> Figure:
    """Monte Carlo: histogram of each error with the error model's predicted normal density over it.

    ``results`` are the runs' ``align --json`` objects, ``stats`` their
    :func:`ins_testbed.studies.montecarlo.statistics` (one panel per quantity, in its order; errors in
    arcsec, each panel drawn in arcsec, arcmin or deg by its size).
    """
    fig = _figure((14, 3.6), 110)
    axes = fig.subplots(1, len(stats))
    for ax, key in zip(np.atleast_1d(axes), stats):
        q = key.removesuffix("_arcsec")
        e = np.array([r["error"][key] for r in results], dtype=float)
        st = stats[key]
        s = st["predicted_sigma"] or 0.0  # None where every run withheld it (coarse on windows not still): n/a
        linear = 0 < s < NONLINEAR_ARCSEC  # a first-order model past 180 deg says only: far beyond linear
        spread = max(float(np.max(np.abs(e))), 1e-9)
        half = 1.05 * max(spread, min(4 * s, 2 * spread) if linear else 0.0)  # the data fill at least half
        unit, size = angle_unit(half)
        ax.hist(
            e / size, bins=max(10, int(np.sqrt(len(e)))), density=True, color="tab:blue", alpha=0.6, label="Monte Carlo"
        )
        if linear:
            x = np.linspace(-half, half, 300)
            pdf = np.exp(-0.5 * ((x - st["mean"]) / s) ** 2) / (s * math.sqrt(2 * math.pi))
            ax.plot(x / size, pdf * size, "r-", label="error model")
        sym = ANGLE_SYMBOLS[unit]
        model = f"{plain_number(s / size)}{sym}" if linear else ("beyond linear" if s > 0 else "n/a")
        ax.set_xlim(-half / size, half / size)
        std = "n/a" if st["std"] is None else f"{plain_number(st['std'] / size)}{sym}"
        ax.set_title(f"{q}\nstd {std}, model {model}", fontsize=9)
        ax.set_xlabel(f"{q} error [{unit}]")
        ax.set_ylabel(f"density [1/{unit}]", fontsize=8)
        finish(ax, xbins=4, ybins=5)
    np.atleast_1d(axes)[0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def grades_figure(grades: dict, lat_deg: float) -> Figure:
    """Latitude and azimuth accuracy (arcmin) against averaging time (s), one line per IMU grade (log-log).

    ``grades`` is :func:`ins_testbed.studies.montecarlo.grade_comparison`'s result at ``lat_deg`` (deg).
    """
    fig = _figure((12, 4.5), 110)
    ax_lat, ax_az = fig.subplots(1, 2)
    for (name, g), color in zip(grades.items(), GRADE_COLORS):
        t = g["times_s"]
        ax_lat.loglog(t, np.array(g["lat_rms"]) / 60, "o-", color=color, label=f"{name} (simulated)")
        ax_az.loglog(t, np.array(g["az_rms"]) / 60, "o-", color=color, label=f"{name} (simulated)")
        if any(g["lat_sigma"]):
            # A first-order model past 180 deg only says "far beyond linear": not drawn.
            for ax, key in ((ax_lat, "lat_sigma"), (ax_az, "az_sigma")):
                sig = np.array(g[key], dtype=float)
                ax.loglog(t, np.where(sig < NONLINEAR_ARCSEC, sig, np.nan) / 60, "--", color=color, alpha=0.7)
    for ax, what in ((ax_lat, "latitude"), (ax_az, "azimuth")):
        ax.axhline(1.0, color="k", lw=0.8, ls=":")
        ax.axhline(60.0, color="k", lw=0.8, ls=":")
        ax.text(min(grades[next(iter(grades))]["times_s"]), 1.1, "1 arcmin", fontsize=8)
        ax.text(min(grades[next(iter(grades))]["times_s"]), 66, "1 deg", fontsize=8)
        ax.set_xlabel("averaging time [s]")
        ax.set_ylabel(f"RMS {what} error [arcmin]")
        ax.grid(True, which="both", alpha=0.3)
        finish(ax)
    ax_lat.set_title(f"Latitude by formula (4) at {lat_deg:g} deg (dashed: error model)")
    ax_az.set_title("Azimuth by analytic gyrocompassing (dashed: error model)")
    ax_lat.legend(fontsize=8)
    return fig


def detectors_figure(rec, scores: dict, events, title: str) -> Figure:
    """One panel per stillness detector: its statistic (log scale) and threshold over the truth labels.

    ``rec`` is the scored :class:`ins_testbed.envs.testbed.sim.ImuRecord` (time ``t`` in s, ``extras["still"]``),
    ``scores`` :func:`ins_testbed.envs.testbed.detect.score_detectors`'s result, ``events`` the scenario's
    ``(start_s, end_s, text)`` events (drawn as vertical lines).
    """
    fig = _figure((11, 2.2 * len(scores) + 1), 110)
    axes = fig.subplots(len(scores), 1, sharex=True)
    t = rec.t
    still = rec.extras["still"]
    for ax, (name, s) in zip(np.atleast_1d(axes), scores.items()):
        for where, color, label in ((still, "tab:green", "truth: still"), (s["still"], "tab:blue", "declared still")):
            ax.fill_between(
                t,
                0,
                1,
                where=where,
                transform=ax.get_xaxis_transform(),
                color=color,
                alpha=0.15,
                step="mid",
                label=label,
            )
        stat = np.where(np.isfinite(s["statistic"]), s["statistic"], np.nan)
        ax.semilogy(t, np.maximum(stat, 1e-3), lw=0.7, color="k", label="statistic")
        ax.axhline(s["threshold"], color="tab:red", lw=1, ls="--", label=f"threshold {plain_number(s['threshold'])}")
        for t0, _, _text in events:
            if t[0] <= t0 <= t[-1]:
                ax.axvline(t0, color="tab:orange", lw=0.6, alpha=0.7)
        prec, rec_ = s["precision"], s["recall"]
        ax.set_ylabel(f"{name.upper()} statistic [-]")
        ax.set_title(
            f"{name.upper()}: precision {prec:.3f}, recall {rec_:.3f}, latency {s['latency_mean_s']:.2f} s mean",
            fontsize=9,
            loc="left",
        )
        ax.legend(loc="upper right", fontsize=7, ncol=4)
        finish(ax, xbins=8)
    np.atleast_1d(axes)[-1].set_xlabel("simulated time [s]  (orange lines: disturbance events)")
    fig.suptitle(title)
    return fig


def _allan_terms(si, u, fit) -> list:
    """The noise-term lines of one sensor's Allan panel: ``(label, f(taus) in u, style)`` each.

    With ``fit`` (the pooled :class:`ins_testbed.align.allan.NoiseFit`, in u) the resolved fitted terms,
    labelled with the configured value beside; without it the configured terms."""
    cfg = (si.white / u.si, si.bias_instability / u.si, si.rrw / u.si)
    got = cfg if fit is None else (fit.white, fit.bias_instability, fit.rrw)
    ok = (True, True, True) if fit is None else (fit.white_resolved, fit.floor_resolved, fit.rrw_resolved)
    what = "configured" if fit is None else "fitted"
    white_name, white_unit = u.white.split()[0], u.white.split()[1][1:-1]
    rrw_unit = u.rrw.split()[-1][1:-1]
    specs = (
        (f"{white_name} {plain_number(got[0] / u.white_size)} {white_unit}", lambda t, v: v / np.sqrt(t), ":"),
        (f"floor 0.664 B, B {plain_number(got[1])} {u.unit}", lambda t, v: np.full_like(t, FLICKER_FLOOR * v), "-."),
        (f"RRW {plain_number(got[2] / u.rrw_size)} {rrw_unit}", lambda t, v: v * np.sqrt(t / 3.0), "--"),
    )
    sizes = (u.white_size, 1.0, u.rrw_size)
    lines = []
    for (label, f, style), v, c, resolved, size in zip(specs, got, cfg, ok, sizes):
        if resolved and v > 0:
            beside = "" if fit is None else f" ({plain_number(c / size)} configured)"
            lines.append((f"{what} {label}{beside}", lambda t, f=f, v=v: f(t, v), style))
    return lines


def allan_figure(spec, curves: dict, fits: dict | None = None) -> Figure:
    """Allan deviation of the gyros (deg/h) and accelerometers (ug) against the configured noise model.

    ``spec`` is the :class:`ins_testbed.models.imu.ImuSpec`; ``curves`` maps ``"gyro"`` and ``"accel"``
    to ``(taus (m,) s, adev (m, 3) in the :data:`ALLAN_UNITS` unit, the sensor's SI error figures)``;
    ``fits`` maps them to ``(per-axis fits, pooled fit)`` of :func:`ins_testbed.align.allan.fit_noise_terms`
    on those curves.  Drawn: the three axes, the configured model's closed form and, with ``fits``, the
    pooled fit's resolved terms (the unresolved ones named in the panel); each term only where it carries
    at least a tenth of the curve, and the axes cover what is drawn.
    """
    fig = _figure((11, 4.8), 120)
    for ax, key in zip(fig.subplots(1, 2), ("gyro", "accel")):
        taus, adev, si = curves[key]
        u = ALLAN_UNITS[key]
        model = si.adev(taus) / u.si
        shown = [adev, model[:, None]]
        for j, axis in enumerate("xyz"):
            ax.loglog(taus, adev[:, j], lw=1.2, label=f"{axis} (simulated)")
        ax.loglog(taus, model, "k--", lw=1, label="configured model (closed form)")
        fit = None if fits is None else fits[key][1]
        for label, f, style in _allan_terms(si, u, fit):
            y = f(taus)
            y = np.where(y >= 0.1 * model, y, np.nan)  # where the term matters, inside the plotted range
            if np.any(np.isfinite(y)):
                ax.loglog(taus, y, style, color="tab:gray", lw=1.1, label=label)
                shown.append(y[:, None])
        if fit is not None:
            missing = [n for n, ok in (("floor", fit.floor_resolved), ("RRW", fit.rrw_resolved)) if not ok]
            if missing:
                ax.text(0.02, 0.02, f"not resolved: {', '.join(missing)}", transform=ax.transAxes, fontsize=7)
        values = np.concatenate([np.ravel(v) for v in shown])
        values = values[np.isfinite(values) & (values > 0)]
        ax.set_ylim(values.min() / 1.6, values.max() * 1.6)
        ax.set_xlim(taus[0] / 1.3, taus[-1] * 1.3)
        ax.set_xlabel("averaging time tau [s]")
        ax.set_ylabel(f"Allan deviation [{u.unit}]")
        ax.set_title("gyroscopes" if key == "gyro" else "accelerometers")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
        finish(ax)
    fig.suptitle(f"Allan deviation, static record: {spec.name} ({spec.description})", fontsize=10)
    return fig


def fig3_figure(method: str) -> Figure:
    """The paper's Fig. 3: error (arcmin) of the approximate rhumb formula ``method`` (taylor (8) or
    mean (9)) against the exact (7), versus azimuth (deg), one curve per latitude of
    :data:`ins_testbed.align.paper.FIG3_LATS_DEG`."""
    curves = paper.fig3_curves(paper.FIG3_AZIMUTHS_DEG, paper.FIG3_LATS_DEG, 50.0, method)
    fig = _figure((7.0, 4.5), 120)
    ax = fig.add_subplot()
    for lat_deg, curve in zip(paper.FIG3_LATS_DEG, curves):
        ax.plot(paper.FIG3_AZIMUTHS_DEG, curve, label=f"phi = {lat_deg:g} deg")
    ax.set_xlabel("azimuth A [deg]")
    ax.set_ylabel("|error of longitude difference| [arcmin]")
    ax.set_title(f"Fig. 3: rhumb longitude difference, {paper.FIG3_FORMULAS[method]} against exact (7), phi0 = 50 deg")
    ax.grid(True, alpha=0.3)
    ax.legend()
    finish(ax, xbins=8)
    return fig


def evaluation_figure(summary: dict) -> Figure:
    """Mean return and paired difference against the reference, +-2 SE, one bar per policy.

    ``summary`` is ``ins-testbed rl evaluate``'s summary (policies by name, each with ``mean_return``,
    ``se_return``, ``paired_difference``, ``paired_se`` and ``reads_truth``). Policies that read the truth
    (the oracle) are hatched: a reference, not a competitor.
    """
    names = list(summary["policies"])
    pol = summary["policies"]
    fig = _figure((11, 0.45 * len(names) + 1.8), 110)
    ax_ret, ax_diff = fig.subplots(1, 2, sharey=True)
    y = np.arange(len(names))
    for ax, key, se_key in ((ax_ret, "mean_return", "se_return"), (ax_diff, "paired_difference", "paired_se")):
        value = np.array([pol[n][key] for n in names], dtype=float)
        err = 2 * np.nan_to_num(np.array([pol[n][se_key] for n in names], dtype=float))
        bars = ax.barh(y, value, xerr=err, color="tab:blue", alpha=0.75, capsize=3)
        for bar, n in zip(bars, names):
            if pol[n].get("reads_truth"):
                bar.set_hatch("//")
                bar.set_color("tab:gray")
        ax.axvline(0.0, color="k", lw=0.8)
        ax.grid(True, axis="x", alpha=0.3)
        linear_axis(ax.xaxis, nbins=5)
    ax_ret.set_yticks(y, names)
    ax_ret.invert_yaxis()
    ax_ret.set_xlabel("mean return [-] (+-2 SE)")
    ax_diff.set_xlabel(f"paired difference vs {summary['reference']} [-] (+-2 SE)")
    first, last = summary["seeds"]
    fig.suptitle(f"{summary['env']}: seeds {first}..{last}; hatched: reads the truth", fontsize=10)
    return fig


def profiles_figure(report: dict) -> Figure:
    """Performance profiles: the fraction of episodes (runs x days) whose return exceeds each threshold, one
    line per policy with its 95% bootstrap band; policies that read the truth (the oracle) dashed.

    ``report`` is ``ins-testbed rl report``'s report (``taus``: the thresholds, dimensionless return; per
    policy ``profile`` with ``value``, ``low`` and ``high`` over them, ``runs``, ``episodes``, ``reads_truth``).
    """
    fig = _figure((9, 5.5), 110)
    ax = fig.subplots()
    taus = np.asarray(report["taus"], dtype=float)
    for i, (name, s) in enumerate(report["policies"].items()):
        color = f"C{i % 10}"
        prof = s["profile"]
        ls = "--" if s.get("reads_truth") else "-"
        runs = f", {s['runs']} runs" if s["runs"] > 1 else ""
        ax.fill_between(taus, prof["low"], prof["high"], color=color, alpha=0.18, lw=0)
        ax.plot(taus, prof["value"], color=color, ls=ls, lw=1.6, label=f"{name}{runs}")
    ax.set_xlabel("return threshold tau [-]")
    ax.set_ylabel("fraction of episodes with return > tau")
    ax.set_ylim(0.0, 1.0)
    ax.grid(True, alpha=0.3)
    linear_axis(ax.xaxis, nbins=8)
    ax.legend(fontsize=8, loc="upper right")
    n = max(s["episodes"] for s in report["policies"].values())
    conf = round(100 * report.get("confidence", 0.95))
    fig.suptitle(
        f"Performance profiles over {n} episodes per policy ({conf}% bootstrap bands; dashed: reads the truth)",
        fontsize=10,
    )
    return fig


#: Line colours of the method comparison, one per method of :data:`ins_testbed.studies.compare_run.METHODS`.
METHOD_COLORS = {"coarse": "tab:red", "i0": "tab:blue", "i0-nolat": "tab:purple", "kf": "tab:green"}
#: Colour of the bound (the limit of a still-base alignment) in the method comparison.
BOUND_COLOR = "0.35"
#: Dash pattern of each method's predicted 1-sigma: distinct, so that sigmas lying on each other still show.
SIGMA_DASHES = {"coarse": (0, (6, 3)), "i0": (0, (2, 2)), "i0-nolat": (0, (7, 2, 2, 2)), "kf": (3, (4, 4))}


def lighter(color, amount: float = 0.45) -> tuple[float, float, float]:
    """``color`` mixed with white: ``amount`` 0 keeps it, 1 gives white (RGB in 0..1)."""
    r, g, b = to_rgb(color)
    return (r + (1 - r) * amount, g + (1 - g) * amount, b + (1 - b) * amount)


def compare_figure(curves: dict, times_s, title: str, bound: dict | None = None) -> Figure:
    """``ins-testbed compare``: RMS error against averaging time (s, log-log) per method, one panel per
    quantity, each method's own predicted 1-sigma a lighter dashed tone of its colour, and the bound (the limit
    of a still-base alignment) a thick grey line.

    ``curves`` is the ``"curves"`` part of :func:`ins_testbed.studies.compare.compare_statistics` (arcsec;
    each panel drawn in arcsec, arcmin or deg by its size), ``bound`` its ``"bound"`` part (``{quantity:
    list}``, arcsec; drawn where it is > 0).  One legend for all panels, below them.
    """
    fig = _figure((11, 8.0), 110)
    t = np.asarray(times_s, dtype=float)
    for ax, q in zip(fig.subplots(2, 2).ravel(), ("latitude", "azimuth", "roll", "pitch")):
        drawn = {m: [np.asarray(c[q][k], dtype=float) for k in ("rms", "predicted_sigma")] for m, c in curves.items()}
        drawn = {m: (rms, sig) for m, (rms, sig) in drawn.items() if np.any(np.isfinite(rms))}
        limit = np.asarray((bound or {}).get(q, np.full(t.shape, np.nan)), dtype=float)
        limit = np.where(np.isfinite(limit) & (limit > 0), limit, np.nan)
        values = np.concatenate([np.r_[rms, sig] for rms, sig in drawn.values()] + [limit])
        unit, size = angle_unit(np.nanmax(np.where(np.isfinite(values), values, np.nan), initial=1.0))
        if np.any(np.isfinite(limit)):
            ax.loglog(t, limit / size, color=BOUND_COLOR, lw=3.0, alpha=0.6, zorder=1)
        for m, (rms, sig) in drawn.items():
            color = METHOD_COLORS.get(m, "k")
            ax.loglog(t, np.maximum(rms, 1e-6) / size, "o-", color=color, lw=1.4, ms=3)
            if np.any(sig > 0):
                ax.loglog(
                    t, np.where(sig > 0, sig, np.nan) / size, color=lighter(color), lw=1.3, ls=SIGMA_DASHES.get(m, "--")
                )
        missing = [m for m in curves if m not in drawn]
        note = f" ({', '.join(missing)}: {'given' if q == 'latitude' else 'n/a'})" if missing else ""
        ax.set_xlabel("averaging time [s]")
        ax.set_ylabel(f"RMS {q} error [{unit}]")
        ax.set_title(q + note, fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        finish(ax)
    handles = []
    for m in curves:
        color = METHOD_COLORS.get(m, "k")
        handles.append(Line2D([], [], color=color, marker="o", ms=3, lw=1.4, label=f"{m}: RMS error"))
        handles.append(
            Line2D([], [], color=lighter(color), lw=1.3, ls=SIGMA_DASHES.get(m, "--"), label=f"{m}: predicted 1-sigma")
        )
    if bound is not None:
        handles.append(Line2D([], [], color=BOUND_COLOR, lw=3.0, alpha=0.6, label="bound: white noise and bias"))
    fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=8)
    fig.suptitle(title, fontsize=10)
    return fig
