"""tow_sim.core.dynamics, kernel by kernel, against independent expectations.

Small inputs (2-5 cable masses, single evaluations or a few steps) so that the file is fast both
compiled and as plain Python (NUMBA_DISABLE_JIT=1, the mutation run: docs/testing.md):

* deriv's accelerations and tensions at random states against the dense Lagrange-multiplier
  formulation of core/reference.py (uniform wind, the tug wake, turbulence, nonlinear aero, both
  drag models and the three lumpings, the reel paying out and reeling in, a turning and climbing
  tug, an offset attachment, the broken cable) and, for the unilateral cable, against the
  brute-force LCP over the reference's active sets;
* the force models that reference.py shares with deriv, written again here: Eq. (10) cable drag
  with the Mach-dependent coefficients of Sec. IV, the Table 1 stability derivatives (linear and
  the nonlinear option), the actuator of Eq. (14) with its limits, quaternion -> DCM against
  scipy, the frozen turbulence field by np.interp, the wake-strip least squares;
* project / project_unilateral: constraints satisfied afterwards, the correction is the
  mass-weighted minimal one (M-orthogonal to the constraint tangent space), slack segments left
  alone, the snap is complementary and loses kinetic energy;
* the LCP and tridiagonal solvers against brute force and numpy;
* integrate: one RK4 / Euler step is the hand combination of deriv calls, the order of
  convergence, the early stop on the top segment's length;
* outputs and deriv's aux: each field against its formula.
Written for issue 15's mutation testing (docs/testing.md)."""
from __future__ import annotations

import functools
import itertools
import math
import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tow_sim.core import dynamics as dyn
from tow_sim.core.cableangles import cable_angles
from tow_sim.core.config import load_scenario
from tow_sim.core.plant import Plant, euler_to_quat, quat_to_matrix
from tow_sim.core.reel import reel_eval
from tow_sim.core.reference import reference_derivative, reference_solve, reference_system

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")
G = 9.80665
TURN = "tug.maneuvers=[{t_start_s: 0.0, kind: turn, turn_rate_dps: 4.0, transition_s: 1.0, climb_angle_deg: 8.0}]"
PAYOUT = ["reel.profile=ramp", "reel.rate_max_mps=6.0", "reel.ramp_s=1.0", "reel.ramp_down_start_s=1.5",
          "reel.end_s=2.5", "reel.max_length_m=60"]
REELIN = ["reel.profile=ramp", "reel.rate_max_mps=-6.0", "reel.ramp_s=1.0", "reel.ramp_down_start_s=1.5",
          "reel.end_s=2.5"]
WAKE = "flow.model=wake", "flow.wake_core_radius_m=0.8"
OFFSET = "vehicle.attach_point_body_m=[0.3, 0.02, -0.05]"


@functools.lru_cache(maxsize=None)
def _cfg(sets):
    return load_scenario(BASE, list(sets))


def plant_of(*sets, n=3, L=15.0):
    return Plant(_cfg((f"cable.n_segments={n}", f"cable.length_m={L}", *sets)))


def lengths(p, t):
    r = p.seglen.copy()
    r[p.n - 1] = p.r_top(t)
    return r


def chain_state(p, rng, t, shrink=None, spread=0.3, vdev=2.0):
    """A chain hanging back and down from P with |d_s| = r_s (times shrink[s] if given); random
    attitude near level, body rates, actuator states, velocities about the tug's."""
    n = p.n
    tug = p.tug.raw(t)
    r = lengths(p, t)
    q = euler_to_quat(*rng.uniform(-0.3, 0.3, 3))
    R = quat_to_matrix(q)
    rho = p.vehp[dyn.V_RHOX:dyn.V_RHOZ + 1]
    X = np.zeros((n, 3))
    up = tug[18:21]
    for s in range(n - 1, -1, -1):
        e = np.array([1.0, 0.0, -0.8]) + rng.normal(0.0, spread, 3)
        e /= np.linalg.norm(e)
        low = up - r[s] * (1.0 if shrink is None else shrink[s]) * e
        X[s] = low
        up = low
    X[0] -= R @ rho
    V = tug[21:24] + rng.normal(0.0, vdev, (n, 3))
    y = np.zeros(6 * n + 13)
    y[:3 * n] = X.ravel()
    y[3 * n:6 * n] = V.ravel()
    y[6 * n:6 * n + 4] = q
    y[6 * n + 4:6 * n + 7] = rng.normal(0.0, 0.4, 3)
    y[6 * n + 7:] = rng.normal(0.0, 0.03, 6)
    return y


def kernel(p, t, y, cmd, aux=None, cablep=None, wk=None):
    n = (y.shape[0] - 13) // 6
    dy = np.zeros_like(y)
    T = np.zeros(n)
    cp = p.cablep if cablep is None else cablep
    if wk is None:     # NaN: deriv must not read a workspace entry it did not write
        wk = np.full((n, dyn.WK_COLS_UNILATERAL if cp[dyn.C_TENSION] != 0.0 else dyn.WK_COLS), math.nan)
    dyn.deriv(float(t), y, n, p.seglen, p.tug.pieces, p.tug.scal, p.tug.glx, p.tug.glw, p.reel.params, p.flowp,
              p.vehp, cp, p.envp, p.actp, p.extm, np.asarray(cmd, float), dy,
              np.zeros(0) if aux is None else aux, T, wk)
    return dy, T


def close(a, b, rtol):
    a, b = np.asarray(a), np.asarray(b)
    scale = np.maximum(1.0, np.abs(b))
    assert np.all(np.abs(a - b) <= rtol * scale), np.max(np.abs(a - b) / scale)


# ------------------------------------------------------------------------ hand force models
def hand_cable_coeffs(mn, mp):
    """Sec. IV (paper, below Eq. (10)): C_c(M_n), pi C_f(M_p)."""
    cc = 1.17 + mn / 40.0 - mn ** 2 / 4.0 + 5.0 * mn ** 3 / 8.0
    picf = 0.038 - 0.0425 * mp if mp < 0.4 else 0.013 + 0.0395 * (mp - 0.85) ** 2
    return cc, picf


def hand_segment_drag(rho, a, d, length, e, rv, const=None):
    """Eq. (10): F = -1/2 rho d r (C_c |v_c| v_c + pi C_f |v_t| v_t e), v_t = v.e, v_c = v - v_t e."""
    e = np.asarray(e, float)
    rv = np.asarray(rv, float)
    vt = rv @ e
    vc = rv - vt * e
    cc, picf = hand_cable_coeffs(np.linalg.norm(vc) / a, abs(vt) / a) if const is None else const
    return -0.5 * rho * d * length * (cc * np.linalg.norm(vc) * vc + picf * abs(vt) * vt * e)


def hand_vehicle_aero(v, rho, vb, w, defl):
    """Table 1 in body axes from the vehicle's config (names, not the kernel's layout):
    C_X = -CD0 (nonlinear: - k (C_Y^2 + C_Z^2)), C_Y = CY_b b + CY_dr dr, C_Z = -(CL_a a + CL_de de)
    (nonlinear: CN_max tanh(. / CN_max)), C_l = Cl_b b + Cl_p p^ + Cl_da da,
    C_m = Cm_a a + Cm_q q^ + Cm_de de, C_n = Cn_b b + Cn_r r^ + Cn_dr dr; rates times c/(2V);
    forces qbar S C, moments qbar S c C."""
    u, vv, ww = vb
    V = math.sqrt(u * u + vv * vv + ww * ww)
    alpha = math.atan2(ww, u)
    beta = math.asin(vv / V)
    da, de, dr = defl
    ph, qh, rh = (np.asarray(w) * v.ref_length_m / (2.0 * V))
    cz = -(v.CL_alpha * alpha + v.CL_de * de)
    cy = v.CY_beta * beta + v.CY_dr * dr
    cx = -v.CD0
    if v.aero_model == "nonlinear":
        cz = v.CN_max * math.tanh(cz / v.CN_max)
        cy = v.CN_max * math.tanh(cy / v.CN_max)
        cx = -(v.CD0 + v.induced_drag_k * (cy * cy + cz * cz))
    cl = v.Cl_beta * beta + v.Cl_p * ph + v.Cl_da * da
    cm = v.Cm_alpha * alpha + v.Cm_q * qh + v.Cm_de * de
    cn = v.Cn_beta * beta + v.Cn_r * rh + v.Cn_dr * dr
    qs = 0.5 * rho * V * V * v.ref_area_m2
    c = v.ref_length_m
    return np.array([qs * cx, qs * cy, qs * cz, qs * c * cl, qs * c * cm, qs * c * cn]), alpha, beta, V


def hand_deflections(p, y, cmd):
    """Eq. (14)'s output delta = x + eps c, position-limited (aileron by its own limit)."""
    n = p.n
    a = p.cfg.actuator
    lim = np.array([a.aileron_max_deflection_rad, a.max_deflection_rad, a.max_deflection_rad])
    return np.clip(y[6 * n + 7:6 * n + 10] + a.scale_error * np.asarray(cmd), -lim, lim)


def test_cable_coefficients_are_sec_iv():
    cab = np.zeros(dyn.NCAB)
    for mn in (0.0, 0.05, 0.3, 0.7, 1.2):
        for mp in (0.0, 0.1, 0.39, 0.4, 0.41, 0.85, 1.3):
            assert dyn.cable_coeffs(cab, mn, mp) == pytest.approx(hand_cable_coeffs(mn, mp), rel=1e-14, abs=1e-16)
    cab[dyn.C_MODEL], cab[dyn.C_CC], cab[dyn.C_PICF] = 1.0, 1.3, 0.02     # constant model
    assert dyn.cable_coeffs(cab, 0.7, 0.9) == (1.3, 0.02)


@pytest.mark.parametrize("const", [None, (1.3, 0.02)])
def test_segment_drag_is_eq_10(const):
    """Random directions and velocities (some beyond M = 0.4 tangentially)."""
    rng = np.random.default_rng(10)
    cab = np.zeros(dyn.NCAB)
    cab[dyn.C_D] = 0.0072847
    if const:
        cab[dyn.C_MODEL], cab[dyn.C_CC], cab[dyn.C_PICF] = 1.0, *const
    env = np.array([1.1, 330.0, G])
    for _ in range(12):
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        rv = rng.normal(0.0, 90.0, 3)
        length = rng.uniform(0.5, 7.0)
        out = np.zeros(3)
        dyn.segment_aero(cab, env, *e, *rv, length, out)
        ref = hand_segment_drag(1.1, 330.0, 0.0072847, length, e, rv, const)
        np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-14)
        assert out @ rv < 0.0                    # drag takes power out of the relative motion


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_vehicle_aero_is_table_1(model):
    p = plant_of(f"vehicle.aero_model={model}", "vehicle.Cl_beta=-0.7", "vehicle.CN_max=1.5")
    rng = np.random.default_rng(11)
    env = p.envp
    for _ in range(10):
        vb = np.array([rng.uniform(40, 120), rng.normal(0, 15), rng.normal(0, 15)])
        w = rng.normal(0, 1.0, 3)
        defl = rng.normal(0, 0.1, 3)
        out = np.zeros(9)
        dyn.vehicle_aero(p.vehp, env, *vb, *w, *defl, out)
        ref, alpha, beta, V = hand_vehicle_aero(p.cfg.vehicle, env[dyn.E_RHO], vb, w, defl)
        np.testing.assert_allclose(out[:6], ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out[6:], [alpha, beta, V], rtol=1e-14)
    out = np.ones(9)
    dyn.vehicle_aero(p.vehp, env, 1e-7, 0.0, 0.0, 1.0, 1.0, 1.0, 0.1, 0.1, 0.1, out)   # no airspeed: no force
    assert np.all(out == 0.0)
    dyn.vehicle_aero(p.vehp, env, 0.0, -3e-6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, out)  # pure sideslip
    assert out[7] == pytest.approx(-math.pi / 2, rel=1e-12)


