"""WGS-84 Earth constants and normal gravity: the one source of truth for the project.

Units: SI (m, s, rad).  The paper's rounded constants are kept beside them for reproducing its
tables, never for the simulation.
"""

from __future__ import annotations

import numpy as np

#: Earth rotation rate (WGS-84), rad/s.
OMEGA_IE = 7.292115e-5
#: Semi-major axis (WGS-84), m.
A_WGS84 = 6378137.0
#: Flattening (WGS-84).
F_WGS84 = 1.0 / 298.257223563
#: First eccentricity squared.
E2_WGS84 = F_WGS84 * (2.0 - F_WGS84)
#: Semi-minor axis, m.
B_WGS84 = A_WGS84 * (1.0 - F_WGS84)
#: Normal gravity at the equator and at the pole (WGS-84), m/s^2.
GAMMA_E = 9.7803253359
GAMMA_P = 9.8321849378
#: Somigliana's constant k = (b gamma_p - a gamma_e) / (a gamma_e).
K_SOMIGLIANA = (B_WGS84 * GAMMA_P - A_WGS84 * GAMMA_E) / (A_WGS84 * GAMMA_E)
#: Mean Earth radius used for the spherical rhumb line, m (IUGG R1 = (2a + b) / 3).
R_MEAN = (2.0 * A_WGS84 + B_WGS84) / 3.0

#: The paper's constants: g = 9.81 m/s^2 and Omega = 15.04 deg/h.
PAPER_G = 9.81
PAPER_OMEGA = np.deg2rad(15.04) / 3600.0


def check_latitude(lat_rad, name: str = "latitude"):
    """Raise ``ValueError`` unless every latitude is finite and within [-pi/2, pi/2] rad."""
    lat = np.asarray(lat_rad, dtype=float)
    bad = ~np.isfinite(lat) | (np.abs(lat) > np.pi / 2 + 1e-15)
    if np.any(bad):
        v = np.ravel(lat)[np.argmax(np.ravel(bad))]
        raise ValueError(f"{name} {np.rad2deg(v):.6g} deg is outside [-90, 90] deg or not finite")
    return lat


def normal_gravity(lat_rad):
    """WGS-84 normal gravity on the ellipsoid (Somigliana's closed formula), m/s^2.

    Parameters
    ----------
    lat_rad : float or array_like
        Geodetic latitude, rad, within [-pi/2, pi/2].
    """
    lat = check_latitude(lat_rad)
    s2 = np.sin(lat) ** 2
    return GAMMA_E * (1.0 + K_SOMIGLIANA * s2) / np.sqrt(1.0 - E2_WGS84 * s2)


def earth_rate_n(lat_rad):
    """Earth rate resolved in the local ENU frame, rad/s, shape (..., 3): (0, W cos(lat), W sin(lat))."""
    lat = check_latitude(lat_rad)
    z = np.zeros_like(lat)
    return OMEGA_IE * np.stack([z, np.cos(lat), np.sin(lat)], axis=-1)
