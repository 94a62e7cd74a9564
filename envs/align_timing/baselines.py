"""Scripted policies for :class:`ins_testbed.envs.align_timing.env.AlignTimingEnv`, with the agent's interface.

Every policy has ``reset(env, seed)`` (called after each ``env.reset``; ``env`` is the unwrapped
environment, for its ``decision_s`` and limits) and ``act(obs, info) -> action``.  All but the oracle
decide from the observation and the IMU-only ``info`` keys (``time_s``, ``collected_s``); the oracle
reads ``truth_`` keys: a reference, not a method (and no upper bound: a policy given its two figures scores
above it, docs/results/rl-benchmark.md).

==========================  ==========================================================================
name                        policy
==========================  ==========================================================================
``random``                  uniform over skip, collect, finish (seeded by the episode's seed)
``collect-everything``      collect every stretch until the episode's limit
``finish-immediately``      finish at the first step (aligns on nothing: the worst score there is)
``clock``                   skip until ``delay_s``, collect for ``window_s``, finish (a fixed schedule)
``shoe``, ``mv``, ``mag``,  start collecting once the detector's median statistic over the stretch has
``are``                     been below ``threshold`` (log10 of its ratio to the 1e-3 false-alarm
                            threshold) for ``hold_s`` seconds, stop when it exceeds ``stop``
                            (hysteresis), finish once ``target_s`` seconds are collected
``oracle``                  collect where the true turns say the stretch lowers the expected error
                            (``truth_expected_z2_if_collect < truth_expected_z2``), finish once
                            ``target_s`` seconds are collected (a reference: reads the truth)
==========================  ==========================================================================

The parameters of ``clock``, the detectors and ``oracle`` are tuned on training seeds only
(:func:`ins_testbed.rl.evaluation.tune`, ``ins-testbed rl tune``); :data:`TUNED` holds the values
found, with the seeds they were found on, and :func:`make_policy` uses them.
"""

from __future__ import annotations

import numpy as np

from ins_testbed.envs.align_timing.interface import COLLECT, FINISH, SKIP, SUMMARY_FEATURES

DETECTOR_FEATURE = {n: SUMMARY_FEATURES.index(f"{n}_median") for n in ("shoe", "mv", "mag", "are")}


class Policy:
    """Base class: ``reset(env, seed)`` at the start of an episode, ``act(obs, info)`` every step."""

    name = "policy"
    #: True only for policies that read ``truth_`` keys of ``info`` (references, not methods).
    reads_truth = False

    def reset(self, env, seed: int | None = None) -> None:
        self.env = env

    def act(self, obs, info) -> int:  # pragma: no cover - abstract
        raise NotImplementedError

    def params(self) -> dict:
        """The policy's parameters (for the evaluation's JSON)."""
        return {}


class RandomPolicy(Policy):
    name = "random"

    def reset(self, env, seed=None):
        super().reset(env, seed)
        self.rng = np.random.default_rng([0 if seed is None else int(seed), 7])

    def act(self, obs, info):
        return int(self.rng.integers(3))


class CollectEverything(Policy):
    name = "collect-everything"

    def act(self, obs, info):
        return COLLECT


class FinishImmediately(Policy):
    name = "finish-immediately"

    def act(self, obs, info):
        return FINISH


class ClockOnly(Policy):
    """Collect from ``delay_s`` for ``window_s`` seconds of episode time, then finish: a fixed schedule."""

    name = "clock"

    def __init__(self, delay_s: float = 0.0, window_s: float = 60.0):
        self.delay_s, self.window_s = float(delay_s), float(window_s)

    def act(self, obs, info):
        t = info["time_s"]
        if t >= self.delay_s + self.window_s - 1e-9:
            return FINISH
        return COLLECT if t >= self.delay_s - 1e-9 else SKIP

    def params(self):
        return {"delay_s": self.delay_s, "window_s": self.window_s}


class _Targeted(Policy):
    def __init__(self, target_s: float = 60.0):
        self.target_s = float(target_s)

    def done(self, info) -> bool:
        return info["collected_s"] >= self.target_s - 1e-9


