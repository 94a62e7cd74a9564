"""The sway methods' running estimates over an alignment window, as a recording shows them converging.

``i0`` and ``i0-nolat`` are estimated at :data:`SWAY_POINTS` window ends, each on the data up to it, by
the same :class:`ins_testbed.align.WindowAligner` that ``align --method i0`` (``i0-nolat``) runs on the
whole window, with the error spec of that growing window and its static alignment (the hemisphere test's
formula (4)) as ``align`` forms them: the last point is the reported estimate.  ``kf`` is one run over the
window, started as ``--method kf`` starts it, its history giving every update.  Angles in rad; the attitude
is the IMU frame's (IMU-to-ENU DCMs); sample counts from the window's start.

:class:`RunningEstimates` takes the window chunk by chunk as it is simulated and keeps no sample: the
aligners' own stores (i0's loci epochs, kf's 13 numbers a second), running sums of the specific force
and rate, and the truth (sim time and chassis attitude) at the window ends the tracks use, so that a
recording's memory does not grow with the record.  :func:`running_estimates` is the same on a whole
record.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ins_testbed.align import WindowAligner, coarse_align
from ins_testbed.align.methods import KF_UPDATE_S
from ins_testbed.envs.testbed.error_spec import imu_errors
from ins_testbed.envs.testbed.sim import ImuRecord
from ins_testbed.models import frames

#: The sway methods whose running estimates a recording holds (the "methods" tab shows them).
SWAY_METHODS = ("i0", "i0-nolat", "kf")
#: Window ends at which i0 and i0-nolat are estimated in a recording (each a fit over the epochs so far).
SWAY_POINTS = 30


@dataclass
class Track:
    """One method's running estimates: at window ends ``ends`` (samples, (m,) int), the IMU-to-ENU DCMs
    ``dcm_ns`` (m, 3, 3), latitudes ``latitude`` (m,) rad and 1-sigmas ``sigma`` (dict of (m,) rad keyed
    latitude, azimuth, roll, pitch; None without an error spec); with the truth at each end where the
    window's samples carried it (:class:`RunningEstimates`): ``t`` (m,) sim time of the end's last sample,
    s, and ``q_nb`` (m, 4) the true chassis attitude there (quaternion w, x, y, z, chassis to ENU)."""

    ends: np.ndarray
    dcm_ns: np.ndarray
    latitude: np.ndarray
    sigma: dict | None
    t: np.ndarray | None = None
    q_nb: np.ndarray | None = None


class RunningEstimates:
    """The sway methods' running estimates on a window fed chunk by chunk (:meth:`add`), in bounded memory.

    Parameters
    ----------
    spec : ImuSpec or None
        The IMU spec: the error model of each growing window (:func:`imu_errors`; None: ideal).
    dt : float
        Output interval, s.
    samples : int
        The window's length in samples, known beforehand as ``align`` knows it: it places the
        ``n_points`` window ends of i0 and i0-nolat and spaces their loci epochs.
    n_points : int
        Window ends of i0 and i0-nolat (default :data:`SWAY_POINTS`).
    epoch_samples : int, optional
        The window's length that spaces the aligners' loci epochs, if not ``samples``.

    What it keeps: three :class:`ins_testbed.align.WindowAligner` (i0, i0-nolat, kf; their stores, at
    most 104 bytes a second of window for kf), the running sums of specific force and rate (added one
    sample after the other, as ``numpy.cumsum`` of the whole window adds them), the i0 fits at the window
    ends passed, and the sim time and true attitude at those ends and at every kf update (40 bytes a
    second).  Samples beyond ``samples`` are ignored.  :meth:`tracks` then runs kf over the window with its
    every update kept for its track (0.5 kB an update, :class:`ins_testbed.align.fine_results.KalmanUpdates`:
    2 MB for an hour).
    """

    def __init__(self, spec, dt: float, samples: int, n_points: int = SWAY_POINTS, epoch_samples: int | None = None):
        self.spec, self.dt, self.samples = spec, float(dt), int(samples)
        if self.samples < 1:
            raise ValueError(f"a window of {samples!r} samples has no running estimates (at least 1)")
        self.ends = np.unique(np.linspace(0, self.samples, int(n_points) + 1).round().astype(int)[1:])
        spaced = self.samples if epoch_samples is None else int(epoch_samples)
        self._aligners = {m: WindowAligner(m, self.dt, None, samples=spaced) for m in ("i0", "i0-nolat")}
        self._kf = WindowAligner("kf", self.dt, None, samples=spaced)
        self._kf_k = max(1, int(round(KF_UPDATE_S / self.dt)))  # samples per kf update, as the filter rounds
        self._rows: dict = {m: [] for m in self._aligners}
        self._f_sum = self._w_sum = None  # running sums after the last sample fed, (3,)
        self._n = 0
        self._marks = _Marks()  # counts, t and q_nb of the samples whose truth is kept
        self._last = None  # (count, t, q_nb) of the last sample

    @property
    def n(self) -> int:
        """Window samples fed so far (at most ``samples``)."""
        return self._n

    def add(self, chunk: ImuRecord) -> None:
        """Feed the window's next samples (an :class:`ImuRecord`, in time order)."""
        k = min(len(chunk), self.samples - self._n)
        if k <= 0:
            return
        part = chunk if k == len(chunk) else chunk.slice(slice(0, k))
        first = self._n
        counts = first + np.arange(1, k + 1)
        f_cum = _running(self._f_sum, part.specific_force)
        w_cum = _running(self._w_sum, part.rate)
        self._f_sum, self._w_sum = f_cum[-1], w_cum[-1]
        self._kf.update(part.dtheta, part.dvel)
        prev = 0
        for e in self.ends[(self.ends > first) & (self.ends <= first + k)]:  # one fit per plotted point
            j = int(e - first)
            errors, coarse = _window_at(self.spec, int(e), self.dt, f_cum[j - 1] / e, w_cum[j - 1] / e)
            for m, aligner in self._aligners.items():
                aligner.update(part.dtheta[prev:j], part.dvel[prev:j])
                if coarse is None:
                    continue
                aligner.set_errors(errors)
                try:
                    r = aligner.estimate(coarse)
                except ValueError:  # refused at this window end (see running_estimates)
                    continue
                self._rows[m].append((int(e), r.estimate.dcm, r.estimate.latitude, r.sigma))
            prev = j
        if prev < k:
            for aligner in self._aligners.values():
                aligner.update(part.dtheta[prev:], part.dvel[prev:])
        keep = np.flatnonzero((counts % self._kf_k == 0) | np.isin(counts, self.ends))
        if keep.size:
            self._marks.append(counts[keep], part.t[keep], part.q_nb[keep])
        self._last = (int(counts[-1]), float(part.t[-1]), part.q_nb[-1].copy())
        self._n += k

    def tracks(self) -> dict:
        """``{method: Track}`` on the window fed so far, with the truth at each end (a method left out where it
        gives none, as :func:`running_estimates` says)."""
        out = {}
        if self._n == 0:
            return out
        counts, t, q = self._truth()
        for m, kept in self._rows.items():
            if kept:
                out[m] = _with_truth(_track(kept), counts, t, q)
        kf = self._kf_track()
        if kf is not None:
            out["kf"] = _with_truth(kf, counts, t, q)
        return out

    def _truth(self) -> tuple:
        """Counts, sim times (s) and true attitudes of the samples whose truth is kept, in order."""
        kept = self._marks.arrays()
        counts, t = (np.append(kept[i], self._last[i]) for i in range(2))
        q = np.concatenate([kept[2], self._last[2][None]])
        order = np.unique(counts, return_index=True)[1]
        return counts[order], t[order], q[order]

    def _kf_track(self) -> Track | None:
        """kf's history over the window fed (None where its start, the window's i0-nolat, is refused)."""
        n = self._n
        errors, coarse = _window_at(self.spec, n, self.dt, self._f_sum / n, self._w_sum / n)
        if coarse is None:
            return None
        try:
            self._kf.set_errors(errors)
            ran = self._kf.estimate(coarse)
        except ValueError:  # its start (the window's i0-nolat) refused
            return None
        return _kf_history(ran, self.dt)


