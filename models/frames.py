"""Frame and attitude conventions, stated once for the whole project.

* Navigation frame ``n``: local ENU (x east, y north, z up), fixed to the Earth at the site.
* Vehicle body frame ``b``: FLU (x forward, y left, z up), the chassis frame of the MJCF model.
* IMU frame ``s``: the frame of the IMU site; any mounting relative to ``b``.
* ``dcm_nb`` maps body vectors to ENU: ``v_n = dcm_nb @ v_b``.
* Euler angles of any frame ``x`` relative to ENU, for ``dcm_nx = Rz(pi/2 - azimuth) Ry(-pitch) Rx(roll)``:
    - azimuth: heading of the frame's x-axis, clockwise from true north, in [0, 2 pi);
    - pitch: x-axis above the horizon positive (nose up), in [-pi/2, pi/2];
    - roll: rotation about x, right-hand positive: for FLU, right side down, in (-pi, pi].
* Quaternions are scalar-first (w, x, y, z) as in MuJoCo; Rerun wants (x, y, z, w): convert with
  :func:`quat_wxyz_to_xyzw` and nowhere else.
"""

from __future__ import annotations

import numpy as np


def rot_x(a):
    """Rotation matrix about x by angle ``a`` (rad), shape (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(a):
    """Rotation matrix about y by angle ``a`` (rad), shape (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(a):
    """Rotation matrix about z by angle ``a`` (rad), shape (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def dcm_from_euler(azimuth, pitch, roll):
    """Body-to-ENU DCM from azimuth (clockwise from north), pitch and roll, rad: (..., 3, 3)."""
    return rot_z(np.pi / 2 - np.asarray(azimuth, float)) @ rot_y(-np.asarray(pitch, float)) @ rot_x(roll)


def euler_from_dcm(dcm_nx):
    """Azimuth, pitch, roll (rad) of a frame from its to-ENU DCM (..., 3, 3).

    Azimuth is wrapped to [0, 2 pi).  Near pitch = +-90 deg azimuth and roll are not separable.
    """
    r = np.asarray(dcm_nx, dtype=float)
    azimuth = np.mod(np.arctan2(r[..., 0, 0], r[..., 1, 0]), 2 * np.pi)
    pitch = np.arcsin(np.clip(r[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(r[..., 2, 1], r[..., 2, 2])
    return azimuth, pitch, roll


def quat_to_dcm(q_wxyz):
    """DCM (..., 3, 3) from unit quaternions (..., 4), scalar first (MuJoCo order)."""
    q = np.asarray(q_wxyz, dtype=float)
    # normalised component by component: the bits of q / np.linalg.norm(q, axis=-1) (its four squares added in
    # order), without the (..., 4) temporaries and their copy, a fifth of the time on strided sensor rows
    c = [q[..., i] for i in range(4)]
    norm = np.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3])
    w, x, y, z = (ci / norm for ci in c)
    xx, yy, zz, xy, xz, yz, wx, wy, wz = x * x, y * y, z * z, x * y, x * z, y * z, w * x, w * y, w * z
    r = np.empty(q.shape[:-1] + (9,))
    r[..., 0] = 1 - 2 * (yy + zz)
    r[..., 1] = 2 * (xy - wz)
    r[..., 2] = 2 * (xz + wy)
    r[..., 3] = 2 * (xy + wz)
    r[..., 4] = 1 - 2 * (xx + zz)
    r[..., 5] = 2 * (yz - wx)
    r[..., 6] = 2 * (xz - wy)
    r[..., 7] = 2 * (yz + wx)
    r[..., 8] = 1 - 2 * (xx + yy)
    return r.reshape(q.shape[:-1] + (3, 3))


def dcm_to_quat(dcm):
    """Unit quaternions (..., 4), scalar first and w >= 0, from DCMs (..., 3, 3)."""
    r = np.asarray(dcm, dtype=float)
    tr = r[..., 0, 0] + r[..., 1, 1] + r[..., 2, 2]
    # Shepperd's method: build from the largest of the four squared components, for stability.
    cand = np.stack([1 + tr, 1 + 2 * r[..., 0, 0] - tr, 1 + 2 * r[..., 1, 1] - tr, 1 + 2 * r[..., 2, 2] - tr], -1)
    i = np.argmax(cand, axis=-1)[..., None]
    s = 2.0 * np.sqrt(np.take_along_axis(cand, i, -1))  # 4 |q_i|
    d21, d02, d10 = r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]
    s01, s02, s12 = r[..., 0, 1] + r[..., 1, 0], r[..., 0, 2] + r[..., 2, 0], r[..., 1, 2] + r[..., 2, 1]
    table = np.stack(
        [  # (..., case, component) times 4 |q_i|
            np.stack([s[..., 0] ** 2 / 4, d21, d02, d10], -1),
            np.stack([d21, s[..., 0] ** 2 / 4, s01, s02], -1),
            np.stack([d02, s01, s[..., 0] ** 2 / 4, s12], -1),
            np.stack([d10, s02, s12, s[..., 0] ** 2 / 4], -1),
        ],
        -2,
    )
    q = np.take_along_axis(table, i[..., None], -2)[..., 0, :] / s
    return q * np.where(q[..., :1] < 0, -1.0, 1.0)


def mean_dcm(dcm_sum):
    """The rotation nearest (Frobenius) to a sum or mean of DCMs (..., 3, 3): the chordal mean attitude."""
    u, _, vt = np.linalg.svd(np.asarray(dcm_sum, dtype=float))
    return u @ vt


def quat_wxyz_to_xyzw(q_wxyz):
    """Reorder quaternions from MuJoCo's (w, x, y, z) to Rerun's (x, y, z, w)."""
    q = np.asarray(q_wxyz)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)
