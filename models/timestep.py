"""The range of physics timesteps the vehicle model is simulated at (no MuJoCo import: the command
line checks ``--timestep`` against it before anything is built)."""

#: Shortest and longest physics timestep, s.  Below 10 us nothing of the vehicle is resolved better (its
#: fastest mode, the parking hold's 5 ms time constant, is resolved at 1 ms) and a run only gets slower.
#: Above 20 ms the parked car is no longer parked: over 20 s it wanders 0.2 mm at 1 ms, 20 mm at 40 ms
#: and 0.6 m at 50 ms, and diverges at 100 ms, without a MuJoCo warning; at 20 ms the 24-hour test keeps
#: it within 1 mm.
MIN_TIMESTEP_S = 1e-5
MAX_TIMESTEP_S = 0.02