class _Marks:
    """The sample counts, sim times (s) and true attitudes (w, x, y, z) kept by :class:`RunningEstimates`,
    packed in arrays that double as they fill (56 bytes a mark, where a tuple of three arrays a chunk took
    some 400 bytes for a chunk's one or two marks)."""

    def __init__(self):
        self._n = 0
        self._a = (np.empty(0, np.int64), np.empty(0), np.empty((0, 4)))

    def append(self, counts: np.ndarray, t: np.ndarray, q_nb: np.ndarray) -> None:
        """Keep marks: sample counts (k,), sim times (k,) s, quaternions (k, 4) (copied)."""
        n, k = self._n, len(counts)
        if n + k > len(self._a[0]):
            cap = max(2 * len(self._a[0]), n + k, 256)
            self._a = tuple(np.concatenate([a[:n], np.empty((cap - n, *a.shape[1:]), a.dtype)]) for a in self._a)
        for a, v in zip(self._a, (counts, t, q_nb)):
            a[n : n + k] = v
        self._n = n + k

    def arrays(self) -> tuple:
        """The marks kept, in order: counts (m,), sim times (m,) s, quaternions (m, 4)."""
        return tuple(a[: self._n] for a in self._a)


def _running(total, rows: np.ndarray) -> np.ndarray:
    """The running sums after each row of ``rows`` (k, 3), starting from ``total`` (3,) or zero: the same
    additions in the same order as ``numpy.cumsum`` over the whole window."""
    if total is None:
        return np.cumsum(rows, axis=0)
    return np.add.accumulate(np.concatenate([total[None], rows]), axis=0)[1:]


