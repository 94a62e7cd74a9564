"""Every alignment method on one simulated record: final errors, predicted 1-sigmas, growing-window errors.

The job behind each run of ``ins-testbed compare`` (:mod:`ins_testbed.studies.compare`): one simulation, and
the four methods of :mod:`ins_testbed.align` on its increments.

Methods, and what each is compared with
----------------------------------------
``coarse``
    The paper's static alignment (:func:`ins_testbed.envs.testbed.align_result.align_record`, window ``all``): its
    latitude by formula (4), its attitude against the chassis attitude *averaged over the window*, the
    attitude a static method estimates (a vehicle that settles into a new tilt has no single attitude).
``i0``, ``i0-nolat``
    Inertial-frame alignment with the true latitude given, and without a prior
    (:func:`ins_testbed.align.i0_align`, :func:`ins_testbed.align.i0_align_nolat`): the attitude at the
    window's end, against the chassis attitude at that instant.
``kf``
    Kalman fine alignment with the true latitude, run over the whole window from the attitude at its start
    that ``i0`` (true latitude) finds on the first :func:`kf_start_s` seconds: after them its estimate at
    each time, against the attitude then (up to them, the ``kf`` chain's estimate is ``i0``'s).  An ``i0``
    start holds on a swaying base (a ``coarse`` start can be off by degrees there, beyond the filter's
    linear error model).  The filter's start covariance is its broad default
    (:data:`ins_testbed.align.fine.DEFAULT_PHI_SIGMA`: 0.1, 0.1 and 1 deg), so the data that gave the start
    counts in the filter alone (the start's share of the azimuth information is under 5 % at 60 s, 1.2 % at
    120 s).  A filter started at the ``i0`` stretch's end lost that stretch to the broad start: at 120 s it
    had filtered one minute (650 against ``i0``'s 453 arcsec RMS azimuth, 20 calm runs).  The filter
    assumes the IMU's velocity is white noise of ``zupt_sigma`` m/s about zero (:class:`ins_testbed.align.KfAligner`):
    by default the sway's lever-arm speed from the window's body rate (:mod:`ins_testbed.align.zupt`); its
    biases, their drift and its noise come from the IMU's error spec (the navigation preset's for the ideal
    IMU, whose own spec is 0).  ``ins-testbed align --method kf`` (:mod:`ins_testbed.align.methods`) takes
    the same sigma and runs the filter over the window too, from ``i0-nolat``'s attitude on all of it.

``smooth``
    The window smoothed at once, no latitude prior (:mod:`ins_testbed.align.smoother`): solved at every curve
    time on the window so far, as ``ins-testbed align --method smooth`` does; its attitude at the last 1 s
    block's end (at most a second before the window's), against the attitude then.

Where a method's output says it cannot predict its error, its 1-sigma is NaN there and ``curve_sigma_note`` says
why (None where it predicts; ``sigma_note`` for the whole window): ``coarse``'s latitude and azimuth where
``auto``'s still test (:mod:`ins_testbed.align.methods`, rule 2: the static azimuth bias of the net rotation that
i0-nolat's gyro-integrated solution shows, against the noise) finds the window swaying, its 1-sigma being the
still base's (its level, from the mean specific force, holds);
``i0-nolat``'s latitude and azimuth where its hemisphere is uncertain (``hemisphere_z`` under
:data:`~ins_testbed.align.method_result.HEMISPHERE_Z_MIN`: the 1-sigma is that of ``|lat|``, and a wrong sign
moves the azimuth by the Earth rate's turn).

Angles are those of the chassis (the mount's fixed rotation applied, as in ``ins-testbed align``);
latitude errors of the methods that are given the latitude are NaN (not estimated).  A method that
refuses the data (``ValueError``: a bias beyond the Earth rate, an estimate past the pole) gives NaN
errors and its message; ``i0`` refusing only a shorter window of the curves (``i0-nolat``'s latitude can
run to the pole on a 10 s window of a rocking base) gives NaN at that time alone.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ins_testbed import align
from ins_testbed.align.bound import alignment_bound
from ins_testbed.align.fine import DEFAULT_ERRORS, DEFAULT_PHI_SIGMA
from ins_testbed.align.fine_blocks import BlockStore, KfBlocks
from ins_testbed.align.method_result import HEMISPHERE_Z_MIN
from ins_testbed.align.smoother import smooth_estimate
from ins_testbed.align.still_test import still_test, tilt_why_prefixes
from ins_testbed.align.window import coarse_align_batch, predicted_sigma_batch
from ins_testbed.align.zupt import record_zupt_sigma
from ins_testbed.envs.testbed.align_result import align_record
from ins_testbed.envs.testbed.error_spec import imu_errors
from ins_testbed.envs.testbed.experiment import Experiment
from ins_testbed.envs.testbed.sim import ImuRecord
from ins_testbed.models import frames
from ins_testbed.models.units import ARCSEC, wrap_pi

#: Methods compared, in the order tables and plots show them.
METHODS = ("coarse", "i0", "i0-nolat", "kf", "smooth")
#: Quantities compared (longitude needs a reference point: see ``ins-testbed align``).
COMPARE_QUANTITIES = ("latitude", "azimuth", "roll", "pitch")
#: Methods given the true latitude (their latitude is not an estimate).
LATITUDE_GIVEN = ("i0", "kf")
#: Longest ``i0`` stretch that starts ``kf``, s.
KF_START_MAX_S = 60.0


def curve_times(duration_s: float) -> np.ndarray:
    """Averaging times (s) of the error-against-time curves: 10, 20, 30, 60, 120, ... below ``duration_s``, and it."""
    base = np.array([10.0, 20.0, 30.0, 60.0, 120.0, 180.0, 300.0, 600.0, 1200.0, 1800.0, 3600.0])
    base = np.concatenate([base, 3600.0 * np.array([2.0, 3.0, 6.0, 12.0, 24.0, 48.0])])
    return np.append(base[base < duration_s - 1e-9], float(duration_s))


def kf_start_s(duration_s: float, dt: float) -> float:
    """Length of the ``i0`` stretch that starts ``kf``, s: :data:`KF_START_MAX_S`, or half a shorter window,
    in whole seconds where the window allows (the filter updates once a second from its start)."""
    t = min(KF_START_MAX_S, 0.5 * duration_s)
    whole = math.floor(t)
    return float(whole) if whole >= 3 else round(t / dt) * dt


def _nan_result(message: str, times) -> dict:
    nan = {q: math.nan for q in COMPARE_QUANTITIES}
    curve = {q: [math.nan] * len(times) for q in COMPARE_QUANTITIES}
    return {"error": dict(nan), "sigma": dict(nan), "curve_error": curve, "curve_sigma": dict(curve), "note": message}


class _Truth:
    """The truth of one record: the chassis attitude at every sample's end and averaged over prefixes."""

    def __init__(self, rec: ImuRecord, exp: Experiment):
        self.dt = rec.dt_out
        self.lat = exp.site.lat_rad
        self.dcm_nb = frames.quat_to_dcm(rec.q_nb)
        self.dcm_bs = exp.mount.dcm_bs

    def index(self, t_s) -> np.ndarray:
        """Sample index whose end is at ``t_s`` (s from the window's start)."""
        return np.clip(np.round(np.asarray(t_s) / self.dt).astype(int) - 1, 0, len(self.dcm_nb) - 1)

    def errors_at(self, t_s, dcm_ns, lat) -> dict:
        """Errors (rad) of IMU-to-ENU estimates ``dcm_ns`` (m, 3, 3) and latitudes (m,) at times ``t_s`` (m,)."""
        est = frames.euler_from_dcm(np.asarray(dcm_ns) @ self.dcm_bs.T)
        true = frames.euler_from_dcm(self.dcm_nb[self.index(t_s)])
        out = {k: wrap_pi(e - t) for k, e, t in zip(("azimuth", "pitch", "roll"), est, true)}
        out["latitude"] = np.asarray(lat, dtype=float) - self.lat
        return out


