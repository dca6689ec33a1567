"""The wake sampled across the vehicle's span (vehicle.wake_strip_points, beyond the paper).

Model (docs/physics.md, 'Wake across the span'): the wake's air velocity a_i is evaluated at N
stations y_i = b ((i + 1/2)/N - 1/2) on the body y axis (the wing pair carrying the ailerons, span
b = vehicle.wing_span_m, ASSUMPTION); their mean is the c.g. relative wind, and the spanwise
variation of the body-z component w_i = a_i . k is a rolling moment through the equivalent roll
rate

    p_wash = - sum_i y_i w_i / sum_i y_i^2,      L_wake = qbar S c C_l_p (p_wash c / 2V)

(strip theory, rectangular wing: a roll rate p changes the local angle of attack by p y / V, the
wake by -w(y)/V; p_wash is the least-squares equivalent, exact for a linear wash).  Checked here
against the numerical Biot-Savart reference of test_wake_biot_savart at the stations, by hand.
"""
from __future__ import annotations

import math
import os

import numpy as np
import pytest
from scipy.integrate import quad

import tow_sim.core.dynamics as dyn
from tow_sim.closedloop import build_plant
from tow_sim.core.config import ConfigError, load_scenario

from test_wake_biot_savart import _biot_savart

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
VORTEX = os.path.join(ROOT, "config", "scenarios", "vortex_trim.yaml")
SPAN = 0.6


def _plant(*ov):
    return build_plant(load_scenario(VORTEX, list(ov)))


@pytest.fixture(scope="module")
def today():
    return _plant("vehicle.wake_strip_points=1", "vehicle.wing_span_m=0.6")


def _stations(n, span=SPAN):
    return np.array([span * ((i + 0.5) / n - 0.5) for i in range(n)])


def _frame(plant, y):
    """Body -> NED rotation of the state's quaternion (q0 scalar), columns = body axes in NED."""
    n = plant.n
    q0, q1, q2, q3 = y[6 * n:6 * n + 4] / np.linalg.norm(y[6 * n:6 * n + 4])
    return np.array([[1 - 2 * (q2 * q2 + q3 * q3), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
                     [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1 * q1 + q3 * q3), 2 * (q2 * q3 - q0 * q1)],
                     [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1 * q1 + q2 * q2)]])


def _ref_strips(plant, y, n_st, span=SPAN):
    """Hand strip sums from the numerical Biot-Savart reference: (mean air NED, p_wash)."""
    fp = plant.flowp
    tug = plant.tug.raw(0.0)
    R = _frame(plant, y)
    cg = y[0:3]
    ys = _stations(n_st, span)
    a = np.array([_biot_savart(fp[dyn.F_GAMMA], fp[dyn.F_RC], fp[dyn.F_HALF], tug[0:3], tug[3:6], cg + yi * R[:, 1])
                  for yi in ys])
    w = a @ R[:, 2]
    return a.mean(0), -np.sum(ys * w) / np.sum(ys * ys), ys, w


def test_one_station_is_the_c_g_evaluation_bit_identical(today):
    """N = 1: the vehicle's air is exactly the kernel's air at the c.g. and the rolling moment has
    no wake term; in uniform flow N has no effect at all (bit-identical state and derivative)."""
    p1, r1 = today
    y = p1.y.copy()
    y[6 * p1.n + 4] = 0.3
    aux = np.zeros(dyn.AUX_FIXED + 8 * p1.n)
    p1.derivative(0.0, y, r1.commands, aux)
    air = np.zeros(3)
    dyn.air_velocity(p1.flowp, p1.tug.raw(0.0), y[0], y[1], y[2], air)
    assert np.array_equal(aux[dyn.X_AIR:dyn.X_AIR + 3], air)
    v = p1.vehp
    V = aux[dyn.X_VA]
    qsc = 0.5 * p1.envp[dyn.E_RHO] * V * V * v[dyn.V_S] * v[dyn.V_C]
    L = qsc * (v[dyn.V_CLP] * 0.3 * v[dyn.V_C] / (2.0 * V) + v[dyn.V_CLDA] * aux[dyn.X_DEFL])
    assert aux[dyn.X_MAERO] == pytest.approx(L, rel=1e-12)
    u1, ru1 = _plant("flow.model=uniform", "vehicle.wake_strip_points=1")
    u9, ru9 = _plant("flow.model=uniform")
    assert u9.vehp[dyn.V_NSTRIP] == 9
    assert np.array_equal(u1.y, u9.y) and np.array_equal(ru1.commands, ru9.commands)
    assert np.array_equal(u1.derivative(0.0, u1.y.copy(), ru1.commands), u9.derivative(0.0, u9.y.copy(), ru9.commands))


def test_strip_points_need_a_span():
    with pytest.raises((ConfigError, ValueError), match="wing_span_m"):
        load_scenario(os.path.join(ROOT, "config", "scenarios", "tug_turn.yaml"), ["vehicle.wake_strip_points=5"])


