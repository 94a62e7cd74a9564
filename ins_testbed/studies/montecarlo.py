"""Monte Carlo of the alignment in the MuJoCo scene, against the error models of :mod:`align`.

Each run ``i`` draws its latitude, azimuth and ground slope, and the seed of its IMU errors, from
``numpy.random.default_rng([seed, i])`` alone, so a run's result does not depend on which worker ran
it or how many there were: results are bit-identical for any ``--jobs`` and on Ray (``--ray``).  The
runs execute where an executor of :mod:`ins_testbed.studies.executors` puts them; an interruption (Ctrl-C,
SIGTERM) ends the workers at once, without waiting for the runs in flight, and the runs already finished
are kept (``outcomes`` of :func:`run_monte_carlo`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ins_testbed import align
from ins_testbed.envs.testbed.experiment import (
    QUANTITIES,
    Experiment,
    Simulation,
    align_simulation,
    imu_errors,
    truth_attitude,
)
from ins_testbed.envs.testbed.scenarios import ScenarioFile, read_scenario
from ins_testbed.models import frames
from ins_testbed.models.imu import resolve_imu
from ins_testbed.models.scene import MAX_SLOPE_DEG, Site
from ins_testbed.models.units import ARCSEC_PER_RAD, wrap_pi
from ins_testbed.studies.executors import LocalProcesses, finished, in_order
from ins_testbed.studies.executors import collect as _collect  # one name, so a test can stand in for the runs

#: Averaging times of the grade comparison, s.
GRADE_TIMES_S = (10.0, 30.0, 60.0, 120.0, 300.0, 600.0)


@dataclass(frozen=True)
class MonteCarlo:
    """A Monte Carlo study: ``runs`` alignments of one IMU at random places, headings and slopes.

    Attributes
    ----------
    imu : str
        IMU preset or TOML file.
    runs : int
        Number of runs.
    duration, settle, timestep, imu_rate_hz : float
        As in :class:`ins_testbed.envs.testbed.experiment.Experiment` (a 2.5 ms timestep keeps 200 runs short; the IMU
        error statistics do not depend on it).
    lat_range_deg, azimuth_range_deg : (float, float)
        Uniform ranges of latitude and vehicle azimuth, deg.
    max_slope_deg : float
        Ground slope pitch and roll are each uniform in +-this, deg (combined tilt capped at the
        hold's rating).
    seed : int
        Base seed.
    scenario, window : str
        Disturbance scenario and alignment window (see ``ins-testbed align``).
    vehicle : str
        The vehicle parked (as :class:`~ins_testbed.envs.testbed.experiment.Experiment`'s ``vehicle``).
    """

    imu: str = "navigation"
    runs: int = 100
    duration: float = 60.0
    settle: float = 10.0
    timestep: float = 2.5e-3
    imu_rate_hz: float = 200.0
    lat_range_deg: tuple = (-70.0, 70.0)
    azimuth_range_deg: tuple = (0.0, 360.0)
    max_slope_deg: float = 5.0
    seed: int = 0
    scenario: str = "calm"
    window: str = "all"
    vehicle: str = "sedan"

    def __post_init__(self):
        if self.runs < 1:
            raise ValueError(f"runs {self.runs!r} must be >= 1")
        lo, hi = self.lat_range_deg
        if not (-90.0 <= lo <= hi <= 90.0):
            raise ValueError(f"latitude range {self.lat_range_deg} must lie within [-90, 90] deg, low <= high")
        if max(abs(lo), abs(hi)) > 89.0:
            raise ValueError(
                f"latitude range {self.lat_range_deg} reaches the pole, where azimuth is undefined "
                "(keep |lat| <= 89 deg)"
            )
        a0, a1 = self.azimuth_range_deg
        if not (math.isfinite(a0) and math.isfinite(a1) and a0 <= a1):
            raise ValueError(f"azimuth range {self.azimuth_range_deg} must be finite, low <= high")
        if not 0.0 <= self.max_slope_deg <= MAX_SLOPE_DEG / math.sqrt(2):
            raise ValueError(
                f"max slope {self.max_slope_deg!r} deg must be in [0, {MAX_SLOPE_DEG / math.sqrt(2):.2f}] deg "
                f"(pitch and roll both at it stay within the hold's {MAX_SLOPE_DEG:g} deg)"
            )

    def experiment(self, i: int) -> Experiment:
        """The experiment of run ``i`` (deterministic in ``seed`` and ``i``)."""
        rng = np.random.default_rng([self.seed, i])
        lat = rng.uniform(*self.lat_range_deg)
        az = rng.uniform(*self.azimuth_range_deg)
        sp, sr = rng.uniform(-self.max_slope_deg, self.max_slope_deg, 2)
        return Experiment(
            site=Site(lat, 30.0, az, sp, sr),
            imu=self.imu,
            duration=self.duration,
            settle=self.settle,
            timestep=self.timestep,
            imu_rate_hz=self.imu_rate_hz,
            seed=int(rng.integers(2**31)),
            scenario=self.scenario,
            window=self.window,
            vehicle=self.vehicle,
        )


@dataclass(frozen=True)
class Study:
    """What every run of a Monte Carlo needs, sent to the workers once: the study, its IMU spec (or
    ``"ideal"``) and its scenario file, read here (a file given by path need not exist on a cluster's nodes);
    for the grade comparison, its averaging times (s); the further IMUs (specs or ``"ideal"``) that ride on
    each run's trajectory beside ``mc.imu``, and their names (as ``mc.imu`` names its IMU)."""

    mc: MonteCarlo
    imu: object
    scenario: ScenarioFile
    times: tuple | None = None
    also: tuple = ()
    also_names: tuple = ()

    @classmethod
    def of(cls, mc: MonteCarlo, times: tuple | None = None, also_imus=()) -> Study:
        """The study's shared data, its IMUs and scenario checked here (a scenario whose events fall outside
        the run is refused once, before any run, not reported by every run)."""
        if isinstance(also_imus, str) or not all(isinstance(x, str) for x in also_imus):
            raise ValueError(f"also_imus {also_imus!r} must be a sequence of IMU names or files")
        also = tuple(resolve_imu(x) or "ideal" for x in also_imus)
        study = cls(mc, resolve_imu(mc.imu) or "ideal", read_scenario(mc.scenario), times, also, tuple(also_imus))
        exp = mc.experiment(0)
        study.scenario.draw(exp.settle + exp.duration, exp.seed)
        return study

    def simulation(self, exp: Experiment) -> Simulation:
        """The simulation of one run's experiment, from the shared specs and scenario file (as ``Simulation.of``),
        its further IMUs named as given."""
        sim = Simulation.of(exp, self.scenario.draw(exp.settle + exp.duration, exp.seed), self.imu, self.also)
        sim.also_imus = self.also_names
        return sim


def _run_one(study: Study, i: int) -> dict:
    result, _ = align_simulation(study.simulation(study.mc.experiment(i)), keep_record=False)
    return result


def run_monte_carlo(
    mc: MonteCarlo, jobs: int = 1, progress=None, executor=None, outcomes=None, also_imus=()
) -> list[dict]:
    """All runs' ``ins-testbed align --json`` objects, in run order.

    Parameters
    ----------
    jobs : int
        Worker processes (0: one per core), when no ``executor`` is given.
    progress : callable, optional
        Called with 1 after each finished run.
    executor : LocalProcesses or RayCluster, optional
        Where the runs execute (:mod:`ins_testbed.studies.executors`); default ``LocalProcesses(jobs)``.
    outcomes : dict, optional
        Filled with ``{run: result or RunFailure}`` as runs finish, so that a caller interrupted
        (Ctrl-C, SIGTERM) keeps what was computed.
    also_imus : sequence of str, optional
        Further IMUs (preset names or TOML files) on each run's trajectory: each result's ``others`` then
        holds their results in order, each the one their own Monte Carlo gives for that run, to the bit (the
        physics does not depend on the IMU, so it is simulated once per run for all of them).

    Raises
    ------
    RunsFailed
        If a run failed (after its retries); the others finished, and the exception holds them.
    """
    executor = executor if executor is not None else LocalProcesses(jobs)
    outcomes = {} if outcomes is None else outcomes
    _collect(executor, _run_one, Study.of(mc, also_imus=also_imus), range(mc.runs), outcomes, progress)
    return in_order(outcomes, mc.runs, lambda i: mc.experiment(i).seed)


def record_run(mc: MonteCarlo, k: int, path, progress=None) -> dict:
    """Run ``k`` of a Monte Carlo again, alone, and write its Rerun recording to ``path`` (``montecarlo --rrd
    PATH --rrd-run K``): :func:`ins_testbed.envs.recording.record_experiment` of kind ``montecarlo``, saying
    which run of how many it is (its run tab, documents and ``review``).  Each run depends only on the base
    seed and ``k``, so it is the run the Monte Carlo made.  Returns its ``align --json`` object.

    Raises ValueError for a ``k`` outside ``0 .. runs - 1``, before anything is simulated or written.
    """
    # Rerun only here, when recording: the worker processes of a Monte Carlo fork without its threads
    from ins_testbed.envs.recording.runs import record_experiment, study_run

    run = study_run("Monte Carlo", k, mc.runs, seed=mc.seed)
    result, _ = record_experiment(mc.experiment(k), path, progress=progress, kind="montecarlo", run=run)
    return result


def statistics(results: list[dict]) -> dict:
    """``{quantity_arcsec: {mean, std, predicted_sigma, normalized_std[, std_note, normalized_std_note]}}``.

    ``mean`` and ``std`` are the sample mean and standard deviation of each error (``std`` None for one
    run, with ``std_note``: one run has no spread to estimate); ``predicted_sigma`` the RMS over runs of
    the error model's 1-sigma (runs differ in latitude and attitude, so their predictions differ);
    ``normalized_std`` the standard deviation of each run's error divided by its own predicted 1-sigma: 1
    when the model is right, whatever the mix of latitudes (the pooled ``std`` is dominated by the few runs
    with the largest sigma, e.g. longitude near the poles).  Where it is undefined (one run; a run predicted
    0, an ideal IMU; a run whose method withheld its 1-sigma, ``coarse`` on a swaying window) it is None and
    ``normalized_std_note`` says why: JSON has no NaN.  Where some runs withheld it, ``predicted_sigma`` and
    ``normalized_std`` are over the runs that gave one (None if fewer than one or two did), each with its note.
    """
    out = {}
    for q in QUANTITIES:
        key = f"{q}_arcsec"
        e = np.array([r["error"][key] for r in results])
        s = np.array([r["predicted_sigma"][key] for r in results], dtype=float)
        n, given = len(e), np.isfinite(s)
        out[key] = {
            "mean": float(e.mean()),
            "std": float(e.std(ddof=1)) if n > 1 else None,
            "predicted_sigma": float(np.sqrt(np.mean(s[given] ** 2))) if given.any() else None,
            "normalized_std": None,
        }
        if n < 2:
            out[key]["std_note"] = "needs at least 2 runs"
        if not given.all():  # the method withheld it (coarse on a swaying window): its output says why
            why = next(r["predicted_sigma"].get(f"{key}_note", "no 1-sigma") for r, g in zip(results, given) if not g)
            note = f"withheld in {n - int(given.sum())} of {n} runs ({why})"
            out[key]["predicted_sigma_note"] = note + ("; the RMS of the others" if given.any() else "")
            if np.count_nonzero(given) >= 2 and np.all(s[given] > 0):
                out[key]["normalized_std"] = float((e[given] / s[given]).std(ddof=1))
                out[key]["normalized_std_note"] = f"over the {int(given.sum())} runs that gave one: {note}"
            else:
                out[key]["normalized_std_note"] = note
        elif n < 2:
            out[key]["normalized_std_note"] = "needs at least 2 runs"
        elif not np.all(s > 0):
            out[key]["normalized_std_note"] = "a run's predicted 1-sigma is 0 (an ideal IMU): no error to divide by"
        else:
            out[key]["normalized_std"] = float((e / s).std(ddof=1))
    return out


# --------------------------------------------------------------------------------------------------
# Grade comparison: accuracy against averaging time for every preset
# --------------------------------------------------------------------------------------------------
def grade_one(study: Study, i: int) -> list:
    """Errors of latitude and azimuth for growing averaging windows of one long run, for each of its IMUs
    (``mc.imu``, then ``also``): one simulated trajectory, every IMU's own output of it."""
    exp = study.mc.experiment(i)  # its duration is the longest of the times
    rec = study.simulation(exp).run()
    az_t = truth_attitude(rec)[0]
    times = GRADE_TIMES_S if study.times is None else study.times
    return [_grade_record(r, exp, az_t, times) for r in (rec, *rec.others)]


def _grade_record(rec, exp: Experiment, az_t: float, times) -> list:
    """``[(latitude error, azimuth error), ...]`` (rad) of one IMU's record averaged over each of ``times``
    (s) from its start; the azimuth error NaN where the estimate is undefined."""
    out = []
    for t in times:
        n = int(round(t / rec.dt_out))
        f, w = rec.specific_force[:n].mean(axis=0), rec.rate[:n].mean(axis=0)
        lat = float(align.latitude(f, w))
        try:
            est = align.coarse_align(f, w)
            az = float(frames.euler_from_dcm(est.dcm @ exp.mount.dcm_bs.T)[0])
            d_az = float(wrap_pi(az - az_t))
        except ValueError:  # a bias larger than the Earth rate can put the estimate past the pole
            d_az = math.nan
        out.append((lat - exp.site.lat_rad, d_az))
    return out


def _grade_errors(mc: MonteCarlo, times, executor, progress=None, also_imus=(), outcomes=None) -> np.ndarray:
    """Latitude and azimuth errors (rad) of every run of ``mc`` at each averaging time, for ``mc.imu`` and
    then each of ``also_imus`` on the same trajectories, shape (runs, 1 + len(also_imus), len(times), 2); NaN
    where the azimuth is undefined.  ``progress(1)`` is called after each run (all its IMUs); ``outcomes``
    is filled with each run's errors as it finishes."""
    study = Study.of(mc, tuple(times), also_imus)
    outcomes = {} if outcomes is None else outcomes
    _collect(executor, grade_one, study, range(mc.runs), outcomes, progress)
    return np.array(in_order(outcomes, mc.runs, lambda i: mc.experiment(i).seed), dtype=float)


def _grade_sigmas(imu: str, lat_deg: float, times) -> tuple[list[float], list[float]]:
    """The error model's 1-sigma of latitude and azimuth (arcsec) at each averaging time (0 for the ideal IMU)."""
    spec = resolve_imu(imu)
    lat_sig, az_sig = [], []
    for t in times:
        if spec is None:
            lat_sig.append(0.0)
            az_sig.append(0.0)
            continue
        s = align.predicted_sigma(np.eye(3), math.radians(lat_deg), imu_errors(spec, duration_s=t), t)
        lat_sig.append(float(s["latitude"]) * ARCSEC_PER_RAD)
        az_sig.append(float(s["azimuth"]) * ARCSEC_PER_RAD)
    return lat_sig, az_sig


def _grade_verdict(lat_rms_arcsec: float) -> str:
    """What a latitude RMS error (arcsec) makes of a grade: see :func:`grade_comparison`."""
    if lat_rms_arcsec < 60:
        return "better than 1 arcmin"
    if lat_rms_arcsec < 3600:
        return "better than 1 deg"
    if lat_rms_arcsec < 20 * 3600:
        return "worse than 1 deg"
    return "not at all"


def grade_comparison(
    presets,
    runs: int,
    lat_deg: float = 50.0,
    times=GRADE_TIMES_S,
    jobs: int = 1,
    timestep: float = 5e-3,
    seed: int = 0,
    progress=None,
    executor=None,
    outcomes=None,
) -> dict:
    """RMS latitude and azimuth errors (arcsec) against averaging time for each IMU preset, from
    ``runs`` simulated runs at ``lat_deg`` (random azimuth), beside the error model's prediction.

    Returns ``{preset: {"times_s", "lat_rms", "az_rms", "lat_sigma", "az_sigma", "verdict"}}`` where
    the verdict reads the latitude RMS at the longest time: ``"better than 1 arcmin"``, ``"better
    than 1 deg"``, ``"worse than 1 deg"`` or ``"not at all"`` (RMS beyond 20 deg, where the
    estimate carries no information about the place).  ``executor`` is where the runs execute
    (default ``LocalProcesses(jobs)``, see :func:`run_monte_carlo`).

    Every preset rides on the same ``runs`` simulated trajectories (run ``i`` of each is the run ``i`` a
    Monte Carlo of that preset alone would simulate, to the bit: the physics does not depend on the IMU),
    so the physics is simulated once per run, not once per preset, and the grades differ by their IMUs
    only (and one IMU's alignment that raises fails its run for every preset).  ``progress(1)`` is called
    after each run, all its presets done; ``outcomes``, if given, is filled with ``{run: errors or
    RunFailure}`` as runs finish, so that a caller interrupted can grade those (:func:`finished_grades`).
    """
    executor = executor if executor is not None else LocalProcesses(jobs)
    presets = list(presets)
    if not presets:
        return {}
    mc = MonteCarlo(
        imu=presets[0],
        runs=runs,
        duration=max(times),
        timestep=timestep,
        seed=seed,
        lat_range_deg=(lat_deg, lat_deg),
        max_slope_deg=0.0,
    )
    every = _grade_errors(mc, times, executor, progress, also_imus=presets[1:], outcomes=outcomes)
    return grade_table(presets, every, lat_deg, times)


def finished_grades(presets, outcomes: dict, lat_deg: float = 50.0, times=GRADE_TIMES_S) -> tuple[dict, int]:
    """The grade table (as :func:`grade_comparison`) of the runs in ``outcomes`` that finished, and their
    number (``({}, 0)`` if none): what an interrupted grade comparison had computed."""
    done = list(finished(outcomes).values())
    if not done:
        return {}, 0
    return grade_table(list(presets), np.array(done, dtype=float), lat_deg, times), len(done)


def grade_table(presets, every: np.ndarray, lat_deg: float, times=GRADE_TIMES_S) -> dict:
    """The grade of each preset from its errors ``every`` (runs, presets, times, 2), rad: see
    :func:`grade_comparison`."""
    out = {}
    for j, name in enumerate(presets):
        errs = every[:, j]
        lat_rms = np.sqrt(np.nanmean(errs[..., 0] ** 2, axis=0)) * ARCSEC_PER_RAD
        az_rms = np.sqrt(np.nanmean(errs[..., 1] ** 2, axis=0)) * ARCSEC_PER_RAD
        lat_sig, az_sig = _grade_sigmas(name, lat_deg, times)
        out[name] = {
            "times_s": list(times),
            "lat_rms": lat_rms.tolist(),
            "az_rms": az_rms.tolist(),
            "lat_sigma": lat_sig,
            "az_sigma": az_sig,
            "verdict": _grade_verdict(lat_rms[-1]),
        }
    return out
