"""Which alignment method runs on a window, and why: ``coarse``, ``i0``, ``i0-nolat``, ``kf``, ``smooth`` or ``auto``.

The methods themselves are :func:`align.coarse_align` (static: mean f and w), :class:`align.I0Aligner`
(inertial frame, with or without a latitude prior), :class:`align.KfAligner` (Kalman fine alignment) and
:mod:`align.smoother` (the window smoothed at once, latitude estimated: short windows);
this module runs the one asked for on a window fed chunk by chunk (:class:`WindowAligner`), for a
simulation and a recorded log alike, and reports what ran with its predicted 1-sigma.

Nothing here has a latitude prior (the testbed's point is autonomy): ``i0`` and ``kf`` take the latitude
that ``i0-nolat`` finds on the same window (with formula (4)'s sign where i0-nolat's hemisphere test is weak
and the two disagree: rule 3), and say so.

The rule of ``auto`` (the most accurate method that suits the window)
---------------------------------------------------------------------
1. A window of scattered samples (a stillness detector's, ``--window shoe`` ...): ``coarse``, the only
   method that averages samples that are not contiguous (the others integrate every increment).
2. A still window: ``coarse``.  ``i0-nolat`` runs first; the body's net rotation over the window relative
   to the Earth, ``dtheta = vee(C_b^n(T) C_b^n(0)^T)``, follows from its solution (gyro-integrated: no sway
   is averaged into it).  It biases the static method's mean rate by ``dtheta / T``, so its azimuth by
   ``e_sway = |dtheta_EN| / (T Omega cos lat)``.  On a still base ``e_sway`` is noise: the gyro's random
   walk (about the static method's own azimuth 1-sigma) and, since i0-nolat's polar axis turns the Earth
   rate out of the gyro's rotation, its latitude error over ``cos lat`` (an axis error ``d lat`` leaves
   ``Omega T d lat`` of rotation about east).  If ``e_sway`` is within :data:`STILL_SIGMAS` times
   ``hypot(sigma_azimuth(coarse), sigma_lat(i0-nolat) / cos lat)`` (or under :data:`STILL_FLOOR_RAD` when
   both are 0), and, with an error spec, the accelerometers' net tilt between the window's first and last
   second is within :data:`STILL_SIGMAS` of its noise (:func:`align.still_test.tilt_test`: the shifts that nearly
   return the body, hidden by i0-nolat's polar axis), the base is still.  Without an error spec (a log) the two
   sigmas come from white noise measured on the data (:meth:`WindowAligner.measured_errors`: the
   sample-to-sample spread of rate and specific force, which sway at 0.5-2 Hz barely has); they steer
   the rule only and are not reported (biases unknown), and there the static method is the better one: exact for an
   ideal IMU (``i0-nolat`` errs 1e-5 arcsec in latitude over 60 s, ``coarse`` 1e-9), at the white-noise
   bound in azimuth (``i0`` 1.2 times it) and in latitude ``N / (Omega sqrt(T))`` against i0-nolat's
   ``N / (Omega |sin lat| sqrt(T))`` (the align module docstrings).  On a still navigation-grade base
   ``e_sway`` is the gyro's own random walk, about its 1-sigma (2.1 times in the testbed's 60 s calm run);
   on the ``rocking`` and ``settling`` presets it is 600 to 2000 times it.
3. A swaying window: ``i0-nolat``'s attitude and latitude (README table: on the synthetic rocking base
   ``coarse`` errs -14 deg in azimuth and -2.8 deg in latitude with an ideal IMU, ``i0-nolat`` 0.1 arcsec).
   The latitude's sign lives in the ``t^3`` term of the loci alone; where the hemisphere test is weak
   (``hemisphere_z`` under :data:`HEMISPHERE_Z_MIN`, or no error spec to give it: no wrong hemisphere was
   seen at z >= 2.3 in the align tests' Monte Carlo, a third of runs at z < 1; on 60 s navigation-grade
   windows z is 0.1-0.3) the sign is taken from formula (4), which the sway leaves alone (its mean vertical
   rate is ``Omega sin lat``; a tilt turns the body about horizontal axes), and ``|lat|`` from
   ``i0-nolat``: then ``i0`` runs at that latitude (a wrong hemisphere costs about 680 arcsec of azimuth
   at 50 deg; a latitude error of 1 deg, 5 arcsec).
4. Then ``kf`` is tried from that attitude at the window's start, with that latitude: the filter's weak
   default start sigma (0.1, 0.1, 1 deg), so that the window's data, which gave the start, is not counted
   twice (a 1/4000 share at most), and a zero-velocity sigma that is the lever-arm speed of the sway,
   ``max(1 mm/s, 0.28 m x rms body rate about its mean / sqrt(2))`` per axis (:mod:`align.zupt`).
   ``kf`` wins when it predicts a smaller azimuth 1-sigma (both 1-sigmas are checked against Monte Carlo:
   the table of honest sigmas in docs/results/methods.md); under strong sway the wide zero-velocity sigma
   makes it the weaker one.  It is not tried without an
   error spec (nothing to compare) or on a window under :data:`MIN_KF_S`.  Its start is known only at the
   window's end, so the filter runs then, on what it needs of each of its 1 s blocks of increments: 13
   numbers that depend on neither the start nor the latitude (:mod:`align.fine_blocks`), kept as the
   increments arrive (104 bytes a second of window: 3 MB for 8 h, against 9.6 kB a second of increments at
   200 Hz), which give the numbers of the filter fed the increments, bit for bit.

``i0`` with the latitude of ``i0-nolat`` solves the same least squares with that latitude fixed and gives
the same attitude.  The attitude of ``coarse`` is the mean over the window; that of the others is at the
window's end (:attr:`MethodResult.epoch`).
"""

