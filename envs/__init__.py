"""The simulated testbed: the MuJoCo run loop, the IMU stream and truth, the CLI and the gymnasium envs.

Importing it imports neither MuJoCo nor gymnasium; the environments are registered with gymnasium by
:mod:`ins_testbed.envs.registration` (see :mod:`ins_testbed`).
"""
