"""``auto``'s still test (rule 2 of :mod:`align.methods`): is a window still enough for ``coarse``?

A swaying body turns about its horizontal axes and back; over the window the net turn that ``i0-nolat``
measures, read as the static method would read it, biases ``coarse``'s azimuth
(:func:`align.errors.net_rotation_bias`).  The window is still where that bias is within :data:`STILL_SIGMAS`
times the white noise of the two estimates it compares (``coarse``'s azimuth and ``i0-nolat``'s latitude,
carried to azimuth), or under :data:`STILL_FLOOR_RAD` for noise-free data.  With an error spec the window must
also pass :func:`tilt_test`: the net tilt that the accelerometers show between its first and last
:data:`TILT_END_S`, within :data:`STILL_SIGMAS` of its noise (white noise and the drifting bias of the spec).
``i0-nolat``'s latitude uncertainty lets a net rotation of several times coarse's 1-sigma pass the first test
on a 60 s window; the accelerometers see it (the ``settling`` preset's passenger shifting back and forth).
``auto`` picks ``coarse`` by them, ``coarse`` asked for withholds its latitude and azimuth 1-sigma by them, and
``compare`` does the same on each of its averaging times.  Pure numpy.
"""

from __future__ import annotations

import math

import numpy as np

from ins_testbed.align.errors import markov_mean_var, net_rotation_bias

#: A window is still when coarse's azimuth bias from its net rotation is within this many of coarse's 1-sigma.
STILL_SIGMAS = 4.0
#: ... or, for noise-free data, under this azimuth bias, rad (0.01 arcsec).
STILL_FLOOR_RAD = np.deg2rad(0.01 / 3600.0)


def still_test(nl, coarse_azimuth_sigma: float, nolat_latitude_sigma: float) -> tuple[float, float]:
    """``(e_sway, limit)``, rad: the window is still where ``e_sway <= limit``.  ``nl``: ``i0-nolat``'s estimate
    on the window (its ``dcm_b0_i0``, ``dcm``, ``duration``, ``latitude``); the 1-sigmas (rad) of ``coarse``'s
    azimuth and ``i0-nolat``'s latitude on it."""
    e_sway = net_rotation_bias(nl.dcm_b0_i0, nl.dcm, nl.duration, nl.latitude)
    noise = math.hypot(coarse_azimuth_sigma, nolat_latitude_sigma / math.cos(nl.latitude))
    return e_sway, max(STILL_FLOOR_RAD, STILL_SIGMAS * noise)


#: Length of the stretch at each end of the window whose mean specific force gives the window's net tilt, s.
TILT_END_S = 1.0


def tilt_noise_sigma(errors, end_s: float, duration_s: float) -> float:
    """1-sigma (rad, per horizontal axis) of :func:`tilt_test`'s net tilt on a still base with the error spec
    ``errors`` (:class:`align.ImuErrors`): the white noise (``vrw``, the largest axis') of the mean specific
    force over each ``end_s`` s end, and the accelerometer's drifting bias (``accel_markov``) between the two ends
    of a ``duration_s`` s window; the turn-on bias, scale and misalignment errors are the same at both ends.  A
    Gauss-Markov term (sigma, tau) adds ``2 (V(a) - C)``: ``V(a)`` the variance of its mean over ``a = end_s``
    (:func:`align.errors.markov_mean_var`), ``C = sigma^2 (tau/a)^2 (1 - e^(-a/tau))^2 e^(-(T - 2a)/tau)`` the
    covariance of its means over the two ends.  Over gravity, m/s^2 to rad.  Left out: the bias's rate random
    walk ``K`` (m/s^2/sqrt(s); ``ImuErrors`` folds it into the bias sigma), ``K^2 (T - 4a/3)`` more variance,
    under 1 % for the presets up to 300 s (8 % for tactical-FOG at 1 h)."""
    a, t = float(end_s), float(duration_s)
    var = 2.0 * max(errors.vrw) ** 2 / a
    for s, tau in errors.accel_markov:
        cov = s * s * (tau / a) ** 2 * math.expm1(-a / tau) ** 2 * math.exp(-(t - 2.0 * a) / tau)
        var += 2.0 * (markov_mean_var([(s, tau)], a) - cov)
    return math.sqrt(var) / 9.80665