from __future__ import annotations

import math

import numpy as np

from ins_testbed.align.coarse import Alignment, coarse_align
from ins_testbed.align.errors import ImuErrors
from ins_testbed.align.fine import DEFAULT_PHI_SIGMA, KfAligner
from ins_testbed.align.fine_blocks import BlockStore, KfBlocks
from ins_testbed.align.inertial import I0Aligner, LatitudeSaturated
from ins_testbed.align.method_result import (
    HEMISPHERE_Z_MIN,
    KfStart,
    MethodResult,
    arcsec,
    coarse_result,
    hemisphere_note,
    sway_method_result,
)
from ins_testbed.align.smoother import smooth_result
from ins_testbed.align.still_test import STILL_FLOOR_RAD as STILL_FLOOR_RAD  # its home is align.still_test
from ins_testbed.align.still_test import STILL_SIGMAS as STILL_SIGMAS
from ins_testbed.align.still_test import TiltEnds, still_test
from ins_testbed.align.strapdown import check_dt, check_increments
from ins_testbed.align.sway_result import check_method_latitude
from ins_testbed.align.zupt import rate_rms, sway_zupt_sigma

METHODS = ("auto", "coarse", "i0", "i0-nolat", "kf", "smooth")
#: The methods that integrate every increment: they need the window's samples contiguous.
SWAY_METHODS = ("i0", "i0-nolat", "kf", "smooth")
#: Most loci epochs i0 keeps for a window of known length: one a second up to an hour, sparser beyond, so
#: that a long window's memory is bounded (the loci are smooth: 48 h at 48 s spacing loses nothing visible).
MAX_I0_EPOCHS = 3600
#: Shortest window on which ``auto`` tries kf, s (30 updates of 1 s: the filter has converged).
MIN_KF_S = 30.0
#: Interval between kf's measurement updates on a window, s (:class:`align.KfAligner`'s ``update_s``).
KF_UPDATE_S = 1.0


def check_method(method) -> str:
    """``method`` if it is one of :data:`METHODS`, else a one-line ``ValueError``."""
    if method not in METHODS:
        raise ValueError(f"alignment method {method!r} is not one of {', '.join(METHODS)}")
    return method


