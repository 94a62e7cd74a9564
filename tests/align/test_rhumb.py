"""Rhumb-line longitude (7)-(10) and its error (11) against quadrature of the ODE and series."""

import numpy as np
import pytest

from ins_testbed.align import isometric_latitude, longitude_error, rhumb_longitude
from ins_testbed.models.earth import E2_WGS84

D = np.deg2rad
NODES, WEIGHTS = np.polynomial.legendre.leggauss(64)

#: (lat0, lat, azimuth), deg: short and long legs, both hemispheres, crossing the equator.
LEGS = [
    (50.0, 48.0, -58.0),
    (50.0, 46.0, 30.0),
    (-60.0, 75.0, 10.0),
    (0.0, -40.0, 135.0),
    (20.0, 21.0, 89.0),
    (-80.0, -70.0, -170.0),
    (35.0, 35.5, 200.0),
]


def quadrature(integrand, a, b):
    """Gauss-Legendre integral of integrand over [a, b] (64 nodes: exact to round-off for these smooth legs)."""
    x = (b - a) / 2 * NODES + (a + b) / 2
    return (b - a) / 2 * np.sum(WEIGHTS * integrand(x))


@pytest.mark.parametrize("leg", LEGS)
def test_exact_rhumb_equals_quadrature_of_ode_6(leg):
    """(6): d(lambda)/d(phi) = tan(K) / cos(phi) on the sphere."""
    lat0, lat, az = D(leg)
    expect = 0.3 + np.tan(az) * quadrature(lambda p: 1.0 / np.cos(p), lat0, lat)
    assert rhumb_longitude(lat0, 0.3, lat, az) == pytest.approx(expect, abs=1e-9)


@pytest.mark.parametrize("leg", LEGS)
def test_ellipsoid_rhumb_equals_quadrature_of_its_ode(leg):
    """WGS-84: d(lambda)/d(phi) = tan(A) (1 - e^2) / ((1 - e^2 sin^2 phi) cos phi), geodetic phi."""
    lat0, lat, az = D(leg)
    dpsi = quadrature(lambda p: (1 - E2_WGS84) / ((1 - E2_WGS84 * np.sin(p) ** 2) * np.cos(p)), lat0, lat)
    assert rhumb_longitude(lat0, -1.0, lat, az, method="ellipsoid") == pytest.approx(-1.0 + np.tan(az) * dpsi, abs=1e-9)


def test_isometric_latitude_on_a_sphere_is_the_mercator_ordinate():
    lat = D(np.array([-75.0, -10.0, 0.0, 33.0, 84.0]))
    assert isometric_latitude(lat, e2=0.0) == pytest.approx(np.log(np.tan(lat / 2 + np.pi / 4)), abs=1e-14)


def test_sphere_vs_ellipsoid_gap_is_about_e2_cos2_lat():
    """d(psi)/d(phi) = sec(phi) (1 - e^2 cos^2 phi + O(e^4)): the ellipsoid leg is shorter by e^2 cos^2 phi."""
    lat0, lat, az = D(50.0), D(48.0), D(-58.0)
    sphere = rhumb_longitude(lat0, 0.0, lat, az, "exact")
    ellipsoid = rhumb_longitude(lat0, 0.0, lat, az, "ellipsoid")
    assert 1 - ellipsoid / sphere == pytest.approx(E2_WGS84 * np.cos(D(49.0)) ** 2, rel=0.02)


@pytest.mark.parametrize("method, extra", [("taylor", 1.0), ("mean", 0.0)])
def test_approximations_differ_from_exact_by_the_third_order_term(method, extra):
    """Series about the mid-latitude m, d = phi - phi0.

    (7) = tanA [d sec m + d^3/24 sec m (sec^2 m + tan^2 m)], (8) = tanA (d - d^3/24) sec m and
    (9) = tanA d sec m, so approx - exact = -tanA d^3/24 sec m (extra + sec^2 m + tan^2 m).
    """
    lat0, az = D(50.0), D(40.0)
    for d in D([0.5, -1.0, 1.5]):
        m = lat0 + d / 2
        series = -np.tan(az) * d**3 / 24 / np.cos(m) * (extra + 1 / np.cos(m) ** 2 + np.tan(m) ** 2)
        got = rhumb_longitude(lat0, 0.0, lat0 + d, az, method) - rhumb_longitude(lat0, 0.0, lat0 + d, az)
        assert got == pytest.approx(series, rel=1e-3)


