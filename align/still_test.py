"""``auto``'s still test (rule 2 of :mod:`align.methods`): is a window still enough for ``coarse``?

A swaying body turns about its horizontal axes and back; over the window the net turn that ``i0-nolat``
measures, read as the static method would read it, biases ``coarse``'s azimuth
(:func:`align.errors.net_rotation_bias`).  The window is still where that bias is within :data:`STILL_SIGMAS`
times the white noise of the two estimates it compares (``coarse``'s azimuth and ``i0-nolat``'s latitude,
carried to azimuth), or under :data:`STILL_FLOOR_RAD` for noise-free data.  ``auto`` picks ``coarse`` by it,
``coarse`` asked for withholds its latitude and azimuth 1-sigma by it, and ``compare`` does the same on each
of its averaging times.  Pure numpy.
"""

from __future__ import annotations

import math

import numpy as np

from ins_testbed.align.errors import net_rotation_bias

#: A window is still when coarse's azimuth bias from its net rotation is within this many of coarse's 1-sigma.
STILL_SIGMAS = 4.0
#: ... or, for noise-free data, under this azimuth bias, rad (0.01 arcsec).
STILL_FLOOR_RAD = np.deg2rad(0.01 / 3600.0)


def still_test(nl, coarse_azimuth_sigma: float, nolat_latitude_sigma: float) -> tuple[float, float]:
    """``(e_sway, limit)``, rad: the window is still where ``e_sway <= limit``.  ``nl``: ``i0-nolat``'s estimate
    on the window (its ``dcm_b0_i0``, ``dcm``, ``duration``, ``latitude``); the 1-sigmas (rad) of ``coarse``'s
    azimuth and ``i0-nolat``'s latitude on it."""
    e_sway = net_rotation_bias(nl.dcm_b0_i0, nl.dcm, nl.duration, nl.latitude)
    noise = math.hypot(coarse_azimuth_sigma, nolat_latitude_sigma / math.cos(nl.latitude))
    return e_sway, max(STILL_FLOOR_RAD, STILL_SIGMAS * noise)
