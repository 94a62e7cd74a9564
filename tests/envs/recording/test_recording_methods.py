"""``align --rrd`` with a sway method: the recording shows the method that ran (its running estimates, error
and 1-sigma in the first tabs, its estimated north in the scene, its name in the documents and in
``review``), every sway method beside the static one in the "methods" tab, one colour per method."""

import numpy as np
import pytest

from ins_testbed.envs.recording.entities import METHOD_ORDER, method_color, sigma_color
from ins_testbed.envs.recording.runs import record_experiment
from ins_testbed.envs.recording.sway import SWAY_METHODS, SWAY_POINTS
from ins_testbed.envs.testbed.experiment import Experiment
from ins_testbed.models.scene import Site
from ins_testbed.report.reader import load_recording
from ins_testbed.report.summary import summarize

from .recording_support import errors_arcsec, event_texts, read_blueprint

#: The methods an ``align --rrd`` recording holds: the static one and the sway methods' running estimates.
RECORDED = ("coarse", *SWAY_METHODS)


def _record(tmp_path_factory, name: str, **kw):
    path = tmp_path_factory.mktemp("rrd") / f"{name}.rrd"
    exp = Experiment(site=Site(lat_deg=50.0, azimuth_deg=37.0), imu="navigation", duration=60.0, **kw)
    result, _ = record_experiment(exp, str(path))
    return path, result


@pytest.fixture(scope="module")
def settling_rrd(tmp_path_factory):
    return _record(tmp_path_factory, "settling", scenario="settling", method="kf")


@pytest.fixture(scope="module")
def rocking_i0_rrd(tmp_path_factory):
    return _record(tmp_path_factory, "rocking", scenario="rocking", method="i0")


