"""The prescribed tug motion (Sec. II, tow_sim.core.tug) against an independent reference: the
flight conditions' turn rate and flight-path angle written out here from the module's
definition (cosine transitions), heading and position integrated numerically (scipy's DOP853),
the attitude from the coordinated-turn relation, the tow point from the quaternion (frames.py's
rotation, not the tug's own matrix), and every derivative against central differences.

The existing test_plant_components tests check self-consistency on a centreline tow point with
zero tug angle of attack; here the tow point has three different non-zero components and the
angle of attack is 4 deg, so that a swapped component or sign shows.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tow_msgs_py.frames import quat_from_euler, quat_to_rotmat
from tow_sim.core.atmosphere import G0
from tow_sim.core.config import TugConfig, TugManeuverConfig
from tow_sim.core.tug import Tug, euler_to_matrix

V, H0, ALPHA_DEG, RHO = 80.0, 1500.0, 4.0, (-3.0, 0.7, 1.2)
MANEUVERS = (
    TugManeuverConfig(t_start_s=2.0, kind="turn", bank_deg=30.0, transition_s=3.0),
    TugManeuverConfig(t_start_s=8.0, kind="turn", turn_rate_dps=-4.0, climb_angle_deg=6.0, transition_s=2.5),
    TugManeuverConfig(t_start_s=14.0, kind="climb", climb_angle_deg=3.0, transition_s=2.0),
    TugManeuverConfig(t_start_s=20.0, kind="level", transition_s=4.0),
    TugManeuverConfig(t_start_s=30.0, kind="turn", bank_deg=25.0, transition_s=2.0),
)
TIMES = [0.0, 1.0, 2.0, 3.3, 5.0, 6.5, 8.9, 10.5, 12.0, 15.0, 17.0, 21.0, 25.0, 31.0, 60.0, 1500.0]


def cfg(maneuvers=MANEUVERS, rho=RHO, alpha_deg=ALPHA_DEG):
    return TugConfig(speed_mps=V, initial_altitude_m=H0, tow_point_body_m=rho, angle_of_attack_deg=alpha_deg,
                     mass_kg=1000.0, wingspan_m=10.0, maneuvers=tuple(maneuvers))


def conditions(maneuvers):
    """(t_start, duration, psi_dot, gamma) of each flight condition, from the config alone."""
    out = []
    for m in maneuvers:
        if m.kind == "turn":
            psd = math.radians(m.turn_rate_dps) if m.turn_rate_dps is not None else G0 * math.tan(math.radians(m.bank_deg)) / V
        else:
            psd = 0.0
        out.append((m.t_start_s, m.transition_s, psd, math.radians(m.climb_angle_deg)))
    return out


def prescribed(conds, t):
    """psi_dot(t), gamma(t): straight and level at first, cosine transitions x = a + (b-a)(1-cos(pi s))/2."""
    psd, gam = 0.0, 0.0
    for ts, T, psd_new, gam_new in conds:
        if t < ts:
            break
        if t < ts + T:
            f = 0.5 * (1.0 - math.cos(math.pi * (t - ts) / T))
            return psd + (psd_new - psd) * f, gam + (gam_new - gam) * f
        psd, gam = psd_new, gam_new
    return psd, gam


def reference(maneuvers, times):
    """Heading and c.g. position by numerical integration of the prescribed motion."""
    conds = conditions(maneuvers)

    def rhs(t, y):
        psd, gam = prescribed(conds, t)
        return [psd, V * math.cos(gam) * math.cos(y[0]), V * math.cos(gam) * math.sin(y[0]), -V * math.sin(gam)]

    sol = solve_ivp(rhs, (0.0, max(times)), [0.0, 0.0, 0.0, -H0], method="DOP853", t_eval=sorted(times),
                    rtol=1e-13, atol=1e-11, max_step=0.25)
    assert sol.success
    return {t: sol.y[:, i] for i, t in enumerate(sol.t)}


@pytest.fixture(scope="module")
def tug():
    return Tug(cfg())


@pytest.fixture(scope="module")
def ref():
    return reference(MANEUVERS, TIMES)


def test_heading_position_and_velocity_follow_the_prescribed_flight_conditions(tug, ref):
    conds = conditions(MANEUVERS)
    for t in TIMES:
        o = tug.raw(t)
        assert o.shape == (31,)
        psi_ref, *pos_ref = ref[t]
        psd, gam = prescribed(conds, t)
        np.testing.assert_allclose(o[0:3], pos_ref, atol=2e-5, err_msg=f"position at t={t}")
        assert o[11] == pytest.approx(psi_ref, abs=1e-9), t
        np.testing.assert_allclose(o[3:6], [V * math.cos(gam) * math.cos(psi_ref), V * math.cos(gam) * math.sin(psi_ref),
                                            -V * math.sin(gam)], atol=1e-8, err_msg=f"velocity at t={t}")
        # attitude: theta = gamma + alpha_tug, coordinated-turn bank tan(phi) = V psi_dot cos(gamma) / g
        assert o[10] == pytest.approx(gam + math.radians(ALPHA_DEG), abs=1e-12), t
        assert math.tan(o[9]) == pytest.approx(V * psd * math.cos(gam) / G0, abs=1e-12), t
    # the origin is on the ground below the tug at t = 0, X along the initial heading
    np.testing.assert_array_equal(tug.raw(0.0)[0:3], [0.0, 0.0, -H0])
    # steady turn: the horizontal path is a circle of radius V / psi_dot (level, 25 deg bank)
    psd = G0 * math.tan(math.radians(25.0)) / V
    c = []
    for t in (40.0, 60.0, 1500.0):
        o = tug.raw(t)
        # centre of curvature: to the right of the velocity (right turn), at distance R
        c.append(o[0:2] + (V / psd) * np.array([-math.sin(o[11]), math.cos(o[11])]))
    np.testing.assert_allclose(c[1], c[0], atol=1e-6)
    np.testing.assert_allclose(c[2], c[0], atol=1e-5)


@pytest.mark.parametrize("t", [1.0, 3.3, 5.1, 8.9, 10.6, 12.0, 15.0, 21.0, 31.0, 60.0])
def test_derivatives_rates_and_tow_point_agree_with_differences_and_the_quaternion(tug, t):
    h = 1e-4
    o, op, om = tug.raw(t), tug.raw(t + h), tug.raw(t - h)
    d = lambda i, n=3: (op[i:i + n] - om[i:i + n]) / (2 * h)
    np.testing.assert_allclose(o[3:6], d(0), atol=1e-6)            # v = dr/dt
    np.testing.assert_allclose(o[6:9], d(3), atol=1e-5)            # a = dv/dt
    np.testing.assert_allclose(o[21:24], d(18), atol=1e-6)         # v_P = dr_P/dt
    np.testing.assert_allclose(o[24:27], d(21), atol=2e-5)         # a_P = dv_P/dt
    # quaternion = the 3-2-1 Euler angles (frames.py's independent construction), unit, and
    # euler_to_matrix is its rotation
    q = o[27:31]
    np.testing.assert_allclose(q, quat_from_euler(*o[9:12]), atol=1e-14)
    R = quat_to_rotmat(q)
    np.testing.assert_allclose(euler_to_matrix(*o[9:12]), R, atol=1e-14)
    np.testing.assert_allclose(tug.rotation(t), R, atol=1e-14)
    # body x axis: heading psi, pitched up by theta = gamma + alpha
    np.testing.assert_allclose(R[:, 0], [math.cos(o[10]) * math.cos(o[11]), math.cos(o[10]) * math.sin(o[11]),
                                         -math.sin(o[10])], atol=1e-14)
    # tow point: r_P = r_A + R rho
    np.testing.assert_allclose(o[18:21], o[0:3] + R @ np.array(RHO), atol=1e-9)
    # body rates from R_dot = R [omega]x, omega_dot from differences of omega
    W = R.T @ (quat_to_rotmat(op[27:31]) - quat_to_rotmat(om[27:31])) / (2 * h)
    np.testing.assert_allclose(o[12:15], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-7)
    np.testing.assert_allclose(o[15:18], d(12), atol=1e-6)
    # Euler-angle rates are consistent with omega (3-2-1 kinematics)
    phid, thd, psid = d(9)
    sph, cph, sth, cth = math.sin(o[9]), math.cos(o[9]), math.sin(o[10]), math.cos(o[10])
    np.testing.assert_allclose(o[12:15], [phid - psid * sth, thd * cph + psid * cth * sph,
                                          -thd * sph + psid * cth * cph], atol=1e-7)


def test_state_is_the_raw_layout(tug):
    t = 10.5
    o, s = tug.raw(t), tug.state(t)
    assert s.t == t
    for name, sl in (("pos_ned", (0, 3)), ("vel_ned", (3, 6)), ("acc_ned", (6, 9)), ("euler", (9, 12)),
                     ("omega_body", (12, 15)), ("p_pos_ned", (18, 21)), ("p_vel_ned", (21, 24)),
                     ("p_acc_ned", (24, 27)), ("quat", (27, 31))):
        np.testing.assert_array_equal(getattr(s, name), o[sl[0]:sl[1]], err_msg=name)
    assert tug.cfg.speed_mps == V


def test_rates_and_accelerations_in_a_simultaneous_bank_and_climb_transition(tug):
    """Mid-transition of maneuver 2 (t = 9.25 s: turn rate 30 deg bank -> -4 deg/s, gamma 0 -> 6 deg):
    turn rate and flight-path angle at the transition's mean, and the c.g. acceleration
    V (d gamma/dt along the path normal + psi_dot cos(gamma) sideways)."""
    conds = conditions(MANEUVERS)
    t = 9.25
    psd, gam = prescribed(conds, t)
    psd0, psd1 = conds[0][2], conds[1][2]
    assert psd == pytest.approx(0.5 * (psd0 + psd1)) and gam == pytest.approx(math.radians(3.0))
    h = 1e-5
    o = tug.raw(t)
    assert (tug.raw(t + h)[11] - tug.raw(t - h)[11]) / (2 * h) == pytest.approx(psd, abs=1e-8)
    gd = math.pi / 2.5 * 0.5 * math.radians(6.0)      # d gamma/dt at mid-transition: (b-a) pi/(2T)
    psi = o[11]
    a_ref = V * np.array([-math.sin(gam) * gd * math.cos(psi) - math.cos(gam) * math.sin(psi) * psd,
                          -math.sin(gam) * gd * math.sin(psi) + math.cos(gam) * math.cos(psi) * psd,
                          -math.cos(gam) * gd])
    np.testing.assert_allclose(o[6:9], a_ref, atol=1e-10)


def test_straight_and_level_without_maneuvers_and_with_a_single_one():
    alone = Tug(cfg(maneuvers=()))
    for t in (0.0, 7.0, 400.0):
        o = alone.raw(t)
        np.testing.assert_allclose(o[0:3], [V * t, 0.0, -H0], atol=1e-9)
        np.testing.assert_allclose(o[9:12], [0.0, math.radians(ALPHA_DEG), 0.0], atol=1e-15)
        np.testing.assert_allclose(o[12:18], 0.0, atol=1e-15)
    one = [TugManeuverConfig(t_start_s=5.0, kind="climb", climb_angle_deg=-5.0, transition_s=2.0)]
    tug1, ref1 = Tug(cfg(maneuvers=one)), reference(one, [4.0, 6.0, 50.0])
    for t in (4.0, 6.0, 50.0):
        o = tug1.raw(t)
        np.testing.assert_allclose(o[0:3], ref1[t][1:], atol=1e-6)
        assert o[11] == 0.0                                   # a climb or descent keeps the heading
    assert tug1.raw(50.0)[5] == pytest.approx(V * math.sin(math.radians(5.0)), abs=1e-12)   # descending: z grows
