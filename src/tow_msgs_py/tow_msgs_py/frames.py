"""Frame conversions between the cores' frames and the wire's (REP-103) frames.  numpy only.

Core frames (Cochran et al. 1992):
  * Earth axes NED: X north = along the tug's initial heading, Y east (to the right), Z down.
  * Body axes FRD: x forward, y right (starboard), z down.
  * Quaternions are scalar first ``(w, x, y, z)`` and rotate *body* vectors into the *Earth*
    frame: ``v_ned = R(q_ned_frd) @ v_frd``.

Wire frames (REP-103):
  * world frame ``map`` = ENU: x east, y north, z up.
  * body frames FLU: x forward, y left, z up.
  * ``geometry_msgs/Quaternion`` of an orientation rotates FLU body vectors into ENU
    (it is still handled here as scalar-first arrays; ``convert.py`` maps to the message's
    named fields).

Because "X north" of the core NED frame is *the tug's initial heading*, "east" on the wire is
simply the core's +Y axis: no geographic meaning is implied by either frame.

Vector maps are signed permutations, so they are exact in floating point and every round trip
is bit-exact:

  NED -> ENU: (n, e, d) -> (e, n, -d)        ENU -> NED: (e, n, u) -> (n, e, -u)
  FRD -> FLU: (x, y, z) -> (x, -y, -z)       FLU -> FRD: the same map (it is an involution)

Orientation: ``R_enu_flu = M @ R_ned_frd @ B`` with M = [[0,1,0],[1,0,0],[0,0,-1]] (NED->ENU)
and B = diag(1,-1,-1) (FLU->FRD, = FRD->FLU).  In quaternions ``q_enu_flu = q_M (x) q (x) q_B``
with q_M = (0, 1/sqrt2, 1/sqrt2, 0) (180 deg about the bisector of N and E) and q_B = (0,1,0,0)
(180 deg about x).  Written out this is a signed permutation with sums scaled by 1/sqrt(2), so
quaternion round trips are exact to ~1 ulp (not bit-exact).

Euler angles: ``euler_from_quat`` / ``quat_from_euler`` use the aerospace 3-2-1 (z-y'-x'')
sequence (psi yaw, theta pitch, phi roll), ``q = qz(psi) (x) qy(theta) (x) qx(phi)``.  Applied
to the NED/FRD quaternion they give the paper's (phi, theta, psi); applied to the ENU/FLU
quaternion they give REP-103 (roll, pitch, yaw) (same z-y-x sequence).  The two sets relate as
  roll_enu = phi,  pitch_enu = -theta,  yaw_enu = pi/2 - psi   (mod 2 pi)
i.e. a nose-up attitude is theta > 0 in the core and pitch < 0 in REP-103 rpy (a right-handed
rotation about the *left* axis lowers the nose); physically the nose still points up (the body
x axis has a positive ENU z component).  A right-wing-down roll is phi > 0 and roll_enu > 0.
Heading east (psi = +90 deg) is yaw_enu = 0.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = [
    "ned_to_enu", "enu_to_ned", "frd_to_flu", "flu_to_frd",
    "ned_to_enu_cov", "enu_to_ned_cov", "frd_to_flu_cov", "flu_to_frd_cov",
    "quat_ned_frd_to_enu_flu", "quat_enu_flu_to_ned_frd",
    "quat_mul", "quat_conj", "quat_normalize", "quat_rotate",
    "quat_to_rotmat", "rotmat_to_quat", "quat_from_euler", "euler_from_quat", "euler_from_quat_scalar",
    "M_NED_ENU", "B_FRD_FLU", "Q_M", "Q_B",
]

#: NED -> ENU matrix (its own inverse).
M_NED_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
#: FRD -> FLU matrix (its own inverse).
B_FRD_FLU = np.diag([1.0, -1.0, -1.0])

_S = float(np.sqrt(0.5))
Q_M = np.array([0.0, _S, _S, 0.0])      # rotation whose matrix is M_NED_ENU
Q_B = np.array([0.0, 1.0, 0.0, 0.0])    # rotation whose matrix is B_FRD_FLU


def _vec(v) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape[-1] != 3:
        raise ValueError(f"expected a 3-vector or an (n, 3) array, got shape {a.shape}")
    return a


# --------------------------------------------------------------------------- vectors
def ned_to_enu(v) -> np.ndarray:
    """(..., 3) NED -> ENU: (n, e, d) -> (e, n, -d).  Exact."""
    a = _vec(v)
    out = a[..., [1, 0, 2]].copy()
    out[..., 2] = -out[..., 2]
    return out


def enu_to_ned(v) -> np.ndarray:
    """(..., 3) ENU -> NED: (e, n, u) -> (n, e, -u).  Exact."""
    return ned_to_enu(v)  # the map is an involution


def frd_to_flu(v) -> np.ndarray:
    """(..., 3) body FRD -> FLU: (x, y, z) -> (x, -y, -z).  Exact."""
    a = _vec(v)
    out = a.copy()
    out[..., 1] = -out[..., 1]
    out[..., 2] = -out[..., 2]
    return out


def flu_to_frd(v) -> np.ndarray:
    """(..., 3) body FLU -> FRD: (x, y, z) -> (x, -y, -z).  Exact."""
    return frd_to_flu(v)


def _cov(c, vecmap) -> np.ndarray:
    c = np.asarray(c, dtype=float)
    if c.shape[-2:] != (3, 3):
        raise ValueError(f"expected (..., 3, 3) covariance, got {c.shape}")
    # C' = P C P^T for a signed permutation P: apply the vector map to rows then columns.
    rows = vecmap(np.swapaxes(c, -1, -2))          # maps the row index
    return vecmap(np.swapaxes(rows, -1, -2))       # maps the column index


def ned_to_enu_cov(c) -> np.ndarray:
    """3x3 covariance NED -> ENU (exact)."""
    return _cov(c, ned_to_enu)


def enu_to_ned_cov(c) -> np.ndarray:
    """3x3 covariance ENU -> NED (exact)."""
    return _cov(c, enu_to_ned)


def frd_to_flu_cov(c) -> np.ndarray:
    """3x3 covariance FRD -> FLU (exact)."""
    return _cov(c, frd_to_flu)


def flu_to_frd_cov(c) -> np.ndarray:
    """3x3 covariance FLU -> FRD (exact)."""
    return _cov(c, flu_to_frd)


# --------------------------------------------------------------------------- quaternions
def quat_mul(a, b) -> np.ndarray:
    """Hamilton product a (x) b of scalar-first quaternions (broadcasts over leading axes)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], axis=-1)


