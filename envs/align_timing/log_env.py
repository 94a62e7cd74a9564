"""AlignTiming on a recorded IMU log: the environment's decisions, observations and score on stretches of a log.

:class:`LogEnv` is :class:`ins_testbed.envs.align_timing.env.AlignTimingEnv` with its days taken from a
recorded log (:class:`ins_testbed.align.logs.ImuLog`) instead of MuJoCo: ``reset(seed=j)`` begins the
episode ``j``, which starts ``j * stride_s`` seconds into the log and lasts ``max_time_s`` (the env's 120 s;
the log must hold the whole of it).  Its stretches (:class:`LogEpisode`) are cut from the log's samples at
the log's own rate, ``decision_s`` each (a whole number of the log's sample intervals), and their features
are computed by the functions the live episode uses (:func:`~ins_testbed.envs.align_timing.episode.detector_windows`,
:func:`~ins_testbed.envs.align_timing.episode.stretch_features`), with the noise scales of the IMU
specification given (``imu``: the log's IMU, for the detectors' thresholds and the reward's sigma).  The
detectors' window reaches back into the log before the episode's start, as the live one reaches into the
settling (the first episode, at the log's start, has none).  The step, the observation, the alignment on
the collected stretches and the reward are the environment's own (inherited).

The truth (:class:`LogTruth`, :func:`log_truth`): the log's reference latitude (``latitude_deg`` given, else
its header) and attitude (its header or ``record.json``), taken as constant over the log (a parked vehicle);
where the log has none, the estimate of the inertial-frame alignment on the whole log (``i0`` at the known
latitude, else ``i0-nolat``), said in ``heading_source`` / ``latitude_source``.  A log records no turn per
stretch, no events and no stillness label: ``info`` has no ``truth_`` keys of the stretch
(:data:`LOG_UNKNOWN_TRUTH`), so the oracle, which reads them, cannot play a log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from ins_testbed import align
from ins_testbed.envs.align_timing.config import check_reset_options
from ins_testbed.envs.align_timing.env import AlignTimingEnv
from ins_testbed.envs.align_timing.episode import (
    FeatureMemory,
    Stretch,
    detector_windows,
    observation_scales,
    place_statistics,
    stretch_features,
)
from ins_testbed.envs.align_timing.interface import OBS_BOUND, SUMMARY_FEATURES
from ins_testbed.models import frames

#: ``info`` keys of the live env that a log cannot fill (it records no turns, events, wind or stillness).
LOG_UNKNOWN_TRUTH = (
    "truth_wind_m_s",
    "truth_events",
    "truth_still_fraction",
    "truth_disturbed_fraction",
    "truth_rotation_rad",
    "truth_expected_z2",
    "truth_expected_z2_if_collect",
)
#: The environment arguments that configure a simulation, which a log replaces (refused by :class:`LogEnv`).
SIMULATION_ARGUMENTS = (
    "disturbances",
    "scenario",
    "settle_s",
    "lat_range_deg",
    "timestep",
    "render_mode",
    "rrd_path",
    "width",
    "height",
    "keep_days",
    "vehicle",
)


@dataclass(frozen=True)
class LogTruth:
    """What a log's episodes are scored against: latitude (deg), the heading of the log's x axis (deg,
    clockwise from north) and the attitude ``dcm_nb`` (3, 3) of its IMU frame (to ENU), with where each came
    from (``latitude_source``, ``heading_source``); ``estimated``: some of it is the whole-log estimate."""

    lat_deg: float
    azimuth_deg: float
    dcm_nb: np.ndarray
    latitude_source: str
    heading_source: str
    estimated: bool

    @property
    def lat_rad(self) -> float:
        return math.radians(self.lat_deg)


def log_truth(log, spec, latitude_deg: float | None = None) -> LogTruth:
    """The :class:`LogTruth` of ``log`` (an :class:`~ins_testbed.align.logs.ImuLog`) recorded by an IMU of
    specification ``spec``: the latitude ``latitude_deg`` (deg) if given, else the log's header latitude; the
    attitude of the log's header (or ``record.json``).  What the log lacks is the estimate of the
    inertial-frame alignment on the whole log (``i0`` at the latitude known, else ``i0-nolat``, which
    estimates the latitude too; :func:`ins_testbed.align.logs.align_log`).  Raises ValueError (naming the log)
    for a latitude outside [-90, 90] deg or a log that cannot be aligned."""
    import functools

    from ins_testbed.align.logs import align_log
    from ins_testbed.envs.testbed.error_spec import imu_errors

    if latitude_deg is not None:
        lat = float(latitude_deg)
        if not (math.isfinite(lat) and abs(lat) <= 90.0):
            raise ValueError(f"latitude {latitude_deg!r} deg must be finite and within [-90, 90]")
        lat_source = "given"
    elif log.position is not None:
        lat = float(log.meta["position_deg"][0])
        lat_source = "the log's header"
    else:
        lat, lat_source = None, None
    attitude = log.initial_attitude
    if lat is not None and attitude is not None:
        dcm = frames.dcm_from_euler(*attitude)
        return LogTruth(lat, math.degrees(attitude[0]) % 360.0, dcm, lat_source, "the log's header", False)
    method = "i0" if lat is not None else "i0-nolat"
    est = align_log(log, method=method, errors_for=functools.partial(imu_errors, spec), latitude_deg=lat)["estimate"]
    said = f"the whole-log {method} estimate ({log.duration:.6g} s)"
    if lat is None:
        lat, lat_source = est["latitude_deg"], said
    if attitude is None:
        attitude = tuple(math.radians(est[k]) for k in ("azimuth_deg", "pitch_deg", "roll_deg"))
        heading_source = said
    else:
        heading_source = "the log's header"
    dcm = frames.dcm_from_euler(*attitude)
    return LogTruth(float(lat), math.degrees(attitude[0]) % 360.0, dcm, lat_source, heading_source, True)


@dataclass(frozen=True)
class LogSampling:
    """The log's output interval ``dt_out`` (s), read where the live episode reads its vehicle's."""

    dt_out: float


class LogEpisode:
    """One episode's stretches cut from a log: ``max_steps`` stretches of ``k`` samples from sample ``start``,
    their features computed at once (as the live :class:`~ins_testbed.envs.align_timing.episode.Episode`
    computes a block's), the detectors' window reaching back into the samples before ``start``.  Each
    stretch's truth attitude is the log's (constant); its turn, stillness and disturbance are unknown (NaN).
    """

    def __init__(self, key, f_b: np.ndarray, w_b: np.ndarray, dt: float, start: int, env, truth: LogTruth):
        self.key, self.vehicle = key, LogSampling(float(dt))
        self.k = int(round(env.decision_s / dt))
        self.max_stretches = env.max_steps
        self.sig_a, self.sig_w, self.W, self.thr, self.sd_f, self.sd_w = observation_scales(
            env.imu_spec, dt, env.decision_s
        )
        self.memory = FeatureMemory()
        # the reward's reference sigma at the log's attitude (the Scoring mixin fills its cache and geometry)
        self.dcm_ns0, self.dcm_bs = truth.dcm_nb, np.eye(3)
        self.sigma_cache: dict[int, np.ndarray] = {}
        self.sigma_geometry = None
        k, n, W = self.k, self.max_stretches, self.W
        f, w = f_b[start : start + n * k], w_b[start : start + n * k]
        before = slice(max(0, start - (W - 1)), start)
        win_f, win_w, whole, short, _, _ = detector_windows(
            f_b[before], w_b[before], f, w, k, W, self.sig_a, self.sig_w
        )
        together = align.detector_statistics(win_f, win_w, W, self.sig_a, self.sig_w) if len(win_f) else {}
        stats = place_statistics(together, whole, short, k)
        features = stretch_features(f, w, stats, k * dt, self.thr, self.sig_a, self.sig_w, self.sd_w, self.memory)
        dcm = np.broadcast_to(truth.dcm_nb, (k, 3, 3))
        unknown = np.full(3, math.nan)
        self.stretches = [
            Stretch(f[j * k : (j + 1) * k], w[j * k : (j + 1) * k], features[j], dcm, unknown, math.nan, math.nan)
            for j in range(n)
        ]

    def stretch(self, i: int) -> Stretch:
        return self.stretches[i]

    def wait(self) -> None:
        """Nothing rolls out ahead (the live episode's interface)."""


class LogEnv(AlignTimingEnv):
    """The AlignTiming environment on a recorded log (module docstring): episode ``j`` starts ``j * stride_s``
    s into the log.

    Parameters
    ----------
    log : ImuLog
        The recorded log (:func:`ins_testbed.formats.read_any_log`), its IMU frame z up at rest.
    imu : str or ImuSpec
        The specification of the IMU that recorded it (a preset or TOML file; not ``"ideal"``): the noise
        scales of the observation and the reward's reference sigma.
    truth : LogTruth, optional
        What episodes are scored against (default :func:`log_truth` of the log, at ``latitude_deg``).
    stride_s : float
        Seconds between the starts of successive episodes (default 30; episodes overlap when it is below
        ``max_time_s``).
    latitude_deg : float, optional
        The log's latitude, deg, where its header has none (or to override it).
    **env_args
        The environment's arguments that do not configure a simulation (``decision_s``, ``max_time_s``,
        ``reference_s``, ``time_cost``, ``obs_mode``, ``method``); the others are refused.
    """

    def __init__(self, log, imu, truth: LogTruth | None = None, stride_s: float = 30.0, latitude_deg=None, **env_args):
        bad = [k for k in env_args if k in SIMULATION_ARGUMENTS]
        if bad:
            raise ValueError(f"{bad[0]} configures a simulation, which a recorded log replaces")
        super().__init__(imu=imu, **env_args)
        self.log = log
        dt = float(log.dt)
        k = self.decision_s / dt
        if abs(k - round(k)) > 1e-6 * k or round(k) < 1:
            raise ValueError(
                f"decision_s {self.decision_s:g} s is not a whole number of the log's sample intervals "
                f"({dt:.6g} s, {1.0 / dt:.6g} Hz): give a decision_s that is"
            )
        stride = float(stride_s)
        if not (math.isfinite(stride) and stride >= dt):
            raise ValueError(f"stride {stride_s!r} s must be finite and at least one sample interval ({dt:.6g} s)")
        self.stride_s, self.k = stride, int(round(k))
        n_samples = self.max_steps * self.k
        last = log.samples - n_samples  # the last sample an episode may start at
        if last < 0:
            raise ValueError(
                f"log {log.path} is {log.duration:.6g} s long ({log.samples} samples at {1.0 / dt:.6g} Hz): "
                f"shorter than one episode of {self.max_time_s:g} s"
            )
        step = stride / dt
        #: The first sample of each episode, in order.
        self.starts = np.round(step * np.arange(int(last / step + 1e-9) + 1)).astype(int)
        self.starts = self.starts[self.starts <= last]
        self.truth = truth if truth is not None else log_truth(log, self.imu_spec, latitude_deg)
        n = len(SUMMARY_FEATURES) + (6 * self.k if self.obs_mode == "window" else 0)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(n,), dtype=np.float32)
        self._next_episode = 0

    @property
    def episodes(self) -> int:
        """How many episodes the log holds at this stride."""
        return len(self.starts)

    def offset_s(self, j: int) -> float:
        """Start of episode ``j`` after the log's start, s (to 1 ns)."""
        return round(float(self.starts[j] * self.log.dt), 9)

    def reset(self, *, seed=None, options=None):
        check_reset_options(options)
        super(AlignTimingEnv, self).reset(seed=seed)
        j = self._next_episode % self.episodes if seed is None else seed
        if isinstance(j, bool) or not isinstance(j, int | np.integer) or not 0 <= j < self.episodes:
            raise ValueError(f"seed {seed!r} is not an episode of the log: 0 to {self.episodes - 1}")
        j = int(j)
        self._next_episode = j + 1
        if self._episode is None or self._episode.key != j:  # every policy on episode j in turn: made once
            self._episode = LogEpisode(j, self.log.f_b, self.log.w_b, self.log.dt, self.starts[j], self, self.truth)
        self._site = self.truth
        self._events, self._wind_m_s = (), math.nan
        self._reset_seed = seed
        return self._start_episode(self._episode.stretch)

    def _expected_z2(self, rotation_sum_b, n: int) -> float:
        return math.nan  # a log records no turns (its info leaves the key out)

    def _info(self, action: int, r_time: float, r_acc: float) -> dict:
        info = super()._info(action, r_time, r_acc)
        for key in LOG_UNKNOWN_TRUTH:
            del info[key]
        info["offset_s"] = self.offset_s(self._episode.key)
        return info
