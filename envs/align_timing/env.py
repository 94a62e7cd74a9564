"""Gymnasium environment: learn *when* the parked vehicle is still enough to align, and when to stop.

.. code-block:: python

    import gymnasium as gym
    env = gym.make("ins_testbed:InsTestbed/AlignTiming-v1")            # the random day, navigation IMU
    env = gym.make("ins_testbed:InsTestbed/AlignTiming-windy-v1", imu="tactical-fog")

(the ``ins_testbed:`` prefix makes gymnasium import the package, which registers the environments;
after ``import ins_testbed`` the bare id works too.)  The registered ids, their arguments and episode
limits are listed in :mod:`ins_testbed.envs.align_timing.registration`.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import fields

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ins_testbed.align.window import WindowSums
from ins_testbed.envs.align_timing.config import check_reset_options, make_config
from ins_testbed.envs.align_timing.days import DaysMixin
from ins_testbed.envs.align_timing.episode import Episode
from ins_testbed.envs.align_timing.interface import (
    ACTIONS,
    COLLECT,
    FINISH,
    IMU_RATE_HZ,
    OBS_BOUND,
    OBS_MODES,
    SKIP,
    SUMMARY_FEATURES,
)
from ins_testbed.envs.align_timing.observation import ObservationMixin
from ins_testbed.envs.align_timing.registration import register
from ins_testbed.envs.align_timing.rendering import RenderingMixin
from ins_testbed.envs.align_timing.scoring import ScoringMixin

# The action ids and the observation's layout, defined in ``interface``, are imported from here too.
__all__ = [
    "ACTIONS",
    "COLLECT",
    "FINISH",
    "IMU_RATE_HZ",
    "OBS_BOUND",
    "OBS_MODES",
    "SKIP",
    "SUMMARY_FEATURES",
    "AlignTimingEnv",
    "ScoreOnTruncation",
]


class AlignTimingEnv(DaysMixin, ScoringMixin, ObservationMixin, RenderingMixin, gym.Env):
    """Choose which stretches of IMU data to align on, and when to stop, while the parked car is disturbed.

    ## Description
    The vehicle stands parked in MuJoCo on the rotating Earth while people get in and out, doors and
    the boot lid slam, cargo goes in, the engine runs, lorries pass and the wind blows.  Every step the
    agent sees the last ``decision_s`` seconds of IMU data (summarised, or raw) and decides whether to
    add that stretch to the alignment, leave it out, or finish.  On finishing, the testbed runs the
    analytic coarse alignment (:func:`ins_testbed.align.coarse_align`) on the mean specific force and
    rate of the collected samples and scores the azimuth and the latitude against the truth (or, with
    ``method``, another alignment method: see Arguments).

    What ruins a static alignment is the vehicle *turning* while data are collected: the mean rate
    then carries the net turn divided by the collected time, and a net turn of 1e-5 rad (2 arcsec)
    in a minute of collected data is an 11 arcmin azimuth error at 45 deg latitude (the Earth's
    horizontal rate there is only 5e-5 rad/s).  A tilt that the car settles into and keeps (a person
    sitting in) does no harm once the suspension has stopped moving (the means of ``f`` and ``w``
    over two attitudes are those of their mean attitude), but the settling goes on for seconds after
    every event, far below what a detector tuned for footsteps sees.  Wind sways the car all the
    time: the net turn over a long contiguous stretch is bounded by the sway, so in a light wind
    long stretches beat waiting for a stillness that never comes; in a strong one nothing aligns well.

    Every episode draws a new day (:class:`ins_testbed.envs.testbed.random_scenarios.ScenarioDistribution`,
    the ``disturbances`` argument): the number, kinds, times and magnitudes of the events and the wind
    are random, so no schedule can be memorised.

    ## Action Space
    ``Discrete(3)``:

    | action | meaning |
    |---|---|
    | 0 | skip: leave the last stretch out of the alignment |
    | 1 | collect: add the last stretch to the alignment |
    | 2 | finish: align now on everything collected so far (not the last stretch) and end the episode |

    ## Observation Space
    ``obs_mode="summary"`` (default): ``Box(-50, 50, (18,), float32)``, values clipped, all from the
    IMU output and the IMU's specification (nothing from the truth).  Detector statistics are divided
    by the detector's threshold at a false-alarm probability of 1e-3 per 0.25 s window (so 0 on a
    log scale is the threshold, whatever the IMU grade); noise figures are the IMU's white noise.

    | index | name | meaning (all dimensionless) |
    |---|---|---|
    | 0-3 | ``shoe_median`` .. ``are_median`` | log10 median SHOE, MV, MAG, ARE statistic / threshold |
    | 4 | ``shoe_max`` | log10 largest SHOE statistic over the stretch / threshold |
    | 5 | ``shoe_still_fraction`` | fraction of the stretch SHOE calls still |
    | 6 | ``rate_norm_std`` | log10 std of ``|w|`` over the stretch / per-sample gyro sigma |
    | 7 | ``force_norm_std`` | log10 std of ``|f|`` over the stretch / per-sample accelerometer sigma |
    | 8 | ``force_vs_collected`` | log10 ``|mean f - collected mean f|`` / its white-noise sigma (0: none yet) |
    | 9 | ``rate_vs_collected`` | log10 ``|mean w - collected mean w|`` / its white-noise sigma (0: none yet) |
    | 10 | ``rate_vs_previous`` | log10 ``|mean w - previous stretch's mean w|`` / its white-noise sigma |
    | 11 | ``time_used`` | elapsed time / ``max_time_s`` |
    | 12 | ``collected`` | collected time / ``reference_s`` |
    | 13 | ``precision_deficit`` | ``0.5 log10(reference_s / collected time)``, 3 before any |
    | 14 | ``any_collected`` | 1 once anything is collected |
    | 15 | ``previous_collected`` | 1 if the previous stretch was collected |
    | 16 | ``quiet_time`` | time since the median SHOE statistic last exceeded the threshold / 10 s (max 12) |
    | 17 | ``since_impact`` | time since the largest SHOE statistic last exceeded 100 thresholds / 10 s (max 12) |

    (log10 values are floored at -3.)  ``obs_mode="window"``: ``Box(-50, 50, (18 + 6 k,), float32)``,
    the 18 summary entries followed by the stretch's ``k = decision_s * 200`` raw samples, row by row
    ``(f_x, f_y, f_z, w_x, w_y, w_z)``, each minus the stretch's mean and divided by the per-sample
    noise sigma, compressed as ``sign(x) log10(1 + |x|)``.

    ## Rewards
    Per step ``reward_time = -time_cost * decision_s`` (0 for ``finish``).  At the end (however it
    ends: finish, the limit, or an outer ``TimeLimit`` with :class:`ScoreOnTruncation`):

    ``reward_accuracy = -0.5 ln(1 + z2)``,  ``z2 = ((e_az / s_az)^2 + (e_lat / s_lat)^2) / 2``

    with ``e_az``, ``e_lat`` the azimuth and latitude errors of the alignment and ``s_az``, ``s_lat``
    the 1-sigma this IMU attains on still data over ``reference_s`` seconds at this latitude and
    attitude (:func:`ins_testbed.align.predicted_sigma`: turn-on and in-run bias, white noise).  Why:

    * one scale fits every site and grade: an error is counted in units of what the IMU could do,
      ``N / (Omega cos(lat) sqrt(T))`` for white gyro noise;
    * ``z2`` splits as contamination (error over the sigma of the *collected* time) times precision
      (that sigma over the reference one), so both clean data and enough of it pay;
    * the logarithm has no flat cap: a 10x worse alignment always costs ``ln 10 = 2.3`` more, from
      arcseconds to the worst error (no estimate: azimuth 180 deg, latitude 90 deg, about -7.7 for a
      navigation IMU), so finishing at once is the worst policy, not a safe one;
    * ``1 +`` keeps a lucky near-zero error from paying without bound.  On still data ``z2`` is
      about ``reference_s / T`` for ``T`` s collected (white noise), so another second is worth
      ``0.5 reference_s / (T (T + reference_s))``: 0.004 at ``T = reference_s = 60`` s, the default
      ``time_cost`` of 0.005 per second puts the best finishing time near 50 s of still data.

    ``info`` carries ``reward_time`` and ``reward_accuracy`` by name (they add up to the reward).

    ## Starting State
    A latitude uniform in ``lat_range_deg``, vehicle azimuth in [0, 360) deg, ground slope within +-3 deg
    along and across, the day's disturbances (``disturbances``) and the IMU's random errors, all drawn
    from ``self.np_random``; the vehicle has settled for ``settle_s`` and the first stretch is observed.

    ## Episode End
    Terminated on ``finish``.  Truncated after ``max_time_s / decision_s`` steps (the registered
    ``max_episode_steps``), scored as if finished on the last step.  Under a shorter outer
    ``TimeLimit`` the env cannot know the episode ends (gymnasium sets ``truncated`` after ``step``
    returns); :class:`ScoreOnTruncation` (registered after ``TimeLimit``) adds the score of
    :meth:`score_if_finished` on truncation.  ``step`` after the end raises ``RuntimeError``.

    ## Info
    IMU-only: ``time_s`` (elapsed), ``collected_s``, ``step``, ``action``, ``reward_time``,
    ``reward_accuracy``, ``scored``.  Truth (named ``truth_...``, for analysis and the oracle
    baseline only): ``truth_latitude_deg``, ``truth_azimuth_deg``, ``truth_wind_m_s``,
    ``truth_events``; of the stretch just observed ``truth_still_fraction`` (the simulation's label;
    wind counts as disturbed), ``truth_disturbed_fraction``, ``truth_rotation_rad`` (its turn);
    ``truth_expected_z2`` and ``truth_expected_z2_if_collect`` (the ``z2`` expected from the true turns
    and the IMU's sigma now, and with the stretch added); at the end ``truth_azimuth_error_arcsec``,
    ``truth_latitude_error_arcsec``, ``truth_z2``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``imu`` | ``"navigation"`` | IMU preset or TOML file (not ``"ideal"``: the reward's scale is the IMU's noise) |
    | ``disturbances`` | ``"random"`` | the day's law: ``calm``, ``busy``, ``random``, ``windy``, or a distribution |
    | ``scenario`` | None | a fixed scenario preset or TOML file instead (the same schedule every episode) |
    | ``decision_s`` | 0.5 | seconds of data per step (a whole number of 5 ms IMU samples) |
    | ``max_time_s`` | 120 | episode time limit after settling, s |
    | ``settle_s`` | 5 | settling before the first stretch, s (> 0) |
    | ``reference_s`` | 60 | averaging time of the reward's reference sigma, s |
    | ``time_cost`` | 0.005 | reward per simulated second spent deciding |
    | ``lat_range_deg`` | (-60, 60) | latitude range, deg |
    | ``timestep`` | 0.0025 | physics timestep, s (divides the 5 ms IMU interval) |
    | ``obs_mode`` | ``"summary"`` | ``"summary"`` or ``"window"`` |
    | ``method`` | ``"coarse"`` | alignment scored: ``coarse``, ``i0``, ``i0-nolat``, ``kf`` or ``auto`` (below) |
    | ``render_mode`` | None | ``"rerun"``: record the episode to ``rrd_path``; ``"rgb_array"``: offscreen image |
    | ``rrd_path`` | ``"align_timing.rrd"`` | where ``render_mode="rerun"`` writes |
    | ``width``, ``height`` | 480, 360 | image size of ``"rgb_array"``, pixels |
    | ``keep_days`` | 1 | days whose simulation is kept, so that a reset to one of them replays it (below) |
    | ``vehicle`` | ``"sedan"`` | the vehicle parked: ``sedan``, ``truck`` or an MJCF file (``docs/vehicles.md``) |

    ``keep_days``: the physics of a day does not depend on the actions, so a reset to a day kept replays
    its simulated stretches (bit-identical, about 30 x faster than simulating: 2800 steps/s against 80-90
    here) and simulates on only past them.  The days reset last are kept, about 8 MB each (a day simulated
    whole; ``python benchmarks/bench_env.py`` prints both figures).  With a ``render_mode`` nothing is
    kept (the recording and the image follow the live simulation).  ``rl train --days`` uses it for a bank of
    training days revisited.  Days simulated once onto disk (``ins-testbed rl days``) are replayed with NumPy
    only, bit-identical, by ``gym.make(id, bank=BANK)`` (:mod:`ins_testbed.envs.align_timing.bank_env`).

    ``method`` (:mod:`ins_testbed.align.methods`): ``coarse`` averages the collected samples, wherever they
    lie.  The others integrate every increment, so scattered stretches will not do: they align on the
    *span* from the first collected stretch to the last, the skipped stretches between included (their
    motion is tracked, not averaged), and are scored against the attitude at the span's end; a span under
    3 s scores as no estimate.  ``auto``'s static fallback is coarse on the collected samples.  The
    observation and the reward's reference sigma do not depend on the method.

    ## Version History
    * v1: disturbances drawn per episode from documented laws (a difficulty ladder of registered
      variants); reward relative to the IMU's own attainable sigma, azimuth and latitude, logarithmic
      without a cap, a time cost that matters; scored however the episode ends; IMU-only observations
      with consistency features and a raw-window mode; truth only under ``truth_`` keys; arguments
      checked in the constructor; ``step`` after the end refused.
    * v0: the fixed ``mixed`` preset (wind all the time, so the stillness truth was never true), a
      linear azimuth penalty capped at 6000 arcsec and a negligible time cost.  The v0 id
      now builds this class on the ``mixed`` preset, for old scripts only; its numbers are not v0's.
    """

    metadata = {"render_modes": ["rerun", "rgb_array"], "render_fps": 2}
    #: Whether an episode rolls its next block of simulation out while the agent steps through this one
    #: (:class:`~ins_testbed.envs.align_timing.episode.Episode`'s ``ahead``; never with a ``render_mode``).
    #: The vector env turns it off in its sub-environments: it simulates their blocks itself (batched, and ahead).
    _roll_ahead = True

    def __init__(
        self,
        imu="navigation",
        disturbances="random",
        scenario=None,
        decision_s=0.5,
        max_time_s=120.0,
        settle_s=5.0,
        reference_s=60.0,
        time_cost=0.005,
        lat_range_deg=(-60.0, 60.0),
        timestep=2.5e-3,
        obs_mode="summary",
        method="coarse",
        render_mode=None,
        rrd_path="align_timing.rrd",
        width=480,
        height=360,
        keep_days=1,
        vehicle="sedan",
    ):
        config = make_config(
            imu=imu,
            disturbances=disturbances,
            scenario=scenario,
            decision_s=decision_s,
            max_time_s=max_time_s,
            settle_s=settle_s,
            reference_s=reference_s,
            time_cost=time_cost,
            lat_range_deg=lat_range_deg,
            timestep=timestep,
            obs_mode=obs_mode,
            method=method,
            render_mode=render_mode,
            rrd_path=rrd_path,
            width=width,
            height=height,
            keep_days=keep_days,
            vehicle=vehicle,
            render_modes=self.metadata["render_modes"],
        )
        for f in fields(config):  # the checked arguments, and what follows from them, as attributes
            setattr(self, f.name, getattr(config, f.name))
        n = len(SUMMARY_FEATURES) + (6 * self.samples_per_step if obs_mode == "window" else 0)
        self.action_space = spaces.Discrete(3)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(n,), dtype=np.float32)
        self._episode: Episode | None = None
        self._days: OrderedDict = OrderedDict()  # key -> Episode, the last ``keep_days`` days reset
        self._recorder = None
        self._renderer = None
        self._done = True
        self._started = False
        self._terminated = False
        self._reset_seed = None
        self._obs = None

    @property
    def run_length_s(self) -> float:
        """Simulated time of a whole episode, settling included, s."""
        return self.settle_s + self.max_time_s + 1.0

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed=None, options=None):
        check_reset_options(options)  # none are known: a key given is a mistake, not ignored
        super().reset(seed=seed)
        key, site, run_seed, sc = self._draw_day(self.np_random)
        self._close_recording()
        self._reset_seed = seed
        self._episode = ep = self._kept_episode(key, site, run_seed, sc)
        self._site, self._scenario = site, ep.sim.scenario
        self._events = self._scenario.events()
        wind = [d for d in self._scenario.disturbances if type(d).__name__ == "Wind"]
        self._wind_m_s = float(wind[0].mean_speed_m_s) if wind else 0.0
        return self._start_episode(self._simulated_stretch)

    def _start_episode(self, stretch):
        """The state of a new episode at its first decision, once its day (``_episode``, ``_site``) is set:
        nothing collected, the reward's reference sigma, and the first stretch ``stretch(0)`` observed.
        ``stretch``: the episode's stretch for a step index.  Returns ``reset``'s ``(obs, info)``."""
        self._sigma_ref = self._sigma(self.reference_s)
        self._collected = WindowSums()
        self._span = None  # (first, last) collected stretch index
        self._score_cache = None
        self._rotation_sum_b = np.zeros(3)
        self._step, self._prev_collected, self._done, self._started = 0, False, False, True
        self._terminated = False
        self._stretch = stretch(0)
        self._obs = self._observe()
        return self._obs, self._info(SKIP, 0.0, 0.0)

    def step(self, action):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self._done:
            raise RuntimeError("the episode has ended (terminated or truncated): call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not one of 0 (skip), 1 (collect), 2 (finish)")
        action = int(action)
        r_time, terminated, truncated = 0.0, action == FINISH, False
        if not terminated:
            if action == COLLECT:
                s = self._stretch
                self._collected.add(s.f_b, s.w_b, s.dcm_nb)
                self._span = (self._step if self._span is None else self._span[0], self._step)
                self._rotation_sum_b = self._rotation_sum_b + s.rotation_b
            self._prev_collected = action == COLLECT
            r_time = -self.time_cost * self.decision_s
            self._step += 1
            truncated = self._step >= self.max_steps
            if not truncated:
                self._stretch = self._simulated_stretch(self._step)
        r_acc = 0.0
        if terminated or truncated:
            self._done, self._terminated = True, terminated
            r_acc = self._score()["reward"]
        self._log_step(action, r_time, r_acc)
        if self._done:
            self._close_recording()
        self._obs = self._observe()
        info = self._info(action, r_time, r_acc)
        return self._obs, float(r_time + r_acc), terminated, truncated, info

    def close(self):
        self._close_recording()
        for ep in [self._episode, *self._days.values()]:
            if ep is not None:
                ep.wait()  # no rollout left running behind a closed env
        self._days.clear()  # the kept days' simulations (about 8 MB each)
        self._episode, self._started = None, False
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class ScoreOnTruncation(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Score an episode that an outer ``TimeLimit`` cuts short (wrap it outside the ``TimeLimit``).

    Gymnasium's ``TimeLimit`` sets ``truncated`` after the environment's ``step`` has returned, so the
    environment cannot add its accuracy score itself; when an episode is truncated and was not
    scored, this wrapper adds :meth:`AlignTimingEnv.score_if_finished` to the reward and to ``info``
    (``reward_accuracy``, ``scored``, and the ``truth_`` errors, as a finished episode has them).
    Registered after the ``TimeLimit`` for every id, so ``gym.make(id, max_episode_steps=n)`` scores
    at step n.
    """

    def __init__(self, env):
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if truncated and not terminated and not info.get("scored", True):
            score = self.env.unwrapped.score_if_finished()
            info = dict(info)
            info["reward_accuracy"], info["scored"], info["truth_z2"] = score["reward"], True, score["z2"]
            info["truth_azimuth_error_arcsec"] = score["azimuth_error_arcsec"]
            info["truth_latitude_error_arcsec"] = score["latitude_error_arcsec"]
            reward = float(reward + score["reward"])
        return obs, reward, terminated, truncated, info


# Importing the environment registers its ids with gymnasium, as gymnasium's third-party packages do on import.
register()
