"""One alignment against the truth: align a window's samples and compare every quantity with the simulated
truth, giving the ``window, method, truth, estimate, error, predicted_sigma`` parts of the
``ins-testbed align --json`` object (truth and estimate in deg, azimuths in [0, 360); error and predicted
1-sigma in arcsec).

The truth attitude is the chassis's (ENU, :mod:`ins_testbed.models.frames`): averaged over the window for
the static alignment, at the epoch of the estimate for the sway methods.  The reference point for
longitude is sighted from the vehicle as the paper says: its azimuth is the gyrocompass azimuth of the
vehicle plus the bearing of the point relative to the vehicle body (known from the geometry, optionally
with a sighting error).  The truth geometry is the WGS-84 rhumb line (the real Earth); the estimate uses
the rhumb formula the experiment picks.
"""

from __future__ import annotations

import math

from ins_testbed import align
from ins_testbed.envs.testbed import seeds
from ins_testbed.envs.testbed.error_spec import imu_errors
from ins_testbed.envs.testbed.experiment_spec import Experiment
from ins_testbed.envs.testbed.imu_record import ImuRecord
from ins_testbed.envs.testbed.window_accumulator import WindowAccumulator
from ins_testbed.models import frames
from ins_testbed.models.units import ARCSEC_PER_RAD, wrap_pi

#: The quantities an alignment estimates and compares with the truth.
QUANTITIES = ("latitude", "longitude", "azimuth", "roll", "pitch")


def rhumb_course(lat0, lon0, lat, lon) -> float:
    """Azimuth (rad) of the WGS-84 rhumb line from (lat0, lon0) to (lat, lon), all rad."""
    d_psi = float(align.isometric_latitude(lat) - align.isometric_latitude(lat0))
    d_lon = float(wrap_pi(lon - lon0))
    return math.atan2(d_lon, d_psi)


def truth_attitude(rec: ImuRecord) -> tuple[float, float, float]:
    """Chassis (azimuth, pitch, roll), rad, averaged over a record (the vehicle is parked)."""
    return tuple(float(x) for x in frames.euler_from_dcm(frames.mean_dcm(frames.quat_to_dcm(rec.q_nb).sum(axis=0))))


def _sighted_longitude(exp: Experiment, ref_rad, course_t: float, lat_est: float, az_est: float, az_t: float, rng):
    """Longitude (rad) along the rhumb line from the reference point ``ref_rad`` (lat0, lon0, rad), on
    the course the vehicle sights: its estimated azimuth plus the bearing of the point in its body,
    which is known from the true geometry (``course_t``, ``az_t``, rad) up to a sighting error."""
    sight_err = math.radians(exp.sight_error_arcsec / 3600.0) * float(rng.standard_normal())
    bearing_body = course_t - az_t + sight_err  # known from the geometry (plus a sighting error)
    course_est = az_est + bearing_body
    return float(align.rhumb_longitude(*ref_rad, lat_est, course_est, exp.rhumb))


def _predicted_sigma(s: dict | None, errors, exp: Experiment, lat0: float, course_t: float) -> dict:
    """Predicted 1-sigma (rad) of each of :data:`QUANTITIES` from the method's ``s`` (0 for the ideal IMU,
    ``errors`` None)."""
    sigma = {k: 0.0 for k in QUANTITIES}
    if errors is not None and s is not None:
        # Predicted 1-sigma of the vehicle's angles: those of the IMU frame's estimate (the mount is
        # a fixed rotation, so first-order sigmas of a level-ish mount carry over).
        sigma.update({k: float(s[k]) for k in ("latitude", "azimuth", "roll", "pitch")})
    # Formula (11) is linear in the azimuth and latitude errors: propagate their sigmas through it.
    lat_t = exp.site.lat_rad
    sd_course = math.hypot(sigma["azimuth"], math.radians(exp.sight_error_arcsec / 3600.0))
    dlon_daz = float(align.longitude_error(lat0, lat_t, course_t, 1.0, 0.0))
    dlon_dlat = float(align.longitude_error(lat0, lat_t, course_t, 0.0, 1.0))
    sigma["longitude"] = math.hypot(dlon_daz * sd_course, dlon_dlat * sigma["latitude"])
    return sigma


