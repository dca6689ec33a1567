"""Quaternion algebra and the covariance maps of tow_msgs_py.frames against rotation matrices
built independently here (Rodrigues' formula from an axis and an angle), on random rotations
with every component non-zero, batched inputs, the gimbal lock and Shepperd's four branches."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tow_msgs_py import frames as F

RNG = np.random.default_rng(20261216)


def rodrigues(axis, angle):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def quat_of(axis, angle):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * k])


def random_rotations(n=25):
    for _ in range(n):
        axis = RNG.normal(size=3)
        angle = RNG.uniform(-math.pi, math.pi)
        yield axis, angle


def test_quaternion_matrix_is_rodrigues_rotation():
    for axis, angle in random_rotations():
        np.testing.assert_allclose(F.quat_to_rotmat(quat_of(axis, angle)), rodrigues(axis, angle), atol=1e-14)
        v = RNG.normal(size=3)
        np.testing.assert_allclose(F.quat_rotate(quat_of(axis, angle), v), rodrigues(axis, angle) @ v, atol=1e-14)


def test_hamilton_product_composes_rotations_and_the_conjugate_inverts():
    for (a1, t1), (a2, t2) in zip(random_rotations(), random_rotations()):
        qa, qb = quat_of(a1, t1), quat_of(a2, t2)
        # R(a (x) b) = R(a) R(b): rotate by b first, then by a
        np.testing.assert_allclose(F.quat_to_rotmat(F.quat_mul(qa, qb)), rodrigues(a1, t1) @ rodrigues(a2, t2), atol=1e-14)
        # the product of unit quaternions is unit (without normalising)
        assert np.linalg.norm(F.quat_mul(qa, qb)) == pytest.approx(1.0, abs=1e-15)
        # conj(q) is the inverse rotation; q (x) conj(q) = identity; conj(q) = (w, -x, -y, -z)
        np.testing.assert_allclose(F.quat_to_rotmat(F.quat_conj(qa)), rodrigues(a1, t1).T, atol=1e-14)
        np.testing.assert_allclose(F.quat_mul(qa, F.quat_conj(qa)), [1.0, 0.0, 0.0, 0.0], atol=1e-15)
        np.testing.assert_array_equal(F.quat_conj(qa), qa * [1.0, -1.0, -1.0, -1.0])
        # the product of a non-unit quaternion scales by the norms
        np.testing.assert_allclose(F.quat_mul(2.0 * qa, 3.0 * qb), 6.0 * F.quat_mul(qa, qb), atol=1e-14)
    # batched: (n, 4) x (n, 4), and (n, 4) x (4,)
    A = np.array([quat_of(a, t) for a, t in random_rotations(6)])
    B = np.array([quat_of(a, t) for a, t in random_rotations(6)])
    np.testing.assert_allclose(F.quat_mul(A, B), [F.quat_mul(a, b) for a, b in zip(A, B)], atol=0)
    np.testing.assert_allclose(F.quat_mul(A, B[0]), [F.quat_mul(a, B[0]) for a in A], atol=0)
    np.testing.assert_allclose(F.quat_to_rotmat(A), [F.quat_to_rotmat(a) for a in A], atol=0)
    np.testing.assert_allclose(F.quat_normalize(3.0 * A), A, atol=1e-15)


@pytest.mark.parametrize("axis,angle", [((1.0, 0.2, -0.3), 0.4),            # trace branch
                                         ((1.0, 0.05, 0.1), 3.0),            # x pivot (near 180 deg about x)
                                         ((0.1, -1.0, 0.07), -3.05),         # y pivot
                                         ((0.03, 0.08, 1.0), 3.1),           # z pivot
                                         # off-diagonal elements larger than every diagonal one, with a zero
                                         # x (resp. y) component: a pivot chosen off the diagonal would be 0
                                         ((0.0, 0.6, 0.8), math.radians(-150.0)),
                                         ((0.8, 0.0, 0.6), math.radians(150.0)),
                                         ((0.0, 0.0, 1.0), math.pi),         # exactly 180 deg: w = 0
                                         ((1.0, 1.0, 0.0), math.pi)])
def test_rotmat_to_quat_every_shepperd_branch(axis, angle):
    R = rodrigues(axis, angle)
    q = F.rotmat_to_quat(R)
    assert q[0] >= 0.0 and np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(F.quat_to_rotmat(q), R, atol=1e-14)
    qr = quat_of(axis, angle)
    np.testing.assert_allclose(q, qr if qr[0] > 0 or (qr[0] == 0 and q @ qr > 0) else -qr, atol=1e-14)


def test_rotmat_to_quat_random_and_scaled_matrices_give_unit_quaternions():
    for axis, angle in random_rotations(200):
        R = rodrigues(axis, angle)
        np.testing.assert_allclose(F.quat_to_rotmat(F.rotmat_to_quat(R)), R, atol=1e-13)
        # a matrix off by a scale factor (a drifting direction-cosine matrix): still a unit quaternion
        q = F.rotmat_to_quat(1.02 * R)
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
    with pytest.raises(ValueError, match=r"expected a 3x3 matrix, got \(3, 4\)"):
        F.rotmat_to_quat(np.zeros((3, 4)))


# pitch +-90 deg: with s = sqrt(0.5) rounded, 2 (w y - z x) = 2 s^2 = 1.0000000000000002
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_euler_at_the_gimbal_lock_is_finite(sign):
    sq = math.sqrt(0.5)
    q = np.array([sq, 0.0, sign * sq, 0.0])
    w, x, y, z = F.quat_normalize(q)
    assert abs(2.0 * (w * y - z * x)) > 1.0                  # the rounding the clip exists for
    e = F.euler_from_quat(q)
    assert np.all(np.isfinite(e)) and e[1] == sign * math.pi / 2
    # only phi - psi (theta = +90 deg) or phi + psi (-90 deg) is defined there: the rotation is kept
    np.testing.assert_allclose(F.quat_to_rotmat(F.quat_from_euler(*e)), F.quat_to_rotmat(q), atol=1e-12)


def test_covariance_maps_batched_and_exact():
    P_ne = F.M_NED_ENU
    P_fb = F.B_FRD_FLU
    covs = []
    for _ in range(4):
        A = RNG.normal(size=(3, 3))
        covs.append(A @ A.T)                                  # symmetric positive definite, full
    C = np.array(covs)
    for fn, P in ((F.ned_to_enu_cov, P_ne), (F.enu_to_ned_cov, P_ne), (F.frd_to_flu_cov, P_fb), (F.flu_to_frd_cov, P_fb)):
        out = fn(C)
        assert out.shape == (4, 3, 3)
        for c, o in zip(C, out):
            np.testing.assert_array_equal(o, P @ c @ P.T)      # signed permutation: exact
        np.testing.assert_array_equal(fn(C[0]), P @ C[0] @ P.T)
    with pytest.raises(ValueError, match=r"expected \(\.\.\., 3, 3\) covariance, got \(3, 2\)"):
        F.ned_to_enu_cov(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"expected a 3-vector or an \(n, 3\) array, got shape \(2,\)"):
        F.ned_to_enu([1.0, 2.0])
    with pytest.raises(ValueError, match="^quaternion with zero or non-finite norm$"):
        F.quat_normalize([0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="^quaternion with zero or non-finite norm$"):
        F.quat_normalize([1.0, math.nan, 0.0, 0.0])
