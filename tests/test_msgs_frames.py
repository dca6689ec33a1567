"""tow_msgs_py.frames: exact vector maps, quaternion/Euler conversions, known attitudes."""
import ast
import os
import pathlib

import numpy as np
import pytest

from tow_msgs_py import frames as F

RNG = np.random.default_rng(1992)


def _rand_quats(n):
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _same_rot(q1, q2, tol=1e-12):
    return np.allclose(F.quat_to_rotmat(q1), F.quat_to_rotmat(q2), atol=tol)


def test_frames_imports_numpy_only():
    src = pathlib.Path(F.__file__).read_text()
    mods = set()
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, ast.Import):
            mods |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            mods.add(node.module.split(".")[0])
    # under mutation testing (make mutation) the mutated copy imports mutmut's trampolines
    allowed = {"numpy", "math", "__future__"} | ({"mutmut"} if os.environ.get("TOW_SIL_MUTATION") else set())
    assert mods <= allowed, mods


def test_vector_maps_exact_and_bit_exact_round_trip():
    v = RNG.normal(size=(50, 3)) * 10.0 ** RNG.integers(-8, 8, size=(50, 1))
    enu = F.ned_to_enu(v)
    assert np.array_equal(enu[:, 0], v[:, 1]) and np.array_equal(enu[:, 1], v[:, 0])
    assert np.array_equal(enu[:, 2], -v[:, 2])
    assert np.array_equal(F.enu_to_ned(enu), v)
    assert np.array_equal(F.flu_to_frd(F.frd_to_flu(v)), v)
    assert np.array_equal(F.frd_to_flu(v)[:, 1:], -v[:, 1:])
    # single vectors, and the matrices agree
    assert np.array_equal(F.ned_to_enu([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0])
    assert np.array_equal(F.frd_to_flu([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])
    assert np.array_equal(F.M_NED_ENU @ v[0], F.ned_to_enu(v[0]))
    assert np.array_equal(F.B_FRD_FLU @ v[0], F.frd_to_flu(v[0]))
    # inputs are not modified
    w = v.copy()
    F.ned_to_enu(w), F.frd_to_flu(w)
    assert np.array_equal(w, v)
    with pytest.raises(ValueError):
        F.ned_to_enu([1.0, 2.0])


def test_covariance_maps():
    a = RNG.normal(size=(3, 3))
    c = a @ a.T
    ce = F.ned_to_enu_cov(c)
    assert np.array_equal(ce, F.M_NED_ENU @ c @ F.M_NED_ENU.T)
    assert np.array_equal(F.enu_to_ned_cov(ce), c)
    cb = F.frd_to_flu_cov(c)
    assert np.array_equal(cb, F.B_FRD_FLU @ c @ F.B_FRD_FLU.T)
    assert np.array_equal(F.flu_to_frd_cov(cb), c)


def test_quaternion_conversion_matches_matrices_and_round_trips():
    for q in _rand_quats(200):
        qe = F.quat_ned_frd_to_enu_flu(q)
        r_expected = F.M_NED_ENU @ F.quat_to_rotmat(q) @ F.B_FRD_FLU
        assert np.allclose(F.quat_to_rotmat(qe), r_expected, atol=1e-14)
        back = F.quat_enu_flu_to_ned_frd(qe)
        assert np.allclose(back, q, atol=4e-16, rtol=0)  # same sign, ~1 ulp
        # a body vector maps consistently through either path
        vb = RNG.normal(size=3)
        lhs = F.ned_to_enu(F.quat_rotate(q, vb))
        rhs = F.quat_rotate(qe, F.frd_to_flu(vb))
        assert np.allclose(lhs, rhs, atol=1e-13)
    # vectorised
    qs = _rand_quats(7)
    assert F.quat_ned_frd_to_enu_flu(qs).shape == (7, 4)
    assert np.allclose(F.quat_enu_flu_to_ned_frd(F.quat_ned_frd_to_enu_flu(qs)), qs, atol=1e-15)


def test_rotmat_quat_round_trip():
    for q in _rand_quats(200):
        r = F.quat_to_rotmat(q)
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-14) and np.isclose(np.linalg.det(r), 1)
        q2 = F.rotmat_to_quat(r)
        assert q2[0] >= 0
        assert np.allclose(q2, q * np.sign(q[0]), atol=1e-14)
    # 180 deg rotations (trace -1) take the other branches
    for axis in np.eye(3):
        q = np.r_[0.0, axis]
        assert np.allclose(np.abs(F.rotmat_to_quat(F.quat_to_rotmat(q))), np.abs(q))


def test_euler_round_trip_and_axes():
    n = 300
    phi = RNG.uniform(-np.pi, np.pi, n)
    theta = RNG.uniform(-1.5, 1.5, n)
    psi = RNG.uniform(-np.pi, np.pi, n)
    q = F.quat_from_euler(phi, theta, psi)
    assert q.shape == (n, 4)
    e = F.euler_from_quat(q)
    assert np.allclose(e, np.stack([phi, theta, psi], axis=1), atol=1e-12)
    # 3-2-1 means R = Rz(psi) Ry(theta) Rx(phi)
    def rx(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])

    def ry(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])

    def rz(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])

    for i in range(5):
        r = rz(psi[i]) @ ry(theta[i]) @ rx(phi[i])
        assert np.allclose(F.quat_to_rotmat(q[i]), r, atol=1e-14)