class DetectorPolicy(_Targeted):
    """A stillness detector with hysteresis and a hold-off, finishing once ``target_s`` s are collected.

    Thresholds are on the detector's median statistic over the stretch, as log10 of its ratio to the
    detector's 1e-3 false-alarm threshold.  Collecting starts once the statistic has stayed below
    ``threshold`` for more than ``hold_s`` seconds (the suspension settles after an event for longer
    than the event lasts) and goes on until it exceeds ``stop`` (default ``threshold``: no
    hysteresis), so that a light sway below ``stop`` does not cut the collection into pieces (the net
    turn of one contiguous stretch is bounded, that of many pieces adds up).
    """

    def __init__(
        self,
        detector: str = "shoe",
        threshold: float = 0.0,
        hold_s: float = 0.0,
        target_s: float = 60.0,
        stop: float | None = None,
    ):
        if detector not in DETECTOR_FEATURE:
            raise ValueError(f"detector {detector!r} is not one of {', '.join(DETECTOR_FEATURE)}")
        super().__init__(target_s)
        self.detector, self.threshold, self.hold_s = detector, float(threshold), float(hold_s)
        self.stop = self.threshold if stop is None else max(float(stop), self.threshold)
        self.name = detector
        self._i = DETECTOR_FEATURE[detector]

    def reset(self, env, seed=None):
        super().reset(env, seed)
        self._dt, self._quiet, self._on = env.decision_s, 0.0, False

    def act(self, obs, info):
        if self.done(info):
            return FINISH
        m = float(obs[self._i])
        if self._on:
            self._on = m <= self.stop
            self._quiet = 0.0 if not self._on else self._quiet
        else:
            self._quiet = self._quiet + self._dt if m < self.threshold else 0.0
            self._on = self._quiet > self.hold_s + 1e-9
        return COLLECT if self._on else SKIP

    def params(self):
        return {
            "detector": self.detector,
            "threshold": self.threshold,
            "stop": self.stop,
            "hold_s": self.hold_s,
            "target_s": self.target_s,
        }


class Oracle(_Targeted):
    """Upper bound: collect where the stretch's true turn lowers the expected ``z2``; reads the truth."""

    name = "oracle"
    reads_truth = True

    def act(self, obs, info):
        if self.done(info):
            return FINISH
        return COLLECT if info["truth_expected_z2_if_collect"] < info["truth_expected_z2"] else SKIP

    def params(self):
        return {"target_s": self.target_s}


def _tuned(train_mean_return: float, **params) -> dict:
    """One :data:`TUNED` entry: the parameters, and their mean return on the 16 training seeds 0-15."""
    return {"params": params, "train_mean_return": train_mean_return, "seeds": [0, 15]}


