"""Every run reviewable in Rerun: the vehicle in 3D, the IMU stream, the estimates converging, the events.

One job per module: :mod:`.writer` (:class:`RunRecorder`, one ``.rrd`` file per run, compacted on
close by :mod:`.compaction` where asked, its large temporaries given back by :mod:`.memory`; what it writes
comes from :mod:`.columns` (IMU, truth, the final result),
:mod:`.estimates` (each method's estimates against the truth), :mod:`.sway` (the sway methods' running
estimates), :mod:`.units` and :mod:`.layout` (the units and y ranges chosen from the values),
:mod:`.events` (events, state lanes), :mod:`.detectors`, :mod:`.window` (the alignment window
streamed) and :mod:`.episode` (a gym episode)), :mod:`.geometry` (the MuJoCo scene as Rerun
archetypes), :mod:`.blueprint` (the default layout of each kind of recording), :mod:`.documents` (the
Markdown scenario and result), :mod:`.text` (the lines ``review`` prints and the documents share),
:mod:`.runs` (:func:`record_experiment`, ``align --rrd``) and :mod:`.entities` (the names they share).
The growing-window estimates are :mod:`ins_testbed.align.window`'s; reading a recording back
(``load_recording``, ``Recording``, ``summarize``) is the application's, in :mod:`ins_testbed.report`.

Imports: MuJoCo, Rerun, numpy, ``ins_testbed.envs.testbed``, ``ins_testbed.align``,
``ins_testbed.models`` and ``ins_testbed.metadata``; never the application (``ins_testbed.cli``,
``studies``, ``rl``, ``report``).

Each kind of recording has its application id (the viewer keeps one active blueprint per id) and its
default blueprint: ``ins-testbed-align``, ``-detect``, ``-montecarlo`` (one run of a Monte Carlo),
``-align-timing`` (a gym episode).

Entity tree, on the timeline ``sim_time`` (simulated s, settling included); angles in the names'
units, frames as in :mod:`ins_testbed.models.frames`::

    world                                  ENU frame of the site (x east, y north, z up) = the Earth body
    world/earth/ground                     Boxes3D, the ground slab (static)
    world/earth/truth_directions           Arrows3D, true north, from above the roof at the IMU (static)
    world/vehicle/chassis                  Transform3D over time: true chassis pose in ENU
    world/vehicle/chassis/body_lower|cabin Boxes3D (static, chassis frame), translucent
    world/vehicle/chassis/wheel_fl|...     Transform3D (static hub offset) + Cylinders3D
    world/vehicle/chassis/imu              Transform3D (static): the IMU site's mounting
    world/vehicle/chassis/imu/axes         Arrows3D, the IMU frame's x, y, z axes (pure red, green, blue, labelled),
                                           above the roof (static)
    world/vehicle/chassis/imu/estimate     Arrows3D over time: north estimated by the method that ran, IMU frame
                                           (magenta, longer, raised, labelled by the method)
    imu/rate_deg_h (or imu/rate_deg_s), imu/specific_force_m_s2    Scalars (x, y, z) per output sample (the
                                           rate in deg/s where it passes 1 deg/s, :mod:`.units`)
    imu/specific_force_z_mg                Scalars: z's offset from 1 g, mg (where z carries gravity)
    imu/dtheta_rad, imu/dvel_m_s           Scalars (x, y, z): the increments themselves (``include_increments``)
    imu/saturated                          Scalars 0/1 (``include_increments``; its changes are events always)
    truth/<extra>                          Scalars per sample from ``ImuRecord.extras``: ``energy_j``
                                           (disturbance kinetic energy, J), ``disturbed``, ``still`` (0/1,
                                           and StateChange lanes: still/moving, disturbed/calm)
    truth/log10_energy_j                   Scalars: log10 of the energy, floored at 1 nJ (what the blueprint plots)
    align/<method>/<q>/value_deg           Scalars (estimate, truth), deg, q in latitude, azimuth, roll, pitch;
                                           method coarse (the static method's growing window) and, when
                                           ``align --method`` is not coarse, i0, i0-nolat, kf (running estimates)
    align/<method>/<q>/error_arcsec        Scalars (estimate - truth, +1 sigma, -1 sigma) predicted, in arcsec,
      (or .../error_arcmin)                or arcmin where the converged errors pass 10,000 arcsec
    align/<method>/<q>/log10_abs_error_arcsec  Scalars (log10 |error|, log10 1-sigma): the "methods" tab
    align/window/accepted                  Scalars 0/1 and StateChange: a stillness detector's decisions
    align/final                            AnyValues (static): final estimate, error, 1-sigma of every quantity,
                                           the method that ran (method_ran, method_asked, method_reason)
    detect/<name>/statistic                Scalars: a stillness detector's test statistic (``ins-testbed detect``;
                                           NaN until its window is full), name in shoe, mv, mag, are
    detect/<name>/threshold                Scalars: its threshold (constant over the run)
    detect/<name>/still                    Scalars 0/1 and StateChange: its decisions (statistic < threshold)
    detect/<name>/log10                    Scalars (log10 statistic, log10 threshold): what the blueprint plots,
                                           as Rerun 0.41's plots have no log-scale axis
    detect/<name>/score                    AnyValues (static): threshold, precision, recall, f1, latencies (s)
    agent/action                           Scalars (the index) and StateChange (over the stretch it is about):
                                           a gym agent's actions
    agent/reward                           Scalars: each reward term, then the total, per step
    agent/return, agent/collected_s        Scalars: the running sum of the rewards; averaging time collected, s
    agent/observation/<name>               Scalars: each observation feature the agent acted on
    agent/result                           AnyValues (static): the episode's outcome (final azimuth error, ...)
    events                                 TextLog, each text led by its sim time (``+39.00 s  ``): window start
                                           and end, disturbances (the truth flag's starts and ends, and the
                                           scenario's named events), saturation, interruptions
    meta/scenario                          TextDocument (static, Markdown): the run, the IMU's figures, the
                                           scenario's events, the scenario as JSON
    meta/result                            TextDocument (static, Markdown): the final errors or the episode's outcome
    /__properties/ins_testbed              recording property: scenario JSON, IMU, kind, software versions
"""

from ins_testbed.envs.recording.blueprint import default_blueprint
from ins_testbed.envs.recording.runs import record_experiment, window_errors
from ins_testbed.envs.recording.writer import RunRecorder

__all__ = [
    "RunRecorder",
    "default_blueprint",
    "record_experiment",
    "window_errors",
]