def tilt_test(f_start, f_end, f_mean, noise_sigma: float) -> tuple[float, float]:
    """``(tilt, limit)``, rad: the net tilt of the body over the window that its accelerometers show, against
    :data:`STILL_SIGMAS` times its noise ``noise_sigma`` (:func:`tilt_noise_sigma`, per horizontal axis; 0: no
    test): the tilt has two horizontal components, so on a still base ``tilt^2 / noise_sigma^2`` is chi-square
    with 2 degrees of freedom and a still window fails with probability ``exp(-STILL_SIGMAS^2 / 2)`` (3.4e-4
    at 4).  ``f_start``,
    ``f_end``: mean specific force (m/s^2, body frame) over the window's first and last :data:`TILT_END_S`;
    ``f_mean`` over all of it.  The body's turn between them, ``-(f_start x f_end) / |f_mean|^2`` (its horizontal
    part; a turn about the vertical leaves gravity alone), is the net rotation whose mean rate biases ``coarse``
    (:func:`align.errors.net_rotation_bias`), seen by the accelerometers instead of by ``i0-nolat``'s polar axis,
    whose latitude uncertainty (1100 arcsec of azimuth at 60 s, navigation grade) hides a passenger's shifts that
    nearly return the body (a net 7 arcsec of roll, 1260 arcsec of azimuth error) from :func:`still_test`."""
    f_mean = np.asarray(f_mean, dtype=float)
    turn = -np.cross(np.asarray(f_start, dtype=float), np.asarray(f_end, dtype=float)) / float(f_mean @ f_mean)
    return float(np.linalg.norm(turn)), (STILL_SIGMAS * noise_sigma if noise_sigma > 0 else math.inf)


class TiltEnds:
    """The mean specific force over a contiguous window's first and last :data:`TILT_END_S` (of ``dt`` s
    samples), kept as the window's samples arrive (:meth:`update`): what :func:`tilt_test` needs of it, 2
    vectors and the last second's samples, whatever the window's length."""

    def __init__(self, dt: float):
        self.dt, self.k = float(dt), max(1, int(round(TILT_END_S / float(dt))))
        self._head, self._head_n, self._tail = np.zeros(3), 0, np.zeros((0, 3))

    def update(self, f_b) -> None:
        """Feed the window's next specific-force samples (m, 3), m/s^2, body frame."""
        f = np.asarray(f_b, dtype=float).reshape(-1, 3)
        take = f[: self.k - self._head_n]
        self._head, self._head_n = self._head + take.sum(axis=0), self._head_n + take.shape[0]
        self._tail = np.concatenate([self._tail, f])[-self.k :]

    def why(self, f_mean, errors, n_samples: int) -> str | None:
        """Why :meth:`test` finds the window not still (its tilt beyond its limit, arcsec), or None."""
        tilt, limit = self.test(f_mean, errors, n_samples)
        if tilt <= limit:
            return None
        return (
            f"net tilt of the accelerometers {math.degrees(tilt) * 3600:.3g} > {math.degrees(limit) * 3600:.3g} arcsec"
        )

    def test(self, f_mean, errors, n_samples: int) -> tuple[float, float]:
        """:func:`tilt_test` on the window fed (``n_samples`` long, mean specific force ``f_mean``) with the
        noise of the error spec ``errors``; ``(0, inf)`` (no test) without one or on a window under two ends."""
        if errors is None or n_samples < 2 * self.k:
            return 0.0, math.inf
        noise = tilt_noise_sigma(errors, self.k * self.dt, n_samples * self.dt)
        return tilt_test(self._head / self.k, self._tail.mean(axis=0), f_mean, noise)


def tilt_why_prefixes(f_b, ends, dt: float, errors) -> list:
    """:meth:`TiltEnds.why` on each prefix ``f_b[:end]`` of one record (``f_b`` (n, 3) m/s^2, body frame, of
    ``dt`` s samples; ``ends``: sample counts): ``compare``'s growing windows."""
    f = np.asarray(f_b, dtype=float)
    out = []
    for n in (int(e) for e in ends):
        ends_of = TiltEnds(dt)
        ends_of.update(f[:n])
        out.append(ends_of.why(f[:n].mean(axis=0), errors, n))
    return out
