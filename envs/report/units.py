"""The units a person reads the Allan deviation in: datasheet units per sensor, with their SI sizes."""

from __future__ import annotations

from ins_testbed.models.units import DEG_PER_H, MICRO_G

#: Per sensor: the Allan-deviation unit and its SI size, and the datasheet units of the white and RRW
#: terms with their size in (display unit) sqrt(s) and (display unit) / sqrt(s).
ALLAN_UNITS = {
    "gyro": dict(
        unit="deg/h",
        si=DEG_PER_H,
        white="ARW [deg/rt-h]",
        white_size=60.0,
        rrw="rate random walk [deg/h/rt-h]",
        rrw_size=1.0 / 60.0,
    ),
    "accel": dict(
        unit="ug",
        si=MICRO_G,
        white="VRW [ug/rt-Hz]",
        white_size=1.0,
        rrw="rate random walk [ug/rt-s]",
        rrw_size=1.0,
    ),
}
