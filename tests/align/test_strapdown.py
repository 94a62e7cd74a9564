"""The b0 strapdown integration and the Earth's loci: closed forms, chunk invariance, refusals."""

from decimal import Decimal, getcontext
from math import factorial

import numpy as np
import pytest

from ins_testbed.align.strapdown import (
    BLOCK,
    StrapdownB0,
    _qmul_cf,
    dcm_n_i0,
    loci_basis,
    loci_i0,
    loci_i0_dlat,
    quat_from_rotvec,
    quat_mul,
    quat_to_rotvec,
    rotvec_to_dcm,
)
from ins_testbed.models.earth import OMEGA_IE, normal_gravity
from ins_testbed.models.frames import quat_to_dcm

from .sway_support import ROCKING, D, Sway, cached_record, sway_record


def _truth_loci(rec, t, observation):
    """C_i0^b0 g r(t): the loci in b0 of an IMU without lever arm (closed form)."""
    g = normal_gravity(rec.lat)
    return g * loci_i0(loci_basis(t, observation), rec.lat) @ rec.dcm(0.0)


@pytest.mark.parametrize("rocking", [False, True], ids=["still", "rocking"])
def test_attitude_and_loci_match_the_closed_form(rocking):
    """C_b^b0 = C_n^b(0) C_n^i0(t) C_b^n(t); v^b0 = C_i0^b0 g r(t) (no lever arm, so the loci are exact)."""
    sway = Sway(ROCKING.rocking, ROCKING.steps) if rocking else Sway()  # no lever arm
    rec = sway_record(D(45.0), 130.0, sway=sway)
    st = StrapdownB0(rec.dt).update(rec.dtheta_b, rec.dvel_b)
    t = st.index * rec.dt
    k = np.arange(199, rec.n, 500)
    c_true = rec.dcm(0.0).T @ dcm_n_i0(t[k], rec.lat) @ rec.dcm(t[k])
    att = np.max(np.abs(quat_to_dcm(st.q[k]) - c_true))
    v_err = np.max(np.linalg.norm(st.v_b0[k] - _truth_loci(rec, t[k], "velocity"), axis=-1))
    p_err = np.max(np.linalg.norm(st.p_b0[k] - _truth_loci(rec, t[k], "position"), axis=-1))
    print(f"\n{'rocking' if rocking else 'still'}: |C_b^b0| {att:.2e}, v^b0 {v_err:.2e} m/s, p^b0 {p_err:.2e} m")
    assert att < 1e-11
    # Rocking: the one-plus-previous sculling leaves a drift of order theta^2 g (w dt)^2 / 12 = 6e-9 m/s^2
    # (0.08 deg at up to 1.9 Hz, dt 5 ms), 8e-7 m/s over 130 s.  At rest only rounding is left.
    assert v_err < (1e-6 if rocking else 1e-10)
    assert p_err < (1e-4 if rocking else 1e-6)


def test_any_chunking_is_bit_identical():
    rec = cached_record(30.0, 20.0, rocking=True)
    whole = StrapdownB0(rec.dt).update(rec.dtheta_b, rec.dvel_b)
    rng = np.random.default_rng(4)
    for sizes in ([1, BLOCK - 1, 1, BLOCK, BLOCK + 1], list(rng.integers(0, 700, 60)), [0, 3]):
        sd = StrapdownB0(rec.dt)
        parts, s = [], 0
        for m in [*sizes, rec.n]:
            e = min(rec.n, s + int(m))
            parts.append(sd.update(rec.dtheta_b[s:e], rec.dvel_b[s:e]))
            s = e
            if s == rec.n:
                break
        for field in ("index", "q", "dv_b0", "v_b0", "p_b0"):
            assert np.array_equal(np.concatenate([getattr(p, field) for p in parts]), getattr(whole, field)), field


def _exact(tau: float):
    """tau - sin(tau) and tau^2/2 - (1 - cos tau) to 50 digits."""
    getcontext().prec = 60
    x = Decimal(tau)
    sin_minus = sum((-1) ** (n + 1) * x ** (2 * n + 1) / factorial(2 * n + 1) for n in range(1, 40))
    cos_minus = sum((-1) ** n * x ** (2 * n) / factorial(2 * n) for n in range(2, 40))
    return float(sin_minus), float(cos_minus)


