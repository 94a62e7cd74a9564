"""Names the writer, the scene, the blueprint and the readers of a recording share: entity paths,
the timeline, the metadata property, and the colours and arrow lengths of the drawn quantities.

The whole entity tree is in :mod:`ins_testbed.envs.recording`.
"""

from __future__ import annotations

#: The timeline every temporal entity is logged on: simulated time, s (a Rerun duration).
TIMELINE = "sim_time"
#: Name of the recording property holding the static metadata.
PROPERTY = "ins_testbed"
IMU_ENTITY = "world/vehicle/chassis/imu"
CHASSIS_ENTITY = "world/vehicle/chassis"
EVENTS_ENTITY = "events"

#: Colours (RGB, 0-255): the x, y, z axes; the truth; the estimates; the 1-sigma band; thresholds.
AXIS_COLORS = [[230, 60, 60], [60, 200, 60], [70, 110, 240]]
TRUE_COLOR = [235, 235, 235]
EST_COLOR = [255, 150, 20]
SIGMA_COLOR = [150, 150, 150]
THRESHOLD_COLOR = [230, 60, 60]
#: Arrow lengths, m: the IMU axes and the north/up directions.
AXES_LEN_M = 0.6
DIR_LEN_M = 1.5
