"""The cable angles Phi_T and Theta_T: the one definition every part of tow-sil uses.

The paper (Sec. II): "The Ax_Ay_Az_A system is fixed in the towing aircraft with its origin at the
aircraft's center of mass. The x_A axis is the longitudinal axis of the towing aircraft, and the y_A
axis is directed out the right side of the aircraft."  Sec. III: the SKA uses "the tow cable angle
Phi_T, measured at the vehicle".  So the angles are those of the cable at the vehicle (the
direction from the next mass up the cable down to the attachment point) expressed in the tug's own
axes x_A y_A z_A: rotated by the tug's heading, pitch and bank (R_tug^T d), not in heading-only
axes.  In a level coordinated turn at bank phi a cable hanging straight down in Earth axes has
Phi_T = -phi; in level flight (tug pitched up by its angle of attack alpha_tug) a cable in the
plane of symmetry at e below the horizontal has Phi_T = 0, Theta_T = e - alpha_tug.

  Theta_T: the angle between the cable and the trailing direction -x_A (0 = trailing straight
           back, 90 deg = in the plane normal to x_A);
  Phi_T:   the rotation about x_A of the plane holding x_A and the cable, 0 with the vehicle below
           and behind P in the tug's plane of symmetry, positive clockwise as seen from behind the
           tug (towards -y_A).

Used by the plant kernel (``dynamics.outputs``), the sensors node's truth rebuilt from wire
messages (``nodes.common``), the trim solver, the reports and the verdict signals; written once
here as numba functions (callable from Python) so that all of them give the same bits.  Fixed
arithmetic order (sequential sums, libm atan2/sqrt), no BLAS.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def ned_to_tug(v0, v1, v2, q0, q1, q2, q3):
    """R(q)^T v: an NED vector in the tug axes x_A y_A z_A; q is the tug's body->NED quaternion
    (scalar first, unit)."""
    R00 = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
    R01 = 2.0 * (q1 * q2 - q0 * q3)
    R02 = 2.0 * (q1 * q3 + q0 * q2)
    R10 = 2.0 * (q1 * q2 + q0 * q3)
    R11 = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3
    R12 = 2.0 * (q2 * q3 - q0 * q1)
    R20 = 2.0 * (q1 * q3 - q0 * q2)
    R21 = 2.0 * (q2 * q3 + q0 * q1)
    R22 = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
    return ((R00 * v0 + R10 * v1) + R20 * v2,
            (R01 * v0 + R11 * v1) + R21 * v2,
            (R02 * v0 + R12 * v1) + R22 * v2)


@njit(cache=True)
def angles_from_tug_direction(dx, dy, dz):
    """(Phi_T, Theta_T) (rad) of a down-cable vector (any nonzero length) given in tug axes."""
    return math.atan2(-dy, dz), math.atan2(math.sqrt(dy * dy + dz * dz), -dx)


@njit(cache=True)
def cable_angles(d0, d1, d2, q0, q1, q2, q3):
    """(Phi_T, Theta_T) (rad) of the NED vector d (from the next mass up the cable down to the
    vehicle's attachment point, any nonzero length) for the tug attitude quaternion q."""
    x, y, z = ned_to_tug(d0, d1, d2, q0, q1, q2, q3)
    return angles_from_tug_direction(x, y, z)


@njit(cache=True)
def points_to_tug(points, q, origin):
    """(K, 3) NED points -> (K, 3) positions relative to ``origin`` in tug axes."""
    out = np.empty_like(points)
    for k in range(points.shape[0]):
        x, y, z = ned_to_tug(points[k, 0] - origin[0], points[k, 1] - origin[1], points[k, 2] - origin[2],
                             q[0], q[1], q[2], q[3])
        out[k, 0] = x
        out[k, 1] = y
        out[k, 2] = z
    return out


def cable_angles_ned(d_ned, tug_quat) -> tuple[float, float]:
    """Python entry: (Phi_T, Theta_T) from an NED down-cable vector and the tug's quaternion."""
    q = np.asarray(tug_quat, dtype=float)
    return cable_angles(float(d_ned[0]), float(d_ned[1]), float(d_ned[2]),
                        float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def to_tug_axes(v_ned, tug_quat) -> np.ndarray:
    """One NED vector in tug axes (x_A forward, y_A right, z_A down)."""
    q = np.asarray(tug_quat, dtype=float)
    return np.array(ned_to_tug(float(v_ned[0]), float(v_ned[1]), float(v_ned[2]),
                               float(q[0]), float(q[1]), float(q[2]), float(q[3])))