def test_actuator_output_limits_per_axis():
    actp = np.array([62.8, 0.7, 1.0, 0.1, 0.3, 5.0, 0.05])
    assert dyn.actuator_output(actp, 0.01, 0.1, 0) == pytest.approx(0.02)      # x + eps c
    assert dyn.actuator_output(actp, 0.04, 0.2, 0) == 0.05                    # aileron limit
    assert dyn.actuator_output(actp, -0.04, -0.2, 0) == -0.05
    assert dyn.actuator_output(actp, 0.04, 0.2, 1) == pytest.approx(0.06)     # elevator: its own limit 0.3
    assert dyn.actuator_output(actp, 0.29, 0.2, 2) == 0.3
    assert dyn.actuator_output(actp, -0.29, -0.2, 1) == -0.3


def test_quaternion_to_dcm_is_scipys():
    rng = np.random.default_rng(12)
    for _ in range(8):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        R = np.zeros((3, 3))
        dyn.quat_to_R(*q, R)
        np.testing.assert_allclose(R, Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix(), atol=1e-14)


def test_lengths_and_finiteness():
    reelp = plant_of(*PAYOUT).reel.params
    seglen = np.array([1.5, 2.0, 2.5, 9.0])
    assert dyn.inner_length(seglen, 4) == 6.0
    assert dyn.inner_length(seglen, 1) == 0.0
    L, Ld, Ldd = reel_eval(reelp, 0.6)
    assert Ld > 0.0 and Ldd != 0.0
    assert dyn.top_segment(reelp, seglen, 4, 0.6) == pytest.approx((L - 6.0, Ld, Ldd), rel=1e-15)
    assert dyn.all_finite(np.array([0.0, -1e308, 5.0]))
    for bad in (math.nan, math.inf, -math.inf):
        assert not dyn.all_finite(np.array([0.0, 1.0, bad]))
        assert not dyn.all_finite(np.array([bad, 1.0]))
    assert dyn.strip_stations(2.0, 4) == pytest.approx([-0.75, -0.25, 0.25, 0.75])


# ------------------------------------------------------------------------ turbulence, by hand
def turb_tail(rng, nsamp=40, t0=0.1, V=100.0, xi0=-120.0, dxi=7.0):
    head = np.zeros(dyn.F_TURB_DATA - dyn.NFLOW)
    head[dyn.F_TURB - dyn.NFLOW] = 1.0
    head[dyn.F_TURB_T0 - dyn.NFLOW] = t0
    head[dyn.F_TURB_V - dyn.NFLOW] = V
    head[dyn.F_TURB_XI0 - dyn.NFLOW] = xi0
    head[dyn.F_TURB_DXI - dyn.NFLOW] = dxi
    head[dyn.F_TURB_N - dyn.NFLOW] = nsamp
    data = rng.normal(0.0, 3.0, (nsamp, 3))
    return np.concatenate([head, data.ravel()]), data


def hand_gust(flowp, data, t, tug, x):
    """The frozen field at xi = V t + (x - x_tug) . e, e the tug's air-velocity direction, gust
    axes (u along e, v right horizontal, w = e x v), linear interpolation, held at the ends."""
    if t < flowp[dyn.F_TURB_T0]:
        return np.zeros(3)
    e = tug[3:6] - flowp[dyn.F_WX:dyn.F_WZ + 1]
    e = e / np.linalg.norm(e)
    r = np.array([-e[1], e[0], 0.0])
    r = r / np.linalg.norm(r) if np.linalg.norm(r) > 1e-9 else np.array([0.0, 1.0, 0.0])
    d = np.cross(e, r)
    xi = flowp[dyn.F_TURB_V] * t + (np.asarray(x) - tug[0:3]) @ e
    grid = flowp[dyn.F_TURB_XI0] + flowp[dyn.F_TURB_DXI] * np.arange(data.shape[0])
    g = [np.interp(xi, grid, data[:, c]) for c in range(3)]
    return g[0] * e + g[1] * r + g[2] * d


def test_gust_is_the_interpolated_frozen_field():
    rng = np.random.default_rng(13)
    tail, data = turb_tail(rng)
    flowp = np.concatenate([np.array([0.0, 2.0, -1.0, 0.5, 0.0, 0.0, 0.0]), tail])
    for k in range(16):
        tug = np.zeros(31)
        tug[0:3] = rng.normal(0, 50, 3)
        tug[3:6] = [100.0, 10.0, -5.0] if k % 2 else [0.0, 0.0, 80.0]      # climbing / vertical air path
        t = rng.uniform(0.0, 1.5)
        x = tug[0:3] + rng.normal(0, 60, 3) + (300.0 if k == 3 else 0.0)    # k = 3: beyond the field's end
        if k == 5:
            x = tug[0:3] - 500.0 * tug[3:6] / np.linalg.norm(tug[3:6])       # before its start
        if k == 7:
            t = flowp[dyn.F_TURB_T0]                                         # the field starts at t0
        if k in (8, 9):                                                      # the first sample interval
            e = (tug[3:6] - [2.0, -1.0, 0.5]) / np.linalg.norm(tug[3:6] - [2.0, -1.0, 0.5])
            x = tug[0:3] + e * (-120.0 + 0.4 * 7.0 - 100.0 * t) + 3.0 * np.cross(e, [0.0, 0.0, 1.0])
        if k == 10:
            tug[3:6] = [2.0, -1.0, 80.5]                                     # air path straight down
        got = dyn._gust(flowp, t, tug, 2.0, -1.0, 0.5, *x)
        np.testing.assert_allclose(got, hand_gust(flowp, data, t, tug, x), atol=1e-12)
        tot = dyn._air_t(flowp, t, tug, True, *x)
        np.testing.assert_allclose(tot, np.array([2.0, -1.0, 0.5]) + hand_gust(flowp, data, t, tug, x), atol=1e-12)
        assert dyn._air_t(flowp, t, tug, False, *x) == (2.0, -1.0, 0.5)


def test_wake_is_downwash_between_the_tips_and_upwash_outboard():
    """The sense of the circulation (Kutta-Joukowski, lift up; test_wake_biot_savart.py has the
    numerical Biot-Savart): 10 m behind the wing on the centre line each semi-infinite tip
    vortex at h = b'/2 induces Gamma/(2 pi h) (1 + 10/sqrt(10^2 + h^2))/2 downward (+z NED);
    outboard of the right tip at 2h from the centre line the air goes up.  The reference
    formulation shares _air, so this is the dense tests' guard of the sign."""
    p = plant_of(*WAKE, n=2, L=8.0)
    tug = np.zeros(31)
    tug[3] = 100.0
    gam, half, rc = p.flowp[dyn.F_GAMMA], p.flowp[dyn.F_HALF], p.flowp[dyn.F_RC]
    one = gam / (2 * math.pi * half) * 0.5 * (1 + 10 / math.hypot(10, half)) * (1 - math.exp(-half ** 2 / rc ** 2))
    assert dyn._air(p.flowp, tug, -10.0, 0.0, 0.0) == pytest.approx((0.0, 0.0, 2 * one), abs=1e-12)
    assert 2 * one == pytest.approx(2.68, abs=0.01)
    assert dyn._air(p.flowp, tug, -10.0, 2 * half, 0.0)[2] < -0.5
    assert dyn._air(p.flowp, tug, -10.0, -2 * half, 0.0)[2] < -0.5


def test_wake_of_a_vertical_flight_path_is_the_rotated_level_one():
    """Flying straight down the span direction is undefined: the model takes body y (east).
    The field is then the level-flight field rotated by -90 deg about y (x -> z)."""
    p = plant_of(*WAKE, n=2, L=8.0)
    R = Rotation.from_euler("y", -90.0, degrees=True).as_matrix()
    np.testing.assert_allclose(R @ [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], atol=1e-15)
    level = np.zeros(31)
    level[3] = 100.0
    down = np.zeros(31)
    down[5] = 100.0
    rng = np.random.default_rng(39)
    for _ in range(6):
        x = rng.normal(0.0, 6.0, 3) - [10.0, 0.0, 0.0]
        got = np.array(dyn._air(p.flowp, down, *(R @ x)))
        np.testing.assert_allclose(got, R @ np.array(dyn._air(p.flowp, level, *x)), atol=1e-12)
        assert np.linalg.norm(got) > 1e-3


