"""The running sums of an alignment window: what the alignment needs of its samples, kept chunk by chunk.

Sums of specific force (m/s^2) and rate (rad/s), IMU frame, and of the true chassis-to-ENU DCM over the
samples the window's detector accepts, bit-identical to numpy's sums on the whole record; counts of
samples, saturated samples and truly still ones; for a sway method the increments fed to its
:class:`ins_testbed.align.WindowAligner` and the true attitude (quaternion w, x, y, z) at the last whole
second and the last sample (the epochs of the sway methods' estimates).  Nothing kept grows with the
window's samples but the aligner's own store (at most 104 bytes a second of window, for kf).
"""

from __future__ import annotations

import numpy as np

from ins_testbed import align
from ins_testbed.align.methods import WindowAligner
from ins_testbed.envs.testbed.detector_setup import detector_name, detector_setup
from ins_testbed.envs.testbed.imu_record import ImuRecord
from ins_testbed.models import frames


def _running_sum(total, rows: np.ndarray):
    """``total`` plus the rows of ``rows`` (axis 0), added one after the other: the same additions in
    the same order as numpy's own sum of all the rows at once, so chunked sums are bit-identical."""
    if total is None:
        return rows.sum(axis=0)
    return np.add.reduce(np.concatenate([total[None], rows]), axis=0)


class WindowAccumulator:
    """What the alignment needs of its window, kept as running sums chunk by chunk (bounded memory).

    Feed the window's chunks in time order with :meth:`add`; the samples ``window`` accepts
    (``all``, ``auto`` or a detector name, the detector run in streaming form: bit-identical to
    :func:`ins_testbed.envs.testbed.detector_setup.run_detector` on the whole record) add to the sums of
    specific force, rate and true chassis DCM, counted with their saturated samples; the stillness
    truth is counted over every sample.  The sums are those numpy forms on the whole record, to the
    last bit.  On a contiguous window every increment also goes to an :class:`ins_testbed.align.WindowAligner`
    (without kf's history of every update; ``coarse``'s runs ``auto``'s still test on them, which says whether
    its 1-sigma holds), and for a method other than ``coarse`` the true chassis attitude is kept at the last
    whole second and at the last sample (the epochs of the sway methods' estimates: kf's last 1 s update, the
    window's end).
    """

    def __init__(self, window: str, spec=None, dt_out: float | None = None, method: str = "coarse", samples=None):
        self._aligner_args = (method, window == "all", samples)
        self.aligner = None if dt_out is None else self._new_aligner(dt_out)
        self._truth_mark = self._truth_last = None  # truth at the last whole second and the last sample
        self.method = window
        self._detector = None
        if window != "all":
            name = detector_name(window)
            w, sigma_a, sigma_w, gamma = detector_setup(name, spec, dt_out)
            self._detector = align.StillnessDetector(name, w, sigma_a, sigma_w, gamma)
        self.f_sum = self.w_sum = self.dcm_sum = None
        self.n_seen = self.n = self.saturated = self.still = 0
        self.has_truth_still = True
        self.dt_out = dt_out

    def _new_aligner(self, dt_out: float) -> WindowAligner:
        method, contiguous, samples = self._aligner_args
        self._truth_k = max(1, int(round(1.0 / dt_out)))
        return WindowAligner(method, dt_out, contiguous=contiguous, samples=samples, kf_history=False)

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
        self.aligner.update(chunk.dtheta, chunk.dvel)  # coarse's too, on a contiguous window: its still test
        if self.aligner.method != "coarse":
            first = self.n_seen - len(chunk)  # samples before this chunk
            marks = np.flatnonzero((first + np.arange(len(chunk)) + 1) % self._truth_k == 0)
            if marks.size:
                self._truth_mark = chunk.q_nb[marks[-1]].copy()
            self._truth_last = chunk.q_nb[-1].copy()
        if keep.any():
            self.f_sum = _running_sum(self.f_sum, f[keep])
            self.w_sum = _running_sum(self.w_sum, w[keep])
            self.dcm_sum = _running_sum(self.dcm_sum, frames.quat_to_dcm(chunk.q_nb[keep]))

    def truth_at(self, epoch_s: float) -> np.ndarray:
        """True chassis attitude (quaternion w, x, y, z) at ``epoch_s`` s from the window's start: the end of
        the last sample, or of the last whole second."""
        idx = int(round(epoch_s / self.dt_out))
        if idx == self.n_seen:
            return self._truth_last
        if idx == 0 or idx != self.n_seen // self._truth_k * self._truth_k:
            raise ValueError(
                f"no truth kept at {epoch_s:g} s into the window (kept at its end and at its last whole second)"
            )
        return self._truth_mark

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