def _sigma_dict(sigma, nan_latitude: bool, refused: bool = False) -> dict:
    """A method's sigma dict (rad): zeros for the ideal IMU (None), NaN for a given latitude or a refused window."""
    if refused:
        return {q: math.nan for q in COMPARE_QUANTITIES}
    s = {q: 0.0 for q in COMPARE_QUANTITIES} if sigma is None else {q: float(sigma[q]) for q in COMPARE_QUANTITIES}
    if nan_latitude:
        s["latitude"] = math.nan
    return s


def _coarse(rec: ImuRecord, exp: Experiment, spec, times) -> dict:
    """``coarse``: the whole window as ``ins-testbed align`` does it, and its growing prefixes."""
    result = align_record(rec, dataclasses.replace(exp, window="all"), spec)
    error = {q: result["error"][f"{q}_arcsec"] * ARCSEC for q in COMPARE_QUANTITIES}
    sigma = {q: result["predicted_sigma"][f"{q}_arcsec"] * ARCSEC for q in COMPARE_QUANTITIES}
    n = np.round(np.asarray(times) / rec.dt_out).astype(int)
    f_sum, w_sum = np.cumsum(rec.specific_force, axis=0)[n - 1], np.cumsum(rec.rate, axis=0)[n - 1]
    f_mean, w_mean = f_sum / n[:, None], w_sum / n[:, None]
    est = coarse_align_batch(f_mean, w_mean)
    truth_dcm = frames.mean_dcm(np.cumsum(frames.quat_to_dcm(rec.q_nb), axis=0)[n - 1])
    est_eul = frames.euler_from_dcm(est["dcm"] @ exp.mount.dcm_bs.T)
    true_eul = frames.euler_from_dcm(truth_dcm)
    curve = {k: wrap_pi(e - t) for k, e, t in zip(("azimuth", "pitch", "roll"), est_eul, true_eul)}
    curve["latitude"] = est["latitude"] - exp.site.lat_rad
    curve_sigma = {q: np.zeros(len(n)) for q in COMPARE_QUANTITIES}
    if spec is not None:
        for j, t in enumerate(times):  # the error spec depends on the window (its bias averaging, mean f and w)
            e = imu_errors(spec, float(t), f_mean[j], w_mean[j])
            s = predicted_sigma_batch(est["dcm"][j : j + 1], est["latitude"][j : j + 1], e, float(t))
            for q in COMPARE_QUANTITIES:
                curve_sigma[q][j] = s[q][0]
    return {"error": error, "sigma": sigma, "curve_error": curve, "curve_sigma": curve_sigma}


