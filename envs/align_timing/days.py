"""The days of the AlignTiming environment: drawing a day, simulating it, and keeping days to replay.

:class:`DaysMixin` holds the methods of :class:`ins_testbed.envs.align_timing.env.AlignTimingEnv` that
make its :class:`~ins_testbed.envs.align_timing.episode.Episode` s.  The physics of a day does not depend on
the actions, so a reset to a day kept (``keep_days``) replays its simulated stretches; a simulation that
raised is forgotten.
"""

from __future__ import annotations

from ins_testbed.envs.align_timing.episode import SIM_BLOCK_S, Episode
from ins_testbed.envs.align_timing.interface import IMU_RATE_HZ
from ins_testbed.envs.testbed.experiment import Experiment, Simulation
from ins_testbed.models.scene import Site


class DaysMixin:
    """The episode-making methods of the AlignTiming environment (they read its arguments, its random
    generator and its kept days, ``_days``)."""

    def _draw_day(self, rng):
        """The episode's draws from ``rng``, in order: ``(key, site, run_seed, scenario or None)``."""
        lat = float(rng.uniform(*self.lat_range_deg))
        site = Site(lat, 30.0, float(rng.uniform(0, 360)), float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)))
        sc = self.distribution.draw(self.run_length_s, rng) if self.scenario is None else None
        run_seed = int(rng.integers(2**31))
        return (site, run_seed), site, run_seed, sc

    def _kept_episode(self, key, site, run_seed, sc) -> Episode:
        """The day ``key``: the episode in hand or a kept one (replayed: the physics does not depend on the
        actions), else a new simulation; the last ``keep_days`` days are kept.  A recorded or rendered
        episode is always simulated anew (its recorder and renderer follow the live simulation)."""
        if self.render_mode is not None:
            self._days.clear()
            return self._new_episode(key, site, run_seed, sc)
        if self._episode is not None and self._episode.key == key:
            ep = self._episode  # also the one the vector env simulated ahead and left here
            self._days.pop(key, None)
        else:
            ep = self._days.pop(key, None)
            if ep is None:
                ep = self._new_episode(key, site, run_seed, sc)
        self._days[key] = ep  # the newest
        while len(self._days) > self.keep_days:
            self._days.popitem(last=False)[1].wait()  # its block rolling out ahead, if any, ended first
        return ep

    def _simulated_stretch(self, i: int):
        """Stretch ``i`` of the episode, simulated if need be.  A simulation that raised (unstable,
        interrupted) has advanced the vehicle part of a block: that day is forgotten, not kept or
        replayed, and the env must be reset."""
        try:
            return self._episode.stretch(i)
        except BaseException:
            self._forget_episode()
            raise

    def _forget_episode(self) -> None:
        """Drop the episode in hand, whose vehicle a simulation that raised has left part of a block on:
        not kept, not replayed; ``step()`` is refused until reset."""
        if self._episode is not None:
            self._days.pop(self._episode.key, None)
            self._episode.wait()  # a block it began rolling out ahead: ended before the day is let go
        self._episode, self._started = None, False

    def _new_episode(self, key, site, run_seed, sc) -> Episode:
        sim = self._new_simulation(site, run_seed, sc)
        recorder = self._start_recording(sim) if self.render_mode == "rerun" else None
        return Episode(key, sim, self, recorder, ahead=self._roll_ahead and self.render_mode is None)

    def _new_simulation(self, site, run_seed, sc) -> Simulation:
        exp = Experiment(
            site=site,
            imu=self.imu,
            duration=self.max_time_s + 1.0,
            settle=self.settle_s,
            timestep=self.timestep,
            imu_rate_hz=IMU_RATE_HZ,
            seed=run_seed,
            scenario=self.scenario or "calm",
            vehicle=self.vehicle,
        )
        # the vehicle's chunks are the simulation's blocks (2 s), as the banks were made
        if self.scenario is not None:
            return Simulation.of(exp, chunk_s=SIM_BLOCK_S)
        return Simulation.of(exp, scenario=sc, chunk_s=SIM_BLOCK_S)