#: Parameters tuned on training seeds (``ins-testbed rl tune --env ID --episodes 16 --seed-start 0``), by
#: environment id, with the seeds they were tuned on and the mean return there.  Ids not listed use the
#: defaults of each class.  ``AlignTiming-random-v1`` is ``AlignTiming-v1``; the other rungs of the ladder
#: are tuned the same way.
TUNED: dict[str, dict] = {
    "InsTestbed/AlignTiming-v1": {
        "clock": _tuned(-2.068, delay_s=10.0, window_s=15.0),
        "shoe": _tuned(-2.826, threshold=0.5, stop=0.5, hold_s=0.0, target_s=20.0),
        "mv": _tuned(-2.626, threshold=1.0, stop=3.0, hold_s=0.0, target_s=40.0),
        "mag": _tuned(-2.605, threshold=0.0, stop=1.0, hold_s=0.0, target_s=20.0),
        "are": _tuned(-2.692, threshold=0.5, stop=1.5, hold_s=0.0, target_s=40.0),
        "oracle": _tuned(-1.104, target_s=30.0),
    },
    "InsTestbed/AlignTiming-calm-v1": {
        "clock": _tuned(-0.617, delay_s=0.0, window_s=45.0),
        "shoe": _tuned(-0.551, threshold=1.0, stop=3.0, hold_s=3.0, target_s=40.0),
        "mv": _tuned(-0.551, threshold=0.0, stop=2.0, hold_s=3.0, target_s=40.0),
        "mag": _tuned(-0.551, threshold=0.0, stop=2.0, hold_s=3.0, target_s=40.0),
        "are": _tuned(-0.551, threshold=1.0, stop=3.0, hold_s=3.0, target_s=40.0),
        "oracle": _tuned(-0.615, target_s=30.0),
    },
    "InsTestbed/AlignTiming-busy-v1": {
        "clock": _tuned(-2.863, delay_s=10.0, window_s=15.0),
        "shoe": _tuned(-2.525, threshold=1.0, stop=3.0, hold_s=3.0, target_s=20.0),
        "mv": _tuned(-2.485, threshold=1.0, stop=3.0, hold_s=3.0, target_s=20.0),
        "mag": _tuned(-2.254, threshold=0.0, stop=2.0, hold_s=0.0, target_s=20.0),
        "are": _tuned(-2.437, threshold=1.0, stop=3.0, hold_s=3.0, target_s=20.0),
        "oracle": _tuned(-1.049, target_s=90.0),
    },
    "InsTestbed/AlignTiming-windy-v1": {
        "clock": _tuned(-4.636, delay_s=10.0, window_s=120.0),
        "shoe": _tuned(-4.499, threshold=1.0, stop=3.0, hold_s=0.0, target_s=40.0),
        "mv": _tuned(-4.497, threshold=1.0, stop=3.0, hold_s=0.0, target_s=40.0),
        "mag": _tuned(-4.601, threshold=1.0, stop=1.0, hold_s=0.0, target_s=20.0),
        "are": _tuned(-4.375, threshold=1.0, stop=3.0, hold_s=0.0, target_s=40.0),
        "oracle": _tuned(-2.196, target_s=20.0),
    },
}
TUNED["InsTestbed/AlignTiming-random-v1"] = TUNED["InsTestbed/AlignTiming-v1"]  # the same environment

#: Names :func:`make_policy` knows.
BASELINES = ("random", "collect-everything", "finish-immediately", "clock", "shoe", "mv", "mag", "are", "oracle")


def make_policy(name: str, env_id: str | None = None, **params) -> Policy:
    """A baseline by name, with its tuned parameters for ``env_id`` (from :data:`TUNED`) unless given."""
    tuned = dict(TUNED.get(env_id or "", {}).get(name, {}).get("params", {}))
    tuned.update(params)
    if name == "random":
        return RandomPolicy()
    if name == "collect-everything":
        return CollectEverything()
    if name == "finish-immediately":
        return FinishImmediately()
    if name == "clock":
        return ClockOnly(**tuned)
    if name in DETECTOR_FEATURE:
        tuned.pop("detector", None)
        return DetectorPolicy(name, **tuned)
    if name == "oracle":
        return Oracle(**tuned)
    raise ValueError(f"policy {name!r} is not one of {', '.join(BASELINES)} (or a saved model file)")


def parameter_grid(name: str) -> list[dict]:
    """The candidate parameters :func:`ins_testbed.rl.evaluation.tune` tries for a baseline."""
    targets = (20.0, 40.0, 90.0)
    if name == "clock":
        return [
            {"delay_s": d, "window_s": w}
            for d in (0.0, 10.0, 20.0, 40.0, 60.0)
            for w in (15.0, 30.0, 45.0, 60.0, 90.0, 120.0)
        ]
    if name in DETECTOR_FEATURE:
        return [
            {"threshold": t, "stop": t + d, "hold_s": h, "target_s": s}
            for t in (0.0, 0.5, 1.0)
            for d in (0.0, 1.0, 2.0)
            for h in (0.0, 3.0)
            for s in targets
        ]
    if name == "oracle":
        return [{"target_s": s} for s in (20.0, 30.0, 40.0, 60.0, 90.0)]
    return [{}]