def test_loci_basis_is_exact_where_the_differences_cancel():
    for t in (1e-3, 1.0, 300.0, 3600.0, 13000.0, 20000.0):  # tau from 7e-8 to 1.46 rad
        tau = OMEGA_IE * t
        b_v, b_p = loci_basis(t, "velocity"), loci_basis(t, "position")
        sm, cm = _exact(tau)
        assert b_v[2] * OMEGA_IE == pytest.approx(sm, rel=1e-15)
        assert b_p[1] * OMEGA_IE**2 == pytest.approx(sm, rel=1e-15)
        assert b_p[2] * OMEGA_IE**2 == pytest.approx(cm, rel=1e-15)
        assert b_v[0] == pytest.approx(np.sin(tau) / OMEGA_IE, rel=1e-15)


def test_loci_are_integrals_of_gravity_turning_about_the_polar_axis():
    """d/dt v^i0 = g C_n^i0(t) up, d/dt p^i0 = v^i0 (central differences), and d/dlat by differences."""
    lat, t, h = D(-37.0), 1500.0, 1e-2
    up = np.array([0.0, 0.0, 1.0])
    v = [loci_i0(loci_basis(t + s, "velocity"), lat) for s in (-h, h)]
    p = [loci_i0(loci_basis(t + s, "position"), lat) for s in (-h, h)]
    assert np.allclose((v[1] - v[0]) / (2 * h), dcm_n_i0(t, lat) @ up, rtol=0, atol=1e-9)
    assert np.allclose((p[1] - p[0]) / (2 * h), loci_i0(loci_basis(t, "velocity"), lat), rtol=1e-9)
    b = loci_basis(t, "velocity")
    num = (loci_i0(b, lat + 1e-6) - loci_i0(b, lat - 1e-6)) / 2e-6
    assert np.allclose(loci_i0_dlat(b, lat), num, rtol=1e-7)


def test_quaternion_helpers_agree_with_frames():
    rng = np.random.default_rng(2)
    axis = rng.standard_normal((50, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    phi = axis * np.array([1e-9, 1e-4, 0.5, 2.0, 3.1]).repeat(10)[:, None]  # angles below pi
    q = quat_from_rotvec(phi)
    assert np.allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-15)
    assert np.allclose(quat_to_rotvec(q), phi, rtol=1e-12, atol=1e-20)
    a, b = quat_from_rotvec(phi[:25]), quat_from_rotvec(phi[25:])
    assert np.allclose(quat_to_dcm(quat_mul(a, b)), rotvec_to_dcm(phi[:25]) @ rotvec_to_dcm(phi[25:]), atol=1e-14)


@pytest.mark.parametrize(
    ("shape_a", "shape_b"),
    [
        ((4, 3, 50), (4, 3, 50)),
        ((4, 3, 1), (4, 3, 50)),
        ((4, 7), (4, 7)),
        ((4,), (4,)),
        ((4, 9), (4,)),
        ((4,), (4, 3, 5)),
    ],
)
def test_component_first_product_has_quat_mul_bits(shape_a, shape_b):
    """The block scan's product, component first and broadcasting, is quat_mul's to the bit (signed zeros
    included): the chunk invariance and the recorded results rest on it."""
    rng = np.random.default_rng(3)
    a, b = rng.standard_normal(shape_a), rng.standard_normal(shape_b)
    a.flat[:2] = 0.0
    b.flat[1:3] = -0.0
    got = _qmul_cf(a, b)
    want = np.moveaxis(quat_mul(*np.broadcast_arrays(np.moveaxis(a, 0, -1), np.moveaxis(b, 0, -1))), -1, 0)
    assert got.shape == want.shape
    assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))


@pytest.mark.parametrize(
    ("dt", "th", "dv", "match"),
    [
        (0.0, np.zeros((2, 3)), np.zeros((2, 3)), r"dt = 0.0 s must be finite, > 0"),
        (np.nan, np.zeros((2, 3)), np.zeros((2, 3)), r"dt = nan s"),
        ("fast", np.zeros((2, 3)), np.zeros((2, 3)), r"dt = 'fast' must be a number"),
        (0.01, np.zeros((2, 3)), np.zeros((3, 3)), r"dtheta_b of shape \(2, 3\) and dvel_b of shape \(3, 3\)"),
        (0.01, np.zeros(3), np.zeros(3), r"dtheta_b must have shape \(n, 3\)"),
        (0.01, [[0, 0, 0], [0, np.nan, 0]], np.zeros((2, 3)), r"dtheta_b sample 1 = \[0.0, nan, 0.0\] rad"),
        (0.01, np.zeros((2, 3)), [[0, 0, np.inf], [0, 0, 0]], r"dvel_b sample 0 = \[0.0, 0.0, inf\] m/s"),
    ],
)
def test_bad_inputs_name_the_value(dt, th, dv, match):
    with pytest.raises(ValueError, match=match):
        StrapdownB0(dt).update(th, dv)