def _deg(angles_rad: dict) -> dict:
    """``{name_deg: value}`` in degrees, azimuths in [0, 360)."""
    return {f"{k}_deg": math.degrees(v) % 360.0 if k == "azimuth" else math.degrees(v) for k, v in angles_rad.items()}


def _arcsec(angles_rad: dict) -> dict:
    """``{name_arcsec: value}`` in arcseconds."""
    return {f"{k}_arcsec": v * ARCSEC_PER_RAD for k, v in angles_rad.items()}


def align_record(rec: ImuRecord, exp: Experiment, spec=None, rng=None) -> dict:
    """Align on a record (on the samples ``exp.window`` accepts) and compare with its truth: the
    ``window, truth, estimate, error, predicted_sigma`` parts of the ``ins-testbed align --json``
    object."""
    sums = WindowAccumulator(exp.window, spec, rec.dt_out, exp.method, len(rec))
    sums.add(rec)
    return align_window(sums, exp, spec, rng)


def align_window(sums: WindowAccumulator, exp: Experiment, spec=None, rng=None) -> dict:
    """:func:`align_record` on the running sums of a window fed chunk by chunk."""
    rng = rng if rng is not None else seeds.stream(exp.seed, seeds.SIGHTING)
    window = sums.summary()
    t_avg = sums.n * sums.dt_out
    f_mean, w_mean = sums.f_sum / sums.n, sums.w_sum / sums.n
    errors = imu_errors(spec, t_avg, f_mean, w_mean)
    coarse = align.coarse_align(f_mean, w_mean, errors=errors, averaging_time=t_avg)
    sums.aligner.set_errors(errors)
    ran = sums.aligner.estimate(coarse)
    est = ran.estimate
    az, pitch, roll = (float(x) for x in frames.euler_from_dcm(est.dcm @ exp.mount.dcm_bs.T))
    if ran.epoch == "window mean":
        # The truth is the vehicle's attitude averaged over the samples aligned on (which is what a
        # static alignment estimates when the vehicle settles into a new tilt during the window).
        dcm_t = frames.mean_dcm(sums.dcm_sum)
    else:  # the sway methods' attitude is that at the epoch of the estimate (the window's end)
        dcm_t = frames.quat_to_dcm(sums.truth_at(ran.epoch_s))
    az_t, pitch_t, roll_t = (float(x) for x in frames.euler_from_dcm(dcm_t))

    lat_t, lon_t = exp.site.lat_rad, math.radians(exp.site.lon_deg)
    lat0, lon0 = (math.radians(v) for v in exp.reference_point())
    # The course from the reference point to the vehicle; the vehicle sights the reverse bearing,
    # and tan(A) is the same for both directions.
    course_t = rhumb_course(lat0, lon0, lat_t, lon_t)
    lon_est = _sighted_longitude(exp, (lat0, lon0), course_t, est.latitude, az, az_t, rng)

    truth = {"latitude": lat_t, "longitude": lon_t, "azimuth": az_t, "roll": roll_t, "pitch": pitch_t}
    estimate = {"latitude": est.latitude, "longitude": lon_est, "azimuth": az, "roll": roll, "pitch": pitch}
    error = {k: float(wrap_pi(estimate[k] - truth[k])) for k in QUANTITIES}
    return {
        "window": window,
        "method": ran.describe(),
        "truth": _deg(truth),
        "estimate": _deg(estimate),
        "error": _arcsec(error),
        "predicted_sigma": ran.with_notes(_arcsec(_predicted_sigma(ran.sigma, errors, exp, lat0, course_t))),
    }
