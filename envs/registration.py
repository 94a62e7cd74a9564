"""The gymnasium environments of the testbed, registered by id.

Gymnasium 1.x has no plugin entry points (the ``gymnasium.envs`` entry-point group of gym 0.2x was
removed in 1.0; the installed 1.4 reads none), so registration happens on import of this module:
``gym.make("ins_testbed:InsTestbed/AlignTiming-v0")`` imports :mod:`ins_testbed`, which calls
:func:`register` when gymnasium is loaded, and ``import ins_testbed`` after ``import gymnasium``
registers too.
"""

from __future__ import annotations

#: Environment ids and their entry points.
ENVIRONMENTS = {
    "InsTestbed/AlignTiming-v0": "ins_testbed.envs.align_timing:AlignTimingEnv",
}


def register() -> None:
    """Register every environment of :data:`ENVIRONMENTS` not yet in gymnasium's registry."""
    import gymnasium as gym

    for env_id, entry_point in ENVIRONMENTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, max_episode_steps=None)
