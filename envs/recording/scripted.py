"""A gym episode recorded without the gym: a scripted agent on a real simulation, written through
:class:`~ins_testbed.envs.recording.RunRecorder`'s episode methods exactly as the
``InsTestbed/AlignTiming-v0`` environment's ``render_mode="rerun"`` is to call them.

It serves the tests and ``tools/screenshots.py`` (an episode recording without gymnasium or a
trained agent) and shows the calls in order: :meth:`~RunRecorder.start_episode`, then per simulated
chunk :meth:`~RunRecorder.log_chunk`, per step :meth:`~RunRecorder.log_agent_step`, and at the end
:meth:`~RunRecorder.log_episode_end`.

The agent is a rule, not a policy: every ``decision_s`` it looks at the stretch just simulated and
collects it when the SHOE detector accepts most of the samples it scores; it finishes once
``target_s`` of data are collected, or the time limit truncates the episode.  The final azimuth
error is that of ``ins-testbed align`` on the collected samples
(:func:`ins_testbed.envs.experiment.align_record`).
"""

from __future__ import annotations

import math

import numpy as np

from ..experiment import Experiment, Simulation, align_record, run_detector
from ..sim import ImuRecord
from .blueprint import default_blueprint
from .writer import RunRecorder

#: The scripted agent's observation features (not the environment's: a smaller set of the same kind).
OBS_NAMES = ("shoe_accepted_fraction", "log10_rate_std_rad_s", "log10_force_std_m_s2", "time_used", "collected_frac")
SKIP, COLLECT, FINISH = 0, 1, 2


def record_scripted_episode(
    path,
    *,
    imu: str = "navigation",
    scenario: str = "mixed",
    seed: int = 0,
    settle_s: float = 5.0,
    max_time_s: float = 60.0,
    decision_s: float = 0.5,
    target_s: float = 20.0,
    time_cost: float = 0.005,
    error_scale_arcsec: float = 600.0,
    error_cap: float = 10.0,
    accept_fraction: float = 0.7,
    timestep: float = 2.5e-3,
) -> dict:
    """Simulate one episode of the scripted agent and record it to ``path`` (kind ``align-timing``).

    The rewards are the environment's: ``-time_cost * decision_s`` per step (term ``time``) and, on
    finishing or at the time limit, ``-min(|azimuth error| / error_scale_arcsec, error_cap)`` (term
    ``accuracy``; ``-error_cap`` with fewer than two samples collected).

    Returns
    -------
    dict
        ``steps``, ``actions`` (the list), ``collected_s``, ``return``, ``azimuth_error_arcsec``
        (NaN if nothing was aligned), ``terminated``, ``truncated``.
    """
    exp = Experiment(
        imu=imu, duration=max_time_s + decision_s, settle=settle_s, timestep=timestep, seed=seed, scenario=scenario
    )
    sim = Simulation.of(exp)
    tb, spec = sim.vehicle, sim.vehicle.imu_spec
    env = {"max_time_s": max_time_s, "target_s": target_s, "time_cost": time_cost, "agent": "scripted (SHOE rule)"}
    actions, collected, ret = [], [], 0.0
    with RunRecorder(path, blueprint=default_blueprint(kind="align-timing", obs_names=OBS_NAMES)) as rec:
        rec.start_episode(exp.describe(), imu, tb.model, sim.scenario.events(), decision_s=decision_s, env=env)

        def advance(seconds: float) -> ImuRecord:
            parts = list(tb.stream(seconds))
            for p in parts:
                rec.log_chunk(p)
            return ImuRecord.concatenate(parts)

        advance(settle_s)
        t_used, terminated, truncated = 0.0, False, False
        while not (terminated or truncated):
            stretch = advance(decision_s)
            t_used += decision_s
            n_col = sum(len(c) for c in collected)
            obs = _observation(stretch, spec, t_used / max_time_s, n_col * tb.dt_out / target_s)
            accepted = obs[0] >= accept_fraction
            action = FINISH if n_col * tb.dt_out >= target_s else COLLECT if accepted else SKIP
            if action == COLLECT:
                collected.append(stretch)
            terminated = action == FINISH
            truncated = not terminated and t_used >= max_time_s - 1e-9
            terms = {"time": -time_cost * decision_s, "accuracy": 0.0}
            err = math.nan
            if terminated or truncated:
                err = _azimuth_error(collected, exp, spec)
                terms["accuracy"] = -error_cap if math.isnan(err) else -min(abs(err) / error_scale_arcsec, error_cap)
            ret += sum(terms.values())
            actions.append(action)
            n_col = sum(len(c) for c in collected)
            rec.log_agent_step(tb.time, action, terms, obs, OBS_NAMES, collected_s=n_col * tb.dt_out)
        result = {
            "azimuth_error_arcsec": err,
            "collected_s": n_col * tb.dt_out,
            "terminated": terminated,
            "truncated": truncated,
        }
        rec.log_episode_end(result)
    return {"steps": len(actions), "actions": actions, "return": ret, **result}


def _observation(stretch: ImuRecord, spec, time_used: float, collected_frac: float) -> np.ndarray:
    """The scripted agent's observation of a stretch (see :data:`OBS_NAMES`), from the IMU only (the
    SHOE detector on a window of a quarter of the stretch, so that most of it is scored)."""
    shoe = float(run_detector(stretch, "shoe", spec, window_s=0.25 * len(stretch) * stretch.dt_out)[1].mean())
    w_std = float(np.std(np.linalg.norm(stretch.rate, axis=1)))
    f_std = float(np.std(np.linalg.norm(stretch.specific_force, axis=1)))
    return np.array([shoe, np.log10(w_std + 1e-15), np.log10(f_std + 1e-15), time_used, collected_frac])


def _azimuth_error(collected: list[ImuRecord], exp: Experiment, spec) -> float:
    """``ins-testbed align``'s azimuth error (arcsec) on the collected stretches; NaN with fewer than 2 samples."""
    if sum(len(c) for c in collected) < 2:
        return math.nan
    result = align_record(ImuRecord.concatenate(collected), exp, spec)
    return float(result["error"]["azimuth_arcsec"])