def _with_truth(track: Track, counts, t, q) -> Track:
    """``track`` with the sim time and true attitude at each of its ends (kept by :class:`RunningEstimates`)."""
    i = np.searchsorted(counts, track.ends)
    if np.any(i >= len(counts)) or np.any(counts[np.minimum(i, len(counts) - 1)] != track.ends):
        raise RuntimeError("a running estimate ends at a sample whose truth was not kept")
    track.t, track.q_nb = t[i], q[i]
    return track


def running_estimates(rec: ImuRecord, spec, samples: int | None = None, n_points: int = SWAY_POINTS) -> dict:
    """The running estimates of every sway method on a window's record: ``{method: Track}`` (a method
    left out where it gives none).

    A window end whose data a method refuses (fewer than three loci epochs; a short disturbed window
    whose cone fit runs to the pole, where no azimuth is defined) is left out, and kf when its start is
    refused: the recording shows what the methods give.  ``samples`` is the window's length as
    ``align`` knows it beforehand (its loci epoch spacing), default the record's; the ends are placed on
    the record's own length.  The same as :class:`RunningEstimates` fed the record.
    """
    if len(rec) == 0:
        return {}
    run = RunningEstimates(spec, rec.dt_out, len(rec), n_points, epoch_samples=samples)
    run.add(rec)
    return run.tracks()


def _window_at(spec, e: int, dt: float, f_mean, w_mean):
    """The error spec and static alignment of the window's first ``e`` samples, as ``align`` forms them for
    a whole window (None for the alignment where its geometry is unusable)."""
    t_avg = e * dt
    errors = imu_errors(spec, t_avg, f_mean, w_mean)
    try:
        return errors, coarse_align(f_mean, w_mean, errors=errors, averaging_time=t_avg)
    except ValueError:
        return errors, None


def _track(rows: list) -> Track:
    """A :class:`Track` from (end, dcm, latitude, sigma) rows."""
    sigmas = [r[3] for r in rows]
    sigma = None
    if all(s is not None for s in sigmas):
        sigma = {q: np.array([s[q] for s in sigmas]) for q in ("latitude", "azimuth", "roll", "pitch")}
    return Track(np.array([r[0] for r in rows]), np.array([r[1] for r in rows]), np.array([r[2] for r in rows]), sigma)


def _kf_history(ran, dt: float) -> Track:
    """kf's every update as a :class:`Track` (the window ends of its updates)."""
    h = ran.estimate.history
    ends = np.round(h.time / dt).astype(int)
    dcm = frames.dcm_from_euler(h.azimuth, h.pitch, h.roll)
    sigma = None
    if ran.sigma is not None:
        lat_sigma = np.full(len(ends), ran.sigma["latitude"])
        sigma = {"latitude": lat_sigma, "azimuth": h.sigma_azimuth, "roll": h.sigma_roll, "pitch": h.sigma_pitch}
    return Track(ends, dcm, np.full(len(ends), ran.estimate.latitude), sigma)
