"""The Earth model against published constants, not against itself.

The scene sets MuJoCo's gravity from :func:`ins_testbed.models.earth.normal_gravity` and the alignment
tests build their specific force from it, so a wrong formula would cancel everywhere else: here it is
checked against NIMA TR8350.2 (WGS 84, 3rd ed., 2000) typed in as printed, and against the
International Gravity Formula 1980 (GRS 80), a series derived independently of Somigliana's closed form.
"""

import math

import numpy as np
import pytest

from ins_testbed.models import earth

# NIMA TR8350.2, tables 3.1 and 3.3 (the defining and derived constants, as printed)
GAMMA_EQUATOR = 9.7803253359  # m/s^2
GAMMA_POLE = 9.8321849378  # m/s^2
K_PRINTED = 0.00193185265241  # Somigliana's constant
E2_PRINTED = 0.00669437999013  # first eccentricity squared
OMEGA_PRINTED = 7292115.0e-11  # rad/s


def test_wgs84_constants_are_the_printed_ones():
    assert earth.OMEGA_IE == OMEGA_PRINTED
    assert earth.E2_WGS84 == pytest.approx(E2_PRINTED, abs=1e-13)
    # derived in earth.py from a, b and the gammas, which are printed to 1e-10 m/s^2: 6e-12 apart
    assert earth.K_SOMIGLIANA == pytest.approx(K_PRINTED, abs=2e-11)


@pytest.mark.parametrize("lat_deg", [-90.0, -60.0, -45.0, -10.0, 0.0, 10.0, 30.0, 45.0, 60.0, 75.0, 90.0])
def test_normal_gravity_is_somigliana_with_the_printed_constants(lat_deg):
    s2 = math.sin(math.radians(lat_deg)) ** 2
    want = GAMMA_EQUATOR * (1.0 + K_PRINTED * s2) / math.sqrt(1.0 - E2_PRINTED * s2)
    assert float(earth.normal_gravity(math.radians(lat_deg))) == pytest.approx(want, abs=1e-9)


def test_normal_gravity_at_the_equator_and_poles_and_against_the_1980_formula():
    assert float(earth.normal_gravity(0.0)) == pytest.approx(GAMMA_EQUATOR, abs=1e-12)
    assert float(earth.normal_gravity(math.pi / 2)) == pytest.approx(GAMMA_POLE, abs=1e-9)
    assert float(earth.normal_gravity(-math.pi / 2)) == pytest.approx(GAMMA_POLE, abs=1e-9)
    # International Gravity Formula 1980 (GRS 80): a truncated series, on an ellipsoid whose normal gravity
    # differs from WGS 84's by about 1e-6 m/s^2; a slip in a constant or a sin/cos would be 1e-3 or more.
    lat = np.radians(np.linspace(-90.0, 90.0, 37))
    s2 = np.sin(lat) ** 2
    igf = 9.780327 * (1.0 + 0.0053024 * s2 - 0.0000058 * np.sin(2.0 * lat) ** 2)
    np.testing.assert_allclose(earth.normal_gravity(lat), igf, atol=3e-6)
    assert np.all(np.diff(earth.normal_gravity(lat[18:])) > 0)  # grows from the equator to the pole


def test_earth_rate_in_enu_is_omega_cos_lat_north_and_sin_lat_up():
    for lat_deg in (-70.0, -5.0, 0.0, 33.0, 90.0):
        lat = math.radians(lat_deg)
        w = earth.earth_rate_n(lat)
        np.testing.assert_allclose(w, OMEGA_PRINTED * np.array([0.0, math.cos(lat), math.sin(lat)]), atol=1e-19)


def test_latitudes_beyond_the_poles_are_refused():
    for bad in (math.radians(90.001), float("nan"), float("inf")):
        with pytest.raises(ValueError, match="latitude"):
            earth.normal_gravity(bad)
