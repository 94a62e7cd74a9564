"""The AlignTiming gymnasium environments: when is the parked vehicle still enough to align, and when to stop.

* ``env``: :class:`~ins_testbed.envs.align_timing.env.AlignTimingEnv` (the gymnasium API) and ``ScoreOnTruncation``;
* ``interface``: the action ids, the observation's entries, bound and log scale, the IMU rate;
* ``config``: the constructor's arguments checked into an ``AlignTimingConfig``, and ``reset``'s options;
* ``days``: drawing a day, simulating it, keeping days to replay;
* ``episode``: the physics of one episode, its stretches of IMU data and their features;
* ``observation``: the observation vector and the ``info`` dict;
* ``scoring``: the reward's reference sigma, ``z2`` and the final alignment's errors;
* ``rendering``: ``render()`` and the Rerun recording of an episode; ``offscreen``: the ``rgb_array`` image
  on an OpenGL backend that works here (headless EGL or OSMesa without a display);
* ``vector``: the in-process vector env; ``processes``: the vector env across worker processes;
* ``vector_entry``: the registered vector entry point, picking one of the two;
* ``registration``: the registered ids, their arguments and limits; ``baselines``: scripted policies;
* ``bank``: the day bank on disk (its format, opening and checks); ``bank_build``: simulating days into one;
  ``bank_env`` and ``bank_vector``: the environment and the vector env that replay a bank's days in NumPy;
* ``log_env``: an episode cut from a recorded IMU log.

Imports: :mod:`ins_testbed.envs.testbed`, :mod:`ins_testbed.align`, :mod:`ins_testbed.models` (and gymnasium,
numpy, MuJoCo); :mod:`ins_testbed.envs.recording` only in ``rendering``, when an episode is recorded.  Never
the application (:mod:`ins_testbed.cli`, ``studies``, ``rl``, ``report``).  Importing this package imports
nothing.
"""