@pytest.mark.parametrize("leg", LEGS[:4])
def test_longitude_error_11_is_the_differential_of_7(leg):
    lat0, lat, az = D(leg)
    h = 1e-6
    d_dazimuth = (rhumb_longitude(lat0, 0.0, lat, az + h) - rhumb_longitude(lat0, 0.0, lat, az - h)) / (2 * h)
    d_dlat = (rhumb_longitude(lat0, 0.0, lat + h, az) - rhumb_longitude(lat0, 0.0, lat - h, az)) / (2 * h)
    assert longitude_error(lat0, lat, az, 1.0, 0.0) == pytest.approx(d_dazimuth, rel=1e-7)
    assert longitude_error(lat0, lat, az, 0.0, 1.0) == pytest.approx(d_dlat, rel=1e-7)


def test_rhumb_is_vectorised_and_unwrapped():
    lat = D(np.array([46.0, 47.0, 48.0]))[:, None]
    az = D(np.array([-60.0, 0.0, 60.0]))
    lon = rhumb_longitude(D(50.0), D(179.0), lat, az)
    assert lon.shape == (3, 3)
    assert np.all(lon[:, 1] == D(179.0))
    assert np.all(lon[:, 0] > np.pi)  # south-west of a point at 179 deg E on course -60 deg: beyond 180 deg


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(lat0=D(91.0)), "lat0 91 deg must lie within"),
        (dict(lat=D(-90.0)), "lat -90 deg must lie within"),
        (dict(azimuth=D(90.0)), "azimuth 90 deg: a course along a parallel leaves the rhumb formula undefined"),
        (dict(azimuth=D(-90.0)), "azimuth -90 deg: a course along a parallel"),
        (dict(azimuth=D(270.0)), "azimuth 270 deg: a course along a parallel"),
        (dict(lon0=np.nan), "lon0 = nan rad is not finite"),
        (dict(lat=np.inf), "lat = inf rad is not finite"),
        (dict(method="vincenty"), "method 'vincenty' is not one of exact, taylor, mean, ellipsoid"),
    ],
)
def test_rhumb_bad_inputs(kwargs, message):
    args = dict(lat0=D(50.0), lon0=D(30.0), lat=D(48.0), azimuth=D(-58.0)) | kwargs
    with pytest.raises(ValueError, match=message):
        rhumb_longitude(**args)


def test_longitude_error_bad_inputs():
    with pytest.raises(ValueError, match="azimuth 90 deg"):
        longitude_error(D(50.0), D(48.0), D(90.0), 1.0, 1.0)
    with pytest.raises(ValueError, match="d_lat = nan is not finite"):
        longitude_error(D(50.0), D(48.0), D(-58.0), 1.0, np.nan)


@pytest.mark.parametrize("lat0_deg,lat_deg", [(89.99999999, 50.0), (50.0, -89.95), (89.99999999, 89.99999999)])
def test_rhumb_refuses_latitudes_where_it_is_numerically_meaningless(lat0_deg, lat_deg):
    """Near a pole the Mercator ordinate is infinite or all rounding: refused with the bound, never inf/NaN."""
    lat0, lat = np.radians(lat0_deg), np.radians(lat_deg)
    with pytest.raises(ValueError, match=r"within \+-89.9 deg"):
        rhumb_longitude(lat0, 0.0, lat, np.radians(30.0))
    with pytest.raises(ValueError, match=r"within \+-89.9 deg"):
        longitude_error(lat0, lat, np.radians(30.0), 1.0, 1.0)


def test_rhumb_is_finite_up_to_the_bound():
    lat = np.radians(89.9)
    for method in ("exact", "taylor", "mean", "ellipsoid"):
        assert np.isfinite(rhumb_longitude(lat, 0.0, lat - 1e-3, np.radians(30.0), method))
