"""Every run reviewable in Rerun: the vehicle in 3D, the IMU stream, the estimates converging, the events.

One job per module: :mod:`.writer` (:class:`RunRecorder`, one ``.rrd`` file per run),
:mod:`.geometry` (the MuJoCo scene as Rerun archetypes), :mod:`.blueprint` (the default layout),
:mod:`.runs` (:func:`record_experiment`, ``align --rrd``), :mod:`.reader` (:func:`load_recording`,
with Rerun's own :class:`rerun.chunk.RrdReader`), :mod:`.summary` (:func:`summarize`, the facts
``review`` prints) and :mod:`.entities` (the names they share).  The growing-window estimates are
:mod:`ins_testbed.align.window`'s.

Entity tree, on the timeline ``sim_time`` (simulated s, settling included); angles in the names'
units, frames as in :mod:`ins_testbed.models.frames`::

    world                                  ENU frame of the site (x east, y north, z up) = the Earth body
    world/earth/ground                     Boxes3D, the ground slab (static)
    world/earth/truth_directions           Arrows3D, true north and up at the IMU (static)
    world/vehicle/chassis                  Transform3D over time: true chassis pose in ENU
    world/vehicle/chassis/body_lower|cabin Boxes3D (static, chassis frame)
    world/vehicle/chassis/wheel_fl|...     Transform3D (static hub offset) + Cylinders3D
    world/vehicle/chassis/imu              Transform3D (static): the IMU site's mounting
    world/vehicle/chassis/imu/axes         Arrows3D, the IMU frame's x, y, z axes (static)
    world/vehicle/chassis/imu/estimate     Arrows3D over time: estimated north and up, IMU frame
    imu/rate_rad_s, imu/specific_force_m_s2    Scalars (x, y, z) per output sample
    imu/dtheta_rad, imu/dvel_m_s               Scalars (x, y, z): the increments themselves
    imu/saturated                          Scalars 0/1
    truth/<extra>                          Scalars per sample from ``ImuRecord.extras``: ``energy_j``
                                           (disturbance kinetic energy, J), ``disturbed``, ``still`` (0/1)
    align/<q>/value_deg                    Scalars (estimate, truth), q in latitude, azimuth, roll, pitch
    align/<q>/error_arcsec                 Scalars (estimate - truth, +1 sigma, -1 sigma) predicted
    align/window/accepted                  Scalars 0/1: a stillness detector's decisions (--window DETECTOR)
    align/final                            AnyValues (static): final estimate, error, 1-sigma of every quantity
    detect/<name>/statistic                Scalars: a stillness detector's test statistic (``ins-testbed detect``;
                                           NaN until its window is full), name in shoe, mv, mag, are
    detect/<name>/threshold                Scalars: its threshold (constant over the run)
    detect/<name>/still                    Scalars 0/1: its decisions (statistic < threshold)
    detect/<name>/log10                    Scalars (log10 statistic, log10 threshold): what the blueprint plots,
                                           as Rerun 0.41's plots have no log-scale axis
    detect/<name>/score                    AnyValues (static): threshold, precision, recall, f1, latencies (s)
    events                                 TextLog: window start and end, disturbances (the truth flag's starts
                                           and ends, and the scenario's named events), interruptions
    meta/scenario                          TextDocument (static): the scenario as JSON
    /__properties/ins_testbed              recording property: scenario JSON, IMU, software versions
"""

from .blueprint import default_blueprint
from .reader import Recording, load_recording
from .runs import record_experiment, window_errors
from .summary import summarize
from .writer import RunRecorder

__all__ = [
    "Recording",
    "RunRecorder",
    "default_blueprint",
    "load_recording",
    "record_experiment",
    "summarize",
    "window_errors",
]