def _i0(rec: ImuRecord, truth: _Truth, spec, times, latitude, f_mean, w_mean) -> tuple[dict, list]:
    """``i0`` (``latitude`` given) or ``i0-nolat`` (None): streamed once, estimated at every curve time.

    Returns the method's result and its estimates at the curve times (the last: the whole window).
    """
    aligner = align.I0Aligner(rec.dt_out, latitude)
    ends = np.round(np.asarray(times) / rec.dt_out).astype(int)
    start, estimates, refused = 0, [], None
    for t, end in zip(times, ends):
        aligner.update(rec.dtheta[start:end], rec.dvel[start:end])
        aligner.errors = imu_errors(spec, float(t), f_mean, w_mean)  # the spec of this window's length
        try:
            estimates.append(aligner.estimate())
        except ValueError as exc:  # this window only (a short one's latitude past the pole): NaN there
            estimates.append(None)
            refused = f"at {t:g} s: {exc}"
        start = end
    if estimates[-1] is None:
        raise ValueError(refused)
    out = _from_estimates(truth, estimates, times, latitude is not None)
    if refused:
        out["note"] = f"a shorter window was refused ({refused})"
    if latitude is None and estimates[-1].hemisphere_z is not None:
        out["hemisphere_z"] = float(estimates[-1].hemisphere_z)  # how surely the latitude's sign was decided
    return out, estimates


