"""Gymnasium environment: learn *when* the parked vehicle is still enough to align.

.. code-block:: python

    import gymnasium as gym
    env = gym.make("ins_testbed:InsTestbed/AlignTiming-v0", imu="navigation", scenario="mixed")

(the ``ins_testbed:`` prefix makes gymnasium import the package, which registers the environment;
after ``import gymnasium`` and then ``import ins_testbed``, or :func:`ins_testbed.register_envs`, the
bare id works too).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ins_testbed import align
from ins_testbed.align.window import WindowSums
from ins_testbed.models import earth, frames
from ins_testbed.models.scene import Site
from ins_testbed.models.units import ARCSEC_PER_RAD, wrap_pi

from .experiment import DETECT_WINDOW_S, Experiment, Simulation, detector_sigmas
from .scenarios import load_scenario

SKIP, COLLECT, FINISH = 0, 1, 2


class AlignTimingEnv(gym.Env):
    """Choose which stretches of IMU data to align on, and when to stop, while the car is disturbed.

    ## Description
    The vehicle stands parked in MuJoCo on the rotating Earth while a disturbance scenario (people
    getting in, doors, engine, wind, tremor) shakes it.  Every step the agent sees summary
    statistics of the last ``decision_s`` seconds of IMU data and decides whether to add that
    stretch to the alignment, skip it, or finish.  On finishing, the testbed runs the analytic
    coarse alignment (:func:`ins_testbed.align.coarse_align`) on the collected samples and scores the azimuth
    against the truth.  Aligning on shaken samples ruins the azimuth; waiting too long costs time.

    ## Action Space
    ``Discrete(3)``:

    | action | meaning |
    |---|---|
    | 0 | skip: leave the last stretch out of the alignment |
    | 1 | collect: add the last stretch to the alignment |
    | 2 | finish: align now on everything collected and end the episode |

    ## Observation Space
    ``Box(-30, 30, (9,), float32)`` (values clipped), all from the IMU (nothing from the truth):

    | index | meaning | unit |
    |---|---|---|
    | 0-3 | log10 of the median SHOE, MV, MAG, ARE statistic over the last stretch | - |
    | 4 | log10 of the std of the rate magnitude over the stretch | log10(rad/s) |
    | 5 | log10 of the std of the specific-force magnitude over the stretch | log10(m/s^2) |
    | 6 | fraction of the episode's time limit used | - |
    | 7 | collected averaging time / ``target_s`` | - |
    | 8 | predicted azimuth 1-sigma of the collected samples (white noise only), log10(arcsec) | - |

    ## Rewards
    Per step ``-time_cost * decision_s`` (``reward_time`` in ``info``).  On finishing (or at the time
    limit) ``-min(|azimuth error| / error_scale_arcsec, error_cap)`` (``reward_accuracy``), or
    ``-error_cap`` if fewer than two samples were collected.

    ## Starting State
    A random latitude in ``lat_range_deg``, azimuth in [0, 360), ground slope within +-3 deg, the
    scenario's random events and the IMU's random errors, all drawn from ``self.np_random``; the
    vehicle has settled for ``settle_s``.

    ## Episode End
    Terminated on ``finish``; truncated (and scored as if finished) at ``max_time_s``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``imu`` | ``"navigation"`` | IMU preset or TOML file |
    | ``scenario`` | ``"mixed"`` | disturbance scenario, preset or TOML |
    | ``decision_s`` | 0.5 | seconds of data per step |
    | ``max_time_s`` | 120 | episode time limit after settling |
    | ``settle_s`` | 5 | settling before the first step |
    | ``target_s`` | 60 | averaging time the observation's index 7 is scaled by |
    | ``time_cost`` | 0.005 | reward per simulated second waited |
    | ``error_scale_arcsec`` | 600 | azimuth error worth a reward of -1 |
    | ``error_cap`` | 10 | largest accuracy penalty |
    | ``lat_range_deg`` | (-60, 60) | latitude range |
    | ``timestep`` | 0.0025 | physics timestep, s |
    | ``render_mode`` | None | ``"rerun"``: record the episode (``rrd_path``) |
    | ``rrd_path`` | ``"align_timing.rrd"`` | where ``render_mode="rerun"`` writes |
    """

    metadata = {"render_modes": ["rerun"], "render_fps": 2}

    def __init__(
        self,
        imu="navigation",
        scenario="mixed",
        decision_s=0.5,
        max_time_s=120.0,
        settle_s=5.0,
        target_s=60.0,
        time_cost=0.005,
        error_scale_arcsec=600.0,
        error_cap=10.0,
        lat_range_deg=(-60.0, 60.0),
        timestep=2.5e-3,
        render_mode=None,
        rrd_path="align_timing.rrd",
    ):
        if render_mode not in (None, "rerun"):
            raise ValueError(f"render_mode {render_mode!r} is not one of None, 'rerun'")
        for name, v in (
            ("decision_s", decision_s),
            ("max_time_s", max_time_s),
            ("target_s", target_s),
            ("error_scale_arcsec", error_scale_arcsec),
            ("error_cap", error_cap),
        ):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} {v!r} must be finite and > 0")
        self.imu, self.scenario = imu, scenario
        self.decision_s, self.max_time_s, self.settle_s = float(decision_s), float(max_time_s), float(settle_s)
        self.target_s, self.time_cost = float(target_s), float(time_cost)
        self.error_scale, self.error_cap = float(error_scale_arcsec), float(error_cap)
        self.lat_range_deg, self.timestep = tuple(lat_range_deg), float(timestep)
        self.render_mode, self.rrd_path = render_mode, rrd_path
        self.action_space = spaces.Discrete(3)
        self.observation_space = spaces.Box(-30.0, 30.0, shape=(9,), dtype=np.float32)
        self._tb = None
        self._recorder = None
        load_scenario(scenario, settle_s + max_time_s, 0)  # refuse a bad scenario now, not mid-training

    # ------------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        rng = self.np_random
        lat = float(rng.uniform(*self.lat_range_deg))
        site = Site(lat, 30.0, float(rng.uniform(0, 360)), float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)))
        run_seed = int(rng.integers(2**31))
        # The episode's run: its scenario spans settling, the time limit and one more stretch.
        exp = Experiment(
            site=site,
            imu=self.imu,
            duration=self.max_time_s + self.decision_s,
            settle=self.settle_s,
            timestep=self.timestep,
            seed=run_seed,
            scenario=self.scenario,
        )
        sim = Simulation.of(exp)
        self._tb, sc = sim.vehicle, sim.scenario
        self._events = sc.events()
        self._sig_a, self._sig_w = detector_sigmas(self._tb.imu_spec, self._tb.dt_out)
        spec = self._tb.imu_spec
        self._arw = float(spec.errors_for_alignment()["arw"]) if spec is not None else 0.0
        self._w = align.window_samples(min(DETECT_WINDOW_S, self.decision_s / 2), self._tb.dt_out)
        self._collected = WindowSums()  # the stretches collected so far, with the chassis truth
        self._t = 0.0
        if self.render_mode == "rerun":
            self._start_recording(sc)
        for chunk in self._tb.stream(self.settle_s):
            self._render_chunk(chunk)
        self._last = self._advance()
        return self._observe(), {"latitude_deg": lat, "scenario_events": len(self._events)}

    def step(self, action):
        if self._tb is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not one of 0 (skip), 1 (collect), 2 (finish)")
        action = int(action)
        if action == COLLECT:
            rec = self._last
            self._collected.add(rec.specific_force, rec.rate, frames.quat_to_dcm(rec.q_nb))
        r_time = -self.time_cost * self.decision_s
        info = {
            "reward_time": r_time,
            "reward_accuracy": 0.0,
            "collected_s": self._collected.n * self._tb.dt_out,
            "still_fraction": float(self._last.extras["still"].mean()),
            "action": action,
        }
        self._log_decision(action)
        terminated = action == FINISH
        truncated = False
        if not terminated:
            self._t += self.decision_s
            truncated = self._t >= self.max_time_s - 1e-9
            self._last = self._advance()
        if terminated or truncated:
            r_acc, err = self._score()
            info["reward_accuracy"], info["azimuth_error_arcsec"] = r_acc, err
            self._close_recording()
        reward = r_time + info["reward_accuracy"]
        return self._observe(), float(reward), terminated, truncated, info

    def render(self):
        """With ``render_mode="rerun"`` the episode is written to ``rrd_path`` as it runs."""
        return None

    def close(self):
        self._close_recording()

    # ------------------------------------------------------------------
    def _advance(self):
        parts = list(self._tb.stream(self.decision_s))
        for p in parts:
            self._render_chunk(p)
        from .sim import ImuRecord

        return ImuRecord.concatenate(parts)

    def _observe(self) -> np.ndarray:
        rec = self._last
        f, w = rec.specific_force, rec.rate
        stats = []
        for name in align.DETECTORS:
            s = align.detector_statistic(name, f, w, self._w, self._sig_a, self._sig_w)
            stats.append(np.log10(max(np.nanmedian(s), 1e-12)))
        w_std = np.std(np.linalg.norm(w, axis=1))
        f_std = np.std(np.linalg.norm(f, axis=1))
        t_col = self._collected.n * self._tb.dt_out
        lat = math.radians(np.mean(self.lat_range_deg))
        if t_col > 0 and self._arw > 0:
            sig = self._arw / (earth.OMEGA_IE * math.cos(lat) * math.sqrt(t_col)) * ARCSEC_PER_RAD
        else:
            sig = 1e6 if t_col == 0 else 1e-6
        obs = stats + [
            np.log10(w_std + 1e-15),
            np.log10(f_std + 1e-15),
            self._t / self.max_time_s,
            t_col / self.target_s,
            np.log10(sig),
        ]
        return np.clip(np.asarray(obs, dtype=np.float32), -30.0, 30.0)

    def _score(self) -> tuple[float, float]:
        c = self._collected
        if c.n < 2:
            return -self.error_cap, math.nan
        try:
            est = align.coarse_align(c.f_mean_b, c.w_mean_b)
        except ValueError:
            return -self.error_cap, math.nan
        az_true = frames.euler_from_dcm(frames.mean_dcm(c.dcm_sum_nb))[0]
        az = frames.euler_from_dcm(est.dcm @ self._tb.scene.mount.dcm_bs.T)[0]
        err = float(wrap_pi(az - az_true)) * ARCSEC_PER_RAD
        return -min(abs(err) / self.error_scale, self.error_cap), err

    # ------------------------------------------------------------------ rendering (Rerun)
    def _start_recording(self, sc):
        from .recording import RunRecorder

        self._close_recording()
        self._recorder = RunRecorder(self.rrd_path)
        self._recorder.log_scene_geometry(self._tb.model)
        if self._events:
            self._recorder.log_events([e[0] for e in self._events], [e[2] for e in self._events])

    def _render_chunk(self, chunk):
        if self._recorder is not None:
            self._recorder.log_chunk(chunk)

    def _log_decision(self, action):
        if self._recorder is not None:
            names = {SKIP: "agent: skip", COLLECT: "agent: collect", FINISH: "agent: finish"}
            self._recorder.log_events([self._tb.time], [names[action]])

    def _close_recording(self):
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None