def test_scalar_euler_is_the_array_form_bit_for_bit():
    """euler_from_quat_scalar (the vertical gyro decoders' per-tick path) = euler_from_quat to
    the last bit: unit and non-unit quaternions over 6 decades, and next to the gimbal lock
    (theta clipped at +-pi/2); zero and non-finite norms raise the same error."""
    q = RNG.normal(size=(4000, 4)) * RNG.choice([1e-3, 1.0, 1e3], size=(4000, 1))
    lock = np.array([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0]) + RNG.normal(size=(2000, 4)) * 1e-9
    q = np.vstack([q, lock, -lock])
    a = F.euler_from_quat(q)
    b = np.array([F.euler_from_quat_scalar(*row) for row in q.tolist()])
    assert np.array_equal(a, b)
    assert np.any(np.abs(b[:, 1]) == np.pi / 2)          # the clipped case is among them
    for bad in ((0.0, 0.0, 0.0, 0.0), (np.nan, 0.0, 0.0, 1.0), (np.inf, 0.0, 0.0, 0.0)):
        with pytest.raises(ValueError, match="zero or non-finite norm"):
            F.euler_from_quat_scalar(*bad)
        with pytest.raises(ValueError, match="zero or non-finite norm"):
            F.euler_from_quat(np.array(bad))


def test_known_heading_east_is_enu_yaw_zero():
    q = F.quat_from_euler(0.0, 0.0, np.pi / 2)       # nose east in NED
    assert np.allclose(F.quat_rotate(q, [1, 0, 0]), [0, 1, 0], atol=1e-15)
    qe = F.quat_ned_frd_to_enu_flu(q)
    roll, pitch, yaw = F.euler_from_quat(qe)
    assert abs(yaw) < 1e-15 and abs(roll) < 1e-15 and abs(pitch) < 1e-15
    assert np.allclose(F.quat_rotate(qe, [1, 0, 0]), [1, 0, 0], atol=1e-15)  # ENU x = east
    # heading north (the tug's initial heading) is ENU yaw +90 deg
    r, p, y = F.euler_from_quat(F.quat_ned_frd_to_enu_flu(F.quat_from_euler(0, 0, 0)))
    assert np.isclose(y, np.pi / 2)


def test_known_nose_up_pitch():
    th = np.radians(10.0)
    q = F.quat_from_euler(0.0, th, 0.0)
    nose_ned = F.quat_rotate(q, [1, 0, 0])
    assert nose_ned[2] < 0                       # nose up: negative down component
    qe = F.quat_ned_frd_to_enu_flu(q)
    nose_enu = F.quat_rotate(qe, [1, 0, 0])
    assert nose_enu[2] > 0 and np.isclose(nose_enu[2], np.sin(th))  # still nose up on the wire
    roll, pitch, yaw = F.euler_from_quat(qe)
    # REP-103 rpy about the *left* axis: nose-up is a negative pitch angle
    assert np.isclose(pitch, -th) and np.isclose(roll, 0) and np.isclose(yaw, np.pi / 2)
    # and the core angle keeps its sign through the round trip
    assert np.isclose(F.euler_from_quat(F.quat_enu_flu_to_ned_frd(qe))[1], th)


def test_known_right_roll():
    ph = np.radians(20.0)
    q = F.quat_from_euler(ph, 0.0, 0.0)
    right_wing_ned = F.quat_rotate(q, [0, 1, 0])
    assert right_wing_ned[2] > 0                 # right wing goes down (NED z down)
    qe = F.quat_ned_frd_to_enu_flu(q)
    left_wing_enu = F.quat_rotate(qe, [0, 1, 0])
    assert left_wing_enu[2] > 0                  # left wing goes up
    roll, pitch, yaw = F.euler_from_quat(qe)
    assert np.isclose(roll, ph)                  # right roll positive in both conventions


def test_euler_relation_core_vs_rep103():
    for _ in range(50):
        phi, theta, psi = RNG.uniform(-3, 3), RNG.uniform(-1.4, 1.4), RNG.uniform(-3, 3)
        r, p, y = F.euler_from_quat(F.quat_ned_frd_to_enu_flu(F.quat_from_euler(phi, theta, psi)))
        assert np.isclose(r, phi) and np.isclose(p, -theta)
        assert np.isclose(np.angle(np.exp(1j * (y - (np.pi / 2 - psi)))), 0, atol=1e-12)


def test_quat_normalize_rejects_zero():
    with pytest.raises(ValueError):
        F.quat_normalize([0, 0, 0, 0])


def test_rotmat_T_apply_is_the_transpose_product():
    """The written-out R^T v equals numpy's product to round-off, and inverts R v."""
    import numpy as np
    from tow_msgs_py import frames as F
    rng = np.random.default_rng(3)
    for _ in range(200):
        R = F.quat_to_rotmat(rng.normal(size=4))
        v = rng.normal(size=3) * 10.0 ** rng.uniform(-3, 4)
        got = F.rotmat_T_apply(R, v)
        np.testing.assert_allclose(got, R.T @ v, rtol=0, atol=4e-16 * np.abs(v).sum())
        np.testing.assert_allclose(R @ got, v, rtol=0, atol=1e-15 * np.abs(v).sum())
