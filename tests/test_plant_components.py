"""Plant components: analytic tug kinematics, Sec. IV cable coefficients, Eq. (14) actuator, Euler."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from tow_sim.core import dynamics as dyn
from tow_sim.core.atmosphere import isa
from tow_sim.core.config import load_scenario
from tow_sim.core.plant import Plant, quat_to_matrix
from tow_sim.core.trim import trim_by_angles

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")

SEQUENCE = ["tug.maneuvers=[{t_start_s: 1.0, kind: turn, bank_deg: 25.0, transition_s: 2.0},"
            " {t_start_s: 5.0, kind: climb, climb_angle_deg: 5.0, transition_s: 3.0},"
            " {t_start_s: 9.0, kind: turn, turn_rate_dps: -3.0, climb_angle_deg: -2.0, transition_s: 1.5}]"]


def test_isa_sea_level_and_11km():
    rho, p, T, a = isa(0.0)
    assert abs(rho - 1.225) < 1e-4 and abs(p - 101325) < 1e-6 and abs(a - 340.294) < 1e-2
    rho, p, T, a = isa(11000.0)
    assert abs(T - 216.65) < 1e-9 and abs(p - 22632.0) / 22632.0 < 1e-3


@pytest.mark.parametrize("t", [0.5, 1.7, 2.9, 4.0, 6.3, 9.7, 12.0])
def test_tug_kinematics_analytic_and_consistent(t):
    """r_P, v_P, a_P and the attitude are analytic: check them against central differences of
    the analytic position (the test uses differences, the code does not)."""
    plant = Plant(load_scenario(BASE, SEQUENCE))
    tug = plant.tug
    h = 1e-4
    s0, sp, sm = tug.raw(t), tug.raw(t + h), tug.raw(t - h)
    for pos, vel, acc in ((0, 3, 6), (18, 21, 24)):   # c.g. and tow point P
        v_fd = (sp[pos:pos + 3] - sm[pos:pos + 3]) / (2 * h)
        a_fd = (sp[vel:vel + 3] - sm[vel:vel + 3]) / (2 * h)
        np.testing.assert_allclose(s0[vel:vel + 3], v_fd, atol=2e-6)
        np.testing.assert_allclose(s0[acc:acc + 3], a_fd, atol=2e-5)
    # constant airspeed, body rates consistent with the attitude: R_dot = R [w]x
    assert abs(np.linalg.norm(s0[3:6]) - 100.0) < 1e-9
    R0, Rp, Rm = (quat_to_matrix(x[27:31]) for x in (s0, sp, sm))
    W = R0.T @ (Rp - Rm) / (2 * h)
    w = np.array([W[2, 1], W[0, 2], W[1, 0]])
    np.testing.assert_allclose(s0[12:15], w, atol=1e-6)
    wd_fd = (sp[12:15] - sm[12:15]) / (2 * h)
    np.testing.assert_allclose(s0[15:18], wd_fd, atol=2e-5)


def test_coordinated_turn_and_climb_values():
    plant = Plant(load_scenario(BASE, SEQUENCE))
    s = plant.tug.raw(4.0)           # steady 25 deg bank turn
    psi_dot = 9.80665 * math.tan(math.radians(25.0)) / 100.0
    assert abs(math.degrees(s[9]) - 25.0) < 1e-9
    a_lat = np.linalg.norm(s[6:9])
    assert abs(a_lat - 100.0 * psi_dot) < 1e-9          # V psi_dot centripetal
    s = plant.tug.raw(8.5)           # climbing at 5 deg, still turning
    assert abs(-s[5] / 100.0 - math.sin(math.radians(5.0))) < 1e-12


def test_cable_coefficients_sec_iv():
    cab = np.array([0.0072847, 0.059527, 0.0, 0.0, 0.0, 1.0, 1.0])
    cc, picf = dyn.cable_coeffs(cab, 0.0, 0.0)
    assert cc == 1.17 and picf == 0.038
    mn = 0.5
    cc, _ = dyn.cable_coeffs(cab, mn, 0.1)
    assert abs(cc - (1.17 + mn / 40 - mn ** 2 / 4 + 5 * mn ** 3 / 8)) < 1e-15
    _, lo = dyn.cable_coeffs(cab, 0.0, 0.4 - 1e-12)
    _, hi = dyn.cable_coeffs(cab, 0.0, 0.4)
    assert abs(lo - 0.021) < 1e-9 and abs(hi - 0.021) < 2e-6          # continuous at M_p = 0.4 to 4 digits (NOTES.md: both 0.0210)
    # drag opposes the relative velocity, crossflow and tangential parts by Eq. (10)
    out = np.zeros(3)
    env = np.array([1.225, 340.0, 9.80665])
    dyn.segment_aero(cab, env, 1.0, 0.0, 0.0, 30.0, 40.0, 0.0, 2.0, out)
    k = 0.5 * 1.225 * 0.0072847 * 2.0
    cc, picf = dyn.cable_coeffs(cab, 40.0 / 340.0, 30.0 / 340.0)
    np.testing.assert_allclose(out, [-k * picf * 30.0 * 30.0, -k * cc * 40.0 * 40.0, 0.0], rtol=1e-14)


def test_actuator_second_order_scale_error_and_limits():
    """Eq. (14): a 1 mrad step settles at (K + eps) x command; 10 Hz, zeta = 0.7 step response;
    position limit."""
    cfg = load_scenario(BASE, ["actuator.scale_error=0.05", "actuator.gain=0.9"])
    plant = Plant(cfg)
    trim_by_angles(plant, math.radians(1.0), 0.0)
    act0 = plant.outputs().surfaces[0]
    cmd = np.array([1e-3, plant.cmd[1], plant.cmd[2]])
    ys = []
    for k in range(200):                 # 0.4 s
        plant.step(1, cmd)
        ys.append(plant.outputs().surfaces[0])
    ys = np.array(ys)
    assert abs(ys[-1] - (0.9 + 0.05) * 1e-3) < 1e-9
    # step of a 10 Hz, zeta 0.7 second-order system: 2 % settling ~ 4/(zeta w) = 91 ms
    t = np.arange(1, 201) * 0.002
    x = (ys - 0.05e-3) / 0.9e-3
    wn, z = 2 * math.pi * 10.0, 0.7
    wd = wn * math.sqrt(1 - z * z)
    x_an = 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t))
    assert np.max(np.abs(x - x_an)) < 0.01
    plant.step(500, np.array([1.0, plant.cmd[1], plant.cmd[2]]))
    assert abs(plant.outputs().surfaces[0]) <= cfg.actuator.limits_rad[0] + 1e-12


def test_euler_is_first_order_and_rk4_fourth_order():
    """Pendulum-free check on the towed system: error of the vehicle position after 1 s against a
    fine RK4 reference, for two step sizes (Euler ~ h, RK4 ~ h^4)."""
    def run(method, h):
        plant = Plant(load_scenario(BASE, ["cable.n_segments=4", f"sim.integrator={method}", f"sim.plant_dt_s={h}",
                                           "sim.control_rate_hz=50.0"]))
        trim_by_angles(plant, math.radians(1.0), 0.0)
        plant.omega[:] += [0.0, 0.05, 0.1]
        plant.step(int(round(1.0 / h)))
        return plant.X[0].copy()

    ref = run("rk4", 0.0005)
    e1 = np.linalg.norm(run("euler", 0.002) - ref)
    e2 = np.linalg.norm(run("euler", 0.001) - ref)
    assert 1.6 < e1 / e2 < 2.5, (e1, e2)
    r1 = np.linalg.norm(run("rk4", 0.004) - ref)
    r2 = np.linalg.norm(run("rk4", 0.002) - ref)
    assert r1 / r2 > 8.0, (r1, r2)


def test_plant_outputs_fields_match_the_state_and_the_python_formulas():
    """Plant.outputs (one kernel, lazily made views) against the plant's state and the
    pure-Python twins of its formulas, for every PlantOutputs field."""
    import dataclasses
    import math as _m

    import numpy as np

    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    from tow_sim.core.plant import quat_to_euler, quat_to_matrix
    from tow_sim.core.types import PlantOutputs, cable_angles_from_direction, specific_force

    cfg = load_scenario(os.path.join(ROOT, "config", "scenarios", "case2_retrieval.yaml"),
                        ["sim.duration_s=3.0"])
    loop = ClosedLoop(cfg, None)
    for _ in range(250):                       # into the retrieval: masses merged
        loop.tick()
    p = loop.plant
    out = p.outputs()
    n = p.n
    assert n < cfg.cable.n_segments
    names = [f.name for f in dataclasses.fields(PlantOutputs)]
    vals = {k: getattr(out, k) for k in names}     # every field readable
    assert out == out and vals["n_masses"] == n
    np.testing.assert_array_equal(vals["node_pos_ned"], p.X)
    np.testing.assert_array_equal(vals["node_vel_ned"], p.V)
    np.testing.assert_array_equal(vals["veh_pos_ned"], p.X[0])
    np.testing.assert_array_equal(vals["veh_vel_ned"], p.V[0])
    np.testing.assert_array_equal(vals["veh_quat"], p.quat)
    np.testing.assert_array_equal(vals["veh_omega_body"], p.omega)
    np.testing.assert_array_equal(vals["surfaces_cmd"], p.cmd)
    np.testing.assert_allclose(vals["tensions"], p.tensions(), rtol=1e-13)
    ts = p.tug.state(p.t)
    for f in ("pos_ned", "vel_ned", "acc_ned", "quat", "euler", "omega_body", "p_pos_ned", "p_vel_ned", "p_acc_ned"):
        np.testing.assert_array_equal(getattr(out.tug, f), getattr(ts, f))
    np.testing.assert_array_equal(vals["veh_euler"], quat_to_euler(p.quat))
    R = quat_to_matrix(p.quat)
    np.testing.assert_array_equal(vals["specific_force_body"], specific_force(R, vals["veh_acc_ned"], p.g))
    # the cable angles: the attachment-point direction in the tug-fixed axes (the full attitude R_tug)
    d = quat_to_matrix(ts.quat).T @ (vals["attach_pos_ned"] - p.X[1])
    phi_t, theta_t = cable_angles_from_direction(d / _m.sqrt(float(d @ d)))
    assert abs(vals["cable_phi_t"] - phi_t) < 1e-14 and abs(vals["cable_theta_t"] - theta_t) < 1e-14
    L = p.reel(p.t)[0]
    assert vals["reel_length"] == L
    np.testing.assert_allclose(vals["extra"]["segment_lengths"].sum(), L, rtol=1e-14)
    from tow_sim.core import dynamics as dyn
    assert abs(out.flat[dyn.O_FTUGN] - np.linalg.norm(vals["force_on_tug_ned"])) <= 1e-12 * out.flat[dyn.O_FTUGN]
    assert out.flat[dyn.O_TMIN] == vals["tensions"].min()
    with pytest.raises(AttributeError):
        out.no_such_field
