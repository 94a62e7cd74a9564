"""kf's zero-velocity sigma on a window: the IMU's swinging speed, from the body rate's spread.

:class:`align.KfAligner` takes the IMU's velocity for zero-mean white noise of ``zupt_sigma`` m/s on each
ENU axis.  On a swaying base the IMU, at a lever arm ``l`` from the sway's pivot, moves at ``w x l``: its
horizontal speed is ``l |w_h|``, shared by the two horizontal axes, so that each axis's RMS is
``l w_rms / sqrt(2)`` for a sway about horizontal axes (``w_rms`` the RMS of the body rate about its window
mean, all three axes, rad/s).  Sampled once a second by the filter's updates that velocity is near white
(lag-1 correlation -0.07 at 0.5-2 Hz sway), so its RMS is the sigma the filter needs.

A sigma below the swing over-weights the zero-velocity updates and the filter claims more than it knows:
1 mm/s on ``rocking`` (2.2 mm/s of swing) gave 0.74 of the Monte Carlo RMS azimuth error at 60 s; one far
above it (``1.5 m x w_rms``, 16 mm/s) gave 2.7.  :data:`ZUPT_LEVER_ARM_M` is the sedan's: over 200 rocking
runs of 60 s (navigation IMU) each horizontal axis's velocity RMS of its IMU (0.6 m above the chassis
origin) was ``0.198 w_rms`` to three digits (1.5-2.9 mm/s), a lever of 0.28 m from the pivot.  The truck
sways a twentieth as much, under :data:`MIN_ZUPT_SIGMA`.  Both ``ins-testbed align --method kf`` and
``ins-testbed compare``'s ``kf`` take their sigma from :func:`sway_zupt_sigma`.
"""

from __future__ import annotations

import math

import numpy as np

#: Distance of the IMU from the pivot of the sway, m (the sedan's: module docstring).
ZUPT_LEVER_ARM_M = 0.28
#: Smallest zero-velocity sigma, m/s (the filter's default: a still base with residual vibration).
MIN_ZUPT_SIGMA = 1e-3


def rate_rms(n: int, w_sum, w2_sum: float) -> float:
    """RMS of the body rate about its window mean, rad/s, from ``n`` samples' sum of rates ``w_sum`` (3,)
    rad/s and sum of squared rate norms ``w2_sum`` (rad/s)^2 (sway, plus the gyro noise); 0 for none."""
    if n <= 0:
        return 0.0
    mean = np.asarray(w_sum, dtype=float) / n
    return math.sqrt(max(float(w2_sum) / n - float(mean @ mean), 0.0))


def sway_zupt_sigma(w_rms: float) -> float:
    """kf's zero-velocity sigma, m/s, for a window whose body rate has RMS ``w_rms`` rad/s about its mean:
    ``max(MIN_ZUPT_SIGMA, ZUPT_LEVER_ARM_M w_rms / sqrt(2))`` (module docstring)."""
    return max(MIN_ZUPT_SIGMA, ZUPT_LEVER_ARM_M * float(w_rms) / math.sqrt(2.0))


def record_zupt_sigma(rate) -> float:
    """:func:`sway_zupt_sigma` of a record's body rates ``rate`` (m, 3), rad/s."""
    w = np.asarray(rate, dtype=float)
    return sway_zupt_sigma(rate_rms(w.shape[0], w.sum(axis=0), float(np.square(w).sum())))