def check_window_fits(method: str, contiguous: bool) -> None:
    """Refuse, before any data, a method the window cannot take: a sway method on scattered samples (no method
    limits the window's length)."""
    check_method(method)
    if not contiguous and method in SWAY_METHODS:
        raise ValueError(
            f"method {method!r} integrates every increment of the window, and a stillness detector's window "
            "keeps scattered samples: use --window all, or --method coarse or auto"
        )


class WindowAligner:
    """Run ``method`` on a window fed chunk by chunk (:meth:`update`), keeping no increment.

    It keeps running sums, i0-nolat's loci epochs (:class:`align.I0Aligner`: at most :data:`MAX_I0_EPOCHS`
    for a window of known length) and, for ``kf`` and ``auto``, the 13 numbers of each 1 s block that the
    filter needs (:class:`align.fine_blocks.BlockStore`, 104 bytes a second of window, whatever its sample
    rate): the filter runs at the window's end, from the start that the whole window gives.

    Parameters
    ----------
    method : str
        One of :data:`METHODS` (rule of ``auto`` in the module docstring).
    dt : float
        Sample interval, s.
    errors : ImuErrors, optional
        Error spec of the IMU, for the predicted 1-sigma, the hemisphere test and kf's noise model.
    contiguous : bool
        Whether the window's samples follow one another (False for a stillness detector's window).
    samples : int, optional
        The window's length in samples if known, to space i0's loci epochs so that there are at most
        :data:`MAX_I0_EPOCHS` (1 s apart up to an hour).
    kf_history : bool
        Whether kf's result holds its every update (:attr:`align.KalmanAlignment.history`, about 0.5 kB an
        update, formed at the window's end) or its last one only.
    latitude : float, optional
        A latitude prior, rad (a user's ``--lat``, a log's header): ``i0``, ``kf`` and ``auto``'s sway
        branch then run at it instead of i0-nolat's latitude; ``i0-nolat`` still estimates its own.
    latitude_source : str
        Where the prior came from, for :attr:`MethodResult.latitude_source`.
    """

    def __init__(
        self,
        method,
        dt,
        errors=None,
        *,
        contiguous=True,
        samples=None,
        kf_history=True,
        latitude=None,
        latitude_source="given",
    ):
        check_window_fits(method, contiguous)
        self.method, self.dt, self.errors = method, check_dt(dt), errors
        self.latitude = None if latitude is None else check_method_latitude(latitude)
        self.latitude_source = str(latitude_source)
        sway = contiguous and method != "coarse"
        epoch_s = max(1.0, samples * self.dt / MAX_I0_EPOCHS) if samples else 1.0
        # coarse too keeps i0-nolat on a contiguous window: its still test says whether its 1-sigma holds
        self._nolat = I0Aligner(self.dt, None, errors=errors, epoch_s=epoch_s) if contiguous else None
        self._tilt = TiltEnds(self.dt) if contiguous else None  # the accelerometers' net tilt: rule 2
        self.kf_history = bool(kf_history)
        kf = sway and method in ("kf", "auto", "smooth")  # smooth reads the blocks' attitudes and velocities
        k = max(1, int(round(KF_UPDATE_S / self.dt)))  # samples per kf update, as KfAligner rounds them
        self._kf_blocks = KfBlocks(self.dt, k) if kf else None
        self._kf_store = BlockStore(k) if kf else None
        self._n, self._w_sum, self._w2_sum = 0, np.zeros(3), 0.0
        self._dw2_sum, self._df2_sum, self._last = 0.0, 0.0, None

    @property
    def n_samples(self) -> int:
        return self._n

    def set_errors(self, errors) -> None:
        """Give the IMU error spec once the window is known (its averaging time and mean readings set it)."""
        self.errors = errors
        if self._nolat is not None:
            self._nolat.errors = errors

    def update(self, dtheta_b, dvel_b) -> None:
        """Feed the window's next increments: delta angles (m, 3), rad, and delta velocities (m, 3), m/s."""
        if self._nolat is None:
            return
        th, dv = check_increments(dtheta_b, dvel_b, allow_empty=True)
        self._tilt.update(dv / self.dt)
        # kf's blocks from i0-nolat's strapdown solution: one integration of the increments for both
        self._nolat.update(th, dv, steps=None if self._kf_store is None else self._kf_feed)
        self._n += th.shape[0]
        w = th / self.dt
        self._w_sum = self._w_sum + w.sum(axis=0)
        self._w2_sum += float(np.square(w).sum())
        if w.shape[0]:
            x = np.concatenate([w, dv / self.dt], axis=1)
            prev = x[:1] if self._last is None else self._last[None]
            d2 = np.square(np.diff(np.concatenate([prev, x]), axis=0)).sum(axis=0)
            self._dw2_sum += float(d2[:3].sum())
            self._df2_sum += float(d2[3:].sum())
            self._last = x[-1].copy()

    def _kf_feed(self, steps) -> None:
        """Keep the kf blocks that the strapdown solution ``steps`` of the window's next samples completes."""
        self._kf_store.append(self._kf_blocks.feed(steps))

    @property
    def kf_store(self) -> BlockStore | None:
        """What kf keeps of the window so far (None for a method without kf)."""
        return self._kf_store

    def sway_rate_rms(self) -> float:
        """RMS of the body rate about its window mean, rad/s (sway, plus the gyro noise)."""
        return rate_rms(self._n, self._w_sum, self._w2_sum)

    def measured_errors(self) -> ImuErrors:
        """White noise measured on the window: per-axis sigmas of rate and specific force from their
        sample-to-sample spread (``sigma^2 = mean |x_k - x_(k-1)|^2 / 6`` over three axes), as ARW and VRW
        (``sigma sqrt(dt)``); no biases.  What ``auto`` uses without an error spec."""
        k = 6.0 * max(self._n - 1, 1)
        root = math.sqrt(self.dt)
        return ImuErrors(arw=math.sqrt(self._dw2_sum / k) * root, vrw=math.sqrt(self._df2_sum / k) * root)

    def estimate(self, coarse: Alignment) -> MethodResult:
        """The result of the method on the window fed; ``coarse`` is the static alignment of the same window
        (run by the caller on its means: it is the answer of ``coarse`` and the fallback of ``auto``)."""
        if self.method == "coarse":
            return self._coarse(coarse)
        if self._nolat is None:
            why = "the window's samples are scattered (a stillness detector's): the static method averages them"
            return coarse_result(self.method, coarse, f"auto: {why}")
        try:
            nl = self._nolat.estimate()
        except LatitudeSaturated as exc:
            return self._saturated(exc, coarse)
        except ValueError as exc:
            if self.method != "auto":
                raise
            return coarse_result(self.method, coarse, f"auto: window too short for i0-nolat ({exc})")
        if self.method == "i0-nolat":
            return self._sway(nl, "asked for" + hemisphere_note(nl), nl, "estimated by i0-nolat")
        if self.method == "smooth" and self.latitude is None:
            weights = self.errors if self.errors is not None else self.measured_errors()
            return smooth_result(self._nolat, nl, self._kf_store.blocks(), self.errors, weights)
        start, src, flip = self._start(nl, coarse)
        if self.method in ("i0", "smooth"):  # smooth with a latitude prior: i0 at it
            i0 = start if start.method == "i0" else self._nolat.with_latitude(start.latitude).estimate()
            return self._sway(i0, "asked for" + flip, nl, src)
        if self.method == "kf":
            return self._sway(self._kf(start), self._kf_note() + flip, nl, src)
        return self._auto(nl, coarse, start, src, flip)

    def _coarse(self, coarse: Alignment) -> MethodResult:
        """``coarse`` asked for: its latitude and azimuth 1-sigma (the still base's) withheld where ``auto``'s
        still test (rule 2) finds the window swaying (:func:`align.method_result.coarse_result`)."""
        nl = None
        if coarse.sigma is not None and self._nolat is not None:
            try:
                nl = self._nolat.estimate()
            except ValueError:  # too short for i0-nolat, or its latitude at a pole: nothing to test with
                pass
        e_sway, limit, tilt = (0.0, 0.0, None) if nl is None else self._still_test(nl, coarse)
        if e_sway <= limit and tilt is None:
            return coarse_result("coarse", coarse, "asked for")
        why = tilt or f"static azimuth bias of the net rotation {arcsec(e_sway)} > {arcsec(limit)} arcsec"
        return coarse_result("coarse", coarse, "asked for", withheld=f"window not still ({why})")

    def _still_test(self, nl, coarse: Alignment) -> tuple[float, float, str | None]:
        """``(e_sway, limit, tilt)`` of ``auto``'s still test (rule 2): the window is still where ``e_sway <= limit``
        (rad) and ``tilt``, why the accelerometers' net tilt says otherwise (asked only then), is None."""
        s_coarse, s_lat = coarse.sigma, nl.sigma
        if self.errors is None:  # steer by white noise measured on the data (not reported)
            measured = self.measured_errors()
            s_coarse = coarse_align(coarse.f_mean, coarse.w_mean, errors=measured, averaging_time=nl.duration).sigma
            s_lat = self._nolat_with(measured).sigma
        e_sway, limit = still_test(nl, s_coarse["azimuth"], s_lat["latitude"])
        tilt = self._tilt.why(coarse.f_mean, self.errors, self._n) if e_sway <= limit else None
        return e_sway, limit, tilt

    def _saturated(self, exc: LatitudeSaturated, coarse: Alignment) -> MethodResult:
        """The rule where i0-nolat's latitude saturated at a pole: ``auto`` falls back to ``coarse``; the sway
        methods run ``i0`` at the latitude prior, or else at formula (4)'s latitude (which the sway leaves
        alone), and ``kf`` from it; each says so.  A latitude truly at the pole is refused by ``i0`` itself."""
        why = f"{exc}"
        if self.method == "auto":
            return coarse_result("auto", coarse, f"auto: {why}: the static method instead")
        if self.latitude is not None:
            lat, src = self.latitude, self.latitude_source
        else:
            lat, src = coarse.latitude, "formula (4) (i0-nolat's saturated)"
        i0 = self._nolat.with_latitude(lat).estimate()
        note = f"{why}; i0 at the latitude {src} instead"
        if self.method == "kf":
            return self._sway(self._kf(i0), f"{self._kf_note()}; {note}", i0, src)
        return self._sway(i0, note, i0, src)

    def _start(self, nl, coarse: Alignment):
        """The sway solution that i0 and kf start from, its latitude's source, and a note if its sign was
        changed: i0-nolat's, but where its hemisphere test is weak (``hemisphere_z`` under
        :data:`HEMISPHERE_Z_MIN`, or none) and its latitude's sign disagrees with formula (4)'s, i0 at
        ``|lat|`` with formula (4)'s sign (module docstring, rule 3)."""
        if self.latitude is not None:
            return self._nolat.with_latitude(self.latitude).estimate(), self.latitude_source, ""
        z = nl.hemisphere_z
        same_sign = math.copysign(1.0, nl.latitude) == math.copysign(1.0, coarse.latitude)
        if (z is not None and z >= HEMISPHERE_Z_MIN) or same_sign:
            return nl, "from i0-nolat on the same window (no latitude prior)", ""
        lat = math.copysign(abs(nl.latitude), coarse.latitude)
        zs = "no error spec" if z is None else f"z = {z:.2f} < {HEMISPHERE_Z_MIN:g}"
        flip = f"; i0-nolat's hemisphere uncertain ({zs}) and against formula (4)'s: its sign taken from (4)"
        return self._nolat.with_latitude(lat).estimate(), "|lat| by i0-nolat, its sign by formula (4)", flip

    def _sway(self, est, reason: str, nl, source: str) -> MethodResult:
        """The result of a sway method: no 1-sigma without an error spec (kf's filter then ran on its default
        noise model, whose covariance says nothing of this IMU)."""
        if self.errors is None:
            return sway_method_result(self.method, est, reason, nl, source, sigma=None)
        return sway_method_result(self.method, est, reason, nl, source)

    def _auto(self, nl, coarse: Alignment, start, src: str, flip: str) -> MethodResult:
        e_sway, limit, tilt = self._still_test(nl, coarse)
        still = f"static azimuth bias of the net rotation {arcsec(e_sway)} arcsec"
        if e_sway <= limit and tilt is None:
            return coarse_result("auto", coarse, f"auto: still window ({still} <= {arcsec(limit)})", nl.hemisphere_z)
        best, z = start, nl.hemisphere_z
        why = f"auto: swaying window ({tilt or f'{still} > {arcsec(limit)}'}): {best.method}"
        why += (f" (hemisphere z = {z:.2f})" if z is not None else "") + flip
        src = "estimated by i0-nolat" if best is nl else src
        if self.errors is None or best.sigma is None:
            return self._sway(best, f"{why}; kf not tried: no IMU error spec to compare 1-sigmas", nl, src)
        if self._n * self.dt < MIN_KF_S:
            return self._sway(best, f"{why}; kf not tried: window under {MIN_KF_S:g} s", nl, src)
        kf = self._kf(best)
        s_kf, s_best = kf.sigma["azimuth"], best.sigma["azimuth"]
        cmp = f"azimuth 1-sigma kf {arcsec(s_kf)} vs {best.method} {arcsec(s_best)} arcsec"
        if s_kf < s_best:
            return self._sway(kf, f"{why}; kf from it predicts better ({cmp}; {self._kf_note()})", nl, src)
        return self._sway(best, f"{why}; kf from it does not predict better ({cmp})", nl, src)

    def _nolat_with(self, errors):
        """i0-nolat's estimate on the window with another error spec (the same fit, other sigmas)."""
        saved = self._nolat.errors
        self._nolat.errors = errors
        try:
            return self._nolat.estimate()
        finally:
            self._nolat.errors = saved

    def _zupt_sigma(self) -> float:
        return sway_zupt_sigma(self.sway_rate_rms())

    def _kf_note(self) -> str:
        return f"kf started from i0-nolat, zero-velocity sigma {self._zupt_sigma() * 1e3:.3g} mm/s"

    def _kf(self, start):
        """kf from ``start`` (its attitude at the window's start and its latitude), run on the kept blocks.

        The filter's start covariance is its weak default plus the start's own predicted misalignment
        covariance where it has one, with the start's covariance with the turn-on biases
        (:attr:`align.InertialAlignment.start_cov`): where the window cannot tell an east gyro bias from an
        azimuth error (a MEMS gyro), the start is as far off as that bias makes it, and a filter that took
        the default 1 deg for it reported a 1-sigma a thirteenth of its RMS error (0.075 over 10 static
        120 s MEMS runs; a start held independent of the biases, 0.72 over 20); on a navigation-grade IMU
        the start's share is a thousandth of the default's and changes nothing."""
        cov, cross = np.diag(np.square(DEFAULT_PHI_SIGMA)), None
        if getattr(start, "start_cov", None) is not None:
            cov, cross = cov + start.start_cov[:, :3], start.start_cov[:, 3:]
        kf = KfAligner(
            self.dt,
            start.latitude,
            KfStart(start.dcm_b0_i0, cov, cross),
            errors=self.errors,
            zupt_sigma=self._zupt_sigma(),
            update_s=KF_UPDATE_S,
            history=self.kf_history,
        )
        kf.feed(self._kf_store.blocks())
        return kf.estimate()


def align_increments(method, dtheta_b, dvel_b, dt, coarse: Alignment, errors=None, **prior) -> MethodResult:
    """Batch form of :class:`WindowAligner` on a contiguous record (a recorded log's window); ``prior``:
    ``latitude`` and ``latitude_source`` of :class:`WindowAligner`."""
    th, dv = check_increments(dtheta_b, dvel_b)
    aligner = WindowAligner(method, dt, errors, samples=th.shape[0], **prior)
    aligner.update(th, dv)
    return aligner.estimate(coarse)