def _dcm_lat(estimates: list):
    """DCMs (m, 3, 3) and latitudes (m,) of estimates, NaN where a window was refused (None)."""
    dcm = np.stack([np.full((3, 3), np.nan) if e is None else e.dcm for e in estimates])
    return dcm, np.array([np.nan if e is None else e.latitude for e in estimates])


def _from_estimates(truth: _Truth, estimates: list, times, latitude_given: bool) -> dict:
    """Final and curve errors and sigmas (rad) of a sway method's estimates at the curve times."""
    dcm, lat = _dcm_lat(estimates)
    err = truth.errors_at(np.asarray(times), dcm, lat)
    sig = [_sigma_dict(None if e is None else e.sigma, latitude_given, e is None) for e in estimates]
    if latitude_given:
        err["latitude"] = np.full(len(times), np.nan)
    curve_sigma = {q: np.array([s[q] for s in sig]) for q in COMPARE_QUANTITIES}
    return {
        "error": {q: float(err[q][-1]) for q in COMPARE_QUANTITIES},
        "sigma": sig[-1],
        "curve_error": err,
        "curve_sigma": curve_sigma,
    }


def _kf(rec: ImuRecord, truth: _Truth, exp: Experiment, spec, times, i0_estimates, zupt_sigma, f_mean, w_mean):
    """``kf`` over the window from an ``i0`` start on its first :func:`kf_start_s` seconds (module docstring)."""
    t0 = kf_start_s(exp.duration, rec.dt_out)
    n0 = int(round(t0 / rec.dt_out))
    t_end = len(rec) * rec.dt_out
    errors = imu_errors(spec, t_end, f_mean, w_mean)
    start = align.i0_align(rec.dtheta[:n0], rec.dvel[:n0], rec.dt_out, exp.site.lat_rad, errors=errors)
    filt = align.kf_align(
        rec.dtheta,
        rec.dvel,
        rec.dt_out,
        exp.site.lat_rad,
        start.dcm_b0_i0,  # the attitude at the window's start
        errors=errors if errors is not None else DEFAULT_ERRORS,
        phi_sigma=DEFAULT_PHI_SIGMA,
        zupt_sigma=zupt_sigma,
    )
    h = filt.history
    t_hist, times = h.time, np.asarray(times, dtype=float)
    dcm = frames.dcm_from_euler(h.azimuth, h.pitch, h.roll)
    # the estimate at each curve time: i0's up to the start's stretch's end, then the filter's last update
    pick = np.searchsorted(t_hist, times + 1e-9 * rec.dt_out, side="right") - 1
    early = (pick < 0) | (times <= t0 + 1e-9 * rec.dt_out)
    est_dcm = np.where(early[:, None, None], _dcm_lat(i0_estimates)[0], dcm[np.maximum(pick, 0)])
    t_est = np.where(early, times, t_hist[np.maximum(pick, 0)])
    err = truth.errors_at(t_est, est_dcm, np.full(len(times), exp.site.lat_rad))
    err["latitude"] = np.full(len(times), np.nan)
    sig_h = {"azimuth": h.sigma_azimuth, "pitch": h.sigma_pitch, "roll": h.sigma_roll}
    curve_sigma = {"latitude": np.full(len(times), np.nan)}
    for q, s in sig_h.items():
        early_sig = np.array([_sigma_dict(None if e is None else e.sigma, True, e is None)[q] for e in i0_estimates])
        curve_sigma[q] = np.where(early, early_sig, s[np.maximum(pick, 0)])
    return {
        "error": {q: float(err[q][-1]) for q in COMPARE_QUANTITIES},
        "sigma": _sigma_dict(filt.sigma, True),
        "curve_error": err,
        "curve_sigma": curve_sigma,
        "kf_start_s": t0,
    }


