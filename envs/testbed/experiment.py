"""One alignment experiment: park the vehicle, simulate, align, compare with the truth.

This is the job behind ``ins-testbed align`` (and each run of ``ins-testbed montecarlo``): the
data flow is models (scene) -> envs (simulate and sense) -> align (estimate) -> this report.

This module holds the experiment's simulation (:class:`Simulation`, :func:`run_experiment`); the parts
of the job have their own modules, whose names it re-exports: :mod:`.experiment_spec` (the
:class:`Experiment`, what defines a run), :mod:`.align_result` (aligning a window and comparing with the
truth, the sighted longitude), :mod:`.window_accumulator` (the window's running sums), :mod:`.detector_setup`
(the stillness detectors set up for the IMU) and :mod:`.error_spec` (the IMU spec as the alignment's error
model).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ins_testbed.envs.testbed.align_result import QUANTITIES, align_record, align_window, rhumb_course, truth_attitude
from ins_testbed.envs.testbed.detector_setup import (
    AUTO_DETECTOR,
    DETECT_WINDOW_S,
    FALSE_ALARM_P,
    detector_sigmas,
    run_detector,
    stillness_mask,
)
from ins_testbed.envs.testbed.error_spec import imu_errors
from ins_testbed.envs.testbed.experiment_spec import DEFAULT_REF_AZIMUTH_DEG, DEFAULT_REF_DISTANCE_M, Experiment
from ins_testbed.envs.testbed.scenarios import Scenario, load_scenario
from ins_testbed.envs.testbed.sim import ImuRecord, ParkedVehicle
from ins_testbed.envs.testbed.window_accumulator import WindowAccumulator

__all__ = [
    "AUTO_DETECTOR",
    "DEFAULT_REF_AZIMUTH_DEG",
    "DEFAULT_REF_DISTANCE_M",
    "DETECT_WINDOW_S",
    "FALSE_ALARM_P",
    "QUANTITIES",
    "DISTURBED_CHUNK_S",
    "RUN_CHUNK_S",
    "Experiment",
    "Simulation",
    "WindowAccumulator",
    "align_record",
    "align_simulation",
    "align_window",
    "detector_sigmas",
    "imu_errors",
    "rhumb_course",
    "run_detector",
    "run_experiment",
    "stillness_mask",
    "truth_attitude",
]


#: Simulated seconds per rollout chunk of an undisturbed :class:`Simulation` (``chunk_s`` of its vehicle),
#: unless :meth:`Simulation.of` is told otherwise: the run loop's work around each chunk (a few hundred
#: microseconds of Python) is then paid five times less often than in 2 s chunks, and the readings are those of
#: gravity updated at every step whatever the chunk (:mod:`.run_loop`; ``tools/chunk_length.py``: on ``calm``
#: the 10 s chunks' increments are those of 2 s ones to 3e-14 rad and 2e-12 m/s).  A scenario with
#: disturbances keeps :data:`DISTURBED_CHUNK_S`: its forces take their points of application and axes from the
#: chassis's pose at each chunk's start, which a longer chunk leaves further behind (on ``busy`` 10 s chunks
#: moved single increments by up to 3.4e-6 rad and 5e-4 m/s, the alignment by 0.4 arcsec).  The gymnasium
#: environment keeps 2 s chunks, its decision blocks.
RUN_CHUNK_S = 10.0
#: Simulated seconds per rollout chunk of a :class:`Simulation` whose scenario has disturbances.
DISTURBED_CHUNK_S = 2.0


@dataclass
class Simulation:
    """An experiment set up to run: the one way every command, the gym env and the tests simulate.

    Build it with :meth:`of`, look at (or record) the vehicle and the scenario, then :meth:`run` it.

    Attributes
    ----------
    experiment : Experiment
        What is simulated.
    scenario : Scenario
        Its disturbance scenario, loaded for ``settle + duration`` from the experiment's seed.
    vehicle : ParkedVehicle
        The parked vehicle at the experiment's site, with its mount, IMU, timestep, output rate and
        seed, disturbed by the scenario.
    also_imus : tuple of str
        The further IMUs on the vehicle's trajectory, named as an :class:`Experiment`'s ``imu`` is (the names
        or files given to :meth:`of`; a spec given as an object by its ``name``): what their results are
        called.
    """

    experiment: Experiment
    scenario: Scenario
    vehicle: ParkedVehicle
    also_imus: tuple = ()

    @classmethod
    def of(
        cls, exp: Experiment, scenario: Scenario | None = None, imu=None, also_imus=(), chunk_s: float | None = None
    ) -> Simulation:
        """Load the scenario and build the vehicle of ``exp`` (refusing a bad IMU, scenario, rate).

        ``scenario``, if given, is used instead of loading ``exp.scenario`` (e.g. a day drawn by the gym env);
        ``imu`` (an :class:`~ins_testbed.models.imu.ImuSpec`, or ``"ideal"``) instead of loading ``exp.imu``
        (e.g. a spec read once by a Monte Carlo's driver and sent to its workers); ``also_imus``, further
        IMUs on the same trajectory (each record's ``others``, see
        :class:`~ins_testbed.envs.testbed.sim.ParkedVehicle`); ``chunk_s``, the vehicle's simulated seconds per
        rollout chunk (None: :data:`RUN_CHUNK_S`, or :data:`DISTURBED_CHUNK_S` where the scenario disturbs).
        """
        if scenario is None:
            scenario = load_scenario(exp.scenario, exp.settle + exp.duration, exp.seed)
        if chunk_s is None:
            chunk_s = DISTURBED_CHUNK_S if scenario.disturbances else RUN_CHUNK_S
        vehicle = ParkedVehicle(
            exp.site,
            exp.mount,
            exp.imu if imu is None else imu,
            exp.timestep,
            exp.imu_rate_hz,
            seed=exp.seed,
            disturbances=scenario.disturbances,
            also_imus=also_imus,
            vehicle=exp.vehicle,
            chunk_s=chunk_s,
        )
        names = tuple(x if isinstance(x, str) else getattr(x, "name", "ideal") for x in also_imus)
        return cls(exp, scenario, vehicle, names)

    def run(self, progress=None, on_chunk=None) -> ImuRecord:
        """Settle for ``settle`` s, then simulate ``duration`` s; the record of the ``duration`` part.

        ``on_chunk``, if given, is called with every simulated chunk (an :class:`ImuRecord`,
        settling included) in time order as it streams, e.g.
        :meth:`ins_testbed.envs.recording.RunRecorder.log_chunk`; ``progress`` with the simulated
        seconds of each chunk.
        """
        return ImuRecord.concatenate(list(self.stream(progress, on_chunk)))

    def stream(self, progress=None, on_chunk=None):
        """As :meth:`run`, but yield the ``duration`` part chunk by chunk instead of keeping it."""
        exp, vehicle = self.experiment, self.vehicle
        for chunk in vehicle.stream(exp.settle, progress):
            if on_chunk is not None:
                on_chunk(chunk)
        for chunk in vehicle.stream(exp.duration, progress):
            if on_chunk is not None:
                on_chunk(chunk)
            yield chunk


def run_experiment(exp: Experiment, progress=None, on_chunk=None, keep_record: bool = True):
    """Simulate the parked vehicle for ``settle + duration`` and align on the last ``duration`` s.

    ``progress`` and ``on_chunk`` are those of :meth:`Simulation.run`.  The alignment runs on sums
    kept chunk by chunk (:class:`WindowAccumulator`), so with ``keep_record=False`` memory does not grow
    with the duration.

    Returns
    -------
    result : dict
        ``{"scenario", "truth", "estimate", "error", "predicted_sigma"}`` (the ``--json`` object).
    record : ImuRecord or None
        The IMU stream and truth that were aligned on (None unless ``keep_record``).
    """
    return align_simulation(Simulation.of(exp), progress, on_chunk, keep_record)


def align_simulation(sim: Simulation, progress=None, on_chunk=None, keep_record: bool = True):
    """:func:`run_experiment` on a :class:`Simulation` already built (e.g. to record its scene first).

    A simulation with further IMUs (``Simulation.of(..., also_imus=...)``) aligns each on its own output of
    the trajectory: ``result["others"]`` holds their results in order, each the one the experiment with that
    IMU alone gives (its ``scenario`` names that IMU as ``sim.also_imus`` does).  One IMU that cannot align
    (a ``ValueError``, e.g. an estimate past the pole) fails the run for all of them, the message naming it.
    """
    exp, v = sim.experiment, sim.vehicle
    specs = (v.imu_spec, *v.also_specs)
    sums = [WindowAccumulator(exp.window, spec, v.dt_out, exp.method, exp.window_samples) for spec in specs]
    parts = []
    for chunk in sim.stream(progress, on_chunk):
        for s, rec in zip(sums, (chunk, *chunk.others)):
            s.add(rec)
        if keep_record:
            parts.append(chunk)
    result = {"scenario": exp.describe()}
    result.update(align_window(sums[0], exp, specs[0]))
    if len(sim.also_imus) != len(v.also_specs):
        raise ValueError(f"the simulation names {len(sim.also_imus)} further IMUs, its vehicle has {len(v.also_specs)}")
    if sim.also_imus:
        result["others"] = []
        for imu, s, spec in zip(sim.also_imus, sums[1:], specs[1:]):
            exp_j = replace(exp, imu=imu)
            try:
                result["others"].append({"scenario": exp_j.describe(), **align_window(s, exp_j, spec)})
            except ValueError as exc:  # the run fails for every IMU: say which one could not align
                raise ValueError(f"IMU {imu}: {exc}") from exc
    return result, (ImuRecord.concatenate(parts) if keep_record else None)
