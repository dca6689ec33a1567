"""tow_sim.core.types' helpers against hand values and independent constructions (scipy's
Rotation): the cable-angle direction and its inverses, the specific force R^T (a - g e_z)."""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tow_sim.core.cableangles import cable_angles_ned
from tow_sim.core.types import (cable_angles_from_direction, direction_from_cable_angles,
                                direction_ned_from_cable_angles, specific_force)

D = math.pi / 180.0


def _R(q):
    return Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()


@pytest.mark.parametrize("phi_t, theta_t, d", [
    (0.0, 0.0, (-1.0, 0.0, 0.0)),                 # trailing straight back along -x_A
    (0.0, 90 * D, (0.0, 0.0, 1.0)),               # hanging straight down below P
    (90 * D, 90 * D, (0.0, -1.0, 0.0)),           # Phi_T > 0: clockwise from behind, towards -y_A
    (-90 * D, 90 * D, (0.0, 1.0, 0.0)),
    (0.0, 30 * D, (-math.cos(30 * D), 0.0, 0.5)),  # 30 deg below the trailing direction
    (45 * D, 60 * D, (-0.5, -math.sin(60 * D) * math.sqrt(0.5), math.sin(60 * D) * math.sqrt(0.5))),
])
def test_direction_from_cable_angles_by_hand_and_back(phi_t, theta_t, d):
    u = direction_from_cable_angles(phi_t, theta_t)
    assert np.allclose(u, d, atol=1e-15)
    # any length: the angles of a direction do not depend on its norm
    assert cable_angles_from_direction(3.3 * np.array(d)) == pytest.approx((phi_t, theta_t), abs=1e-15)


def test_cable_angle_round_trips_for_random_angles_and_tug_attitudes():
    rng = np.random.default_rng(4)
    for _ in range(50):
        phi_t, theta_t = rng.uniform(-3.0, 3.0), rng.uniform(0.05, 3.0)
        u = direction_from_cable_angles(phi_t, theta_t)
        assert np.linalg.norm(u) == pytest.approx(1.0, abs=1e-15)
        assert cable_angles_from_direction(list(u)) == pytest.approx((phi_t, theta_t), abs=1e-12)
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        dn = direction_ned_from_cable_angles(phi_t, theta_t, list(q))
        assert np.allclose(dn, _R(q) @ u, atol=1e-14)                    # R(q) d_tug, q body -> NED
        assert cable_angles_ned(dn, q) == pytest.approx((phi_t, theta_t), abs=1e-12)


def test_direction_in_ned_of_a_tug_heading_east():
    c = math.cos(math.pi / 4)
    q = (c, 0.0, 0.0, c)                                                 # 90 deg yaw: x_A points east
    assert np.allclose(direction_ned_from_cable_angles(0.0, 0.0, q), (0.0, -1.0, 0.0), atol=1e-15)   # trails west
    assert np.allclose(direction_ned_from_cable_angles(90 * D, 90 * D, q), (1.0, 0.0, 0.0), atol=1e-15)  # -y_A = north


def test_specific_force_is_rt_of_acceleration_minus_gravity():
    g = 9.80665
    # at rest, level: the accelerometer reads 1 g upwards (-z in FRD)
    assert np.array_equal(specific_force(np.eye(3), np.zeros(3), g), [0.0, 0.0, -g])
    # in free fall it reads nothing
    assert np.allclose(specific_force(np.eye(3), [0.0, 0.0, g], g), 0.0, atol=0)
    rng = np.random.default_rng(7)
    for _ in range(30):
        q = rng.normal(size=4)
        R = _R(q)
        a = rng.normal(size=3) * 5.0
        sf = specific_force(R.tolist(), list(a), g)
        assert np.allclose(sf, R.T @ (a - [0.0, 0.0, g]), rtol=0, atol=1e-13)
    # banked 30 deg right, level: gravity's reaction is split -g (0, sin 30, cos 30) in body axes
    R = _R([math.cos(15 * D), math.sin(15 * D), 0.0, 0.0])
    assert np.allclose(specific_force(R, np.zeros(3), g), [0.0, -g * 0.5, -g * math.cos(30 * D)], atol=1e-14)
