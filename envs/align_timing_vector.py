"""The vector AlignTiming environment: N episodes whose simulation runs on the batched testbed.

.. code-block:: python

    import gymnasium as gym
    import ins_testbed
    envs = gym.make_vec("InsTestbed/AlignTimingVec-v1", num_envs=8, vectorization_mode="vector_entry_point")

It is gymnasium's :class:`~gymnasium.vector.SyncVectorEnv` over the single environments (each
``AlignTimingEnv`` inside the ``TimeLimit`` and :class:`ScoreOnTruncation` that ``gym.make`` gives it), with
one change: before every step, the blocks of IMU data the step will need (every ``SIM_BLOCK_S``, per
sub-environment) are simulated for all the sub-environments at once, their MuJoCo rollouts in parallel on
``nthread`` threads (:class:`ins_testbed.envs.batch.VehicleBatch`).  Autoreset is gymnasium's ``NEXT_STEP``
(``metadata["autoreset_mode"]``), and since vehicle k of a batch is vehicle k alone, the trajectories are
those of ``gym.make_vec(id, num_envs=N, vectorization_mode="sync")`` for the same seeds, to the last bit.

Not batched: a reset's settling and first block (7 s of the 125 s of an episode at the defaults) are
simulated by the resetting sub-environment alone.
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.wrappers import OrderEnforcing, TimeLimit

from .align_timing import FINISH, AlignTimingEnv, ScoreOnTruncation
from .batch import VehicleBatch, default_threads


class AlignTimingVectorEnv(SyncVectorEnv):
    """``num_envs`` AlignTiming environments stepped together (see the module docstring).

    Parameters
    ----------
    num_envs : int
        Number of sub-environments.
    nthread : int, optional
        Threads for the MuJoCo rollouts (default: the cores available).
    max_episode_steps : int, optional
        The ``TimeLimit`` of each sub-environment (default: the environment's own step limit).
    **kwargs
        :class:`AlignTimingEnv`'s arguments (``render_mode`` must be None).
    """

    def __init__(self, num_envs: int = 1, nthread: int | None = None, max_episode_steps: int | None = None, **kwargs):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs {num_envs!r} must be a whole number >= 1")
        if kwargs.get("render_mode") is not None:
            raise ValueError("the vector environment does not render: leave render_mode None")
        self.nthread = default_threads() if nthread is None else int(nthread)

        def make():
            env = AlignTimingEnv(**kwargs)
            return ScoreOnTruncation(TimeLimit(OrderEnforcing(env), max_episode_steps or env.max_steps))

        super().__init__([make for _ in range(num_envs)], autoreset_mode=AutoresetMode.NEXT_STEP)

    def step(self, actions):
        self._simulate_ahead(np.asarray(actions))
        return super().step(actions)

    def _simulate_ahead(self, actions: np.ndarray) -> None:
        """Simulate, as one batch, the block every sub-environment's coming step will observe."""
        episodes, durations = [], []
        for i, env in enumerate(self.envs):
            if self._autoreset_envs[i] or int(actions[i]) == FINISH:
                continue
            base = env.unwrapped
            ep = base._episode
            if ep is not None and not base._done and ep.needs_block(base._step + 1):
                episodes.append(ep)
                durations.append(ep.block_s())
        if not episodes:
            return
        records = VehicleBatch([ep.vehicle for ep in episodes], self.nthread).stream(durations)
        parts: list[list] = [[] for _ in episodes]
        for recs in records:
            for p, r in zip(parts, recs):
                if r is not None:
                    p.append(r)
        for ep, p in zip(episodes, parts):
            ep.add_block(p)


def make_vector(num_envs: int = 1, **kwargs) -> AlignTimingVectorEnv:
    """The registered ``vector_entry_point`` (gymnasium passes ``num_envs``, the id's keywords and
    ``max_episode_steps``)."""
    return AlignTimingVectorEnv(num_envs=num_envs, **kwargs)
