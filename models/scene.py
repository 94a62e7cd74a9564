"""Build the alignment scene: the vehicle of ``models/vehicle`` parked on a rotating Earth.

The scene is edited through :class:`mujoco.MjSpec` (never by formatting XML): gravity, the ground
slope, the vehicle's pose, the IMU mounting, the spring preload and the parking hold are set from a
:class:`Site` and an :class:`ImuMount`.  The Earth is a mocap body, not a joint: its pose is prescribed
at every physics step by the run loop (:meth:`Scene.earth_quat`: turned by ``OMEGA_IE * t`` about the
site's polar axis), so nothing the vehicle does can change its rate.

Frames (see :mod:`models.frames`): the world frame is inertial and equals the local ENU frame of the
site at t = 0; the Earth body's frame *is* that ENU frame for all t; the chassis frame is FLU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from ins_testbed.models import earth, frames, vehicles
from ins_testbed.models.timestep import MAX_TIMESTEP_S, MIN_TIMESTEP_S

VEHICLE_DIR = Path(__file__).resolve().parent / "vehicle"
#: The default vehicle's (the sedan's) scene file.
SCENE_XML = VEHICLE_DIR / "scene.xml"


#: Steepest ground the parking hold is rated for, deg (angle between the ground normal and the
#: vertical).  Beyond it a real parked car slides or tips its load; the testbed refuses it.
MAX_SLOPE_DEG = 15.0

#: The sedan's held wheels and their suspension joints (its ``testbed_hold`` text and the joints on them).
WHEELS = ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr")
SUSPENSION = ("susp_fl", "susp_fr", "susp_rl", "susp_rr")


def _finite(name: str, value: float, unit: str = "") -> float:
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} {value!r}{unit} is not finite")
    return v


@dataclass(frozen=True)
class ImuMount:
    """Where and how the IMU sits on the chassis.

    Attributes
    ----------
    lever_arm_m : (3,) float
        IMU site position in the chassis frame (FLU), m.
    euler_deg : (3,) float
        Mounting rotation (roll, pitch, yaw), deg: ``dcm_bs = Rz(yaw) Ry(pitch) Rx(roll)`` maps
        IMU-frame vectors to the chassis frame.
    """

    lever_arm_m: tuple[float, float, float] = (0.0, 0.0, 0.6)
    euler_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        for name, vec in (("IMU lever arm", self.lever_arm_m), ("IMU mounting angle", self.euler_deg)):
            if len(vec) != 3:
                raise ValueError(f"{name} needs 3 values, got {len(vec)}")
            for v in vec:
                _finite(name, v)
        if max(abs(v) for v in self.lever_arm_m) > 3.0:
            raise ValueError(f"IMU lever arm {self.lever_arm_m} m is outside the vehicle (|component| <= 3 m)")

    @property
    def dcm_bs(self) -> np.ndarray:
        """IMU-to-chassis DCM, (3, 3)."""
        r, p, y = np.deg2rad(self.euler_deg)
        return frames.rot_z(y) @ frames.rot_y(p) @ frames.rot_x(r)


@dataclass(frozen=True)
class Site:
    """Where the vehicle is parked and how.

    Attributes
    ----------
    lat_deg, lon_deg : float
        Geodetic latitude in [-90, 90] deg and longitude in [-180, 360) deg of the site.  Longitude
        is only reported: it cannot be sensed inertially.
    azimuth_deg : float
        Heading of the chassis x-axis (forward), clockwise from true north, deg.
    slope_pitch_deg, slope_roll_deg : float
        Ground slope under the vehicle, deg: the grade along the vehicle's heading (nose up
        positive) and across it (right side down positive).  The combined tilt must not exceed
        :data:`MAX_SLOPE_DEG`.
    """

    lat_deg: float = 50.0
    lon_deg: float = 30.0
    azimuth_deg: float = 37.0
    slope_pitch_deg: float = 0.0
    slope_roll_deg: float = 0.0

    def __post_init__(self):
        lat = _finite("latitude", self.lat_deg, " deg")
        if abs(lat) > 90.0:
            raise ValueError(f"latitude {lat:g} deg is outside [-90, 90] deg")
        lon = _finite("longitude", self.lon_deg, " deg")
        if not -180.0 <= lon < 360.0:
            raise ValueError(f"longitude {lon:g} deg is outside [-180, 360) deg")
        _finite("azimuth", self.azimuth_deg, " deg")
        sp = _finite("slope pitch", self.slope_pitch_deg, " deg")
        sr = _finite("slope roll", self.slope_roll_deg, " deg")
        if self.tilt_deg > MAX_SLOPE_DEG + 1e-9:
            raise ValueError(
                f"ground slope (pitch {sp:g} deg, roll {sr:g} deg) tilts {self.tilt_deg:.3g} deg, beyond the "
                f"{MAX_SLOPE_DEG:g} deg the parking hold supports"
            )

    @property
    def lat_rad(self) -> float:
        return math.radians(self.lat_deg)

    @property
    def tilt_deg(self) -> float:
        """Angle between the ground normal and the local vertical, deg."""
        c = math.cos(math.radians(self.slope_pitch_deg)) * math.cos(math.radians(self.slope_roll_deg))
        return math.degrees(math.acos(min(1.0, c)))

    @property
    def dcm_n_ground(self) -> np.ndarray:
        """Ground-surface frame to ENU, (3, 3): the chassis attitude before suspension sag."""
        return frames.dcm_from_euler(
            math.radians(self.azimuth_deg), math.radians(self.slope_pitch_deg), math.radians(self.slope_roll_deg)
        )

    @property
    def earth_axis_n(self) -> np.ndarray:
        """Unit polar axis in ENU, (3,)."""
        return np.array([0.0, math.cos(self.lat_rad), math.sin(self.lat_rad)])

    @property
    def gravity_m_s2(self) -> float:
        """WGS-84 normal gravity at the site, m/s^2."""
        return float(earth.normal_gravity(self.lat_rad))


@dataclass(frozen=True)
class Scene:
    """A compiled scene and what the run loop needs to know about it."""

    model: mujoco.MjModel
    site: Site
    mount: ImuMount
    spec: mujoco.MjSpec = field(repr=False)
    #: The vehicle parked (:class:`~ins_testbed.models.vehicles.Vehicle`; None: the sedan).
    vehicle: vehicles.Vehicle | None = field(repr=False, default=None)
    #: Unit polar axis in ENU (3,) and normal gravity (m/s^2), cached from the site.
    axis_n: np.ndarray = field(repr=False, default=None)
    g_m_s2: float = float("nan")

    def __post_init__(self):
        k = self.site.earth_axis_n
        g_n = np.array([0.0, 0.0, -self.site.gravity_m_s2])
        object.__setattr__(self, "axis_n", k)
        object.__setattr__(self, "g_m_s2", self.site.gravity_m_s2)
        # Rodrigues terms of g_n about the polar axis: g(a) = g_perp cos a + k x g sin a + g_par.
        object.__setattr__(self, "_g_terms", (g_n - k * (k @ g_n), np.cross(k, g_n), k * (k @ g_n)))

    def sensor_slice(self, name: str) -> slice:
        """Columns of ``data.sensordata`` holding sensor ``name``."""
        s = self.model.sensor(name)
        return slice(int(s.adr[0]), int(s.adr[0] + s.dim[0]))

    @property
    def earth_mocap_id(self) -> int:
        return int(self.model.body("earth").mocapid[0])

    def earth_quat(self, t_s) -> np.ndarray:
        """Orientation of the Earth body in the inertial world frame at times ``t_s`` (s): (..., 4) w,x,y,z.

        The Earth has turned by ``OMEGA_IE * t`` about the polar axis through the site.
        """
        half = 0.5 * earth.OMEGA_IE * np.asarray(t_s, dtype=float)
        sin = np.sin(half)
        out = np.empty((*half.shape, 4))
        out[..., 0] = np.cos(half)
        for i in range(3):  # column by column: the products of sin (..., 1) * axis (3,), without the broadcast
            out[..., i + 1] = sin * self.axis_n[i]
        return out

    def gravity_world(self, t_s) -> np.ndarray:
        """Gravity in the inertial world frame at times ``t_s`` (s), m/s^2, (..., 3).

        Constant in the Earth (ENU) frame: (0, 0, -g(lat)), turned with the Earth (Rodrigues).
        """
        return self.gravity_turned(earth.OMEGA_IE * np.asarray(t_s, dtype=float))

    def gravity_turned(self, angle_rad) -> np.ndarray:
        """The ENU gravity vector (0, 0, -g) turned about the polar axis by ``angle_rad``, (..., 3)."""
        a = np.asarray(angle_rad, dtype=float)
        cos, sin = np.cos(a), np.sin(a)
        g_perp, k_x_g, g_par = self._g_terms
        out = np.empty((*a.shape, 3))
        for i in range(3):  # column by column: the same products and sums as the (..., 3) broadcast, faster
            out[..., i] = (g_perp[i] * cos + k_x_g[i] * sin) + g_par[i]
        return out

    def initial_state(self, data: mujoco.MjData) -> None:
        """Reset ``data`` to the parked pose, everything turning rigidly with the Earth."""
        m = self.model
        mujoco.mj_resetData(m, data)
        w_n = earth.OMEGA_IE * self.site.earth_axis_n
        data.mocap_quat[self.earth_mocap_id] = self.earth_quat(0.0)
        free = m.joint("chassis_free")
        qa, da = int(free.qposadr[0]), int(free.dofadr[0])
        p = data.qpos[qa : qa + 3].copy()
        r_wb = frames.quat_to_dcm(data.qpos[qa + 3 : qa + 7])
        data.qvel[da : da + 3] = np.cross(w_n, p)  # world-frame linear velocity of the body origin
        data.qvel[da + 3 : da + 6] = r_wb.T @ w_n  # free-joint angular velocity is in the body frame
        m.opt.gravity[:] = self.gravity_world(0.0)
        mujoco.mj_forward(m, data)


def build_scene(site: Site | None = None, mount: ImuMount | None = None, timestep: float = 1e-3, vehicle=None) -> Scene:
    """Compile the scene for a site, an IMU mounting, a physics timestep (s) and a vehicle.

    ``vehicle`` is a shipped name (``sedan``, ``truck``), an MJCF file that meets the contract of
    :mod:`ins_testbed.models.vehicles`, a :class:`~ins_testbed.models.vehicles.Vehicle`, or None (the sedan).

    Raises
    ------
    ValueError
        For a timestep outside [:data:`MIN_TIMESTEP_S`, :data:`MAX_TIMESTEP_S`], bad site / mounting values or a
        vehicle that breaks the contract.
    """
    site = site or Site()
    mount = mount or ImuMount()
    ts = _finite("timestep", timestep, " s")
    if not MIN_TIMESTEP_S <= ts <= MAX_TIMESTEP_S:
        raise ValueError(f"timestep {ts:g} s is outside [{MIN_TIMESTEP_S:g}, {MAX_TIMESTEP_S:g}] s")
    v = vehicle if isinstance(vehicle, vehicles.Vehicle) else vehicles.load_vehicle(vehicle)

    spec = vehicles.scene_spec(v)
    spec.option.timestep = ts
    g = site.gravity_m_s2
    spec.option.gravity = [0.0, 0.0, -g]

    r_ng = site.dcm_n_ground
    ground = spec.geom("ground")
    ground.quat = frames.dcm_to_quat(r_ng)
    ground.pos = r_ng @ np.array([0.0, 0.0, -ground.size[2]])

    chassis = spec.body("chassis")
    chassis.pos = [0.0, 0.0, 0.0]
    chassis.quat = frames.dcm_to_quat(r_ng)

    imu = spec.site("imu")
    imu.pos = list(mount.lever_arm_m)
    imu.quat = frames.dcm_to_quat(mount.dcm_bs)

    _preload(spec, v, g, math.cos(math.radians(site.tilt_deg)))
    _hold(spec, v)

    model = spec.compile()
    return Scene(model=model, site=site, mount=mount, spec=spec, vehicle=v)


def _preload(spec: mujoco.MjSpec, v: vehicles.Vehicle, g: float, cos_tilt: float) -> None:
    """Set the suspension's spring preload: static ride height at q = 0 for the gravity ``g`` (m/s^2) along the
    chassis z-axis (``cos_tilt`` of the slope), the sprung weight shared as a rigid body's statics give it."""
    if not v.suspension:
        return
    m = spec.compile()
    c = m.body("chassis").id
    sprung = np.nonzero(m.body_weldid == m.body_weldid[c])[0]
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    r_wc = d.xmat[c].reshape(3, 3)
    # centres of mass in the chassis frame: the chassis's own from its model, the welded payload's from kinematics
    com = np.array([m.body_ipos[c] if b == c else r_wc.T @ (d.xipos[b] - d.xpos[c]) for b in sprung])
    masses = m.body_mass[sprung]
    mass = masses.sum()
    weight = mass * g * cos_tilt
    com_xy = (masses[:, None] * com[:, :2]).sum(axis=0) / mass
    joints = [m.joint(n) for n in v.suspension]
    k = np.array([float(j.stiffness[0]) for j in joints])
    xy = np.array([m.body_pos[int(j.bodyid[0])][:2] for j in joints])  # children of the chassis: its frame
    for name, dq in zip(v.suspension, static_deflection(k, xy, weight, com_xy)):
        spec.joint(name).springref = -dq


