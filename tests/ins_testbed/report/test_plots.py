"""The figures of ins_testbed.report.plots are readable at the size they are saved at: tick labels that
never run into each other, plain numbers (no offset, no e-notation, no ``x 10^n``), angles in a unit their
size reads in, units in every axis label, and the Allan figure draws only what it resolved."""

from __future__ import annotations

import itertools
import re
from types import SimpleNamespace

import numpy as np
import pytest

from ins_testbed.align.allan import fit_noise_terms
from ins_testbed.models.imu import load_imu
from ins_testbed.report import plots
from ins_testbed.report.ticks import angle_unit, plain_number
from ins_testbed.report.units import ALLAN_UNITS

#: What a tick label or title must not contain: e-notation, "x 10^n" (mathtext or unicode), an offset.
NOT_PLAIN = re.compile(r"\de[+-]?\d|\$|×|\\times|10\^|\u2212?\d+\u00d7")


def _shown_ticks(ax, axis, renderer):
    """The drawn tick labels of ``axis`` ("x" or "y") of ``ax``: inside the view and not empty."""
    lo, hi = sorted(ax.get_xlim() if axis == "x" else ax.get_ylim())
    labels = ax.get_xticklabels() if axis == "x" else ax.get_yticklabels()
    ticks = ax.get_xticks() if axis == "x" else ax.get_yticks()
    out = []
    for t, lab in zip(ticks, labels):
        if lab.get_visible() and lab.get_text() and lo * (1 - 1e-9) <= t <= hi * (1 + 1e-9) + 1e-12:
            out.append((lab.get_text(), lab.get_window_extent(renderer)))
    return out


