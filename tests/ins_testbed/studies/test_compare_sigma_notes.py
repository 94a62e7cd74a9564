"""Where a compared method cannot predict its error it says so: ``coarse``'s latitude and azimuth 1-sigma on a
window that ``auto``'s still test finds swaying, ``i0-nolat``'s where its hemisphere is uncertain, withheld
(NaN) with a note, and kept where the window is still and the hemisphere certain."""

import math

import numpy as np
import pytest

from ins_testbed.align.method_result import HEMISPHERE_Z_MIN
from ins_testbed.envs.testbed.experiment import Simulation
from ins_testbed.report.tables import compare_table
from ins_testbed.studies.compare import Comparison, error_stats
from ins_testbed.studies.compare_run import bound_record, compare_record

TIMES = np.array([30.0, 60.0])


def _run(scenario: str, imu: str = "navigation"):
    exp = Comparison(scenario=scenario, imu=imu, runs=1, seed_start=2000, duration=60.0).monte_carlo().experiment(2000)
    sim = Simulation.of(exp)
    rec = sim.run()
    spec = sim.vehicle.imu_spec
    return compare_record(rec, exp, spec, TIMES), bound_record(rec, exp, spec, TIMES)


@pytest.mark.slow
def test_coarse_says_a_swaying_window_is_beyond_its_1_sigma():
    out, bound = _run("rocking")
    coarse = out["coarse"]
    notes = coarse["curve_sigma_note"]
    assert all(n is not None and n.startswith("window not still") for n in notes)
    assert np.all(np.isnan(coarse["curve_sigma"]["azimuth"])) and np.all(np.isnan(coarse["curve_sigma"]["latitude"]))
    assert np.all(np.isfinite(coarse["curve_sigma"]["roll"])) and np.all(np.isfinite(coarse["curve_sigma"]["pitch"]))
    assert math.isnan(coarse["sigma"]["azimuth"]) and coarse["sigma_note"] == notes[-1]
    # the note was due: the error is far beyond anything the still base allows
    assert abs(coarse["error"]["azimuth"]) > 20 * bound["final"]["azimuth"]


@pytest.mark.slow
def test_a_still_window_keeps_coarses_1_sigma_and_an_uncertain_hemisphere_withholds_i0_nolats():
    out, _ = _run("calm")
    assert "curve_sigma_note" not in out["coarse"] and np.all(np.isfinite(out["coarse"]["curve_sigma"]["azimuth"]))
    nolat = out["i0-nolat"]
    z = nolat["hemisphere_z"]
    print(f"\ni0-nolat hemisphere z over 60 s, navigation IMU: {z:.2f}")
    assert z < HEMISPHERE_Z_MIN  # a navigation-grade minute cannot tell the hemisphere
    assert nolat["curve_sigma_note"][-1].startswith("hemisphere uncertain")
    for j, note in enumerate(nolat["curve_sigma_note"]):
        withheld = note is not None
        for q in ("latitude", "azimuth"):
            assert np.isnan(nolat["curve_sigma"][q][j]) == withheld
        assert np.isfinite(nolat["curve_sigma"]["roll"][j])
    # the ideal IMU has no error spec, so no hemisphere statistic: nothing is withheld on its say
    ideal, _ = _run("calm", "ideal")
    assert "curve_sigma_note" not in ideal["i0-nolat"] and "curve_sigma_note" not in ideal["coarse"]


@pytest.mark.slow
def test_coarse_withholds_where_the_net_tilt_shows_a_shift_that_the_net_rotation_lets_through():
    """``settling`` run 2005 (300 s, navigation IMU): at 60 s the passenger's shifts have nearly returned the body,
    the net rotation passes the still test, and only the accelerometers' net tilt (12.6 > 8.69 arcsec) withholds
    ``coarse``'s 1-sigma, while it errs 2880 arcsec (its still-base 1-sigma there is about 300); later windows fail
    the net rotation test itself."""
    exp = Comparison(scenario="settling", imu="navigation", runs=1, seed_start=2005, duration=300.0)
    exp = exp.monte_carlo().experiment(2005)
    sim = Simulation.of(exp)
    rec = sim.run()
    coarse = compare_record(rec, exp, sim.vehicle.imu_spec, np.array([60.0, 120.0, 300.0]))["coarse"]
    notes = coarse["curve_sigma_note"]
    assert notes[0].startswith("window not still (net tilt of the accelerometers")
    assert all(n.startswith("window not still (static azimuth bias of the net rotation") for n in notes[1:])
    assert np.isnan(coarse["curve_sigma"]["azimuth"][0]) and np.isfinite(coarse["curve_sigma"]["roll"][0])
    assert abs(coarse["curve_error"]["azimuth"][0]) > np.deg2rad(2000.0 / 3600.0)


def test_statistics_keep_the_errors_of_runs_whose_1_sigma_was_withheld():
    """The RMS error counts every run; the 1-sigma only those that gave one, with a note of the others."""
    e = np.array([3.0, -4.0, 12.0, 0.0])
    s = np.array([2.0, np.nan, np.nan, 2.0])
    notes = [None, "window not still (x): the still-base 1-sigma does not hold", "window not still (y)", None]
    st = error_stats(e, s, np.ones(4), notes)
    assert st["runs"] == 4 and st["rms"] == pytest.approx(math.sqrt((9 + 16 + 144) / 4))
    assert st["predicted_sigma"] == pytest.approx(2.0) and st["sigma_runs"] == 2
    assert st["predicted_sigma_note"] == f"no 1-sigma in 2 of 4 runs: {notes[1]}"
    none = error_stats(e, np.full(4, np.nan), np.ones(4), ["hemisphere uncertain (z = 0.01 < 3)"] * 4)
    assert none["rms"] == st["rms"] and none["predicted_sigma"] is None and none["sigma_runs"] == 0
    plain = error_stats(e, np.full(4, 2.0), np.ones(4))
    assert "predicted_sigma_note" not in plain and plain["predicted_sigma"] == pytest.approx(2.0)
    # compare's table prints n/a for a withheld 1-sigma and says why
    empty = {k: None for k in ("rms", "rms_se", "p95", "mean", "predicted_sigma")} | {"runs": 0, "note": "given"}
    per = {"latitude": empty, "azimuth": none, "roll": plain, "pitch": st}
    text = compare_table(Comparison(runs=4), {"coarse": per})
    row = next(line for line in text.splitlines() if line.startswith("azimuth"))
    assert row.split()[6] == "n/a" and "1-sigma: no 1-sigma in 4 of 4 runs: hemisphere uncertain" in text