# ------------------------------------------------------------------------ deriv vs reference
CASES = {
    "uniform wind": ["flow.wind_ned_mps=[3.0, -2.0, 1.0]"],
    "wake, offset attachment": [*WAKE, OFFSET],
    "nonlinear aero, constant drag": ["vehicle.aero_model=nonlinear", "cable.drag_model=constant",
                                      "cable.crossflow_cd=1.2", "cable.tangential_picf=0.03"],
    "midpoint lumping, paying out": ["cable.drag_lumping=midpoint", *PAYOUT],
    "node lumping, reeling in, turning and climbing": ["cable.drag_lumping=node", *REELIN, TURN, OFFSET],
    "wake, turning and climbing": [*WAKE, TURN, "cable.drag_lumping=node"],
    "scale error, I_y != I_z, no cable aero": ["actuator.scale_error=0.07", "vehicle.inertia_kg_m2=[1.3, 9.0, 11.5]",
                                               "cable.aerodynamics=false", OFFSET],
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("n", [2, 4])
def test_deriv_matches_the_dense_reference(case, n):
    p = plant_of(*CASES[case], n=n, L=6.0 * n)
    rng = np.random.default_rng(abs(hash((case, n))) % 2 ** 32)
    p.extm[:] = rng.normal(0.0, 3.0, 3)
    for _ in range(2):
        t = float(rng.uniform(0.2, 0.8))
        y = chain_state(p, rng, t)
        y[6 * n:6 * n + 4] *= 1.7                      # deriv normalises the quaternion
        cmd = rng.normal(0.0, 0.2, 3)                  # some beyond the limits
        dy, T = kernel(p, t, y, cmd)
        sysm = reference_system(p, t, y, cmd)
        dy_ref, T_ref, resid = reference_solve(sysm, np.ones(n, bool))
        close(T, T_ref, 1e-9)
        close(dy, dy_ref, 1e-9)
        assert np.max(np.abs(resid)) < 1e-9 * (1.0 + np.abs(sysm["gamma"]).max())


@pytest.mark.parametrize("lumping", ["midpoint", "paper", "node"])
def test_deriv_with_turbulence_matches_the_reference_on_the_hand_field(monkeypatch, lumping):
    """The reference's air is the wake/wind; with the hand gust added to it (np.interp of the
    same samples) the dense solve must reproduce deriv's turbulent accelerations."""
    rng = np.random.default_rng(14)
    p = plant_of(*WAKE, "flow.wind_ned_mps=[1.0, 2.0, 0.0]", f"cable.drag_lumping={lumping}", n=3)
    tail, data = turb_tail(rng, xi0=-60.0, dxi=3.0)
    p.flowp = np.concatenate([p.flowp, tail])
    orig = dyn.air_velocity

    def with_gust(flowp, tug, x, y, z, out):
        orig(flowp, tug, x, y, z, out)
        out += hand_gust(flowp, data, state["t"], tug, [x, y, z])

    monkeypatch.setattr(dyn, "air_velocity", with_gust)
    state = {}
    for t in (0.05, 0.4):                              # before the field starts, then in it
        state["t"] = t
        y = chain_state(p, rng, t)
        cmd = np.array([0.01, -0.02, 0.0])
        aux = np.zeros(dyn.AUX_FIXED)
        dy, T = kernel(p, t, y, cmd, aux)
        dy_ref = reference_derivative(p, t, y, cmd)
        close(dy, dy_ref, 1e-9)
        air = np.zeros(3)
        with_gust(p.flowp, p.tug.raw(t), *y[0:3], air)
        np.testing.assert_allclose(aux[dyn.X_AIR:dyn.X_AIR + 3], air, atol=1e-12)
    assert np.linalg.norm(hand_gust(p.flowp, data, 0.4, p.tug.raw(0.4), y[0:3])) > 0.5


@pytest.mark.parametrize("n", [3, 4])
def test_broken_cable_matches_the_reference_and_frees_the_top(n):
    p = plant_of("cable.drag_lumping=midpoint", *PAYOUT, n=n, L=5.0 * n)
    rng = np.random.default_rng(15 + n)
    t = 0.7
    y = chain_state(p, rng, t, shrink=[1.0] * (n - 1) + [0.6])
    p.cablep[dyn.C_BROKEN] = 1.0
    aux = np.zeros(dyn.AUX_FIXED)
    dy, T = kernel(p, t, y, np.zeros(3), aux)
    close(dy, reference_derivative(p, t, y, np.zeros(3)), 1e-9)
    assert T[n - 1] == 0.0 and np.all(T[:n - 1] != 0.0)
    np.testing.assert_array_equal(aux[dyn.X_FTUG:dyn.X_FTUG + 3], 0.0)          # nothing pulls the tug
    assert tuple(aux[dyn.X_RTOP:dyn.X_RTOP + 3]) == (0.0, 0.0, 0.0)
    # the free end: gravity, its lower segment's tension and half the drag of that segment only
    top = np.asarray(y[3 * (n - 1):3 * n])
    d = top - y[3 * (n - 2):3 * (n - 1)]
    e = d / np.linalg.norm(d)
    m_top = 0.5 * p.mu * p.seglen[n - 2]
    mid = 0.5 * (top + y[3 * (n - 2):3 * (n - 1)])
    vmid = 0.5 * (y[3 * n + 3 * (n - 1):3 * n + 3 * n] + y[3 * n + 3 * (n - 2):3 * n + 3 * (n - 1)])
    drag = hand_segment_drag(p.rho, p.sound_speed, p.cfg.cable.diameter_m, p.seglen[n - 2], e, vmid - 0.0 * mid)
    acc = (-T[n - 2] * e + 0.5 * drag) / m_top + [0.0, 0.0, G]
    np.testing.assert_allclose(dy[3 * n + 3 * (n - 1):3 * n + 3 * n], acc, rtol=1e-9)


def test_free_flight_has_no_tension_and_newtons_law():
    p = plant_of("cable.attached=false", "trim.by=free_flight", "vehicle.thrust_N=40.0", "flow.wind_ned_mps=[0.0, 3.0, 0.0]", n=1, L=5.0)
    rng = np.random.default_rng(16)
    t = 0.3
    y = chain_state(p, rng, t)
    cmd = np.array([0.01, 0.02, -0.03])
    aux = np.zeros(dyn.AUX_FIXED)
    dy, T = kernel(p, t, y, cmd, aux)
    assert np.all(T == 0.0)
    R = quat_to_matrix(y[6:10])
    vb = R.T @ (y[3:6] - [0.0, 3.0, 0.0])
    fm, *_ = hand_vehicle_aero(p.cfg.vehicle, p.rho, vb, y[10:13], hand_deflections(p, y, cmd))
    acc = R @ (fm[:3] + [40.0, 0.0, 0.0]) / p.cfg.vehicle.mass_kg + [0.0, 0.0, G]
    np.testing.assert_allclose(dy[3:6], acc, rtol=1e-12)
    np.testing.assert_allclose(aux[dyn.X_FAERO:dyn.X_FAERO + 3], fm[:3] + [40.0, 0.0, 0.0], rtol=1e-12)
    I = np.array(p.cfg.vehicle.inertia_kg_m2)
    w = y[10:13]
    np.testing.assert_allclose(dy[10:13], (fm[3:] - np.cross(w, I * w)) / I, rtol=1e-12)
    np.testing.assert_array_equal(dy[0:3], y[3:6])


def test_free_flight_at_the_tow_point_and_a_short_top_segment():
    """The free vehicle's attachment point exactly at P (a zero-length segment: any direction,
    no tension) gives Newton's law; a 0.4 m top segment (the end of a retrieval) is an ordinary
    constraint (the reference's accelerations)."""
    p = plant_of("cable.attached=false", "trim.by=free_flight", n=1, L=5.0)
    rng = np.random.default_rng(38)
    t = 0.3
    y = chain_state(p, rng, t)
    y[0:3] = p.tug.raw(t)[18:21]
    dy, T = kernel(p, t, y, np.zeros(3))
    assert np.all(T == 0.0) and np.all(np.isfinite(dy))
    R = quat_to_matrix(y[6:10])
    fm, *_ = hand_vehicle_aero(p.cfg.vehicle, p.rho, R.T @ y[3:6], y[10:13], hand_deflections(p, y, np.zeros(3)))
    np.testing.assert_allclose(dy[3:6], R @ fm[:3] / p.cfg.vehicle.mass_kg + [0.0, 0.0, G], rtol=1e-12)
    p = plant_of("reel.min_length_m=0.1", n=2, L=4.4)
    p.seglen[0] = 4.0                                   # top segment 0.4 m
    y = chain_state(p, rng, t)
    assert lengths(p, t)[1] == pytest.approx(0.4)
    dy, T = kernel(p, t, y, np.zeros(3))
    close(dy, reference_derivative(p, t, y, np.zeros(3)), 1e-9)


def test_deriv_aux_fields_are_their_formulas():
    p = plant_of(*WAKE, "cable.drag_lumping=midpoint", OFFSET, *PAYOUT, TURN, n=3)
    rng = np.random.default_rng(17)
    t = 0.6
    y = chain_state(p, rng, t)
    n = 3
    cmd = np.array([0.2, -0.1, 0.5])
    aux = np.zeros(dyn.AUX_FIXED + 3)
    dy, T = kernel(p, t, y, cmd, aux)
    tug = p.tug.raw(t)
    q = y[6 * n:6 * n + 4]
    R = quat_to_matrix(q)
    rho = np.array([0.3, 0.02, -0.05])
    air = np.zeros(3)
    dyn.air_velocity(p.flowp, tug, *y[0:3], air)
    np.testing.assert_allclose(aux[dyn.X_AIR:dyn.X_AIR + 3], air, rtol=1e-14)
    defl = hand_deflections(p, y, cmd)
    np.testing.assert_allclose(aux[dyn.X_DEFL:dyn.X_DEFL + 3], defl, rtol=1e-14)
    fm, alpha, beta, V = hand_vehicle_aero(p.cfg.vehicle, p.rho, R.T @ (y[9:12] - air), y[22:25], defl)
    np.testing.assert_allclose(aux[[dyn.X_ALPHA, dyn.X_BETA, dyn.X_VA]], [alpha, beta, V], rtol=1e-12)
    np.testing.assert_allclose(aux[dyn.X_FAERO:dyn.X_FAERO + 6], fm, rtol=1e-11)
    np.testing.assert_array_equal(aux[dyn.X_ACC0:dyn.X_ACC0 + 3], dy[9:12])
    np.testing.assert_array_equal(aux[dyn.X_WDOT:dyn.X_WDOT + 3], dy[6 * n + 4:6 * n + 7])
    att = y[0:3] + R @ rho
    np.testing.assert_allclose(aux[dyn.X_ATT:dyn.X_ATT + 3], att, rtol=1e-14)
    e0 = (y[3:6] - att) / np.linalg.norm(y[3:6] - att)
    np.testing.assert_allclose(aux[dyn.X_FVEH:dyn.X_FVEH + 3], T[0] * e0, rtol=1e-12)
    P, vP = tug[18:21], tug[21:24]
    np.testing.assert_array_equal(aux[dyn.X_PPOS:dyn.X_PPOS + 3], P)
    np.testing.assert_array_equal(aux[dyn.X_PVEL:dyn.X_PVEL + 3], vP)
    r = lengths(p, t)
    L, Ld, Ldd = p.reel(t)
    np.testing.assert_allclose(aux[dyn.X_RTOP:dyn.X_RTOP + 3], [r[2], Ld, Ldd], rtol=1e-14)
    assert aux[dyn.X_MTOP] == pytest.approx(0.5 * p.mu * (r[1] + r[2]), rel=1e-14)
    # force on the tug: -T_top e_top plus the P half of the top segment's midpoint drag
    d = P - y[6:9]
    e = d / np.linalg.norm(d)
    mid = 0.5 * (P + y[6:9])
    dyn.air_velocity(p.flowp, tug, *mid, air)
    drag = hand_segment_drag(p.rho, p.sound_speed, p.cfg.cable.diameter_m, r[2], e,
                             0.5 * (vP + y[15:18]) - air)
    np.testing.assert_allclose(aux[dyn.X_FTUG:dyn.X_FTUG + 3], -T[2] * e + 0.5 * drag, rtol=1e-10)
    assert np.all(aux[dyn.AUX_FIXED:] == 0.0)
    short = np.full(dyn.AUX_FIXED - 1, 7.0)             # too short an aux: left alone
    kernel(p, t, y, cmd, short)
    assert np.all(short == 7.0)


@pytest.mark.parametrize("nst", [2, 5])
def test_wake_strips_are_the_hand_least_squares(nst):
    """N spanwise stations y_i on the body y axis: the mean air replaces the c.g. air, and
    p_wash = -sum y_i w_i / sum y_i^2 (w_i: body-z air at station i) adds to p in C_l_p."""
    p = plant_of(*WAKE, "flow.wake_core_radius_m=0.6", "vehicle.wing_span_m=1.5", TURN,
                 "flow.wind_ned_mps=[2.0, -1.0, 0.5]", f"vehicle.wake_strip_points={nst}", n=2, L=8.0)
    rng = np.random.default_rng(18)
    tail, data = turb_tail(rng, t0=0.0, xi0=-80.0, dxi=2.0)
    p.flowp = np.concatenate([p.flowp, tail])
    t = 0.2
    y = chain_state(p, rng, t)
    tug = p.tug.raw(t)
    y[0:3] = tug[18:21] + [-8.0, -6.0, 1.0]            # next to the left tip vortex
    y[3:6] = tug[18:21] + [-3.0, -3.0, 0.5]
    n = 2
    R = quat_to_matrix(y[12:16])
    stations = [1.5 * ((i + 0.5) / nst - 0.5) for i in range(nst)]
    airs = []
    for yi in stations:
        a = np.zeros(3)
        dyn.air_velocity(p.flowp, tug, *(y[0:3] + yi * R[:, 1]), a)
        airs.append(a + hand_gust(p.flowp, data, t, tug, y[0:3] + yi * R[:, 1]))
    airs = np.array(airs)
    mean = airs.mean(axis=0)
    wz = airs @ R[:, 2]
    p_wash = -np.dot(stations, wz) / np.dot(stations, stations)
    got = dyn._wake_strips(p.flowp, t, tug, True, p.vehp, *y[0:3], *R[:, 1], *R[:, 2])
    np.testing.assert_allclose(got, [*mean, p_wash], rtol=1e-12)
    assert abs(p_wash) > 0.05
    cmd = np.zeros(3)
    aux = np.zeros(dyn.AUX_FIXED)
    kernel(p, t, y, cmd, aux)
    np.testing.assert_allclose(aux[dyn.X_AIR:dyn.X_AIR + 3], mean, rtol=1e-12)
    w = y[6 * n + 4:6 * n + 7] + [p_wash, 0.0, 0.0]
    fm, *_ = hand_vehicle_aero(p.cfg.vehicle, p.rho, R.T @ (y[6:9] - mean), w, hand_deflections(p, y, cmd))
    np.testing.assert_allclose(aux[dyn.X_FAERO:dyn.X_FAERO + 6], fm, rtol=1e-11)


# ------------------------------------------------------------------------ unilateral tensions
def segment_rates(p, y, t, rs=None):
    """c_s = d_s . d_s' - r_s r_s' and vs = |v_lower| + |v_upper| of every segment, and d_s
    (r_s: the segment lengths, ``lengths(p, t)`` unless given)."""
    n = p.n
    tug = p.tug.raw(t)
    X = y[:3 * n].reshape(n, 3).copy()
    V = y[3 * n:6 * n].reshape(n, 3).copy()
    R = quat_to_matrix(y[6 * n:6 * n + 4] / np.linalg.norm(y[6 * n:6 * n + 4]))
    rho = p.vehp[dyn.V_RHOX:dyn.V_RHOZ + 1]
    X[0] += R @ rho
    V[0] += R @ np.cross(y[6 * n + 4:6 * n + 7], rho)
    pts = np.vstack([X, tug[18:21]])
    vel = np.vstack([V, tug[21:24]])
    rd = np.zeros(n)
    rd[n - 1] = p.reel(t)[1]
    d = np.diff(pts, axis=0)
    c = (d * np.diff(vel, axis=0)).sum(axis=1) - (lengths(p, t) if rs is None else rs) * rd
    return c, np.linalg.norm(vel[:-1], axis=1) + np.linalg.norm(vel[1:], axis=1), d


def taut_candidates(p, y, t, rs):
    """The classification, written again: taut = |d| >= (1 - 1e-9) r and not separating
    (d.d' - r r' >= -1e-9 r (|v_lower| + |v_upper|))."""
    c, vs, d = segment_rates(p, y, t, rs)
    return (np.linalg.norm(d, axis=1) >= rs * (1 - 1e-9)) & (c >= -1e-9 * rs * vs)


def brute_lcp(p, t, y, cand, cmd):
    sysm = reference_system(p, t, y, cmd)
    n = p.n
    idx = np.flatnonzero(cand)
    sols = []
    for k in range(len(idx) + 1):
        for sub in itertools.combinations(idx, k):
            a = np.zeros(n, bool)
            a[list(sub)] = True
            dy, T, resid = reference_solve(sysm, a)
            sc = 1.0 + np.abs(T).max()
            if np.all(T[a] >= -1e-11 * sc) and np.all(resid[cand & ~a] <= 1e-9 * (1 + np.abs(resid).max())):
                sols.append((a, dy, T))
    assert len(sols) == 1
    return sols[0]


def test_unilateral_tensions_are_the_brute_force_lcp():
    rng = np.random.default_rng(19)
    seen = {"slack": 0, "released": 0, "tension": 0, "separating": 0}
    for k in range(10):
        n = 3 + k % 3
        p = plant_of("cable.tension_model=unilateral", *(REELIN if k % 2 else [TURN]), n=n, L=4.0 * n)
        t = float(rng.uniform(0.2, 0.8))
        shrink = np.where(rng.random(n) < 0.3, 0.8, 1.0)
        y = chain_state(p, rng, t, shrink=shrink, spread=0.6, vdev=3.0)
        cmd = rng.normal(0, 0.05, 3)
        rs = lengths(p, t)
        cand = taut_candidates(p, y, t, rs)
        wk = np.zeros((n, dyn.WK_COLS_UNILATERAL))
        dy, T = kernel(p, t, y, cmd, wk=wk)
        a, dy_ref, T_ref = brute_lcp(p, t, y, cand, cmd)
        np.testing.assert_array_equal(wk[:, dyn.WK_TAUT], cand.astype(float))
        assert wk[0, dyn.WK_LCP] > 0
        close(T, T_ref, 1e-9)
        close(dy, dy_ref, 1e-8)
        assert np.all(T >= 0.0) and np.all(T[~a] == 0.0)
        seen["slack"] += int((shrink < 1).any())
        seen["separating"] += int((~cand & (shrink == 1)).any())
        seen["released"] += int((cand & ~a).any())
        seen["tension"] += int((T > 0).any())
        # C_TENSION = 2: the classification given in wk (all candidates) is the one used
        cp = p.cablep.copy()
        cp[dyn.C_TENSION] = 2.0
        wk2 = np.zeros((n, dyn.WK_COLS_UNILATERAL))
        wk2[:, dyn.WK_TAUT] = 1.0
        _, T2 = kernel(p, t, y, cmd, cablep=cp, wk=wk2)
        _a2, _, T2_ref = brute_lcp(p, t, y, np.ones(n, bool), cmd)
        close(T2, T2_ref, 1e-9)
    assert min(seen.values()) >= 1, seen
    with pytest.raises(ValueError, match=r"^unilateral tension model: deriv's workspace needs WK_COLS_UNILATERAL columns$"):
        kernel(p, t, y, cmd, wk=np.zeros((n, dyn.WK_COLS)))


def test_unilateral_broken_cable_top_tension_zero():
    n = 3
    p = plant_of("cable.tension_model=unilateral", n=n, L=12.0)
    rng = np.random.default_rng(20)
    t = 0.3
    y = chain_state(p, rng, t, shrink=[1.0, 1.0, 0.5], vdev=0.0)
    p.cablep[dyn.C_BROKEN] = 1.0
    wk = np.full((n, dyn.WK_COLS_UNILATERAL), 5.0)
    dy, T = kernel(p, t, y, np.zeros(3), wk=wk)
    assert T[n - 1] == 0.0
    rs = lengths(p, t)
    rs[n - 1] = 0.0
    cand = taut_candidates(p, y, t, rs)
    cand[n - 1] = False
    a, dy_ref, T_ref = brute_lcp(p, t, y, cand, np.zeros(3))
    close(T, T_ref, 1e-9)
    close(dy, dy_ref, 1e-8)


@pytest.mark.parametrize("inside", [True, False])
def test_unilateral_classification_bands(inside):
    """A taut segment separates when d.d' - r r' < -SEP_TOL r (|v_lower| + |v_upper|) and is slack
    when |d| < (1 - SLACK_TOL) r: states 1e-5 inside / outside the separation band on every
    segment (offset attachment, rotating vehicle, turning tug, reel paying out), and 10 % inside /
    outside the slack band, read from deriv's classification wk[:, WK_TAUT]."""
    n = 3
    p = plant_of("cable.tension_model=unilateral", OFFSET, TURN, *PAYOUT, n=n, L=12.0)
    rng = np.random.default_rng(35)
    t = 0.6
    y = chain_state(p, rng, t)
    V = y[3 * n:6 * n].reshape(n, 3)
    f = (1.0 - 1e-5) if inside else (1.0 + 1e-5)
    for s in range(n - 1, -1, -1):
        for _ in range(4):
            c, vs, d = segment_rates(p, y, t)
            target = -f * dyn.SEP_TOL * lengths(p, t)[s] * vs[s]
            V[s] += (c[s] - target) / (d[s] @ d[s]) * d[s]
    c, vs, d = segment_rates(p, y, t)
    np.testing.assert_allclose(c, -f * dyn.SEP_TOL * lengths(p, t) * vs, rtol=1e-7)
    wk = np.zeros((n, dyn.WK_COLS_UNILATERAL))
    kernel(p, t, y, np.zeros(3), wk=wk)
    np.testing.assert_array_equal(wk[:, dyn.WK_TAUT], 1.0 if inside else 0.0)
    # the slack band: the top segment shortened by 0.9 or 1.1 SLACK_TOL (P stays, the chain moves up)
    y2 = chain_state(p, rng, t, shrink=[1.0, 1.0, 1.0 - (0.9 if inside else 1.1) * dyn.SLACK_TOL], vdev=0.0)
    c, vs, d = segment_rates(p, y2, t)
    y2[3 * n + 6:3 * n + 9] += c[2] / (d[2] @ d[2]) * d[2]              # not separating (the reel pays out)
    wk = np.zeros((n, dyn.WK_COLS_UNILATERAL))
    kernel(p, t, y2, np.zeros(3), wk=wk)
    assert wk[2, dyn.WK_TAUT] == (1.0 if inside else 0.0)


def folded_pair(p, t, stretch):
    """n = 2, folded: segment 1 trails straight back from P (stretched by ``stretch``), segment 0
    runs forward and down from mass 1 to the vehicle at 60 deg: moving mass 1 toward P shortens
    segment 0.  Velocities: all P's."""
    tug = p.tug.raw(t)
    r = lengths(p, t)
    X1 = tug[18:21] - r[1] * (1.0 + stretch) * np.array([1.0, 0.0, 0.0])
    X0 = X1 + r[0] * np.array([0.5, 0.0, math.sqrt(0.75)])
    y = np.zeros(6 * 2 + 13)
    y[0:3], y[3:6] = X0, X1
    y[6:9] = y[9:12] = tug[21:24]
    y[12] = 1.0
    return y


@pytest.mark.parametrize("held0", [0.0, 1.0])
def test_unilateral_projection_releases_a_segment_that_would_have_to_push(held0):
    """Positions: pulling the stretched segment 1 back moves mass 1 toward P, which shortens
    segment 0: a pull-only segment 0 goes (slightly) slack and the vehicle stays where it is; held
    (bilateral), it keeps its length and the vehicle follows.  Velocities: mass 1 and the vehicle
    moving back together (segment 1 lengthening, segment 0 at a constant length): the snap of
    segment 1 would make segment 0 push, so it is released and the vehicle's velocity stays;
    held, the vehicle is snapped along."""
    p = plant_of("cable.tension_model=unilateral", n=2, L=8.0)
    t = 0.1
    held = np.array([held0, 0.0])
    y = folded_pair(p, t, 1e-4)
    y0 = y.copy()
    proj(p, t, y, held=held, stats=np.zeros(6))
    e, c, J = residuals(p, y, t, 2)
    assert abs(e[1]) < 1e-13
    if held0:
        assert abs(e[0]) < 1e-13 and np.abs(y[0:3] - y0[0:3]).max() > 1e-6
    else:
        assert e[0] < -1e-5
        np.testing.assert_array_equal(y[0:3], y0[0:3])
    y = folded_pair(p, t, 0.0)
    y[6:12] -= [1.0, 0.0, 0.0, 1.0, 0.0, 0.0]
    y0 = y.copy()
    stats = np.zeros(6)
    proj(p, t, y, held=held, stats=stats)
    e, c, J = residuals(p, y, t, 2)
    assert abs(c[1]) < 1e-9 and stats[4] == 1.0
    if held0:
        assert abs(c[0]) < 1e-9 and np.abs(y[6:9] - y0[6:9]).max() > 1e-3
    else:
        assert c[0] < -1e-3
        np.testing.assert_array_equal(y[6:9], y0[6:9])
    m1 = p.node_masses(t)[1]
    imp = m1 * (y[9:12] - y0[9:12]) @ (-J[1, 3:6] / np.linalg.norm(J[1, 3:6]))
    if not held0:
        assert stats[5] == pytest.approx(imp, rel=1e-9)          # the snap impulse on mass 1 (N s)


def collinear_pair(p, t, s1, s0):
    """n = 2 trailing straight back from P: segment 1 stretched by s1, segment 0 by s0."""
    tug = p.tug.raw(t)
    r = lengths(p, t)
    y = np.zeros(6 * 2 + 13)
    y[3:6] = tug[18:21] - r[1] * (1.0 + s1) * np.array([1.0, 0.0, 0.0])
    y[0:3] = y[3:6] - r[0] * (1.0 + s0) * np.array([1.0, 0.0, 0.0])
    y[6:9] = y[9:12] = tug[21:24]
    y[12] = 1.0
    return y


def test_unilateral_projection_takes_up_a_slack_segment_the_correction_stretches():
    """Collinear chain, nothing held.  Positions: pulling the stretched segment 1 back drags
    mass 1 toward P and stretches segment 0 (slack by 1e-8 before): in the same correction
    segment 0 is pulled too (one iteration: both at r to second order).  Velocities: segment 1
    lengthening, segment 0 separating (the vehicle closing at 0.1 m/s): the snap of segment 1
    would leave segment 0 lengthening at 0.9 m/s, so it snaps too; both rates 0 afterwards."""
    p = plant_of("cable.tension_model=unilateral", n=2, L=8.0)
    t = 0.1
    y = collinear_pair(p, t, 1e-4, -1e-8)
    proj(p, t, y, iters=1, held=np.zeros(2), stats=np.zeros(6))
    e, c, J = residuals(p, y, t, 2)
    assert np.abs(e).max() < 1e-7, e
    y = collinear_pair(p, t, 0.0, 0.0)
    y[9:12] -= [1.0, 0.0, 0.0]
    y[6:9] = y[9:12] + [0.1, 0.0, 0.0]
    c0, _, _ = segment_rates(p, y, t)
    assert c0[0] < 0.0 < c0[1]
    stats = np.array([0.0, 0.0, 0.0, 0.0, 3.0, 0.0])
    proj(p, t, y, held=np.zeros(2), stats=stats)
    e, c, J = residuals(p, y, t, 2)
    assert np.abs(c).max() < 1e-9 * lengths(p, t).max() * 200.0, c
    assert stats[4] == 4.0 and stats[5] > 0.0


# ------------------------------------------------------------------------ the solvers
def tridiag(rng, n):
    """A random symmetric positive-definite tridiagonal matrix (diagonally dominant)."""
    off = rng.normal(0.0, 1.0, n - 1)
    dg = np.abs(np.r_[off, 0.0]) + np.abs(np.r_[0.0, off]) + rng.uniform(0.1, 2.0, n)
    lo = np.r_[0.0, off]
    up = np.r_[off, 0.0]
    K = np.diag(dg) + np.diag(off, 1) + np.diag(off, -1)
    return dg, lo, up, K


def test_tridiagonal_solve_is_numpys():
    rng = np.random.default_rng(21)
    for n in (1, 2, 5, 8):
        dg, lo, up, K = spd_tridiag(rng, n)
        b = rng.normal(size=n)
        x = b.copy()
        dyn._tridiag_solve(dg.copy(), lo, up, x, n)
        np.testing.assert_allclose(x, np.linalg.solve(K, b), rtol=1e-12, atol=1e-14)


def spd_tridiag(rng, n):
    """A general symmetric positive-definite tridiagonal K = B B^T (B lower bidiagonal; not
    diagonally dominant: block pivoting then needs its backup passes and Murty's exchanges).
    lo[0] and up[n-1] couple to nothing: NaN, so any use of them shows."""
    B = np.diag(rng.uniform(0.2, 2.0, n)) + np.diag(rng.normal(0.0, 1.5, n - 1), -1)
    K = B @ B.T
    lo = np.r_[math.nan, np.diag(K, -1)]
    up = np.r_[np.diag(K, 1), math.nan]
    return np.diag(K).copy(), lo, up, K


def pivoting_passes(K, q, cand, act, tol, maxit):
    """The documented rule (Judice & Pires 1994, block principal pivoting), written again with
    dense algebra: each pass solves the active rows (z = 0 on the others), counts the
    infeasible indices (active z < -tol, inactive candidate w = K z - q < -tol); all of them
    change sides while the count falls below its best so far, or for at most 3 passes without
    that progress; then only the largest infeasible index changes side (Murty).  Returns
    (passes, negated at maxit; the final active set; the number of Murty exchanges)."""
    n = len(q)
    act = act.astype(bool).copy()
    cand = cand.astype(bool)
    best, backup, murty = n + 1, 3, 0
    for it in range(maxit):
        z = np.zeros(n)
        if act.any():
            z[act] = np.linalg.solve(K[np.ix_(act, act)], q[act])
        w = K @ z - q
        bad = cand & ((act & (z < -tol)) | (~act & (w < -tol)))
        ninf = int(bad.sum())
        if ninf == 0:
            return it + 1, act, murty
        if ninf < best or backup > 0:
            if ninf < best:
                best, backup = ninf, 3
            else:
                backup -= 1
            act = act ^ bad
        else:
            last = np.flatnonzero(bad)[-1]
            act[last] = not act[last]
            murty += 1
    return -maxit, act, murty


# seeds of 8 x 8 problems (spd_tridiag, q, half the indices active at the start) whose pivoting
# reaches Murty's exchanges (found by a search with pivoting_passes; checked below)
MURTY_SEEDS = (4563, 6696, 7509)
# ... and whose pivoting stagnates with several infeasible indices (the backup passes and Murty's
# single exchange then differ: 6 passes, 7 with one backup pass fewer; 2176: the count of
# infeasible indices decides between the two)
STAGNATION_SEEDS = (2221, 2583, 2687, 2176)


def lcp_cases():
    rng = np.random.default_rng(22)
    for k in range(60):
        n = 1 + k % 8
        dg, lo, up, K = spd_tridiag(rng, n)
        q = rng.normal(size=n)
        cand = (rng.random(n) < 0.85).astype(float)
        act = cand * (rng.random(n) < 0.5) if k % 2 else cand.copy()       # cold and warm starts
        yield dg, lo, up, K, q, cand, act
    for seed in MURTY_SEEDS + STAGNATION_SEEDS:
        rng = np.random.default_rng(seed)
        dg, lo, up, K = spd_tridiag(rng, 8)
        q = rng.normal(size=8)
        yield dg, lo, up, K, q, np.ones(8), (rng.random(8) < 0.5).astype(float)


def test_lcp_is_complementary_unique_and_follows_the_pivoting_rule():
    seen = {"released": 0, "backup": 0, "murty": 0}
    for dg, lo, up, K, q, cand, act in lcp_cases():
        n = len(q)
        z, w, cd, cb = (np.zeros(n) for _ in range(4))
        tol = np.full(n, 1e-12)
        passes, act_ref, murty = pivoting_passes(K, q, cand, act, 1e-12, 4 * n + 20)
        res = dyn._lcp_tridiag(dg, lo, up, q, cand, act, tol, tol, z, w, cd, cb, n, 4 * n + 20)
        assert res == passes and res > 0
        np.testing.assert_array_equal(act != 0, act_ref)
        # brute force: the unique active set with z >= 0 on it and w >= 0 off it
        sols = []
        for sub in itertools.product([False, True], repeat=n):
            a = np.array(sub) & (cand != 0)
            if not np.array_equal(a, np.array(sub)):
                continue
            zz = np.zeros(n)
            if a.any():
                zz[a] = np.linalg.solve(K[np.ix_(a, a)], q[a])
            ww = K @ zz - q
            if np.all(zz[a] >= -1e-12) and np.all(ww[(cand != 0) & ~a] >= -1e-12):
                sols.append((a, zz))
        assert len(sols) == 1
        a, zz = sols[0]
        np.testing.assert_allclose(z, zz, atol=1e-9 * (1 + np.abs(zz).max()))
        assert np.array_equal(act != 0, a)
        wc = K @ z - q
        for s in range(n):
            if cand[s] == 0:
                assert z[s] == 0.0
            elif act[s] != 0:
                assert abs(wc[s]) < 1e-9 * (1 + np.abs(q).max())
            else:
                assert z[s] == 0.0 and w[s] == pytest.approx(wc[s], abs=1e-12) and w[s] >= -1e-12
        seen["released"] += int(((cand != 0) & ~a).any())
        seen["backup"] += int(res > 2)
        seen["murty"] += int(murty > 0)
        # started from its own solution: one pass
        act2 = (act != 0).astype(float)
        assert dyn._lcp_tridiag(dg, lo, up, q, cand, act2, tol, tol, z, w, cd, cb, n, 4 * n + 20) == 1
        assert not np.isnan(z).any()
    assert min(seen.values()) >= 2, seen
    # a pass limit too small for a cold start: the negated count
    dg, lo, up, K = spd_tridiag(np.random.default_rng(1), 4)
    q = np.ones(4)
    z, w, cd, cb = (np.zeros(4) for _ in range(4))
    tol = np.full(4, 1e-12)
    assert dyn._lcp_tridiag(dg, lo, up, q, np.ones(4), np.zeros(4), tol, tol, z, w, cd, cb, 4, 1) == -1


def test_lcp_bookkeeping():
    """_lcp_stats: a failed deriv LCP (negative count) is counted in stats[0], the most passes
    kept in stats[1]; returns the number of segments without tension."""
    wk = np.zeros((4, dyn.WK_COLS_UNILATERAL))
    stats = np.array([0.0, 2.0, 7.0, 7.0, 7.0, 7.0])
    wk[0, dyn.WK_LCP] = 3.0
    assert dyn._lcp_stats(wk, np.array([0.0, 5.0, 0.0, 1.0]), 4, stats) == 2
    assert list(stats) == [0.0, 3.0, 7.0, 7.0, 7.0, 7.0]
    wk[0, dyn.WK_LCP] = 1.0
    assert dyn._lcp_stats(wk, np.array([1.0, 5.0, 2.0, 1.0]), 4, stats) == 0
    assert list(stats) == [0.0, 3.0, 7.0, 7.0, 7.0, 7.0]
    wk[0, dyn.WK_LCP] = -36.0
    assert dyn._lcp_stats(wk, np.array([0.0, 0.0, 0.0, 0.0]), 3, stats) == 3
    assert dyn._lcp_stats(wk, np.zeros(4), 4, stats) == 4
    assert list(stats) == [2.0, 3.0, 7.0, 7.0, 7.0, 7.0]


# ------------------------------------------------------------------------ projection
def jacobian(p, y, t, ns):
    """Rows d_s^T (upper minus lower) of the constraints, columns the 3n positions (the vehicle
    moves in translation only: its attachment point moves with its c.g.)."""
    n = p.n
    tug = p.tug.raw(t)
    X = y[:3 * n].reshape(n, 3).copy()
    R = quat_to_matrix(y[6 * n:6 * n + 4])
    X0 = X.copy()
    X0[0] += R @ p.vehp[dyn.V_RHOX:dyn.V_RHOZ + 1]
    pts = np.vstack([X0, tug[18:21]])
    J = np.zeros((ns, 3 * n))
    for s in range(ns):
        d = pts[s + 1] - pts[s]
        J[s, 3 * s:3 * s + 3] = -d
        if s + 1 < n:
            J[s, 3 * s + 3:3 * s + 6] = d
    return J, pts


def residuals(p, y, t, ns):
    n = p.n
    J, pts = jacobian(p, y, t, ns)
    r = lengths(p, t)
    tug = p.tug.raw(t)
    d = np.diff(pts, axis=0)[:ns]
    R = quat_to_matrix(y[6 * n:6 * n + 4])
    V = y[3 * n:6 * n].reshape(n, 3).copy()
    V[0] += R @ np.cross(y[6 * n + 4:6 * n + 7], p.vehp[dyn.V_RHOX:dyn.V_RHOZ + 1])
    vel = np.vstack([V, tug[21:24]])
    rd = np.zeros(n)
    rd[n - 1] = p.reel(t)[1]
    c = (d * np.diff(vel, axis=0)[:ns]).sum(axis=1) - (r * rd)[:ns]
    return np.linalg.norm(d, axis=1) / r[:ns] - 1.0, c, J


def m_orthogonal(p, J, dX, t, broken=False):
    """The mass-weighted minimal correction: M dX is in the row space of J."""
    mm = p.node_masses(t)
    if broken:                                          # no top segment: the free end carries half the one below
        mm[-1] = 0.5 * p.mu * p.seglen[p.n - 2]
    m = np.repeat(mm, 3)
    from scipy.linalg import null_space
    N = null_space(J)
    return np.abs(N.T @ (m * dX)).max() / (np.abs(m * dX).max() + 1e-300)


def proj(p, t, y, iters=3, held=None, stats=None, cablep=None):
    cp = p.cablep if cablep is None else cablep
    args = (float(t), y, p.n, p.seglen, p.tug.pieces, p.tug.scal, p.tug.glx, p.tug.glw, p.reel.params, p.vehp, cp, iters)
    if held is None:
        return dyn.project(*args)
    return dyn.project_unilateral(*args, held, stats)


@pytest.mark.parametrize("broken", [False, True])
def test_projection_satisfies_the_constraints_minimally(broken):
    n = 4
    p = plant_of(OFFSET, *PAYOUT, TURN, n=n, L=16.0)
    rng = np.random.default_rng(23 + broken)
    t = 0.6
    ns = n - 1 if broken else n
    y = chain_state(p, rng, t, shrink=1.0 + rng.normal(0.0, 1e-5, n) + ([0, 0, 0, 0.3] if broken else 0.0))
    y[6 * n:6 * n + 4] *= 1.3                          # an unnormalised quaternion
    if broken:
        p.cablep[dyn.C_BROKEN] = 1.0
    y0 = y.copy()
    err0 = np.abs(residuals(p, y0 / np.r_[np.ones(6 * n), [1.3] * 4, np.ones(9)], t, ns)[0]).max()
    assert err0 > 1e-6
    err = proj(p, t, y)
    np.testing.assert_allclose(y[6 * n:6 * n + 4], y0[6 * n:6 * n + 4] / 1.3, rtol=1e-15)
    np.testing.assert_array_equal(y[6 * n + 4:], y0[6 * n + 4:])
    e, c, J = residuals(p, y, t, ns)
    assert np.abs(e).max() < 1e-13 and err == pytest.approx(np.abs(e).max(), abs=2e-15)
    vscale = np.max(np.abs(y[3 * n:6 * n])) * lengths(p, t).max()
    assert np.abs(c).max() < 1e-12 * vscale
    assert m_orthogonal(p, J, y[:3 * n] - y0[:3 * n], t, broken) < 1e-3    # Gauss-Newton: to O(drift)
    assert m_orthogonal(p, J, y[3 * n:6 * n] - y0[3 * n:6 * n], t, broken) < 1e-9
    assert np.abs(y[3 * n:6 * n] - y0[3 * n:6 * n]).max() > 1.0        # the velocities were off the manifold
    if broken:
        top = y[3 * (n - 1):3 * n]
        assert abs(np.linalg.norm(p.tug.raw(t)[18:21] - top) - lengths(p, t)[n - 1]) > 0.1   # free: not pulled to P


def test_projection_iterations_converge_quadratically():
    n = 3
    p = plant_of(n=n, L=12.0)
    rng = np.random.default_rng(25)
    t = 0.1
    y = chain_state(p, rng, t, shrink=[1.0 + 1e-4, 1.0 - 1e-4, 1.0 + 5e-5])
    e0 = np.abs(residuals(p, y, t, n)[0]).max()
    y1 = y.copy()
    assert proj(p, t, y1, iters=0) == pytest.approx(e0, rel=1e-9)           # no correction, just measured
    np.testing.assert_array_equal(y1[:3 * n], y[:3 * n])
    y1 = y.copy()
    e1 = proj(p, t, y1, iters=1)
    assert e1 < 10 * e0 ** 2 and e1 > 0.0                                   # one Gauss-Newton step
    assert e1 == pytest.approx(np.abs(residuals(p, y1, t, n)[0]).max(), rel=1e-6)


@pytest.mark.parametrize("case", ["reeling in", "offset, turning, rotating", "broken"])
def test_unilateral_projection_with_every_segment_held_is_the_bilateral_one(case):
    n = 4
    sets = {"reeling in": REELIN, "offset, turning, rotating": [OFFSET, TURN, *PAYOUT], "broken": [OFFSET]}[case]
    p = plant_of("cable.tension_model=unilateral", *sets, n=n, L=16.0)
    rng = np.random.default_rng(26)
    t = 0.7
    y = chain_state(p, rng, t, shrink=1.0 + rng.normal(0.0, 1e-5, n) + (case == "broken") * np.r_[0, 0, 0, 0.4])
    y[6 * n:6 * n + 4] *= 0.9
    ns = n
    if case == "broken":
        p.cablep[dyn.C_BROKEN] = 1.0
        ns = n - 1
    yb = y.copy()
    cb = p.cablep.copy()
    cb[dyn.C_TENSION] = 0.0
    eb = proj(p, t, yb, cablep=cb)
    yu = y.copy()
    stats = np.zeros(6)
    eu = proj(p, t, yu, held=np.ones(n), stats=stats)
    np.testing.assert_allclose(yu, yb, rtol=1e-12, atol=1e-12)
    assert eu == pytest.approx(eb, abs=1e-15)
    assert np.all(stats == 0.0)
    e, c, J = residuals(p, yu, t, ns)
    assert np.abs(e).max() < 1e-13 and np.abs(c).max() < 1e-9
    assert m_orthogonal(p, J, yu[3 * n:6 * n] - y[3 * n:6 * n], t, case == "broken") < 1e-9
    # the bilateral entry point hands a unilateral cable to project_unilateral, every segment held
    y2 = y.copy()
    proj(p, t, y2)
    e, c, J = residuals(p, y2, t, ns)
    assert np.all(e < 1e-13) and np.all(c <= 1e-9)
    np.testing.assert_allclose(y2[6 * n:6 * n + 4], y[6 * n:6 * n + 4] / 0.9, rtol=1e-15)
    # the cable moving with P (no body rates; the reel at rest or paying out): nothing to snap,
    # whatever is held
    if case == "reeling in":
        return
    y3 = chain_state(p, rng, t, vdev=0.0)
    y3[6 * n + 4:6 * n + 7] = 0.0
    for held in (np.zeros(n), np.r_[np.ones(ns), np.zeros(n - ns)]):
        stats = np.zeros(6)
        proj(p, t, y3.copy(), held=held, stats=stats)
        assert np.all(stats == 0.0), stats


def test_unilateral_projection_error_measure():
    """Held segments count both ways, the others only when longer than r (iters = 0: measured,
    nothing moved)."""
    n = 3
    p = plant_of("cable.tension_model=unilateral", OFFSET, n=n, L=12.0)
    rng = np.random.default_rng(34)
    t = 0.3
    y = chain_state(p, rng, t, shrink=[1.0 - 4e-5, 1.0 + 3e-5, 0.7])
    y0 = y.copy()
    err = proj(p, t, y, iters=0, held=np.array([1.0, 0.0, 0.0]), stats=np.zeros(6))
    assert err == pytest.approx(4e-5, rel=1e-6)
    np.testing.assert_array_equal(y[:3 * n], y0[:3 * n])
    err = proj(p, t, y0.copy(), iters=0, held=np.array([0.0, 0.0, 0.0]), stats=np.zeros(6))
    assert err == pytest.approx(3e-5, rel=1e-6)
    y1 = y0.copy()
    err = proj(p, t, y1, iters=1, held=np.array([0.0, 0.0, 0.0]), stats=np.zeros(6))
    e, c, J = residuals(p, y1, t, n)
    assert 0.0 < err < 1e-8 and err == pytest.approx(max(e.max(), 0.0), rel=1e-6)
    assert -1e-4 < e[0] < 0.0 and e[2] == pytest.approx(-0.3, abs=1e-4)    # the short ones stay short


def test_unilateral_projection_snaps_and_leaves_slack_alone():
    """Segment 1 slack (0.7 r, untouched), segment 2 too long (pulled back to r), segment 0
    taut and lengthening (snapped: its rate 0 afterwards, an impulse recorded), segment 3 held.
    In the frame of P (straight flight, reel stopped) kinetic energy is not gained."""
    n = 4
    p = plant_of("cable.tension_model=unilateral", n=n, L=16.0)
    rng = np.random.default_rng(27)
    t = 0.2
    y = chain_state(p, rng, t, shrink=[1.0, 0.7, 1.0 + 1e-5, 1.0], vdev=0.0)
    tug = p.tug.raw(t)
    V = y[3 * n:6 * n].reshape(n, 3)
    X = y[:3 * n].reshape(n, 3)
    e0 = (X[1] - X[0]) / np.linalg.norm(X[1] - X[0])
    V[0] -= 2.0 * e0                                   # the vehicle moving away: segment 0 lengthening
    V[1] += rng.normal(0.0, 1.0, 3)
    y[6 * n + 4:6 * n + 7] = 0.0
    held = np.array([0.0, 0.0, 0.0, 1.0])
    rs = lengths(p, t)
    m = np.repeat(p.node_masses(t), 3)
    ke0 = 0.5 * np.sum(m * (y[3 * n:6 * n] - np.tile(tug[21:24], n)) ** 2)
    y0 = y.copy()
    stats = np.zeros(6)
    err = proj(p, t, y, held=held, stats=stats)
    e, c, J = residuals(p, y, t, n)
    assert abs(e[2]) < 1e-12 and abs(e[3]) < 1e-12 and abs(e[0]) < 1e-12      # pulled back / held
    assert e[1] == pytest.approx(-0.3, abs=1e-4)                               # slack, left slack
    assert err == pytest.approx(max(e[0], e[2], abs(e[3])), abs=1e-14) and err < 1e-12
    assert abs(c[0]) < 1e-9 * rs[0] and abs(c[3]) < 1e-9                        # snapped taut, held
    assert stats[4] == 1.0 and stats[5] > 0.0 and stats[2] == 0.0
    ke1 = 0.5 * np.sum(m * (y[3 * n:6 * n] - np.tile(tug[21:24], n)) ** 2)
    assert ke1 < ke0
    # the impulse on the snapped segment: m0 (dV0 . e0) ~ its size (the vehicle stopped along e0)
    dv0 = y[3 * n:3 * n + 3] - y0[3 * n:3 * n + 3]
    assert stats[5] == pytest.approx(abs(p.node_masses(t)[0] * dv0 @ e0), rel=0.2)
    # a second projection: nothing left to snap, nothing moves
    y2 = y.copy()
    s2 = np.zeros(6)
    proj(p, t, y2, held=held, stats=s2)
    np.testing.assert_allclose(y2, y, atol=1e-9)
    assert s2[4] == 0.0
    # separating taut segments (rate < 0) keep their velocities
    y3 = chain_state(p, rng, t, vdev=0.0)
    V3 = y3[3 * n:6 * n].reshape(n, 3)
    V3[0] += 1.0 * (y3[3:6] - y3[0:3]) / np.linalg.norm(y3[3:6] - y3[0:3])   # the vehicle approaching
    y3[6 * n + 4:6 * n + 7] = 0.0
    y4 = y3.copy()
    s3 = np.zeros(6)
    proj(p, t, y4, held=np.zeros(n), stats=s3)
    np.testing.assert_allclose(y4[3 * n:6 * n], y3[3 * n:6 * n], atol=1e-12)
    assert s3[4] == 0.0


# ------------------------------------------------------------------------ integrate
def integ(p, t0, y, nsteps, h, method, do_project, r_lo=-1e300, r_hi=1e300, stats=None, cablep=None):
    return dyn.integrate(float(t0), y, p.n, p.seglen, nsteps, h, method, do_project, r_lo, r_hi, p.tug.pieces,
                         p.tug.scal, p.tug.glx, p.tug.glw, p.reel.params, p.flowp, p.vehp,
                         p.cablep if cablep is None else cablep, p.envp, p.actp, p.extm, p.cmd,
                         np.zeros(6) if stats is None else stats)


def test_rk4_and_euler_steps_are_the_hand_combinations():
    p = plant_of(*PAYOUT, TURN, *WAKE, n=3)
    rng = np.random.default_rng(28)
    p.cmd = np.array([0.01, -0.02, 0.03])
    t0, h = 0.4, 0.003
    y = chain_state(p, rng, t0)
    f = lambda t, yy: kernel(p, t, yy, p.cmd)[0]
    ya = y.copy()
    taken, worst = integ(p, t0, ya, 2, h, 0, False)
    yh = y.copy()
    for k in range(2):
        t = t0 + k * h
        k1 = f(t, yh)
        k2 = f(t + h / 2, yh + h / 2 * k1)
        k3 = f(t + h / 2, yh + h / 2 * k2)
        k4 = f(t + h, yh + h * k3)
        yh = yh + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert (taken, worst) == (2, 0.0)
    np.testing.assert_allclose(ya, yh, rtol=1e-13, atol=1e-13)
    ye = y.copy()
    integ(p, t0, ye, 2, h, 1, False)
    y1 = y + h * f(t0, y)
    np.testing.assert_allclose(ye, y1 + h * f(t0 + h, y1), rtol=1e-13, atol=1e-13)
    # with the projection: the step, then project at t + h; its residual reported
    yp = y.copy()
    taken, worst = integ(p, t0, yp, 1, h, 0, True)
    yq = y.copy()
    integ(p, t0, yq, 1, h, 0, False)
    e = proj(p, t0 + h, yq)
    np.testing.assert_allclose(yp, yq, rtol=1e-13, atol=1e-13)
    assert worst == e and 0.0 < worst < 1e-12


def test_unilateral_rk4_step_uses_stage_one_classification_and_held_segments():
    """RK4: stage 1 classifies (C_TENSION = 1), stages 2-4 keep it (C_TENSION = 2), the
    projection after the step holds the segments in tension at stage 4; Euler: held from its one
    evaluation.  The states are chosen so that holding matters (a held segment comes out of the
    step shortening: released, it would not be projected)."""
    n = 4
    p = plant_of("cable.tension_model=unilateral", TURN, n=n, L=16.0)
    mattered = {0: 0, 1: 0}
    for seed in range(4):
        rng = np.random.default_rng(290 + seed)
        t0, h = 0.2, 0.01
        y = chain_state(p, rng, t0, shrink=[1.0, 0.9, 1.0, 1.0], vdev=4.0)
        V = y[3 * n:6 * n].reshape(n, 3)
        for s_ in (3, 2, 0):                            # the taut segments at a constant length
            c, vs, d = segment_rates(p, y, t0)
            V[s_] += c[s_] / (d[s_] @ d[s_]) * d[s_]
        stats = np.array([0.0, 0.0, 0.0, 0.0, 10.0, 0.0])
        ya = y.copy()
        integ(p, t0, ya, 1, h, 0, True, stats=stats)
        cp2 = p.cablep.copy()
        cp2[dyn.C_TENSION] = 2.0
        wk = np.zeros((n, dyn.WK_COLS_UNILATERAL))
        k1, T1 = kernel(p, t0, y, p.cmd, wk=wk)
        k2, _ = kernel(p, t0 + h / 2, y + h / 2 * k1, p.cmd, cablep=cp2, wk=wk)
        k3, _ = kernel(p, t0 + h / 2, y + h / 2 * k2, p.cmd, cablep=cp2, wk=wk)
        k4, T4 = kernel(p, t0 + h, y + h * k3, p.cmd, cablep=cp2, wk=wk)
        yh = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        free = yh.copy()
        s = np.zeros(6)
        proj(p, t0 + h, yh, held=(T4 > 0).astype(float), stats=s)
        np.testing.assert_allclose(ya, yh, rtol=1e-12, atol=1e-12)
        assert T1[1] == 0.0 and stats[3] == np.sum(T1 == 0.0) and stats[1] >= 1.0 and stats[0] == 0.0
        assert stats[4] == 10.0 + s[4]
        proj(p, t0 + h, free, held=np.zeros(n), stats=np.zeros(6))
        mattered[0] += int(np.abs(free - yh).max() > 1e-9)
        # Euler: held from its single evaluation
        ye = y.copy()
        integ(p, t0, ye, 1, h, 1, True, stats=np.zeros(6))
        k1, T1 = kernel(p, t0, y, p.cmd)
        y1 = y + h * k1
        free = y1.copy()
        proj(p, t0 + h, y1, held=(T1 > 0).astype(float), stats=np.zeros(6))
        np.testing.assert_allclose(ye, y1, rtol=1e-12, atol=1e-12)
        proj(p, t0 + h, free, held=np.zeros(n), stats=np.zeros(6))
        mattered[1] += int(np.abs(free - y1).max() > 1e-9)
    assert min(mattered.values()) >= 1, mattered
    # a slack segment opening up within the step is snapped by the step's projection (counted)
    q = plant_of("cable.tension_model=unilateral", n=2, L=8.0)
    y = collinear_pair(q, 0.1, 0.0, -1e-7)
    y[6:9] -= [1.0, 0.0, 0.0]                          # the vehicle falling back at 1 m/s
    stats = np.zeros(6)
    integ(q, 0.1, y, 1, 0.01, 0, True, stats=stats)
    assert stats[3] == 1.0 and stats[4] == 1.0 and stats[5] > 0.0
    e, c, J = residuals(q, y, 0.11, 2)
    assert np.abs(e).max() < 1e-12


def test_unilateral_step_holds_a_segment_however_small_its_tension():
    """held = T > 0, not above some threshold: a broken cable's trailing chain moving slowly
    through the air (tensions of a fraction of a newton, from its rotation) still has its
    taut segments held by the step's projection (RK4 and Euler)."""
    n = 3
    p = plant_of("cable.tension_model=unilateral", n=n, L=12.0)
    p.cablep[dyn.C_BROKEN] = 1.0
    small = {0: 0, 1: 0}
    for seed in range(8):
        rng = np.random.default_rng(400 + seed)
        t0, h = 0.2, 0.05
        y = chain_state(p, rng, t0, shrink=[1.0, 1.0, 0.5], vdev=2.0)
        V = y[3 * n:6 * n].reshape(n, 3)
        V[:] -= p.tug.raw(t0)[21:24]                   # slow: a few m/s through still air
        y[6 * n + 4:6 * n + 7] = 0.0
        for s_ in (1, 0):
            c, vs, d = segment_rates(p, y, t0)
            V[s_] += c[s_] / (d[s_] @ d[s_]) * d[s_]
        for method in (0, 1):
            ya = y.copy()
            integ(p, t0, ya, 1, h, method, True)
            if method == 0:
                cp2 = p.cablep.copy()
                cp2[dyn.C_TENSION] = 2.0
                wk = np.zeros((n, dyn.WK_COLS_UNILATERAL))
                k1, T = kernel(p, t0, y, p.cmd, wk=wk)
                k2, _ = kernel(p, t0 + h / 2, y + h / 2 * k1, p.cmd, cablep=cp2, wk=wk)
                k3, _ = kernel(p, t0 + h / 2, y + h / 2 * k2, p.cmd, cablep=cp2, wk=wk)
                k4, T = kernel(p, t0 + h, y + h * k3, p.cmd, cablep=cp2, wk=wk)
                yh = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            else:
                k1, T = kernel(p, t0, y, p.cmd)
                yh = y + h * k1
            alt = yh.copy()
            proj(p, t0 + h, yh, held=(T > 0).astype(float), stats=np.zeros(6))
            np.testing.assert_allclose(ya, yh, rtol=1e-12, atol=1e-12)
            proj(p, t0 + h, alt, held=(T > 1.0).astype(float), stats=np.zeros(6))
            if (T[:n - 1] > 0).any() and T.max() < 1.0 and np.abs(alt - yh).max() > 1e-9:
                small[method] += 1
    assert min(small.values()) >= 1, small


def test_orders_of_convergence():
    """Euler first order, RK4 fourth: the error at 0.02 s from a fine RK4 solution halves /
    drops 16-fold when h halves."""
    p = plant_of(n=2, L=8.0)
    rng = np.random.default_rng(30)
    y0 = chain_state(p, rng, 0.0, vdev=0.5)
    proj(p, 0.0, y0)
    fine = y0.copy()
    integ(p, 0.0, fine, 32, 0.02 / 32, 0, False)
    errs = {}
    for method, steps in ((0, (2, 4)), (1, (8, 16))):
        for k in steps:
            yy = y0.copy()
            integ(p, 0.0, yy, k, 0.02 / k, method, False)
            errs[method, k] = np.abs(yy[:12] - fine[:12]).max()
    assert 11.0 < errs[0, 2] / errs[0, 4] < 22.0, errs
    assert 1.7 < errs[1, 8] / errs[1, 16] < 2.3, errs


def test_integration_stops_when_the_top_segment_leaves_its_band():
    n = 2
    p = plant_of("reel.profile=constant_rate", "reel.rate_max_mps=5.0", "reel.start_s=0.0", "reel.end_s=9.0",
                 "reel.max_length_m=60", n=n, L=8.0)
    rng = np.random.default_rng(31)
    y = chain_state(p, rng, 0.0, vdev=0.0)
    h = 0.01
    r0 = p.r_top(0.0)
    # r_top = r0 + 5 t leaves [.., r0 + 0.12] after the step ending at t = 0.03 (r0 + 0.15)
    assert integ(p, 0.0, y.copy(), 10, h, 1, False, r_hi=r0 + 0.12)[0] == 3
    assert integ(p, 0.0, y.copy(), 10, h, 1, False, r_hi=r0 + 0.15 + 1e-9)[0] == 4
    assert integ(p, 0.0, y.copy(), 10, h, 1, False, r_lo=r0 + 0.051, r_hi=r0 + 1.0)[0] == 1
    assert integ(p, 0.0, y.copy(), 10, h, 1, False, r_lo=r0 - 1.0, r_hi=r0 + 1.0)[0] == 10
    # the band is closed: a top segment exactly on r_lo or r_hi is inside
    inner = p.seglen[:n - 1].sum()
    on = [reel_eval(p.reel.params, k * h)[0] - inner for k in (1, 2)]
    assert integ(p, 0.0, y.copy(), 2, h, 1, False, r_lo=on[0], r_hi=r0 + 1.0)[0] == 2
    assert integ(p, 0.0, y.copy(), 2, h, 1, False, r_lo=r0 - 1.0, r_hi=on[0])[0] == 2


# ------------------------------------------------------------------------ outputs
@pytest.mark.parametrize("n, broken, tension", [(3, False, "bilateral"), (3, True, "bilateral"),
                                                (2, False, "unilateral"), (2, True, "unilateral")])
def test_outputs_fields_are_their_formulas(n, broken, tension):
    p = plant_of(*WAKE, *PAYOUT, TURN, OFFSET, f"cable.tension_model={tension}", n=n, L=4.0 * n)
    rng = np.random.default_rng(32)
    t = 0.9
    y = chain_state(p, rng, t)
    if broken:
        p.cablep[dyn.C_BROKEN] = 1.0
    cmd = np.array([0.03, -0.2, 0.1])
    ob = np.full(dyn.O_FIXED + 8 * n, np.nan)
    dyn.outputs(t, y, n, p.seglen, p.tug.pieces, p.tug.scal, p.tug.glx, p.tug.glw, p.reel.params, p.flowp,
                p.vehp, p.cablep, p.envp, p.actp, p.extm, cmd, ob)
    aux = np.zeros(dyn.AUX_FIXED)
    dy, T = kernel(p, t, y, cmd, aux)
    tug = p.tug.raw(t)
    np.testing.assert_array_equal(ob[dyn.O_TUG:dyn.O_TUG + 31], tug)
    np.testing.assert_array_equal(ob[dyn.O_AUX:dyn.O_AUX + dyn.AUX_FIXED], aux)
    q = y[6 * n:6 * n + 4]
    R = Rotation.from_quat([q[1], q[2], q[3], q[0]])
    np.testing.assert_allclose(ob[dyn.O_SF:dyn.O_SF + 3], R.inv().apply(dy[3 * n:3 * n + 3] - [0.0, 0.0, G]),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ob[dyn.O_EUL:dyn.O_EUL + 3], R.as_euler("ZYX")[::-1], rtol=1e-12)
    phi, th = cable_angles(*(aux[dyn.X_ATT:dyn.X_ATT + 3] - y[3:6]), *tug[27:31])
    assert (ob[dyn.O_PHIT], ob[dyn.O_THT]) == (phi, th)
    L, Ld, _ = p.reel(t)
    inner = p.seglen[:n - 1].sum()
    if broken:
        assert (ob[dyn.O_L], ob[dyn.O_LD]) == (inner, 0.0)
    else:
        assert (ob[dyn.O_L], ob[dyn.O_LD]) == (L, Ld) and Ld > 0.0
    assert ob[dyn.O_FTUGN] == pytest.approx(np.linalg.norm(aux[dyn.X_FTUG:dyn.X_FTUG + 3]), rel=1e-15)
    assert ob[dyn.O_TMIN] == (T[:n - 1] if broken else T).min()
    np.testing.assert_array_equal(ob[dyn.O_Q:dyn.O_Q + 4], q)
    np.testing.assert_array_equal(ob[dyn.O_OM:dyn.O_OM + 3], y[6 * n + 4:6 * n + 7])
    np.testing.assert_array_equal(ob[dyn.O_CMD:dyn.O_CMD + 3], cmd)
    assert ob[dyn.O_N] == n
    xo = dyn.O_FIXED
    np.testing.assert_array_equal(ob[xo:xo + 6 * n], y[:6 * n])
    np.testing.assert_array_equal(ob[xo + 6 * n:xo + 7 * n], T)
    seg = ob[xo + 7 * n:xo + 8 * n]
    np.testing.assert_array_equal(seg[:n - 1], p.seglen[:n - 1])
    assert seg[n - 1] == pytest.approx((inner if broken else L) - inner, abs=1e-14)
    # the smallest tension is the smallest of all segments, wherever it sits
    assert not np.isnan(ob).any()


def test_outputs_smallest_tension_wherever_it_sits_and_pitch_at_90_deg():
    """O_TMIN is the smallest tension of the segments that exist, the top one included (a broken
    cable's T[n-1] = 0 excluded); at theta = +-90 deg the Euler pitch is +-pi/2 (the asin argument
    2 (q0 q2 - q3 q1) rounds to 1 + 2e-16 and is clipped)."""
    n = 3
    p = plant_of(n=n, L=12.0)
    where = set()
    for seed in range(12):
        rng = np.random.default_rng(360 + seed)
        y = chain_state(p, rng, 0.2, vdev=6.0)
        ob = np.zeros(dyn.O_FIXED + 8 * n)
        for broken in (0.0, 1.0):
            p.cablep[dyn.C_BROKEN] = broken
            dyn.outputs(0.2, y, n, p.seglen, p.tug.pieces, p.tug.scal, p.tug.glx, p.tug.glw, p.reel.params,
                        p.flowp, p.vehp, p.cablep, p.envp, p.actp, p.extm, np.zeros(3), ob)
            T = ob[dyn.O_FIXED + 6 * n:dyn.O_FIXED + 7 * n]
            ex = T[:n - 1] if broken else T
            assert ob[dyn.O_TMIN] == ex.min()
            where.add((broken, int(np.argmin(ex))))
        p.cablep[dyn.C_BROKEN] = 0.0
    assert {(0.0, 1), (0.0, 2), (1.0, 1)} <= where, where
    for sgn in (1.0, -1.0):
        y = chain_state(p, np.random.default_rng(37), 0.2)
        y[6 * n:6 * n + 4] = [math.sqrt(0.5), 0.0, sgn * math.sqrt(0.5), 0.0]
        dyn.outputs(0.2, y, n, p.seglen, p.tug.pieces, p.tug.scal, p.tug.glx, p.tug.glw, p.reel.params,
                    p.flowp, p.vehp, p.cablep, p.envp, p.actp, p.extm, np.zeros(3), ob)
        assert ob[dyn.O_EUL + 1] == sgn * math.pi / 2


def test_outputs_single_mass_cable_angle_from_p():
    n = 1
    p = plant_of(TURN, n=n, L=5.0)
    rng = np.random.default_rng(33)
    t = 0.5
    y = chain_state(p, rng, t)
    ob = np.zeros(dyn.O_FIXED + 8 * n)
    dyn.outputs(t, y, n, p.seglen, p.tug.pieces, p.tug.scal, p.tug.glx, p.tug.glw, p.reel.params, p.flowp,
                p.vehp, p.cablep, p.envp, p.actp, p.extm, np.zeros(3), ob)
    tug = p.tug.raw(t)
    phi, th = cable_angles(*(y[0:3] - tug[18:21]), *tug[27:31])
    assert (ob[dyn.O_PHIT], ob[dyn.O_THT]) == (pytest.approx(phi, abs=1e-12), pytest.approx(th, abs=1e-12))
    assert ob[dyn.O_TMIN] == ob[dyn.O_FIXED + 6]
