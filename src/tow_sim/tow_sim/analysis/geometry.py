"""Geometry on core-frame arrays (NED world, FRD body, scalar-first quaternions body->NED).

Vectorised over samples; pure numpy, except the tug axes: the cable angles and the cable
projections use the project's one definition (:mod:`tow_sim.core.cableangles`), the tug-fixed
axes x_A y_A z_A of the paper (the tug's heading, pitch and bank applied), as the plant does.
"""
from __future__ import annotations

import numpy as np

from tow_msgs_py import frames as F
from tow_sim.core.cableangles import cable_angles_ned, ned_to_tug, points_to_tug

__all__ = ["quat_to_rotmats", "euler_321", "heading", "to_tug_axes", "cable_in_tug_axes",
           "cable_angles_from_points", "alpha_beta", "specific_force_body"]


def quat_to_rotmats(q) -> np.ndarray:
    """(N, 4) -> (N, 3, 3) rotation matrices R with v_ned = R @ v_frd (tow_msgs_py.frames)."""
    return F.quat_to_rotmat(np.atleast_2d(np.asarray(q, dtype=float)))


def euler_321(q) -> np.ndarray:
    """(N, 4) -> (N, 3) Euler angles (phi, theta, psi) of the 3-2-1 sequence (rad); a single
    quaternion gives a (3,) array (tow_msgs_py.frames.euler_from_quat)."""
    return F.euler_from_quat(np.asarray(q, dtype=float))


def heading(q) -> np.ndarray | float:
    """Heading psi (rad) of body->NED quaternion(s)."""
    e = euler_321(q)
    return float(e[2]) if e.ndim == 1 else e[:, 2]


def to_tug_axes(v_ned, tug_quat) -> np.ndarray:
    """NED vector(s) (N, 3) into tug axes; ``tug_quat`` (4,) for all rows or (N, 4), one per row
    (the tug's body->NED quaternion at each sample)."""
    v = np.atleast_2d(np.asarray(v_ned, dtype=float))
    q = np.asarray(tug_quat, dtype=float)
    q = np.broadcast_to(q, (v.shape[0], 4)) if q.ndim == 1 else q
    out = np.empty_like(v)
    for k in range(v.shape[0]):
        out[k] = ned_to_tug(v[k, 0], v[k, 1], v[k, 2], q[k, 0], q[k, 1], q[k, 2], q[k, 3])
    return out


def cable_in_tug_axes(points_ned, tug_quat) -> np.ndarray:
    """Cable points (P first, then down to the vehicle) as (K, 3) positions relative to P in the
    tug-fixed axes (x_A forward, y_A right, z_A down) of the tug attitude ``tug_quat``, metres."""
    p = np.ascontiguousarray(np.asarray(points_ned, dtype=float).reshape(-1, 3))
    return points_to_tug(p, np.asarray(tug_quat, dtype=float), p[0].copy())


def cable_angles_from_points(points_ned, tug_quat) -> tuple[float, float]:
    """(Phi_T, Theta_T) (rad) at the vehicle from the cable points (P first, vehicle last): the
    direction from the next point up the cable down to the vehicle, in the tug-fixed axes of
    ``tug_quat`` (core.cableangles, the plant's function).

    Equals the plant's cable angles when the cable is attached at the vehicle c.g. (the points
    carry the c.g., not an offset attachment point)."""
    p = np.asarray(points_ned, dtype=float).reshape(-1, 3)
    if p.shape[0] < 2:
        raise ValueError("need P and the vehicle at least")
    d = p[-1] - p[-2]
    if not np.any(d):
        raise ValueError("the last two cable points coincide")
    return cable_angles_ned(d, tug_quat)


def alpha_beta(vel_frd) -> tuple[np.ndarray, np.ndarray]:
    """Angle of attack and sideslip (rad) from body-axis velocity (N, 3): alpha = atan2(w, u),
    beta = asin(v / |V|).  Air-relative only if the velocity given is (no wind, no wake)."""
    v = np.atleast_2d(np.asarray(vel_frd, dtype=float))
    u, vv, w = v[:, 0], v[:, 1], v[:, 2]
    V = np.linalg.norm(v, axis=1)
    alpha = np.arctan2(w, u)
    beta = np.arcsin(np.clip(np.divide(vv, V, out=np.zeros_like(V), where=V > 0), -1, 1))
    return alpha, beta


def specific_force_body(acc_ned, q, g: float = 9.80665) -> np.ndarray:
    """Specific force (a - g) in body FRD axes (N, 3) from the inertial acceleration in NED and
    the attitude: what an ideal accelerometer at the c.g. reads."""
    a = np.atleast_2d(np.asarray(acc_ned, dtype=float)).copy()
    a[:, 2] -= g
    R = quat_to_rotmats(q)
    return np.einsum("nji,nj->ni", R, a)