def quat_conj(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_normalize(q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0) or not np.all(np.isfinite(n)):
        raise ValueError("quaternion with zero or non-finite norm")
    return q / n


def quat_rotate(q, v) -> np.ndarray:
    """R(q) @ v (q scalar first, need not be exactly unit: it is used as R of q/|q|)."""
    return np.einsum("...ij,...j->...i", quat_to_rotmat(q), np.asarray(v, dtype=float))


def rotmat_T_apply(r, v) -> np.ndarray:
    """R^T v for one 3x3 matrix and 3-vector, with the sums written out in a fixed order
    ((r0i v0 + r1i v1) + r2i v2): unlike a BLAS gemv (whose kernel and rounding depend on the
    build), every encoder of the project (convert, fastcdr, fastcdr_block) gives the same bits."""
    a = np.asarray(r, dtype=float).tolist()
    v0, v1, v2 = np.asarray(v, dtype=float).reshape(3).tolist()
    return np.array([(a[0][0] * v0 + a[1][0] * v1) + a[2][0] * v2,
                     (a[0][1] * v0 + a[1][1] * v1) + a[2][1] * v2,
                     (a[0][2] * v0 + a[1][2] * v1) + a[2][2] * v2])


def quat_ned_frd_to_enu_flu(q) -> np.ndarray:
    """Orientation quaternion (FRD body -> NED) to (FLU body -> ENU), scalar first."""
    return quat_mul(quat_mul(Q_M, q), Q_B)


def quat_enu_flu_to_ned_frd(q) -> np.ndarray:
    """Orientation quaternion (FLU body -> ENU) to (FRD body -> NED), scalar first.

    Exact inverse of :func:`quat_ned_frd_to_enu_flu` (uses the conjugates, so no sign flip)."""
    return quat_mul(quat_mul(quat_conj(Q_M), q), quat_conj(Q_B))


def quat_to_rotmat(q) -> np.ndarray:
    """(..., 4) scalar-first quaternion -> (..., 3, 3) rotation matrix (q normalised first)."""
    q = quat_normalize(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - w * z)
    r[..., 0, 2] = 2 * (x * z + w * y)
    r[..., 1, 0] = 2 * (x * y + w * z)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - w * x)
    r[..., 2, 0] = 2 * (x * z - w * y)
    r[..., 2, 1] = 2 * (y * z + w * x)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def rotmat_to_quat(r) -> np.ndarray:
    """(3, 3) rotation matrix -> unit scalar-first quaternion with w >= 0 (Shepperd)."""
    r = np.asarray(r, dtype=float)
    if r.shape != (3, 3):
        raise ValueError(f"expected a 3x3 matrix, got {r.shape}")
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    cands = [tr, r[0, 0], r[1, 1], r[2, 2]]
    k = int(np.argmax(cands))
    if k == 0:
        s = 2.0 * np.sqrt(max(1.0 + tr, 0.0))
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif k == 1:
        s = 2.0 * np.sqrt(max(1.0 + r[0, 0] - r[1, 1] - r[2, 2], 0.0))
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif k == 2:
        s = 2.0 * np.sqrt(max(1.0 + r[1, 1] - r[0, 0] - r[2, 2], 0.0))
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(max(1.0 + r[2, 2] - r[0, 0] - r[1, 1], 0.0))
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    if q[0] < 0:
        q = -q
    return q / np.linalg.norm(q)


