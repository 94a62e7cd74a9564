"""The result of an alignment method on a window (:class:`MethodResult`) and the pieces
:class:`align.methods.WindowAligner` builds it from: angles and sigmas in rad, latitudes in rad.

A result says what ran and why, where its latitude came from, how surely i0-nolat decided the latitude's
hemisphere (:data:`HEMISPHERE_Z_MIN`), and, where it has no 1-sigma, why (:data:`NO_SPEC_NOTE`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ins_testbed.align.coarse import Alignment

#: Smallest hemisphere margin ``auto`` trusts (:attr:`align.InertialAlignment.hemisphere_z`).
HEMISPHERE_Z_MIN = 3.0
#: What the output says in place of a 1-sigma without an error spec.
NO_SPEC_NOTE = "no spec: no 1-sigma"


@dataclass(frozen=True)
class MethodResult:
    """What ran on a window and its estimate.

    Attributes
    ----------
    asked, method : str
        The method asked for (one of :data:`METHODS`) and the one that ran (``auto`` resolved).
    reason : str
        Why that method ran (for ``auto``, the rule's decision with its figures).
    estimate : Alignment or SwayAlignment
        The method's result (``latitude, azimuth, pitch, roll, dcm``, rad).
    sigma : dict or None
        Predicted 1-sigma, rad, keyed ``latitude, azimuth, roll, pitch`` (the latitude's from
        ``i0-nolat`` where the latitude came from it); None without an error spec.
    epoch : str
        ``"window mean"`` (coarse: the attitude averaged over the window) or ``"window end"``.
    epoch_s : float or None
        For ``"window end"``: the epoch of the attitude, s from the window's start.
    latitude_source : str
        Where the latitude came from.
    hemisphere_z : float or None
        ``i0-nolat``'s hemisphere margin where it ran and had an error spec.
    hemisphere_p_wrong : float or None
        The chance that its latitude's sign is wrong (:attr:`align.InertialAlignment.hemisphere_p_wrong`).
    sigma_note : str or None
        Why there is no 1-sigma where ``sigma`` is None (:data:`NO_SPEC_NOTE` without an error spec), or why
        some of its entries are NaN (``coarse`` on a swaying window: :func:`coarse_result`).
    """

    asked: str
    method: str
    reason: str
    estimate: object
    sigma: dict | None
    epoch: str
    epoch_s: float | None
    latitude_source: str
    hemisphere_z: float | None
    hemisphere_p_wrong: float | None = None
    sigma_note: str | None = None

    def with_notes(self, sigma: dict) -> dict:
        """``sigma`` (a result's 1-sigmas by key, any unit) with ``KEY_note`` beside each one withheld (NaN:
        ``coarse``'s latitude and azimuth on a swaying window, and what they make), saying why
        (:attr:`sigma_note`); as it is where nothing was withheld."""
        if self.sigma_note:
            sigma.update({f"{k}_note": self.sigma_note for k, v in list(sigma.items()) if not math.isfinite(v)})
        return sigma

    def describe(self) -> dict:
        """JSON-ready: ``asked, ran, reason, attitude_epoch, attitude_epoch_s, latitude_source, hemisphere_z``,
        ``hemisphere`` (``"certain"``: z >= :data:`HEMISPHERE_Z_MIN`; ``"uncertain"``; None where i0-nolat's
        sign was not used or had no spec) with ``hemisphere_p_wrong``, and ``sigma_note`` where there is no
        1-sigma."""
        z = self.hemisphere_z
        out = {
            "asked": self.asked,
            "ran": self.method,
            "reason": self.reason,
            "attitude_epoch": self.epoch,
            "attitude_epoch_s": self.epoch_s,
            "latitude_source": self.latitude_source,
            "hemisphere_z": z if z is None or math.isfinite(z) else None,
            "hemisphere": None if z is None else ("certain" if z >= HEMISPHERE_Z_MIN else "uncertain"),
            "hemisphere_p_wrong": self.hemisphere_p_wrong,
        }
        if self.sigma is None or self.sigma_note:
            out["sigma_note"] = self.sigma_note or NO_SPEC_NOTE
        if z is not None and not math.isfinite(z):
            out["hemisphere_z_note"] = "infinite: a noise-free error spec"
        return out


@dataclass(frozen=True)
class KfStart:
    """kf's start: the attitude at the window's start (``dcm``), its misalignment covariance (rad^2) and that
    with the turn-on biases (3, 6) or None."""

    dcm: np.ndarray
    phi_cov: np.ndarray
    phi_bias_cov: np.ndarray | None


def hemisphere_note(nl) -> str:
    """The reason's note on i0-nolat's hemisphere where it is uncertain (z under :data:`HEMISPHERE_Z_MIN`)."""
    z = nl.hemisphere_z
    if z is None or z >= HEMISPHERE_Z_MIN:
        return ""
    return (
        f"; hemisphere uncertain: z = {z:.2f} < {HEMISPHERE_Z_MIN:g}, the latitude's sign is wrong with "
        f"probability {nl.hemisphere_p_wrong:.2g}"
    )


def arcsec(angle_rad: float) -> str:
    return f"{math.degrees(angle_rad) * 3600.0:.3g}"


def coarse_result(asked: str, a: Alignment, reason: str, z=None, withheld: str | None = None) -> MethodResult:
    """The result of the static method; ``withheld``: why its latitude and azimuth 1-sigma (a still base's) do
    not hold on this window (a swaying one), which are then NaN, with the note in ``sigma_note``.  Its roll and
    pitch 1-sigma, from the mean specific force, hold under sway."""
    sigma, note = a.sigma, None
    if withheld is not None and sigma is not None:
        sigma = dict(sigma, latitude=math.nan, azimuth=math.nan)
        note = f"{withheld}: the still-base 1-sigma of latitude and azimuth does not hold"
    return MethodResult(asked, "coarse", reason, a, sigma, "window mean", None, "formula (4)", z, sigma_note=note)


_KEEP = object()


def sway_method_result(asked: str, est, reason: str, nl, source: str, sigma=_KEEP) -> MethodResult:
    """``sigma``: the method's own (with i0-nolat's latitude sigma where the latitude is its) unless given."""
    if sigma is _KEEP:
        sigma = None
        if est.sigma is not None:
            sigma = dict(est.sigma)
            if nl.sigma is not None:
                sigma["latitude"] = nl.sigma["latitude"]
    ran = est.method
    z = getattr(nl, "hemisphere_z", None)
    p = getattr(nl, "hemisphere_p_wrong", None)
    return MethodResult(asked, ran, reason, est, sigma, "window end", float(est.duration), source, z, p)
