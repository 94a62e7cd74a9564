"""Strapdown IMU sensor errors: datasheet specs, presets and a streaming error generator.

Pure numpy (no MuJoCo): the simulation hands over *ideal* per-physics-step readings in the IMU frame
(angular rate ``w_b`` in rad/s, specific force ``f_b`` in m/s^2) and :class:`ImuModel` returns what a
real IMU of the given grade would have reported.

Error model (per sensor triad, per physics step ``k`` of length ``dt``)::

    y_k = (I + S + M) x_k + b_const + b_bi(t_k) + b_rw(t_k) + G f_k + n_k

=================  ==========================================================================
``S``              diagonal scale-factor errors, N(0, scale_ppm) each, drawn once
``M``              zero-diagonal 3x3 small-angle matrix, each of the six entries N(0, misalign)
                   drawn once: axis misalignment *and* non-orthogonality (``M`` is not skew)
``b_const``        turn-on bias, N(0, bias) per axis, drawn once
``b_bi``           bias instability: flicker (1/f) noise, see below
``b_rw``           rate random walk: ``b_rw += K sqrt(dt) n``, starts at 0 at turn-on
``G f``            gyro g-sensitivity, ``G = g_sens I`` (a gyro axis sees the specific force along
                   itself; accelerometers have none)
``n_k``            white noise of per-step sigma ``N / sqrt(dt)`` (ARW / VRW), so that the
                   integrated angle or velocity error grows as ``N sqrt(T)`` whatever ``dt`` is
=================  ==========================================================================

``x_k`` is the ideal rate (gyros) or specific force (accelerometers).  Then every axis beyond the
sensor range is clipped and the step flagged as saturated.  Delta-angle and delta-velocity
quantisation (with residual carry-over, as real IMUs do) applies to output increments:
:class:`IncrementQuantizer`, built for a spec by :meth:`ImuModel.quantizers` and used by
:func:`static_record`.

Specs (:class:`ImuSpec`, datasheet units, converted to SI in one place, :meth:`ImuSpec.to_si`) come
from the presets in ``models/imus/*.toml`` or a user TOML file with the same fields
(:func:`load_imu`, :func:`list_presets`).

Bias instability (why a sum of Gauss-Markov processes)
------------------------------------------------------
Datasheets quote bias instability ``B`` as the flat floor of the Allan deviation, ``0.664 B``: the
signature of flicker (1/f) rate noise, ``S(f) = B^2 / (2 pi f)`` (IEEE Std 952).  Flicker noise has no
finite-state exact form, so it is approximated by the sum of ``FLICKER_TERMS`` (9) independent
first-order Gauss-Markov processes of *equal* variance whose correlation times are log-spaced,
``FLICKER_TERMS_PER_DECADE`` (2) per decade over ``FLICKER_DECADES`` (4) decades ending at
``bias_corr_time_s``: equal-variance Lorentzians with log-uniform corners add up to a 1/f spectrum
between the corners.  The common variance is calibrated once, at import, from the closed-form Allan
variance of a Gauss-Markov process (:func:`gauss_markov_avar`), so that the Allan deviation of the sum
peaks at exactly ``0.664 B``; it stays within 2 % below that from ``1.6e-3`` to
``0.19 bias_corr_time_s`` (within 5 % from ``7e-4`` to ``0.44``) and falls off as ``tau^-1/2``
beyond, like white noise, unless the rate random walk takes over.

Each term is discretised exactly and starts in its stationary distribution:
``x_{k+1} = exp(-dt/tc) x_k + sigma sqrt(1 - exp(-2 dt/tc)) n_k``.  What a step reports is the
*mean* of the term over the step (an IMU integrates), drawn jointly with the state
(:class:`_GaussMarkovStep`), so that summed increments are the exact integrals of the continuous
process and no statistic depends on ``dt``, even for correlation times shorter than ``dt``; for
``tc > 1000 dt`` the point value is used (it differs from the mean by a variance fraction below 3e-4).
The rate random walk is likewise reported as its step mean.  Cost: 9 first-order recursions per
axis and step, vectorised (:class:`Ar1Filter`).

Randomness
----------
All randomness comes from one seed (or ``np.random.Generator``) split into independent child streams
(constant errors, white noise, random walk, bias instability), each consumed sample by sample in a
fixed order: feeding :meth:`ImuModel.corrupt` in chunks gives the same numbers as one call on the whole
record (to floating-point rounding of the carried state), and two presets run with the same seed
share their underlying normal deviates.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from ins_testbed.models import presets
from ins_testbed.models.earth import earth_rate_n, normal_gravity
from ins_testbed.models.units import ARCSEC, DEG_PER_H, FLICKER_FLOOR, G_N, MICRO_G

#: Folder of the preset TOML files.
PRESET_DIR = Path(__file__).with_name("imus")

#: Flicker (bias instability) approximation: decades spanned by the correlation times below
#: ``bias_corr_time_s``, terms per decade, and the resulting number of Gauss-Markov terms.
FLICKER_DECADES = 4
FLICKER_TERMS_PER_DECADE = 2
FLICKER_TERMS = FLICKER_DECADES * FLICKER_TERMS_PER_DECADE + 1


# --------------------------------------------------------------------------------------------------
# Specs
# --------------------------------------------------------------------------------------------------
def _check_sensor(spec, table: str, bi_field: str) -> None:
    """Every field a finite number >= 0, and a correlation time wherever there is bias instability."""
    for f in fields(spec):
        v = getattr(spec, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ValueError(f"{table}.{f.name} must be a finite number >= 0, got {v!r}")
    if getattr(spec, bi_field) > 0 and spec.bias_corr_time_s <= 0:
        raise ValueError(f"{table}.bias_corr_time_s must be > 0 when {table}.{bi_field} > 0, got 0")


@dataclass(frozen=True)
class GyroSpec:
    """Gyro triad, datasheet units.  All 1-sigma unless stated; 0 switches a term off.

    Attributes
    ----------
    bias_deg_h : turn-on (run-to-run) bias, deg/h.
    bias_instability_deg_h : bias instability B, deg/h (Allan floor = 0.664 B).
    bias_corr_time_s : longest correlation time of the flicker model, s (floor within 5 % up to 0.44 of it).
    arw_deg_rth : angle random walk, deg/sqrt(h).
    rrw_deg_h_rth : rate random walk, deg/h/sqrt(h).
    scale_ppm : scale-factor error, ppm.
    misalign_arcsec : misalignment and non-orthogonality, arcsec per off-diagonal entry.
    g_sens_deg_h_per_g : g-sensitivity (bias per specific force along the axis), deg/h/g.
    range_deg_s : measurement range (+-), deg/s; 0 = unlimited.
    quant_rad : delta-angle LSB, rad; 0 = not quantised.
    """

    bias_deg_h: float = 0.0
    bias_instability_deg_h: float = 0.0
    bias_corr_time_s: float = 0.0
    arw_deg_rth: float = 0.0
    rrw_deg_h_rth: float = 0.0
    scale_ppm: float = 0.0
    misalign_arcsec: float = 0.0
    g_sens_deg_h_per_g: float = 0.0
    range_deg_s: float = 0.0
    quant_rad: float = 0.0

    def __post_init__(self):
        _check_sensor(self, "gyro", "bias_instability_deg_h")

    def to_si(self) -> SensorSI:
        """The same figures in SI units (rad, s)."""
        return SensorSI(
            bias=self.bias_deg_h * DEG_PER_H,
            bias_instability=self.bias_instability_deg_h * DEG_PER_H,
            bias_corr_time_s=self.bias_corr_time_s,
            white=self.arw_deg_rth * DEG_PER_H * 60.0,  # deg/sqrt(h) = 60 deg/h sqrt(s)
            rrw=self.rrw_deg_h_rth * DEG_PER_H / 60.0,  # deg/h/sqrt(h) = (1/60) deg/h/sqrt(s)
            scale=self.scale_ppm * 1e-6,
            misalign=self.misalign_arcsec * ARCSEC,
            g_sens=self.g_sens_deg_h_per_g * DEG_PER_H / G_N,
            range=np.deg2rad(self.range_deg_s) if self.range_deg_s > 0 else math.inf,
            quant=self.quant_rad,
        )


@dataclass(frozen=True)
class AccelSpec:
    """Accelerometer triad, datasheet units.  All 1-sigma unless stated; 0 switches a term off.

    Attributes
    ----------
    bias_ug : turn-on (run-to-run) bias, micro-g.
    bias_instability_ug : bias instability B, micro-g (Allan floor = 0.664 B).
    bias_corr_time_s : longest correlation time of the flicker model, s.
    vrw_ug_rthz : velocity random walk (white-noise density), micro-g/sqrt(Hz);
        1 ug/sqrt(Hz) = 9.80665e-6 m/s/sqrt(s) = 5.88e-4 m/s/sqrt(h).
    rrw_ug_rts : acceleration (rate) random walk of the bias, micro-g/sqrt(s): the bias wanders by
        ``rrw sqrt(t)``; on the Allan plot, the +1/2 slope line reads ``rrw`` at tau = 3 s.
    scale_ppm : scale-factor error, ppm.
    misalign_arcsec : misalignment and non-orthogonality, arcsec per off-diagonal entry.
    range_g : measurement range (+-), g; 0 = unlimited.
    quant_m_s : delta-velocity LSB, m/s; 0 = not quantised.
    """

    bias_ug: float = 0.0
    bias_instability_ug: float = 0.0
    bias_corr_time_s: float = 0.0
    vrw_ug_rthz: float = 0.0
    rrw_ug_rts: float = 0.0
    scale_ppm: float = 0.0
    misalign_arcsec: float = 0.0
    range_g: float = 0.0
    quant_m_s: float = 0.0

    def __post_init__(self):
        _check_sensor(self, "accel", "bias_instability_ug")

    def to_si(self) -> SensorSI:
        """The same figures in SI units (m, s)."""
        return SensorSI(
            bias=self.bias_ug * MICRO_G,
            bias_instability=self.bias_instability_ug * MICRO_G,
            bias_corr_time_s=self.bias_corr_time_s,
            white=self.vrw_ug_rthz * MICRO_G,  # ug/sqrt(Hz) = ug sqrt(s)
            rrw=self.rrw_ug_rts * MICRO_G,
            scale=self.scale_ppm * 1e-6,
            misalign=self.misalign_arcsec * ARCSEC,
            g_sens=0.0,
            range=self.range_g * G_N if self.range_g > 0 else math.inf,
            quant=self.quant_m_s,
        )


@dataclass(frozen=True)
class SensorSI:
    """One sensor triad in SI units; ``u`` is rad/s for gyros and m/s^2 for accelerometers.

    Attributes
    ----------
    bias : turn-on bias 1-sigma, u.
    bias_instability : bias instability B, u.
    bias_corr_time_s : longest flicker correlation time, s.
    white : white-noise density (ARW, VRW), u sqrt(s).
    rrw : rate random walk, u / sqrt(s).
    scale : scale-factor 1-sigma, fraction.
    misalign : misalignment 1-sigma, rad.
    g_sens : g-sensitivity, (rad/s) / (m/s^2); 0 for accelerometers.
    range : range, u (``inf`` if unlimited).
    quant : increment LSB, u s (rad or m/s); 0 if not quantised.
    """

    bias: float
    bias_instability: float
    bias_corr_time_s: float
    white: float
    rrw: float
    scale: float
    misalign: float
    g_sens: float
    range: float
    quant: float

    def flicker_terms(self):
        """Correlation times (s) and common variance (u^2) of the Gauss-Markov terms of ``b_bi``."""
        if self.bias_instability <= 0:
            return np.zeros(0), 0.0
        tc = self.bias_corr_time_s * 10.0 ** (-np.arange(FLICKER_TERMS) / FLICKER_TERMS_PER_DECADE)
        return tc[::-1].copy(), (self.bias_instability / _FLICKER_GAIN) ** 2

    def adev(self, taus):
        """Closed-form Allan deviation of this error model at averaging times ``taus`` (s), in u.

        Sum of the Allan variances of white noise (``white^2 / tau``), the Gauss-Markov terms of the
        flicker model, rate random walk (``rrw^2 tau / 3``) and increment quantisation
        (``3 (quant^2 / 12) / tau^2``, white angle noise from the residual carry).
        """
        taus = np.asarray(taus, dtype=float)
        avar = self.white**2 / taus + self.rrw**2 * taus / 3.0 + 0.25 * self.quant**2 / taus**2
        tcs, var = self.flicker_terms()
        for tc in tcs:
            avar = avar + gauss_markov_avar(taus, var, tc)
        return np.sqrt(avar)


@dataclass(frozen=True)
class ImuSpec:
    """A strapdown IMU: gyro and accelerometer triads in datasheet units, and provenance.

    Attributes
    ----------
    name : short name (the preset name).
    description : one line.
    source : datasheet reference for the figures.
    gyro : :class:`GyroSpec`.
    accel : :class:`AccelSpec`.
    """

    name: str
    description: str
    source: str
    gyro: GyroSpec = field(default_factory=GyroSpec)
    accel: AccelSpec = field(default_factory=AccelSpec)

    @classmethod
    def ideal(cls) -> ImuSpec:
        """An error-free IMU (all figures zero, unlimited range, no quantisation)."""
        return cls("ideal", "error-free IMU: every error term zero", "none (ideal sensor)")

    def to_si(self) -> tuple[SensorSI, SensorSI]:
        """``(gyro, accel)`` in SI units: the one place datasheet units are converted."""
        return self.gyro.to_si(), self.accel.to_si()

    def errors_for_alignment(self, duration_s: float | None = None) -> dict:
        """Plain-number error summary for the alignment error models, SI units, per axis 1-sigma.

        Parameters
        ----------
        duration_s : float, optional
            Length of the alignment run, s.  Given, the bias sigma is that of the bias *averaged over
            the run*: turn-on bias, the averaged Gauss-Markov terms of the bias instability and the
            averaged rate random walk.  ``None`` (short-run limit): turn-on bias and the full
            stationary spread of the bias-instability process.

        Returns
        -------
        dict
            ``gyro_bias_sigma`` (rad/s), ``accel_bias_sigma`` (m/s^2), ``arw`` (rad/sqrt(s)),
            ``vrw`` (m/s/sqrt(s)).
        """
        gyro, accel = self.to_si()
        out = {}
        for key, sen in (("gyro_bias_sigma", gyro), ("accel_bias_sigma", accel)):
            tcs, var = sen.flicker_terms()
            if duration_s is None:
                v_bi, v_rw = var * len(tcs), 0.0
            else:
                T = float(duration_s)
                if not (math.isfinite(T) and T > 0):
                    raise ValueError(f"duration_s {duration_s!r} must be finite and > 0")
                r = T / tcs
                # variance of the mean of a stationary GM process over T: 2 var (r - 1 + e^-r) / r^2
                v_bi = float(np.sum(2.0 * var * (r + np.expm1(-r)) / r**2))
                v_rw = sen.rrw**2 * T / 3.0
            out[key] = math.sqrt(sen.bias**2 + v_bi + v_rw)
        out["arw"] = gyro.white
        out["vrw"] = accel.white
        return out


# --------------------------------------------------------------------------------------------------
# Loading presets and user files
# --------------------------------------------------------------------------------------------------
_TOP_STRINGS = ("name", "description", "source")
_SENSOR_TABLES = {"gyro": GyroSpec, "accel": AccelSpec}


def list_presets() -> list[str]:
    """Names accepted by :func:`load_imu`: ``ideal`` and the stems of ``models/imus/*.toml``."""
    return ["ideal", *presets.list_presets(PRESET_DIR)]


def load_imu(name_or_path) -> ImuSpec:
    """An :class:`ImuSpec` from a preset name, a TOML file path, or an ``ImuSpec`` (returned as is).

    The TOML file has top-level strings ``name``, ``description``, ``source`` and tables ``[gyro]``
    and ``[accel]`` holding every field of :class:`GyroSpec` / :class:`AccelSpec`.

    Raises
    ------
    ValueError
        Unknown preset, unreadable or malformed file, or a missing, unknown, negative, non-finite or
        wrongly typed field: one message naming the file and every bad field.
    """
    if isinstance(name_or_path, ImuSpec):
        return name_or_path
    text = str(name_or_path)
    if text == "ideal":
        return ImuSpec.ideal()
    path = presets.resolve(text, PRESET_DIR, "IMU", extra=("ideal",))
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise ValueError(f"IMU file {str(path)!r} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"IMU file {str(path)!r} is not valid TOML: {exc}") from None
    return spec_from_dict(data, origin=str(path))


def resolve_imu(imu) -> ImuSpec | None:
    """The error model an ``imu`` argument asks for: None for ``"ideal"`` or None (the simulation's
    readings are used as they are), else the :class:`ImuSpec` of a preset name, a TOML path or a spec
    (see :func:`load_imu`)."""
    if imu is None or (isinstance(imu, str) and imu == "ideal"):
        return None
    return load_imu(imu)


def spec_from_dict(data: dict, origin: str = "<dict>") -> ImuSpec:
    """Validate a parsed TOML mapping and build the :class:`ImuSpec` (see :func:`load_imu`)."""
    problems: list[str] = []

    def bad(where: str, what: str):
        problems.append(f"{where}: {what}")

    if not isinstance(data, dict):
        raise ValueError(f"IMU file {origin!r}: expected a TOML table, got {type(data).__name__}")
    allowed_top = set(_TOP_STRINGS) | set(_SENSOR_TABLES)
    for key in data:
        if key not in allowed_top:
            bad(key, f"unknown field (allowed: {', '.join(sorted(allowed_top))})")
    strings = {}
    for key in _TOP_STRINGS:
        if key not in data:
            bad(key, "missing")
        elif not isinstance(data[key], str) or not data[key].strip():
            bad(key, f"must be a non-empty string, got {data[key]!r}")
        else:
            strings[key] = data[key]
    sensors = {}
    for table, cls in _SENSOR_TABLES.items():
        names = [f.name for f in fields(cls)]
        if table not in data:
            bad(table, f"missing table [{table}]")
            continue
        sub = data[table]
        if not isinstance(sub, dict):
            bad(table, f"must be a table [{table}], got {sub!r}")
            continue
        for key in sub:
            if key not in names:
                bad(f"{table}.{key}", f"unknown field (allowed: {', '.join(names)})")
        values = {}
        for key in names:
            where = f"{table}.{key}"
            if key not in sub:
                bad(where, "missing")
                continue
            v = sub[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                bad(where, f"must be a number, got {type(v).__name__} {v!r}")
            elif not math.isfinite(v):
                bad(where, f"must be finite, got {v!r}")
            elif v < 0:
                bad(where, f"must be >= 0, got {v!r}")
            else:
                values[key] = float(v)
        if len(values) == len(names):
            try:
                sensors[table] = cls(**values)  # the cross-field checks of the dataclass
            except ValueError as exc:
                problems.append(str(exc))
    if problems:
        raise ValueError(f"IMU file {origin!r}: " + "; ".join(problems))
    return ImuSpec(gyro=sensors["gyro"], accel=sensors["accel"], **strings)


# --------------------------------------------------------------------------------------------------
# Numerics
# --------------------------------------------------------------------------------------------------
def gauss_markov_avar(taus, var, tc):
    """Allan variance of a stationary first-order Gauss-Markov process, u^2.

    ``AVAR(tau) = var (tc/tau)^2 (2 tau/tc - 3 + 4 exp(-tau/tc) - exp(-2 tau/tc))``, evaluated by its
    series for ``tau << tc`` where the closed form cancels.

    Parameters
    ----------
    taus : array_like
        Averaging times, s.
    var : float
        Stationary variance, u^2.
    tc : float
        Correlation time, s.
    """
    r = np.asarray(taus, dtype=float) / tc
    small = r < 1e-2
    rs = np.where(small, r, 0.0)
    rb = np.where(small, 1.0, r)
    series = rs**3 * (2.0 / 3.0 - rs * (0.5 - rs * (7.0 / 30.0 - rs / 12.0)))
    closed = 2.0 * rb - 3.0 + 4.0 * np.exp(-rb) - np.exp(-2.0 * rb)
    return var * np.where(small, series, closed) / r**2


def _flicker_gain() -> float:
    """B / sigma_term that puts the peak of the flicker model's Allan deviation at 0.664 B."""
    tcs = 10.0 ** (-np.arange(FLICKER_TERMS) / FLICKER_TERMS_PER_DECADE)
    taus = np.logspace(-FLICKER_DECADES - 1, 1, 3001)
    adev = np.sqrt(sum(gauss_markov_avar(taus, 1.0, tc) for tc in tcs))
    return float(adev.max() / FLICKER_FLOOR)


_FLICKER_GAIN = _flicker_gain()

#: Longest block of the closed-form recursion, shortest block worth it, and the largest exponent
#: ``|k log a|`` a block may reach (it bounds the rounding error of ``a^k`` and ``a^-k`` to ~64 ulp).
_AR1_BLOCK = 4096
_AR1_MIN_BLOCK = 256
_AR1_MAX_EXP = 64.0


class Ar1Filter:
    """First-order recursion ``x_k = a x_{k-1} + u_k`` along axis 0, vectorised, exact to rounding.

    Slowly decaying channels use the closed form ``x_k = a^k (x_{-1} + sum_j a^-j u_j)`` (cumulative
    sums) in blocks short enough that ``|k log a| <= 64`` (no overflow, and the rounding error stays
    within ~1e-14 of ``x``); fast channels (``a < exp(-1/4)``) use a doubling (Hillis-Steele) scan that
    stops once ``a^s`` is below 1e-20.  The power tables are computed once, here.

    Parameters
    ----------
    a : array_like, shape (c,)
        Coefficients in [0, 1].
    """

    def __init__(self, a):
        self.a = np.asarray(a, dtype=float)
        with np.errstate(divide="ignore"):
            la = np.log(self.a)  # <= 0, -inf for a == 0
        self.slow = -la * _AR1_MIN_BLOCK <= _AR1_MAX_EXP
        ls = la[self.slow]
        worst = float(np.max(-ls)) if ls.size else 0.0
        self.block = int(min(_AR1_BLOCK, _AR1_MAX_EXP / worst)) if worst > 0 else _AR1_BLOCK
        kk = np.arange(1, self.block + 1)[:, None] * ls  # k log a, in [-64, 0]
        self._up, self._down = np.exp(-kk), np.exp(kk)
        fast_la = la[~self.slow]
        # carry-in of the fast channels decays as a^(k+1): tabulate it until it underflows
        k_carry = int(np.ceil(745.0 / float(np.min(-fast_la)))) if fast_la.size and np.isfinite(np.min(-fast_la)) else 0
        with np.errstate(under="ignore"):
            self._carry = np.exp(np.arange(1, k_carry + 1)[:, None] * fast_la)

    def __call__(self, u, x0):
        """Run the recursion.

        Parameters
        ----------
        u : ndarray, shape (n, c)
            Inputs.
        x0 : ndarray, shape (c,)
            State before the first sample.

        Returns
        -------
        ndarray, shape (n, c)
            ``x_0 .. x_{n-1}``; the last row is the state to carry to the next call.
        """
        u = np.asarray(u, dtype=float)
        x0 = np.asarray(x0, dtype=float)
        n = u.shape[0]
        x = np.empty_like(u)
        if n == 0:
            return x
        slow = self.slow
        if slow.any():
            us = u[:, slow] if not slow.all() else u
            xs = np.empty_like(us)
            prev = x0[slow]
            for start in range(0, n, self.block):
                blk = us[start : start + self.block]
                m = blk.shape[0]
                xb = self._down[:m] * (prev + np.cumsum(self._up[:m] * blk, axis=0))
                xs[start : start + m] = xb
                prev = xb[-1]
            x[:, slow] = xs
        fast = ~slow
        if fast.any():
            af = self.a[fast]
            xf = u[:, fast].copy()
            p, s = af.copy(), 1
            while s < n and p.max() > 1e-20:
                xf[s:] += p * xf[:-s]  # the right side is evaluated before the in-place add
                p, s = p * p, 2 * s
            k = min(n, self._carry.shape[0])
            xf[:k] += self._carry[:k] * x0[fast]
            x[:, fast] = xf
        return x


def ar1_filter(u, a, x0):
    """``x_k = a x_{k-1} + u_k`` along axis 0 (one-off form of :class:`Ar1Filter`).

    Parameters
    ----------
    u : ndarray, shape (n, c)
    a : ndarray, shape (c,), coefficients in [0, 1]
    x0 : ndarray, shape (c,), state before the first sample
    """
    return Ar1Filter(a)(u, x0)


class IncrementQuantizer:
    """Streaming quantiser of delta-angle or delta-velocity increments with residual carry-over.

    Each output is an integer number of LSBs; what is left over is carried into the next increment,
    so the running sum of quantised increments never departs from the true running sum by more than
    half an LSB (as in IMUs that output accumulated counts).

    Parameters
    ----------
    lsb : float
        Increment LSB (rad or m/s), > 0.
    n_axes : int
        Number of axes (columns).
    """

    def __init__(self, lsb: float, n_axes: int = 3):
        if not (math.isfinite(lsb) and lsb > 0):
            raise ValueError(f"quantiser LSB {lsb!r} must be finite and > 0")
        self.lsb = float(lsb)
        self.residual = np.zeros(n_axes)

    def __call__(self, increments):
        """Quantise increments of shape (n, n_axes).

        Returns
        -------
        counts : ndarray of int64, shape (n, n_axes)
        quantised : ndarray, shape (n, n_axes)
            ``counts * lsb``, in the unit of the increments.
        """
        inc = np.asarray(increments, dtype=float)
        if inc.ndim != 2 or inc.shape[1] != self.residual.shape[0]:
            raise ValueError(f"increments must have shape (n, {self.residual.shape[0]}), got {inc.shape}")
        if inc.shape[0] == 0:
            return np.zeros(inc.shape, dtype=np.int64), np.zeros(inc.shape)
        total = self.residual + np.cumsum(inc, axis=0)  # true running sum since the last carry
        n_total = np.rint(total / self.lsb)
        counts = np.diff(n_total, axis=0, prepend=0.0).astype(np.int64)
        self.residual = total[-1] - n_total[-1] * self.lsb
        return counts, counts * self.lsb


# --------------------------------------------------------------------------------------------------
# The error generator
# --------------------------------------------------------------------------------------------------
_INV_SQRT12 = 1.0 / math.sqrt(12.0)
#: Gauss-Markov terms with ``dt / tc`` above this are output as exact step means; below it the
#: point value differs from the step mean by a variance fraction under ``dt / (3 tc)`` = 3e-4.
_GM_MEAN_ABOVE = 1e-3


class _GaussMarkovStep:
    """Exact discretisation of stationary first-order Gauss-Markov processes, read as step means.

    State ``x_k = a x_{k-1} + e1``, output ``y_k = (1/dt) int x dt = beta x_{k-1} + e2`` over step k,
    with ``a = exp(-r)``, ``r = dt / tc``, ``beta = (1 - a) / r`` and ``(e1, e2)`` jointly Gaussian:
    ``var e1 = q (1 - a^2)``, ``cov = q (1 - a)^2 / r``, ``var e2 = 2 q (r - 2 (1 - a) + (1 - a^2) / 2) / r^2``.
    Integrated over any number of steps this is the continuous process' integral, whatever ``dt``.
    For ``r <= 1e-3`` the point value ``x_k`` is output instead (one normal deviate instead of two).
    """

    def __init__(self, tc, var, dt):
        tc, var = np.asarray(tc, dtype=float), np.asarray(var, dtype=float)
        self.size = tc.size
        r = dt / tc if tc.size else np.zeros(0)
        om_a = -np.expm1(-r)  # 1 - a
        om_a2 = -np.expm1(-2.0 * r)  # 1 - a^2
        self.filter = Ar1Filter(np.exp(-r))
        self.s1 = np.sqrt(var * om_a2)
        self.mean = r > _GM_MEAN_ABOVE
        rm, vm, om, om2 = r[self.mean], var[self.mean], om_a[self.mean], om_a2[self.mean]
        bracket = np.where(
            rm < 1e-2,
            rm**3 * (1.0 / 3.0 - rm * (0.25 - rm * (7.0 / 60.0 - rm / 24.0))),
            rm - 2.0 * om + 0.5 * om2,
        )
        var2 = 2.0 * vm * bracket / rm**2
        cov = vm * om**2 / rm
        self.beta = om / rm
        self.c21 = cov / self.s1[self.mean]
        self.s2 = np.sqrt(np.clip(var2 - self.c21**2, 0.0, None))

    def __call__(self, rng, n, x_prev):
        """``(y, x_last)``: outputs (n, size) and the state after the last step."""
        k = int(self.mean.sum())
        z = rng.standard_normal((n, self.size + k))
        z1 = z[:, : self.size]
        x = self.filter(self.s1 * z1, x_prev)
        y = x.copy()
        if k:
            before = np.concatenate([x_prev[None, self.mean], x[:-1, self.mean]])
            y[:, self.mean] = self.beta * before + self.c21 * z1[:, self.mean] + self.s2 * z[:, self.size :]
        return y, (x[-1].copy() if n else x_prev)


class ImuModel:
    """Streaming, stateful IMU error generator at the physics step ``dt``.

    Parameters
    ----------
    spec : ImuSpec or str
        The IMU (a spec, a preset name or a TOML path: see :func:`load_imu`).
    dt : float
        Physics step, s (one ideal reading per step).
    seed : int, np.random.Generator, np.random.SeedSequence or None
        Source of all randomness.  Turn-on bias, scale factor and misalignment are drawn here, once.

    Attributes
    ----------
    gyro_matrix, accel_matrix : ndarray, shape (3, 3)
        ``I + S + M`` of each triad.
    gyro_bias_const, accel_bias_const : ndarray, shape (3,)
        Turn-on biases, rad/s and m/s^2.
    gyro_g_sens : ndarray, shape (3, 3)
        ``G``, (rad/s) / (m/s^2).
    gyro_si, accel_si : SensorSI
    """

    #: Samples processed per internal pass (bounds memory for long calls).
    max_chunk = 1 << 15

    def __init__(self, spec, dt: float, seed=None):
        self.spec = load_imu(spec)
        try:
            self.dt = float(dt)
        except (TypeError, ValueError):
            raise ValueError(f"IMU step dt {dt!r} must be a finite number > 0 s") from None
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"IMU step dt {dt!r} must be a finite number > 0 s")
        self.gyro_si, self.accel_si = self.spec.to_si()
        base = np.random.default_rng(seed)
        rng_const, self._rng_white, self._rng_rw, self._rng_bi = base.spawn(4)

        g, acc = self.gyro_si, self.accel_si
        z = rng_const.standard_normal((2, 3))
        self.gyro_bias_const = g.bias * z[0]
        self.accel_bias_const = acc.bias * z[1]
        self.gyro_matrix = self._draw_matrix(rng_const, g)
        self.accel_matrix = self._draw_matrix(rng_const, acc)
        self.gyro_g_sens = g.g_sens * np.eye(3)

        # white noise: per-step sigma N / sqrt(dt); rate random walk: per-step increment K sqrt(dt)
        self._white_sigma = np.repeat([g.white, acc.white], 3) / math.sqrt(self.dt)
        self._rw_sigma = np.repeat([g.rrw, acc.rrw], 3) * math.sqrt(self.dt)
        self._rw_state = np.zeros(6)

        # bias instability: channel layout [gyro x terms, y terms, z terms, accel x terms, ...]
        tc_list, v_list = [], []
        self._bi_terms = []  # number of terms per sensor
        for sen in (g, acc):
            tcs, var = sen.flicker_terms()
            self._bi_terms.append(len(tcs))
            tc_list.append(np.tile(tcs, 3))
            v_list.append(np.full(3 * len(tcs), var))
        tc, var = np.concatenate(tc_list), np.concatenate(v_list)
        self._bi = _GaussMarkovStep(tc, var, self.dt)
        self._bi_state = np.sqrt(var) * rng_const.standard_normal(tc.size)
        self.n_steps = 0

    @staticmethod
    def _draw_matrix(rng, sen: SensorSI):
        z = rng.standard_normal((2, 3, 3))
        off = sen.misalign * z[1]
        np.fill_diagonal(off, 0.0)
        return np.eye(3) + np.diag(sen.scale * np.diag(z[0])) + off

    # ------------------------------------------------------------------------------------------
    def corrupt(self, w_b, f_b):
        """Corrupt ideal per-step readings; advances the error state by ``n`` steps.

        Parameters
        ----------
        w_b : array_like, shape (n, 3)
            Ideal angular rate of the IMU frame, rad/s, IMU axes.
        f_b : array_like, shape (n, 3)
            Ideal specific force, m/s^2, IMU axes (at rest: +g up).

        Returns
        -------
        w_meas : ndarray, shape (n, 3)
            Measured angular rate, rad/s.
        f_meas : ndarray, shape (n, 3)
            Measured specific force, m/s^2.
        saturated : ndarray of bool, shape (n,)
            True where any gyro or accelerometer axis was beyond range (and was clipped).
        """
        w = np.asarray(w_b, dtype=float)
        f = np.asarray(f_b, dtype=float)
        if w.ndim != 2 or w.shape[1] != 3 or f.shape != w.shape:
            raise ValueError(f"w_b and f_b must both have shape (n, 3), got {w.shape} and {f.shape}")
        n = w.shape[0]
        w_meas, f_meas = np.empty((n, 3)), np.empty((n, 3))
        sat = np.zeros(n, dtype=bool)
        for s in range(0, n, self.max_chunk):
            e = min(n, s + self.max_chunk)
            w_meas[s:e], f_meas[s:e], sat[s:e] = self._corrupt_chunk(w[s:e], f[s:e])
        return w_meas, f_meas, sat

    def _corrupt_chunk(self, w, f):
        n = w.shape[0]
        bias = np.zeros((n, 6))
        bias += np.concatenate([self.gyro_bias_const, self.accel_bias_const])
        if self._white_sigma.any():
            bias += self._white_sigma * self._rng_white.standard_normal((n, 6))
        if self._rw_sigma.any():
            # the step mean of a Wiener process: W_{k-1} + (z1 / 2 + z2 / sqrt(12)) sigma sqrt(dt)
            z = self._rng_rw.standard_normal((n, 12))
            walk = self._rw_state + np.cumsum(self._rw_sigma * z[:, :6], axis=0)
            prev = np.concatenate([self._rw_state[None], walk[:-1]])
            bias += prev + self._rw_sigma * (0.5 * z[:, :6] + _INV_SQRT12 * z[:, 6:])
            if n:
                self._rw_state = walk[-1].copy()
        if self._bi.size:
            y, self._bi_state = self._bi(self._rng_bi, n, self._bi_state)
            ng, na = self._bi_terms
            if ng:
                bias[:, :3] += y[:, : 3 * ng].reshape(n, 3, ng).sum(axis=2)
            if na:
                bias[:, 3:] += y[:, 3 * ng :].reshape(n, 3, na).sum(axis=2)
        # explicit 3-term products, not BLAS: the rounding must not depend on the chunk length
        w_meas = _apply(self.gyro_matrix, w) + _apply(self.gyro_g_sens, f) + bias[:, :3]
        f_meas = _apply(self.accel_matrix, f) + bias[:, 3:]
        sat = np.zeros(n, dtype=bool)
        for y, lim in ((w_meas, self.gyro_si.range), (f_meas, self.accel_si.range)):
            if math.isfinite(lim):
                over = np.abs(y) > lim
                sat |= over.any(axis=1)
                np.clip(y, -lim, lim, out=y)
        self.n_steps += n
        return w_meas, f_meas, sat

    def quantizers(self):
        """Fresh ``(gyro, accel)`` :class:`IncrementQuantizer` for this spec (``None`` where LSB is 0)."""
        return tuple(IncrementQuantizer(s.quant) if s.quant > 0 else None for s in (self.gyro_si, self.accel_si))

    def errors_for_alignment(self, duration_s: float | None = None) -> dict:
        """Plain-number error summary for the alignment error models: see :meth:`ImuSpec.errors_for_alignment`."""
        return self.spec.errors_for_alignment(duration_s)


def _apply(mat, x):
    """``x @ mat.T`` for x of shape (n, 3), as explicit elementwise products (chunk-invariant)."""
    return x[:, 0:1] * mat[:, 0] + x[:, 1:2] * mat[:, 1] + x[:, 2:3] * mat[:, 2]


# --------------------------------------------------------------------------------------------------
# A static record (stand-in for the MuJoCo simulation of an IMU at rest)
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class StaticRecord:
    """Output-rate increments of an IMU at rest, axes on ENU.

    Attributes
    ----------
    rate_hz : output rate, Hz.
    dt : physics step, s.
    dtheta_b : ndarray (m, 3), delta angles, rad.
    dv_b : ndarray (m, 3), delta velocities (specific force integrated), m/s.
    saturated : ndarray (m,), any step of the interval saturated.
    w_true_b : ndarray (3,), the ideal rate (Earth rate), rad/s.
    f_true_b : ndarray (3,), the ideal specific force (+g up), m/s^2.
    """

    rate_hz: float
    dt: float
    dtheta_b: np.ndarray
    dv_b: np.ndarray
    saturated: np.ndarray
    w_true_b: np.ndarray
    f_true_b: np.ndarray

    @property
    def w_b(self):
        """Mean measured rate over each output interval, rad/s, shape (m, 3)."""
        return self.dtheta_b * self.rate_hz

    @property
    def f_b(self):
        """Mean measured specific force over each output interval, m/s^2, shape (m, 3)."""
        return self.dv_b * self.rate_hz


def static_record(
    spec,
    duration: float,
    dt: float = 1e-3,
    rate_hz: float = 200.0,
    seed=None,
    lat_deg: float = 45.0,
    progress: bool = False,
) -> StaticRecord:
    """Simulate an IMU at rest (axes on ENU) and return quantised output-rate increments.

    The ideal per-step input is constant: ``w = Earth rate`` at ``lat_deg``, ``f = (0, 0, g)`` with
    WGS-84 normal gravity.  It goes through :class:`ImuModel` at the physics step ``dt``; the
    readings of each output interval are summed times ``dt`` into increments and quantised with
    residual carry (LSBs of the spec).  This is the stand-in for the MuJoCo simulation.

    Parameters
    ----------
    spec : ImuSpec or str
    duration : float
        Record length, s.
    dt : float
        Physics step, s; ``1 / (rate_hz dt)`` must be an integer.
    rate_hz : float
        Output rate, Hz.
    seed : int, np.random.Generator or None
    lat_deg : float
        Latitude of the site, deg.
    progress : bool
        Show a tqdm progress bar (only if the run lasts more than a second).
    """
    for name, v in (("duration", duration), ("dt", dt), ("rate_hz", rate_hz)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} {v!r} must be a finite number > 0")
    ratio = 1.0 / (rate_hz * dt)
    m = int(round(ratio))
    if m < 1 or abs(ratio - m) > 1e-9 * ratio:
        raise ValueError(f"output rate {rate_hz:g} Hz must divide the physics rate {1.0 / dt:g} Hz exactly")
    n_out = int(math.floor(duration * rate_hz + 1e-9))
    if n_out < 1:
        raise ValueError(f"duration {duration:g} s is shorter than one output interval ({1.0 / rate_hz:g} s)")
    model = ImuModel(spec, dt, seed)
    lat = np.deg2rad(lat_deg)
    w_true = earth_rate_n(lat)
    f_true = np.array([0.0, 0.0, float(normal_gravity(lat))])
    q_gyro, q_accel = model.quantizers()
    dtheta, dv = np.empty((n_out, 3)), np.empty((n_out, 3))
    sat = np.zeros(n_out, dtype=bool)
    per_chunk = max(1, ImuModel.max_chunk // m)  # output samples per pass
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_out * m, unit="step", unit_scale=True, delay=1.0, desc=f"simulating {model.spec.name}")
    try:
        for s in range(0, n_out, per_chunk):
            e = min(n_out, s + per_chunk)
            k = (e - s) * m
            wm, fm, st = model.corrupt(np.broadcast_to(w_true, (k, 3)), np.broadcast_to(f_true, (k, 3)))
            dth = (wm * dt).reshape(e - s, m, 3).sum(axis=1)
            dvv = (fm * dt).reshape(e - s, m, 3).sum(axis=1)
            dtheta[s:e] = q_gyro(dth)[1] if q_gyro else dth
            dv[s:e] = q_accel(dvv)[1] if q_accel else dvv
            sat[s:e] = st.reshape(e - s, m).any(axis=1)
            if bar is not None:
                bar.update(k)
    finally:
        if bar is not None:
            bar.close()
    return StaticRecord(float(rate_hz), float(dt), dtheta, dv, sat, w_true, f_true)
