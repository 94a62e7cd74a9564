"""One alignment experiment: park the vehicle, simulate, align, compare with the truth.

This is the job behind ``ins-testbed align`` (and each run of ``ins-testbed montecarlo``): the
data flow is models (scene) -> envs (simulate and sense) -> align (estimate) -> this report.

The reference point for longitude is sighted from the vehicle as the paper says: its azimuth is the
gyrocompass azimuth of the vehicle plus the bearing of the point relative to the vehicle body
(known from the geometry, optionally with a sighting error).  The truth geometry is the WGS-84
rhumb line (the real Earth); the estimate uses the rhumb formula the user picks.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ins_testbed import align
from ins_testbed.align.methods import METHODS as ALIGN_METHODS
from ins_testbed.align.methods import WindowAligner, check_window_fits
from ins_testbed.align.rhumb import METHODS as RHUMB_METHODS
from ins_testbed.models import earth, frames
from ins_testbed.models.scene import ImuMount, Site
from ins_testbed.models.units import ARCSEC_PER_RAD, wrap_pi

from . import seeds
from .scenarios import Scenario, load_scenario
from .sim import ImuRecord, ParkedVehicle
from .windows import WINDOWS

#: Detector window (s) and false-alarm probability per window used to set its threshold.
DETECT_WINDOW_S = 0.5
FALSE_ALARM_P = 1e-3
#: The detector ``--window auto`` uses: SHOE, the GLRT, best of the family in Skog et al. (2010)
#: and in ``ins-testbed detect`` on the presets.
AUTO_DETECTOR = "shoe"

QUANTITIES = ("latitude", "longitude", "azimuth", "roll", "pitch")
#: Distance of the default reference point from the site, m, and its rhumb azimuth (the paper's A).
DEFAULT_REF_DISTANCE_M = 200e3
DEFAULT_REF_AZIMUTH_DEG = -58.0


@dataclass(frozen=True)
class Experiment:
    """Everything that defines one alignment run (see ``ins-testbed align --help``).

    Attributes
    ----------
    site, mount : Site, ImuMount
        Where and how the vehicle is parked, and how the IMU sits on it.
    imu : str
        IMU error model: ``ideal``, a preset name or a TOML file.
    duration, settle : float
        Averaging time and the settling time before it, s.
    timestep, imu_rate_hz : float
        Physics timestep (s) and IMU output rate (Hz).
    seed : int
        Seed for the IMU errors, the disturbances and the sighting error.
    scenario : str
        Disturbance scenario: a preset (calm, engine-idle, windy, busy, mixed, rocking, settling) or a
        TOML file.
    window : str
        Samples to align on: ``all`` after settling, ``auto`` (the :data:`AUTO_DETECTOR`), or the
        samples one stillness detector (shoe, mv, mag, are) accepts.
    method : str
        Alignment method (:mod:`ins_testbed.align.methods`): ``coarse`` (static, the default here; the
        command line's default is ``auto``), ``i0``, ``i0-nolat``, ``kf`` (these need ``window="all"``; kf
        at most :data:`ins_testbed.align.methods.MAX_KF_SAMPLES` samples) or ``auto``.
    ref_lat_deg, ref_lon_deg : float or None
        Reference point; None places it 200 km from the site along a rhumb line of azimuth
        -58 deg (the paper's A).
    sight_error_arcsec : float
        1-sigma of the error of sighting the reference point's bearing, arcsec.
    rhumb : str
        Formula for the longitude: ``ellipsoid`` (WGS-84), or the paper's sphere formulas
        ``exact`` (7), ``taylor`` (8), ``mean`` (9).
    """

    site: Site = field(default_factory=Site)
    mount: ImuMount = field(default_factory=ImuMount)
    imu: str = "ideal"
    duration: float = 60.0
    settle: float = 10.0
    timestep: float = 1e-3
    imu_rate_hz: float = 200.0
    seed: int = 0
    ref_lat_deg: float | None = None
    ref_lon_deg: float | None = None
    sight_error_arcsec: float = 0.0
    rhumb: str = "ellipsoid"
    scenario: str = "calm"
    window: str = "all"
    method: str = "coarse"

    def __post_init__(self):
        for name in ("duration", "settle", "sight_error_arcsec"):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0:
                raise ValueError(f"{name.replace('_', ' ')} {v!r} must be finite and >= 0")
        if self.duration <= 0:
            raise ValueError(f"duration {self.duration!r} s must be > 0")
        if self.rhumb not in RHUMB_METHODS:
            raise ValueError(f"rhumb method {self.rhumb!r} is not one of {', '.join(RHUMB_METHODS)}")
        if self.window not in WINDOWS:
            raise ValueError(f"window {self.window!r} is not one of {', '.join(WINDOWS)}")
        if self.method not in ALIGN_METHODS:
            raise ValueError(f"alignment method {self.method!r} is not one of {', '.join(ALIGN_METHODS)}")
        check_window_fits(self.method, self.window == "all", self.window_samples)
        if (self.ref_lat_deg is None) != (self.ref_lon_deg is None):
            raise ValueError("give both --ref-lat and --ref-lon, or neither")
        limit = math.degrees(align.POLE_LATITUDE_LIMIT)
        if abs(self.site.lat_deg) > limit:
            # Refused before simulating: the alignment would find no azimuth (and no rhumb line) there.
            raise ValueError(
                f"azimuth undefined near the pole: latitude {self.site.lat_deg:g} deg is beyond +-{limit:g} deg "
                "(horizontal Earth rate cos(lat) * OMEGA_IE too small)"
            )

    @property
    def window_samples(self) -> int:
        """IMU samples in the window (``duration`` at ``imu_rate_hz``)."""
        return int(round(self.duration * self.imu_rate_hz))

    def reference_point(self) -> tuple[float, float]:
        """(lat, lon) of the reference point, deg."""
        if self.ref_lat_deg is not None:
            lat0, lon0 = float(self.ref_lat_deg), float(self.ref_lon_deg)
            earth.check_latitude(math.radians(lat0), "reference latitude")
            return lat0, lon0
        # The site lies 200 km from the reference point along the paper's course A = -58 deg.
        a = math.radians(DEFAULT_REF_AZIMUTH_DEG)
        lat = self.site.lat_rad
        lat0 = lat - DEFAULT_REF_DISTANCE_M * math.cos(a) / earth.R_MEAN
        lat0 = max(min(lat0, math.radians(89.0)), math.radians(-89.0))
        lon0 = math.radians(self.site.lon_deg) - float(align.rhumb_longitude(lat0, 0.0, lat, a, "ellipsoid"))
        return math.degrees(lat0), math.degrees(lon0)

    def describe(self) -> dict:
        """JSON-ready description of the run."""
        d = {"site": asdict(self.site), "mount": asdict(self.mount)}
        d.update({k: v for k, v in asdict(self).items() if k not in ("site", "mount")})
        d["ref_lat_deg"], d["ref_lon_deg"] = self.reference_point()
        return d


def rhumb_course(lat0, lon0, lat, lon) -> float:
    """Azimuth (rad) of the WGS-84 rhumb line from (lat0, lon0) to (lat, lon), all rad."""
    d_psi = float(align.isometric_latitude(lat) - align.isometric_latitude(lat0))
    d_lon = float(wrap_pi(lon - lon0))
    return math.atan2(d_lon, d_psi)


def truth_attitude(rec: ImuRecord) -> tuple[float, float, float]:
    """Chassis (azimuth, pitch, roll), rad, averaged over a record (the vehicle is parked)."""
    return tuple(float(x) for x in frames.euler_from_dcm(frames.mean_dcm(frames.quat_to_dcm(rec.q_nb).sum(axis=0))))


def imu_errors(spec, duration_s: float | None = None, f_b=None, w_b=None) -> align.ImuErrors | None:
    """The align error specification of an IMU spec (None for the ideal IMU).

    Bias sigmas are those of the bias averaged over ``duration_s`` (turn-on bias, bias instability,
    rate random walk: :meth:`models.imu.ImuSpec.errors_for_alignment`).  Given the mean specific
    force ``f_b`` and rate ``w_b`` the IMU saw (IMU frame), the random scale-factor and
    misalignment errors add, per axis, the variance of ``(S + M) x`` (``s^2 x_i^2 + m^2 sum_{j != i}
    x_j^2``), and the gyro g-sensitivity adds the known bias ``g_sens f_b``.
    """
    if spec is None:
        return None
    e = spec.errors_for_alignment(duration_s)
    gyro_var = np.full(3, float(e["gyro_bias_sigma"]) ** 2)
    accel_var = np.full(3, float(e["accel_bias_sigma"]) ** 2)
    gyro_bias = np.zeros(3)
    gyro, accel = spec.to_si()
    for var, sen, x in ((gyro_var, gyro, w_b), (accel_var, accel, f_b)):
        if x is not None:
            x2 = np.square(np.asarray(x, dtype=float))
            var += sen.scale**2 * x2 + sen.misalign**2 * (x2.sum() - x2)
    if f_b is not None:
        gyro_bias = gyro.g_sens * np.asarray(f_b, dtype=float)
    return align.ImuErrors(
        gyro_bias=tuple(gyro_bias),
        gyro_bias_sigma=tuple(np.sqrt(gyro_var)),
        accel_bias_sigma=tuple(np.sqrt(accel_var)),
        arw=float(e["arw"]),
        vrw=float(e["vrw"]),
    )


def detector_sigmas(spec, dt_out: float) -> tuple[float, float]:
    """Per-sample noise sigmas (m/s^2, rad/s) the detectors assume for an IMU spec (None: ideal)."""
    e = spec.errors_for_alignment() if spec is not None else {"vrw": 0.0, "arw": 0.0}
    return align.noise_sigmas(float(np.max(e["vrw"])), float(np.max(e["arw"])), dt_out)


def run_detector(
    rec: ImuRecord, name: str, spec=None, window_s: float = DETECT_WINDOW_S, p: float = FALSE_ALARM_P
) -> tuple[np.ndarray, np.ndarray, float]:
    """One stillness detector on a record, set up for the IMU: its per-sample noise sigmas, a window
    of ``window_s`` and the threshold at false-alarm probability ``p`` per window for a gyro that
    reads the Earth rate at rest.

    Returns ``(statistic (n,), still (n,) bool, threshold)``; samples without a full window are
    NaN and not still.
    """
    sigma_a, sigma_w = detector_sigmas(spec, rec.dt_out)
    w = align.window_samples(window_s, rec.dt_out)
    gamma = align.threshold_for_false_alarm(name, sigma_a, sigma_w, w, p, rate_rad_s=earth.OMEGA_IE)
    stat = align.detector_statistic(name, rec.specific_force, rec.rate, w, sigma_a, sigma_w)
    return stat, np.nan_to_num(stat, nan=np.inf) < gamma, gamma


def stillness_mask(rec: ImuRecord, method: str, spec=None) -> np.ndarray:
    """Samples of ``rec`` a stillness detector accepts (``all``: every sample), bool (n,)."""
    if method == "all":
        return np.ones(len(rec), dtype=bool)
    return run_detector(rec, AUTO_DETECTOR if method == "auto" else method, spec)[1]


def _running_sum(total, rows: np.ndarray):
    """``total`` plus the rows of ``rows`` (axis 0), added one after the other: the same additions in
    the same order as numpy's own sum of all the rows at once, so chunked sums are bit-identical."""
    if total is None:
        return rows.sum(axis=0)
    return np.add.reduce(np.concatenate([total[None], rows]), axis=0)


class WindowSums:
    """What the alignment needs of its window, kept as running sums chunk by chunk (bounded memory).

    Feed the window's chunks in time order with :meth:`add`; the samples ``window`` accepts
    (``all``, ``auto`` or a detector name, the detector run in streaming form: bit-identical to
    :func:`run_detector` on the whole record) add to the sums of specific force, rate and true
    chassis DCM, counted with their saturated samples; the stillness truth is counted over every
    sample.  The sums are those numpy forms on the whole record, to the last bit.  For an alignment
    ``method`` other than ``coarse`` every increment also goes to an :class:`ins_testbed.align.WindowAligner`
    (bounded memory but for kf), and the true chassis attitude is kept at every whole second and at the
    last sample (the epochs of the sway methods' estimates).
    """

    def __init__(self, window: str, spec=None, dt_out: float | None = None, method: str = "coarse", samples=None):
        self._aligner_args = (method, window == "all", samples)
        self.aligner = None if dt_out is None else self._new_aligner(dt_out)
        self._truth_marks: list = []
        self._truth_last = None
        self.method = window
        self._detector = None
        if window != "all":
            name = AUTO_DETECTOR if window == "auto" else window
            sigma_a, sigma_w = detector_sigmas(spec, dt_out)
            w = align.window_samples(DETECT_WINDOW_S, dt_out)
            gamma = align.threshold_for_false_alarm(name, sigma_a, sigma_w, w, FALSE_ALARM_P, rate_rad_s=earth.OMEGA_IE)
            self._detector = align.StillnessDetector(name, w, sigma_a, sigma_w, gamma)
        self.f_sum = self.w_sum = self.dcm_sum = None
        self.n_seen = self.n = self.saturated = self.still = 0
        self.has_truth_still = True
        self.dt_out = dt_out

    def _new_aligner(self, dt_out: float) -> WindowAligner:
        method, contiguous, samples = self._aligner_args
        self._truth_k = max(1, int(round(1.0 / dt_out)))
        return WindowAligner(method, dt_out, contiguous=contiguous, samples=samples)

    def add(self, chunk: ImuRecord) -> None:
        """Add a chunk of window samples (an :class:`ImuRecord`)."""
        if self.aligner is None:
            self.aligner = self._new_aligner(chunk.dt_out)
        f, w = chunk.specific_force, chunk.rate
        if self._detector is None:
            keep = np.ones(len(chunk), dtype=bool)
        else:
            keep = self._detector.update(f, w)[1]
        self.dt_out = chunk.dt_out
        self.n_seen += len(chunk)
        self.n += int(keep.sum())
        self.saturated += int(chunk.saturated[keep].sum())
        self.has_truth_still &= "still" in chunk.extras
        if self.has_truth_still:
            self.still += int(chunk.extras["still"].sum())
        if self.aligner.method != "coarse":
            self.aligner.update(chunk.dtheta, chunk.dvel)
            first = self.n_seen - len(chunk)  # samples before this chunk
            marks = np.flatnonzero((first + np.arange(len(chunk)) + 1) % self._truth_k == 0)
            self._truth_marks.append(chunk.q_nb[marks])
            self._truth_last = chunk.q_nb[-1]
        if keep.any():
            self.f_sum = _running_sum(self.f_sum, f[keep])
            self.w_sum = _running_sum(self.w_sum, w[keep])
            self.dcm_sum = _running_sum(self.dcm_sum, frames.quat_to_dcm(chunk.q_nb[keep]))

    def truth_at(self, epoch_s: float) -> np.ndarray:
        """True chassis attitude (quaternion w, x, y, z) at ``epoch_s`` s from the window's start: the end of
        the last sample, or a whole second."""
        idx = int(round(epoch_s / self.dt_out))
        if idx == self.n_seen:
            return self._truth_last
        if idx % self._truth_k:
            raise ValueError(f"no truth kept at {epoch_s:g} s into the window (kept at whole seconds)")
        return np.concatenate(self._truth_marks)[idx // self._truth_k - 1]

    def summary(self) -> dict:
        """The ``window`` part of the result; refuses a window with fewer than two samples."""
        if self.n < 2:
            raise ValueError(
                f"window {self.method!r} accepted {self.n} of {self.n_seen} samples: "
                "nothing still enough to align on (try --window all or a longer --duration)"
            )
        window = {
            "method": self.method,
            "samples": self.n,
            "accepted_fraction": self.n / self.n_seen,
            "saturated_samples": self.saturated,
        }
        if self.has_truth_still:
            window["truth_still_fraction"] = self.still / self.n_seen
        return window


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
    sums = WindowSums(exp.window, spec, rec.dt_out, exp.method, len(rec))
    sums.add(rec)
    return align_window(sums, exp, spec, rng)


def align_window(sums: WindowSums, exp: Experiment, spec=None, rng=None) -> dict:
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
        "predicted_sigma": _arcsec(_predicted_sigma(ran.sigma, errors, exp, lat0, course_t)),
    }


@dataclass
class Simulation:
    """An experiment set up to run: the one way every command, the gym env and the tests simulate.

    Build it with :meth:`of`, look at (or record) the vehicle and the scenario, then :meth:`run` it.

    Attributes
    ----------
    experiment : Experiment
        What is simulated.
    scenario : Scenario
        Its disturbance scenario, loaded for ``settle + duration`` from the experiment's seed.
    vehicle : ParkedVehicle
        The parked vehicle at the experiment's site, with its mount, IMU, timestep, output rate and
        seed, disturbed by the scenario.
    """

    experiment: Experiment
    scenario: Scenario
    vehicle: ParkedVehicle

    @classmethod
    def of(cls, exp: Experiment, scenario: Scenario | None = None, imu=None) -> Simulation:
        """Load the scenario and build the vehicle of ``exp`` (refusing a bad IMU, scenario, rate).

        ``scenario``, if given, is used instead of loading ``exp.scenario`` (e.g. a day drawn by the gym env);
        ``imu`` (an :class:`~ins_testbed.models.imu.ImuSpec`, or ``"ideal"``) instead of loading ``exp.imu``
        (e.g. a spec read once by a Monte Carlo's driver and sent to its workers).
        """
        if scenario is None:
            scenario = load_scenario(exp.scenario, exp.settle + exp.duration, exp.seed)
        vehicle = ParkedVehicle(
            exp.site,
            exp.mount,
            exp.imu if imu is None else imu,
            exp.timestep,
            exp.imu_rate_hz,
            seed=exp.seed,
            disturbances=scenario.disturbances,
        )
        return cls(exp, scenario, vehicle)

    def run(self, progress=None, on_chunk=None) -> ImuRecord:
        """Settle for ``settle`` s, then simulate ``duration`` s; the record of the ``duration`` part.

        ``on_chunk``, if given, is called with every simulated chunk (an :class:`ImuRecord`,
        settling included) in time order as it streams, e.g.
        :meth:`ins_testbed.envs.recording.RunRecorder.log_chunk`; ``progress`` with the simulated
        seconds of each chunk.
        """
        return ImuRecord.concatenate(list(self.stream(progress, on_chunk)))

    def stream(self, progress=None, on_chunk=None):
        """As :meth:`run`, but yield the ``duration`` part chunk by chunk instead of keeping it."""
        exp, vehicle = self.experiment, self.vehicle
        for chunk in vehicle.stream(exp.settle, progress):
            if on_chunk is not None:
                on_chunk(chunk)
        for chunk in vehicle.stream(exp.duration, progress):
            if on_chunk is not None:
                on_chunk(chunk)
            yield chunk


def run_experiment(exp: Experiment, progress=None, on_chunk=None, keep_record: bool = True):
    """Simulate the parked vehicle for ``settle + duration`` and align on the last ``duration`` s.

    ``progress`` and ``on_chunk`` are those of :meth:`Simulation.run`.  The alignment runs on sums
    kept chunk by chunk (:class:`WindowSums`), so with ``keep_record=False`` memory does not grow
    with the duration.

    Returns
    -------
    result : dict
        ``{"scenario", "truth", "estimate", "error", "predicted_sigma"}`` (the ``--json`` object).
    record : ImuRecord or None
        The IMU stream and truth that were aligned on (None unless ``keep_record``).
    """
    return align_simulation(Simulation.of(exp), progress, on_chunk, keep_record)


def align_simulation(sim: Simulation, progress=None, on_chunk=None, keep_record: bool = True):
    """:func:`run_experiment` on a :class:`Simulation` already built (e.g. to record its scene first)."""
    exp, spec = sim.experiment, sim.vehicle.imu_spec
    sums = WindowSums(exp.window, spec, sim.vehicle.dt_out, exp.method, exp.window_samples)
    parts = []
    for chunk in sim.stream(progress, on_chunk):
        sums.add(chunk)
        if keep_record:
            parts.append(chunk)
    result = {"scenario": exp.describe()}
    result.update(align_window(sums, exp, spec))
    return result, (ImuRecord.concatenate(parts) if keep_record else None)