def test_strip_rolling_moment_is_c_l_p_of_the_hand_wash_roll_rate(today):
    """In the vortex (the N = 1 trim state, 9 stations): the kernel's mean air and p_wash equal the
    hand sums over the Biot-Savart reference, and the aero rolling moment of deriv equals
    qbar S c [C_l_p (p + p_wash) c / 2V + C_l_da delta_a] with V from the mean air (C_l_beta = 0)."""
    plant9, _ = _plant("vehicle.wake_strip_points=9", "vehicle.wing_span_m=0.6")
    plant1, res1 = today
    y = plant1.y.copy()
    y[6 * plant1.n + 4] = 0.3                                  # a roll rate as well, rad/s
    mean_ref, pw_ref, ys, w = _ref_strips(plant1, y, 9)
    R = _frame(plant1, y)
    tug = plant1.tug.raw(0.0)
    a0, a1, a2, pw = dyn._wake_strips(plant9.flowp, 0.0, tug, False, plant9.vehp, y[0], y[1], y[2],
                                      R[0, 1], R[1, 1], R[2, 1], R[0, 2], R[1, 2], R[2, 2])
    assert np.allclose([a0, a1, a2], mean_ref, rtol=1e-6, atol=1e-9)
    assert pw == pytest.approx(pw_ref, rel=1e-6)
    # a linear wash: two stations see exactly a linear w(y); the kernel's p_wash is then the roll
    # rate whose p y_i / V reproduces the wake's local angle-of-attack change -(w_i - mean w)/V
    vehp2 = plant9.vehp.copy()
    vehp2[dyn.V_NSTRIP] = 2
    pw2 = dyn._wake_strips(plant9.flowp, 0.0, tug, False, vehp2, y[0], y[1], y[2],
                           R[0, 1], R[1, 1], R[2, 1], R[0, 2], R[1, 2], R[2, 2])[3]
    _, _, ys2, w2 = _ref_strips(plant1, y, 2)
    assert np.allclose(pw2 * ys2, -(w2 - w2.mean()), rtol=1e-6)
    aux = np.zeros(dyn.AUX_FIXED + 8 * plant9.n)
    plant9.derivative(0.0, y, res1.commands, aux)
    v = plant9.vehp
    rel = y[3 * plant9.n:3 * plant9.n + 3] - mean_ref
    V = np.linalg.norm(rel)
    assert aux[dyn.X_VA] == pytest.approx(V, rel=1e-9)
    qsc = 0.5 * plant9.envp[dyn.E_RHO] * V * V * v[dyn.V_S] * v[dyn.V_C]
    da = aux[dyn.X_DEFL]
    L_hand = qsc * (v[dyn.V_CLP] * (0.3 + pw_ref) * v[dyn.V_C] / (2.0 * V) + v[dyn.V_CLDA] * da)
    assert aux[dyn.X_MAERO] == pytest.approx(L_hand, rel=1e-6)
    # with no wake the same state has only the roll-rate and aileron terms
    L_rate = qsc * (v[dyn.V_CLP] * 0.3 * v[dyn.V_C] / (2.0 * V) + v[dyn.V_CLDA] * da)
    assert abs(aux[dyn.X_MAERO] - L_rate) > 1.0                # the wake's moment matters (N m)


def test_vortex_rolls_the_vehicle_inboard_of_the_left_tip_vortex_right_wing_down(today):
    """The vehicle sits 0.37 m inboard of and 2 m below the left tip vortex: the hand Biot-Savart
    at the wing tips gives downwash on the right (inboard) tip, less down or up on the left
    (outboard): the right wing loses lift, the wake rolls the vehicle right wing down (L > 0),
    and the trim aileron with 9 stations opposes it (C_l_da > 0: delta_a < 0)."""
    plant1, res1 = today
    y = plant1.y.copy()
    _, pw, ys, w = _ref_strips(plant1, y, 9)
    assert w[-1] > w[0]                              # body-z air velocity: more down at the right tip
    v = plant1.vehp
    assert v[dyn.V_CLP] * pw > 0.0                   # L_wake = qbar S c C_l_p p_wash c/2V > 0
    p9, r9 = _plant("vehicle.wake_strip_points=9", "vehicle.wing_span_m=0.6")
    assert r9.commands[0] < -math.radians(0.5) and abs(res1.commands[0]) < 1e-12
    # the strip trim is an equilibrium of deriv (with the strips)
    n = p9.n
    d = p9.derivative(0.0, p9.y.copy(), r9.commands)
    assert np.abs(d[3 * n:6 * n]).max() < 1e-6 and np.abs(d[6 * n + 4:6 * n + 7]).max() < 1e-6


def test_p_wash_converges_in_n_to_the_span_integral(today):
    """p_wash(N) -> -int y w(y) dy / int y^2 dy over [-b/2, b/2] (quad on the Biot-Savart reference);
    midpoint sums converge as 1/N^2."""
    plant1, _ = today
    y = plant1.y.copy()
    tug = plant1.tug.raw(0.0)
    fp = plant1.flowp
    R = _frame(plant1, y)
    h = SPAN / 2

    def wz(s):
        return _biot_savart(fp[dyn.F_GAMMA], fp[dyn.F_RC], fp[dyn.F_HALF], tug[0:3], tug[3:6], y[0:3] + s * R[:, 1]) @ R[:, 2]
    p_inf = -quad(lambda s: s * wz(s), -h, h, epsabs=1e-12)[0] / (2 * h ** 3 / 3)
    errs = []
    vehp = plant1.vehp.copy()
    vehp[dyn.V_SPAN] = SPAN
    for n_st in (2, 4, 8, 16):
        vehp[dyn.V_NSTRIP] = n_st
        pw = dyn._wake_strips(fp, 0.0, tug, False, vehp, y[0], y[1], y[2], R[0, 1], R[1, 1], R[2, 1],
                              R[0, 2], R[1, 2], R[2, 2])[3]
        errs.append(abs(pw - p_inf))
    assert errs[-1] < 0.01 * abs(p_inf)
    for e0, e1 in zip(errs[1:], errs[2:]):
        assert e1 < 0.4 * e0, errs                   # ~1/4 per doubling