def static_deflection(k, xy, weight: float, com_xy) -> np.ndarray:
    """Static compression (m) of vertical springs of stiffness ``k`` (N/m, (n,)) at points ``xy`` (m, (n, 2)) under a
    rigid body of ``weight`` (N) whose centre of mass is above ``com_xy`` (m, (2,)).

    The body heaves by ``a`` and tilts by ``(b, c)`` about the springs' stiffness centre (the k-weighted mean of
    ``xy``): compression ``a + b x' + c y'``, with the spring forces balancing the weight and its moments
    (least squares where the springs lie in a line).
    """
    k, xy = np.asarray(k, dtype=float), np.asarray(xy, dtype=float)
    ksum = k.sum()
    centre = (k[:, None] * xy).sum(axis=0) / ksum
    r = xy - centre
    tilt = np.linalg.lstsq(np.einsum("i,ij,ik->jk", k, r, r), weight * (np.asarray(com_xy) - centre), rcond=None)[0]
    return weight / ksum + r @ tilt


def _hold(spec: mujoco.MjSpec, v: vehicles.Vehicle) -> None:
    """The parking hold: each held body pinned at its origin to the ground body (the chassis itself: welded)."""
    for name in v.hold:
        eq = spec.add_equality()
        eq.name = f"hold_{name}"
        eq.type = mujoco.mjtEq.mjEQ_WELD if name == "chassis" else mujoco.mjtEq.mjEQ_CONNECT
        eq.objtype = mujoco.mjtObj.mjOBJ_BODY
        eq.name1 = name
        eq.name2 = "earth"
        eq.data[:3] = 0.0  # anchor at the body's origin, in its frame
        if name == "chassis":
            eq.data[3:10] = 0.0  # relative pose: the one at the parked pose
            eq.data[10] = 1.0  # torque scale
        eq.solref = [0.005, 1.0]