def _smooth(rec: ImuRecord, truth: _Truth, spec, times, f_mean, w_mean) -> dict:
    """``smooth`` (no latitude prior: :mod:`ins_testbed.align.smoother`), streamed once and solved at every curve
    time on the window so far, as ``ins-testbed align --method smooth`` solves the whole window."""
    dt = rec.dt_out
    nolat = align.I0Aligner(dt, None)
    blocks = KfBlocks(dt, max(1, int(round(1.0 / dt))))
    store = BlockStore(blocks.k)
    ends = np.round(np.asarray(times) / dt).astype(int)
    start, estimates = 0, []
    for t, end in zip(times, ends):
        nolat.update(rec.dtheta[start:end], rec.dvel[start:end], steps=lambda st: store.append(blocks.feed(st)))
        errors = imu_errors(spec, float(t), f_mean, w_mean)
        nolat.errors = errors
        try:
            # the ideal IMU: a near noise-free model (the smoother's weights need a scale)
            weights = errors if errors is not None else align.ImuErrors(arw=[1e-9] * 3, vrw=[1e-9] * 3)
            estimates.append(smooth_estimate(nolat, nolat.estimate(), store.blocks(), errors, weights)[0])
        except ValueError:  # a window too short for it
            estimates.append(None)
        start = end
    if estimates[-1] is None:
        raise ValueError("smooth refused the window")
    return _from_estimates(truth, estimates, [e.duration if e else t for e, t in zip(estimates, times)], False)


def bound_record(rec: ImuRecord, exp: Experiment, spec, times) -> dict:
    """The limit of a still-base alignment on this run (:func:`ins_testbed.align.bound.alignment_bound`, ``total``:
    the white noise's Cramer-Rao bound and the floor of the constant errors together) at each curve time.

    For the run's latitude, the chassis attitude at the window's end and the IMU's error spec over each window
    (the biases averaged over it, the scale-factor and misalignment errors at the mean readings, taken on the
    chassis axes: the IMU's for the default mount); the ideal IMU's is 0, a pole's NaN.  The bound with the
    latitude estimated (the attitude's is the same, to a part in a million, when the latitude is given).

    Returns
    -------
    dict
        ``{"final": {quantity: rad}, "curve": {quantity: (m,) rad}}`` over :data:`COMPARE_QUANTITIES`.
    """
    dcm = frames.quat_to_dcm(rec.q_nb[-1])
    f_mean, w_mean = rec.specific_force.mean(axis=0), rec.rate.mean(axis=0)
    curve = {q: np.zeros(len(times)) for q in COMPARE_QUANTITIES}
    for j, t in enumerate(np.asarray(times, dtype=float)):
        errors = imu_errors(spec, float(t), f_mean, w_mean)
        if errors is None:
            continue
        try:
            total = alignment_bound(exp.site.lat_rad, errors, float(t), dcm).total
        except ValueError:  # at a pole: no azimuth, no bound (NaN)
            total = dict.fromkeys(COMPARE_QUANTITIES, math.nan)
        for q in COMPARE_QUANTITIES:
            curve[q][j] = total[q]
    return {"final": {q: float(c[-1]) for q, c in curve.items()}, "curve": curve}