def quat_from_euler(phi, theta, psi) -> np.ndarray:
    """3-2-1 Euler angles (roll phi, pitch theta, yaw psi; rad) -> scalar-first quaternion.

    ``q = qz(psi) (x) qy(theta) (x) qx(phi)``; broadcasts over array arguments."""
    cr, sr = np.cos(np.multiply(phi, 0.5)), np.sin(np.multiply(phi, 0.5))
    cp, sp = np.cos(np.multiply(theta, 0.5)), np.sin(np.multiply(theta, 0.5))
    cy, sy = np.cos(np.multiply(psi, 0.5)), np.sin(np.multiply(psi, 0.5))
    return np.stack(np.broadcast_arrays(
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ), axis=-1).astype(float)


def euler_from_quat_scalar(w: float, x: float, y: float, z: float) -> tuple:
    """:func:`euler_from_quat` of one quaternion given as four floats, bit for bit (the same
    products, sum order, square root and numpy's arctan2/arcsin ufuncs, whose results differ
    from the math module's by an ulp on some CPUs), as floats, ~30x faster (no arrays: the
    decoders of the vertical gyro call it every tick)."""
    n = math.sqrt(((w * w + x * x) + y * y) + z * z)
    if n == 0.0 or not math.isfinite(n):
        raise ValueError("quaternion with zero or non-finite norm")
    w, x, y, z = w / n, x / n, y / n, z / n
    phi = _ARCTAN2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = _ARCSIN(min(max(2.0 * (w * y - z * x), -1.0), 1.0))
    psi = _ARCTAN2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return float(phi), float(theta), float(psi)


_ARCTAN2, _ARCSIN = np.arctan2, np.arcsin


def euler_from_quat(q) -> np.ndarray:
    """Scalar-first quaternion -> 3-2-1 Euler angles (..., 3) = (phi, theta, psi) rad.

    phi, psi in (-pi, pi]; theta in [-pi/2, pi/2] (clipped at the gimbal-lock singularity)."""
    q = quat_normalize(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    phi = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    psi = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack([phi, theta, psi], axis=-1)