def assert_readable(fig, min_ticks: int = 2):
    """Every axes of ``fig``: at least ``min_ticks`` labelled ticks per axis, none overlapping another or
    leaving the figure, all plain numbers; no offset text; titles plain too."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        for axis in ("x", "y"):
            labels = ax.get_xticklabels() if axis == "x" else ax.get_yticklabels()
            if not any(t.get_text() and t.get_visible() for t in labels):
                continue  # a shared axis (labelled on its neighbour)
            shown = _shown_ticks(ax, axis, renderer)
            texts = [t for t, _ in shown]
            if axis == "x" and ax.get_xaxis().get_major_formatter().__class__.__name__ == "FuncFormatter":
                assert len(shown) >= min_ticks, (ax.get_title(), axis, texts)
            for text, _ in shown:
                assert not NOT_PLAIN.search(text), (ax.get_title(), axis, text)
            for (ta, a), (tb, b) in itertools.combinations(shown, 2):
                assert not a.overlaps(b), (ax.get_title(), axis, ta, tb)
            for text, box in shown:
                assert box.x0 >= 0 and box.x1 <= fig.bbox.x1 + 0.5, (ax.get_title(), text)
            offset = (ax.xaxis if axis == "x" else ax.yaxis).get_offset_text().get_text()
            assert offset == "", (ax.get_title(), axis, offset)
        assert not NOT_PLAIN.search(ax.get_title()), ax.get_title()
        assert re.search(r"\[.+\]", ax.get_xlabel() + ax.get_ylabel()), (ax.get_xlabel(), ax.get_ylabel())


def test_plain_numbers_and_angle_units():
    assert [plain_number(v) for v in (0.0025, 7.5, 25000.0, -50000.0, -0.0, 1e-7)] == [
        "0.0025",
        "7.5",
        "25,000",
        "-50,000",
        "0",
        "0.0000001",
    ]
    assert angle_unit(9000.0)[0] == "arcsec" and angle_unit(30000.0) == ("arcmin", 60.0)
    assert angle_unit(100 * 3600.0) == ("deg", 3600.0)


def _mc_inputs(sigma_arcsec, n=20, seed=0):
    rng = np.random.default_rng(seed)
    keys = ("latitude_arcsec", "longitude_arcsec", "azimuth_arcsec", "roll_arcsec", "pitch_arcsec")
    scale = dict(zip(keys, (1.0, 2.0, 1.5, 0.01, 0.01)))
    results = [{"error": {k: float(sigma_arcsec * scale[k] * rng.standard_normal()) for k in keys}} for _ in range(n)]
    stats = {}
    for k in keys:
        e = np.array([r["error"][k] for r in results])
        stats[k] = {"mean": float(e.mean()), "std": float(e.std()), "predicted_sigma": sigma_arcsec * scale[k]}
    return results, stats


@pytest.mark.parametrize("sigma", [5.0, 300.0, 25_000.0, 3e5, 1e8])
def test_montecarlo_errors_figure_is_readable_at_every_magnitude(sigma):
    """From arcsec to a model beyond 180 deg (``-50000-25000 0 2500050000`` was a run-together axis)."""
    results, stats = _mc_inputs(sigma)
    fig = plots.errors_figure(results, stats, "Monte Carlo")
    assert_readable(fig, min_ticks=3)
    sizes = {"arcsec": 1.0, "arcmin": 60.0, "deg": 3600.0}
    for ax, k in zip(fig.axes, stats):
        unit = re.search(r"\[(\w+)\]$", ax.get_xlabel()).group(1)
        lo, hi = (v * sizes[unit] for v in ax.get_xlim())  # arcsec
        assert angle_unit(hi)[0] == unit  # the unit reads the panel's range
        assert all(lo <= r["error"][k] <= hi for r in results)  # and every run is on it
        if sigma >= 1e8 and k == "latitude_arcsec":
            assert "beyond linear" in ax.get_title()


def test_montecarlo_errors_figure_says_n_a_where_every_run_withheld_its_1_sigma():
    """``predicted_sigma`` None (``coarse`` on windows not still in every run): the panel draws the histogram and
    says ``model n/a``, with no model curve; the other panels keep theirs."""
    results, stats = _mc_inputs(300.0)
    stats["azimuth_arcsec"]["predicted_sigma"] = None
    fig = plots.errors_figure(results, stats, "Monte Carlo")
    assert_readable(fig, min_ticks=3)
    axes = dict(zip(stats, fig.axes))
    assert "model n/a" in axes["azimuth_arcsec"].get_title() and not axes["azimuth_arcsec"].get_lines()
    assert "model n/a" not in axes["latitude_arcsec"].get_title() and axes["latitude_arcsec"].get_lines()


def _compare_curves(scale):
    t = [10.0, 20.0, 30.0, 60.0, 120.0]
    curve = {}
    for m, f in (("coarse", 100.0), ("i0", 1.0), ("i0-nolat", 1.2), ("kf", 0.9)):
        per = {}
        for q, qs in (("latitude", scale), ("azimuth", scale), ("roll", 8.0), ("pitch", 3.0)):
            rms = [qs * f / np.sqrt(x) * (1 + 0.1 * i) for i, x in enumerate(t)]
            if q == "latitude" and m in ("i0", "kf"):
                rms = [float("nan")] * len(t)  # given
            per[q] = {"rms": rms, "predicted_sigma": [7.5] * len(t) if q in ("roll", "pitch") else rms}
        curve[m] = per
    return curve, t


@pytest.mark.parametrize("scale", [1e3, 1e5])
def test_compare_figure_is_readable_and_tells_the_sigmas_apart(scale):
    curves, t = _compare_curves(scale)
    fig = plots.compare_figure(curves, t, "compare")
    assert_readable(fig)
    assert "given" in fig.axes[0].get_title()
    # the four sigmas of the pitch panel lie on each other: each its method's lighter colour, its own dashes
    pitch = fig.axes[3]
    sigma_lines = [ln for ln in pitch.get_lines() if ln.get_linestyle() != "-"]
    assert len(sigma_lines) == 4
    assert len({ln.get_color() for ln in sigma_lines}) == 4
    assert len({str(plots.SIGMA_DASHES[m]) for m in curves}) == 4
    for ln, m in zip(sigma_lines, curves):
        assert ln.get_color() == plots.lighter(plots.METHOD_COLORS[m])
    # one legend for the figure, outside the panels: a line and a sigma per method
    assert all(ax.get_legend() is None for ax in fig.axes) and len(fig.legends) == 1
    assert len(fig.legends[0].get_texts()) == 2 * len(curves)


def test_compare_figure_draws_the_bound_as_a_line_over_averaging_time():
    """The bound, one thick grey line per panel where it is > 0 (the ideal IMU's 0 is not drawn), in the legend."""
    curves, t = _compare_curves(1e3)
    bound = {q: [50.0 / np.sqrt(x) for x in t] for q in ("latitude", "azimuth", "roll", "pitch")}
    bound["pitch"] = [0.0] * len(t)
    fig = plots.compare_figure(curves, t, "compare", bound)
    assert_readable(fig)
    for ax, q in zip(fig.axes, ("latitude", "azimuth", "roll", "pitch")):
        lines = [ln for ln in ax.get_lines() if ln.get_color() == plots.BOUND_COLOR]
        assert len(lines) == (0 if q == "pitch" else 1), q
        if lines:
            y = lines[0].get_ydata()
            assert np.all(np.diff(y) < 0)  # falls with the averaging time
    labels = [x.get_text() for x in fig.legends[0].get_texts()]
    assert len(labels) == 2 * len(curves) + 1 and labels[-1].startswith("bound")


def _allan_inputs(name, duration, seed=0):
    """Closed-form curves of a preset with some scatter, the fits of the allan command."""
    spec = load_imu(name)
    rng = np.random.default_rng(seed)
    taus = np.unique(np.rint(np.logspace(0, np.log10(duration * 200 / 8), 30))) / 200
    curves, fits = {}, {}
    for key, si in zip(("gyro", "accel"), spec.to_si()):
        adev = (si.adev(taus) / ALLAN_UNITS[key].si)[:, None] * (1 + 0.02 * rng.standard_normal((taus.size, 3)))
        curves[key] = (taus, adev, si)
        fits[key] = (
            fit_noise_terms(taus, adev, duration),
            fit_noise_terms(taus, np.sqrt(np.mean(adev**2, 1)), duration),
        )
    return spec, curves, fits


@pytest.mark.parametrize("name", ["navigation", "consumer-mems"])
def test_allan_figure_draws_only_resolved_terms_inside_its_range(name):
    spec, curves, fits = _allan_inputs(name, 600.0)
    fig = plots.allan_figure(spec, curves, fits)
    assert_readable(fig)
    for ax, key in zip(fig.axes, ("gyro", "accel")):
        pooled = fits[key][1]
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert any(lab.startswith("fitted") and ("ARW" in lab or "VRW" in lab) for lab in labels)
        assert not any("RRW" in lab for lab in labels) and not pooled.rrw_resolved
        assert any("not resolved" in t.get_text() and "RRW" in t.get_text() for t in ax.texts)
        lo, hi = ax.get_ylim()
        for line in ax.get_lines():  # every drawn line lies inside the plotted range
            y = np.asarray(line.get_ydata(), dtype=float)
            y = y[np.isfinite(y)]
            assert y.size and lo <= y.min() and y.max() <= hi, line.get_label()


def test_allan_figure_draws_a_resolved_rrw():
    from tests.align.test_allan import SYNTHETIC

    taus = np.unique(np.rint(np.logspace(0, np.log10(1000 * 200 / 8), 30))) / 200
    curves, fits = {}, {}
    for key, si in zip(("gyro", "accel"), SYNTHETIC.to_si()):
        adev = np.repeat((si.adev(taus) / ALLAN_UNITS[key].si)[:, None], 3, axis=1)
        curves[key] = (taus, adev, si)
        fits[key] = (fit_noise_terms(taus, adev, 1000.0), fit_noise_terms(taus, adev[:, 0], 1000.0))
    fig = plots.allan_figure(SYNTHETIC, curves, fits)
    assert_readable(fig)
    for ax in fig.axes:
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert any(lab.startswith("fitted RRW") for lab in labels) and not ax.texts


def test_grades_detectors_fig3_and_evaluation_figures_are_readable():
    t = [10.0, 30.0, 100.0, 300.0]
    grades = {
        n: {
            "times_s": t,
            "lat_rms": [f * 3000 / np.sqrt(x) for x in t],
            "az_rms": [f * 5000 / np.sqrt(x) for x in t],
            "lat_sigma": [f * 2900 / np.sqrt(x) for x in t],
            "az_sigma": [f * 4900 / np.sqrt(x) for x in t],
        }
        for n, f in (("navigation", 0.01), ("consumer-mems", 30.0))
    }
    assert_readable(plots.grades_figure(grades, 50.0))
    time = np.linspace(0, 60, 2001)
    still = (time % 20) < 12
    rec = SimpleNamespace(t=time, extras={"still": still})
    stat = np.where(still, 0.5, 3e4) * (1 + 0.1 * np.abs(np.sin(time)))
    scores = {
        name: {
            "still": still,
            "statistic": stat,
            "threshold": 12345.678,
            "precision": 0.9,
            "recall": 0.8,
            "latency_mean_s": 0.5,
        }
        for name in ("shoe", "mv")
    }
    fig = plots.detectors_figure(rec, scores, [(12.0, 20.0, "push")], "detect")
    assert_readable(fig)
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert "threshold 12,346" in legend  # not 1.23e+04
    assert_readable(plots.fig3_figure("taylor"))
    summary = {
        "env": "AlignTiming",
        "reference": "fixed",
        "seeds": [0, 99],
        "policies": {
            n: {
                "mean_return": r,
                "se_return": 0.1,
                "paired_difference": r - 1,
                "paired_se": 0.05,
                "reads_truth": n == "oracle",
            }
            for n, r in (("fixed", 1.0), ("ppo", 1.2), ("oracle", 1.5))
        },
    }
    assert_readable(plots.evaluation_figure(summary))
