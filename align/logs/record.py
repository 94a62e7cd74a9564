"""The IMU record every log reader returns: :class:`ImuLog`, in SI units and the log's own IMU frame."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ImuLog:
    """An IMU record read by :func:`align.logs.read_log`, in SI units and the log's own IMU frame.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time at the end of each sample interval, s.
    w_b : ndarray, shape (n, 3)
        Mean angular rate over each interval, IMU frame, rad/s.
    f_b : ndarray, shape (n, 3)
        Mean specific force over each interval, IMU frame, m/s^2 (points up at rest).
    dt : float
        Nominal sample interval, s.
    format : str
        ``"csv-rates"``, ``"csv-increments"`` or ``"psins-imu"``.
    path : str
        The file read.
    t_start : float
        Start of the first sample interval, s: ``t[0] - dt`` for CSV, ``t0`` for PSINS.
    position : tuple or None
        ``(lat_rad, lon_rad, height_m)`` recorded in the file; ``lon_rad`` and ``height_m`` may be
        None (CSV without ``lon_deg`` / ``height_m``).  None when the file has no position.
    initial_attitude : tuple or None
        ``(azimuth, pitch, roll)``, rad, of the IMU frame as recorded, :mod:`models.frames`
        convention (a PSINS attitude is converted).  None when the file has none.
    meta : dict
        Everything else: ``body_frame`` (a description of the IMU frame), ``position_deg``
        ``(lat_deg, lon_deg, height_m)`` and ``attitude_deg`` ``(azimuth_deg, pitch_deg, roll_deg)``
        in degrees as written (None when absent; a PSINS attitude converted), and per format the
        headers, units and comments (CSV) or ``psins_attitude_deg``, ``velocity_enu_mps``,
        ``t0_s``, ``ts_s``, ``g_mps2``, scale factors, ``time_dither`` and comments (PSINS).
    """

    t: np.ndarray
    w_b: np.ndarray
    f_b: np.ndarray
    dt: float
    format: str
    path: str
    t_start: float
    position: tuple | None = None
    initial_attitude: tuple | None = None
    meta: dict = field(default_factory=dict)

    @property
    def samples(self) -> int:
        """Number of samples."""
        return int(self.t.shape[0])

    @property
    def intervals(self) -> np.ndarray:
        """Length of each sample interval, s, shape (n,): ``diff(t)``, the first one ``t[0] - t_start``."""
        return np.diff(self.t, prepend=self.t_start)

    @property
    def duration(self) -> float:
        """Total time covered by the samples, s: ``t[-1] - t_start``."""
        return float(self.t[-1] - self.t_start)

    def mean(self):
        """Time-weighted means over the whole record: ``(f_b, w_b)``, shapes (3,), m/s^2 and rad/s.

        Each sample is weighted by its interval, so that for increments the mean is the total
        increment over the total time.
        """
        iv = self.intervals[:, None]
        total = float(np.sum(iv))
        return np.sum(self.f_b * iv, axis=0) / total, np.sum(self.w_b * iv, axis=0) / total