def test_each_method_converges_in_the_recording(settling_rrd, verify_rrd):
    path, result = settling_rrd
    verify_rrd(path)
    rec = load_recording(path)
    for method, points in (("i0", SWAY_POINTS - 2), ("i0-nolat", SWAY_POINTS - 2), ("kf", 60)):
        t, values = errors_arcsec(rec, method, "azimuth")
        assert len(t) >= points, method
        err, sig = values[:, 0], values[:, 1]
        assert sig[-1] < sig[len(sig) // 4] and sig[-1] > 0  # the 1-sigma shrinks with the window
        assert abs(err[-1]) < 3 * sig[-1]
    # the method that ran: its last point is the reported estimate
    assert result["method"]["ran"] == "kf"
    _, kf = errors_arcsec(rec, "kf", "azimuth")
    assert kf[-1, 0] == pytest.approx(result["error"]["azimuth_arcsec"], abs=1e-3)
    assert kf[-1, 1] == pytest.approx(result["predicted_sigma"]["azimuth_arcsec"], rel=1e-6)
    assert rec.has("align/coarse/azimuth/value_deg")  # the static method's growing window is there too


def test_the_errors_tab_is_the_method_that_ran(rocking_i0_rrd):
    path, result = rocking_i0_rrd
    assert result["method"]["ran"] == "i0"
    bp = read_blueprint(path)
    tabs = bp.tabs()
    assert list(tabs)[:3] == ["alignment errors: i0", "estimates vs truth: i0", "methods"]
    views = bp.views_in(tabs["alignment errors: i0"])
    assert all(v.origin.lstrip("/").startswith("align/i0/") for v in views)
    assert [v.name.split(" error of ")[0] for v in views] == ["latitude", "azimuth", "roll", "pitch"]
    rec = load_recording(path)
    for q in ("latitude", "azimuth", "roll", "pitch"):
        (origin,) = [v.origin for v in views if v.name.startswith(f"{q} ")]
        t, values = rec.temporal(origin, "Scalars:scalars")
        per = 60.0 if origin.endswith("arcmin") else 1.0
        # i0's error at the window end is the one align reports (not the static method's)
        assert values[-1, 0] * per == pytest.approx(result["error"][f"{q}_arcsec"], abs=1e-3 * max(1, per))
        assert values[-1, 1] * per == pytest.approx(result["predicted_sigma"][f"{q}_arcsec"], rel=1e-6)
        assert t[-1] == pytest.approx(70.0)
    _, coarse = errors_arcsec(rec, "coarse", "azimuth")
    assert abs(coarse[-1, 0] - result["error"]["azimuth_arcsec"]) > 1000  # coarse is far off on rocking


def test_the_method_that_ran_is_named_everywhere(rocking_i0_rrd):
    path, _ = rocking_i0_rrd
    rec = load_recording(path)
    assert "method i0" in rec.static("/meta/result", "TextDocument:text")
    assert rec.static("/align/final", "method_ran") == "i0"
    s = summarize(path)
    assert s["final"]["method_ran"] == "i0" and s["methods"] == list(RECORDED)
    from ins_testbed.envs.recording.text import format_summary

    text = format_summary(s)
    assert "method i0" in text and "estimates recorded: coarse, i0, i0-nolat, kf" in text
    _, events = event_texts(rec)
    assert any(e.startswith("final errors, i0:") for e in events)
    # the estimated north is i0's: its label and its last arrow the i0 estimate's north
    assert rec.static("/world/vehicle/chassis/imu/estimate", "Arrows3D:labels") == "north by i0"


def test_no_negative_zero_in_any_text(rocking_i0_rrd, settling_rrd):
    for path, _ in (rocking_i0_rrd, settling_rrd):
        rec = load_recording(path)
        _, events = rec.temporal("events", "TextLog:text")
        texts = [str(e) for e in events] + [
            rec.static(d, "TextDocument:text") for d in ("/meta/result", "/meta/scenario")
        ]
        from ins_testbed.envs.recording.text import format_summary

        texts.append(format_summary(summarize(path)))
        for text in texts:
            assert not any(
                tok.lstrip("(").startswith(("-0.000", '-0"', "-0 ")) and not any(c in "123456789" for c in tok)
                for tok in text.split()
            ), text


def test_a_methods_tab_shows_every_method_on_one_plot_per_quantity(settling_rrd):
    path, _ = settling_rrd
    bp = read_blueprint(path)
    assert list(bp.tabs()) == ["alignment errors: kf", "estimates vs truth: kf", "methods", "IMU", "run"]
    views = bp.views_in(bp.tabs()["methods"])
    assert [v.name.split(":")[0] for v in views] == ["latitude", "azimuth", "roll", "pitch"]
    assert views[1].contents == [f"/align/{m}/azimuth/log10_abs_error_arcsec" for m in RECORDED]
    assert {v.time_axis for v in views} == {("infinite", "infinite")}


def test_one_colour_per_method_in_every_panel(settling_rrd):
    rec = load_recording(settling_rrd[0])
    for m in RECORDED:
        seen = []
        for q in ("latitude", "azimuth", "roll", "pitch"):
            for entity in (f"/align/{m}/{q}/log10_abs_error_arcsec", f"/align/{m}/{q}/value_deg"):
                seen.append(rec.static(entity, "SeriesLines:colors")[0])
            base = "error_arcmin" if rec.has(f"/align/{m}/{q}/error_arcmin") else "error_arcsec"
            colors = rec.static(f"/align/{m}/{q}/{base}", "SeriesLines:colors")
            seen.append(colors[0])
            assert colors[1] == colors[2] != colors[0]  # the 1-sigma band: one lighter tone
        assert len(set(seen)) == 1, m
    packed = {m: method_color(m) for m in METHOD_ORDER}
    assert len({tuple(c) for c in packed.values()}) == len(METHOD_ORDER)
    for m in METHOD_ORDER:  # each sigma is its method's colour towards white
        assert all(s >= c for s, c in zip(sigma_color(m), method_color(m))) and sigma_color(m) != method_color(m)
    assert np.all(np.diff([METHOD_ORDER.index(m) for m in METHOD_ORDER]) > 0)


def test_a_withheld_sigma_is_recorded_with_its_note(tmp_path_factory, verify_rrd):
    """``coarse`` on a swaying window withholds its latitude and azimuth 1-sigma: the recording holds the note
    beside the NaN (the recording no longer fails on the text)."""
    path, result = _record(tmp_path_factory, "coarse_rocking", scenario="rocking", method="coarse", settle=1.0)
    verify_rrd(path)
    note = result["predicted_sigma"]["azimuth_arcsec_note"]
    assert "window not still" in note
    rec = load_recording(path)
    assert rec.static("/align/final", "predicted_sigma_azimuth_arcsec_note") == note
    assert rec.static("/align/final", "predicted_sigma_roll_arcsec") > 0
