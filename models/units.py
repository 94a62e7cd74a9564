"""Units and angle conventions that are not the Earth's: the one home of each conversion factor.

Every factor is the size of the named unit in SI (rad, s, m/s^2): multiply a value in the unit by
it to get SI, divide to go back.  The WGS-84 constants live in :mod:`ins_testbed.models.earth`.
"""

from __future__ import annotations

import math

import numpy as np

#: Standard gravity g_n (CGPM 1901), m/s^2: the unit "g" of datasheets and logs, not the local gravity.
G_N = 9.80665
#: 1 micro-g, m/s^2.
MICRO_G = 1e-6 * G_N
#: 1 deg/h, rad/s.
DEG_PER_H = math.radians(1.0) / 3600.0
#: 1 arcsec, rad.
ARCSEC = math.radians(1.0) / 3600.0
#: 1 arcmin, rad.
ARCMIN = math.radians(1.0) / 60.0
#: Allan deviation of flicker rate noise at its floor, in units of the datasheet's bias instability B:
#: sqrt(2 ln 2 / pi) = 0.664 (IEEE Std 952-1997, Annex C).
FLICKER_FLOOR = math.sqrt(2.0 * math.log(2.0) / math.pi)
#: Arcseconds per radian (``1 / ARCSEC``).
ARCSEC_PER_RAD = 180.0 / math.pi * 3600.0


def wrap_pi(angle_rad):
    """Angles wrapped to (-pi, pi], rad (float array of the input's shape)."""
    return -((-np.asarray(angle_rad, dtype=float) + np.pi) % (2 * np.pi) - np.pi)