def compare_record(rec: ImuRecord, exp: Experiment, spec=None, times=None, zupt_sigma=None) -> dict:
    """Every method of :data:`METHODS` on one record (see the module docstring).

    Parameters
    ----------
    rec : ImuRecord
        The alignment window (after settling), with its truth.
    exp : Experiment
        The experiment that made it (site, mount, duration).
    spec : ImuSpec or None
        The IMU's error spec (None: ideal), for the predicted 1-sigmas and the filter's model.
    times : array_like, optional
        Averaging times of the curves, s (default :func:`curve_times`); the last should be the window.
    zupt_sigma : float or None
        ``kf``'s 1-sigma of the IMU's velocity about zero, m/s (None: the sway's lever-arm speed from the
        window's body rate, :func:`ins_testbed.align.zupt.record_zupt_sigma`).

    Returns
    -------
    dict
        ``{method: {"error", "sigma": {quantity: rad}, "curve_error", "curve_sigma": {quantity: (m,) rad}}}``;
        a method that refused the data also has ``"note"``, ``kf`` has ``"kf_start_s"`` and ``i0-nolat``
        (with an error spec) ``"hemisphere_z"`` (:class:`ins_testbed.align.InertialAlignment`).
    """
    times = curve_times(exp.duration) if times is None else np.asarray(times, dtype=float)
    truth = _Truth(rec, exp)
    f_mean, w_mean = rec.specific_force.mean(axis=0), rec.rate.mean(axis=0)
    out = {}
    try:
        out["coarse"] = _coarse(rec, exp, spec, times)
    except ValueError as exc:
        out["coarse"] = _nan_result(str(exc), times)
    i0_est, nolat_est = None, None
    for name, lat in (("i0", exp.site.lat_rad), ("i0-nolat", None)):
        try:
            out[name], est = _i0(rec, truth, spec, times, lat, f_mean, w_mean)
            i0_est, nolat_est = (est, nolat_est) if name == "i0" else (i0_est, est)
        except ValueError as exc:
            out[name] = _nan_result(str(exc), times)
    try:
        if i0_est is None:
            raise ValueError("kf starts from i0, which refused the data")
        zupt = record_zupt_sigma(rec.rate) if zupt_sigma is None else zupt_sigma
        out["kf"] = _kf(rec, truth, exp, spec, times, i0_est, zupt, f_mean, w_mean)
    except ValueError as exc:
        out["kf"] = _nan_result(str(exc), times)
    try:
        out["smooth"] = _smooth(rec, truth, spec, times, f_mean, w_mean)
    except ValueError as exc:
        out["smooth"] = _nan_result(str(exc), times)
    if nolat_est is not None:
        ends, errors = np.round(times / rec.dt_out).astype(int), imu_errors(spec, float(times[-1]))
        tilt = tilt_why_prefixes(rec.specific_force, ends, rec.dt_out, errors)  # the accelerometers' net tilt
        sway = [_sway_note(e, out["coarse"]["curve_sigma"], j, tilt[j]) for j, e in enumerate(nolat_est)]
        _withhold(out["coarse"], sway, ("latitude", "azimuth"))
        _withhold(out["i0-nolat"], [_hemisphere_note(e) for e in nolat_est], ("latitude", "azimuth"))
    return out


def _sway_note(nl, coarse_sigma: dict, j: int, tilt: str | None):
    """Why ``coarse``'s 1-sigma at curve time ``j`` is not valid (``auto``'s still test, rule 2, finds the window
    swaying), or None; ``nl`` is i0-nolat's estimate on that window (None: refused), ``tilt`` why the
    accelerometers' net tilt over it says it is not still (or None)."""
    if nl is None or nl.sigma is None or not np.isfinite(coarse_sigma["azimuth"][j]):
        return None
    e_sway, limit = still_test(nl, coarse_sigma["azimuth"][j], nl.sigma["latitude"])
    if e_sway <= limit:
        return None if tilt is None else f"window not still ({tilt}): the still-base 1-sigma does not hold"
    why = f"static azimuth bias of the net rotation {e_sway / ARCSEC:.0f} > {limit / ARCSEC:.0f} arcsec"
    return f"window not still ({why}): the still-base 1-sigma does not hold"


def _hemisphere_note(nl):
    """Why ``i0-nolat``'s latitude and azimuth 1-sigma do not hold (its hemisphere uncertain), or None."""
    if nl is None or nl.hemisphere_z is None or nl.hemisphere_z >= HEMISPHERE_Z_MIN:
        return None
    return f"hemisphere uncertain (z = {nl.hemisphere_z:.2f} < {HEMISPHERE_Z_MIN:g}): the 1-sigma is that of |lat|"


def _withhold(result: dict, notes: list, quantities=COMPARE_QUANTITIES) -> None:
    """NaN ``result``'s 1-sigma of ``quantities`` at the curve times with a note, kept in ``curve_sigma_note``."""
    if not any(notes):
        return
    bad = np.array([n is not None for n in notes])
    for q in quantities:
        result["curve_sigma"][q] = np.where(bad, np.nan, np.asarray(result["curve_sigma"][q], dtype=float))
        if bad[-1]:
            result["sigma"][q] = math.nan
    result["curve_sigma_note"] = notes
    if bad[-1]:
        result["sigma_note"] = notes[-1]
