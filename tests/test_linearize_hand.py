"""The free-vehicle linearisation (tow_sim.core.linearize) against derivatives written out by
hand from the stability-derivative model (Table 1 form, docs/physics.md):

    X = -qbar S CD0,  Y = qbar S (CY_beta beta + CY_dr dr),  Z = -qbar S (CL_alpha alpha + CL_de de),
    L = qbar S c (Cl_beta beta + Cl_p p c/2V + Cl_da da),  M = ... Cm,  N = ... Cn,

and the rigid-body equations.  The vehicle is Table 1's with every symmetry assumption broken
(distinct I_y, I_z, yaw derivatives different from the pitch ones, a dihedral Cl_beta), so that
a swapped index or axis shows.  The transfer functions are then checked against the 2-state
subsystems' closed forms (short period (w, q), yaw (v, r), roll (p, phi))."""
from __future__ import annotations

import dataclasses
import math
import os

import numpy as np
import pytest

from tow_sim.core.atmosphere import isa
from tow_sim.core.config import load_scenario
from tow_sim.core.linearize import describe, free_vehicle_tfs, linear_model

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")


@pytest.fixture(scope="module")
def veh():
    v = load_scenario(BASE).vehicle
    return dataclasses.replace(v, inertia_kg_m2=(1.2558, 9.8, 11.7), CY_beta=-43.0, Cn_beta=61.0, Cn_r=-950.0,
                               CY_dr=4.9, Cn_dr=-31.0, Cl_beta=-2.5, CD0=0.35, aero_model="nonlinear")


def dims(veh, V, alt=0.0):
    rho = isa(alt)[0]
    qs = 0.5 * rho * V * V * veh.ref_area_m2
    m, c = veh.mass_kg, veh.ref_length_m
    Ix, Iy, Iz = veh.inertia_kg_m2
    k = c / (2.0 * V)
    return dict(
        Xu=-rho * V * veh.ref_area_m2 * veh.CD0 / m,
        Yv=qs * veh.CY_beta / (m * V), Ydr=qs * veh.CY_dr / m,
        Zw=-qs * veh.CL_alpha / (m * V), Zde=-qs * veh.CL_de / m,
        Lv=qs * c * veh.Cl_beta / (V * Ix), Lp=qs * c * veh.Cl_p * k / Ix, Lda=qs * c * veh.Cl_da / Ix,
        Mw=qs * c * veh.Cm_alpha / (V * Iy), Mq=qs * c * veh.Cm_q * k / Iy, Mde=qs * c * veh.Cm_de / Iy,
        Nv=qs * c * veh.Cn_beta / (V * Iz), Nr=qs * c * veh.Cn_r * k / Iz, Ndr=qs * c * veh.Cn_dr / Iz)


def test_state_space_matrices_equal_the_hand_derivatives(veh):
    V = 100.0
    d = dims(veh, V)
    A, B, C, D, names = linear_model(veh, V, 0.0)
    assert names == ["u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "alpha", "beta", "ny", "nz"]
    A_ref = np.zeros((9, 9))
    A_ref[0, 0] = d["Xu"]
    A_ref[1, 1], A_ref[1, 5] = d["Yv"], -V           # dv/dt = Y/m - r u + p w
    A_ref[2, 2], A_ref[2, 4] = d["Zw"], V            # dw/dt = Z/m - p v + q u
    A_ref[3, 1], A_ref[3, 3] = d["Lv"], d["Lp"]
    A_ref[4, 2], A_ref[4, 4] = d["Mw"], d["Mq"]
    A_ref[5, 1], A_ref[5, 5] = d["Nv"], d["Nr"]
    A_ref[6, 3] = A_ref[7, 4] = A_ref[8, 5] = 1.0    # Euler rates at wings level, theta = 0
    B_ref = np.zeros((9, 3))
    B_ref[1, 2], B_ref[2, 1] = d["Ydr"], d["Zde"]
    B_ref[3, 0], B_ref[4, 1], B_ref[5, 2] = d["Lda"], d["Mde"], d["Ndr"]
    np.testing.assert_allclose(A, A_ref, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(B, B_ref, rtol=1e-6, atol=1e-6)
    C_ref = np.zeros((13, 9))
    C_ref[:9, :9] = np.eye(9)
    C_ref[9, 2] = C_ref[10, 1] = 1.0 / V             # alpha = w/V, beta = v/V
    C_ref[11, 1], C_ref[12, 2] = d["Yv"], d["Zw"]    # ny = Y/m, nz = Z/m (specific force, no kinematics)
    D_ref = np.zeros((13, 3))
    D_ref[:9] = 0.0
    D_ref[11, 2], D_ref[12, 1] = d["Ydr"], d["Zde"]
    np.testing.assert_allclose(C, C_ref, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(D, D_ref, rtol=1e-6, atol=1e-6)


def test_linearisation_about_a_nonzero_trim_alpha(veh):
    """At alpha0 = 3 deg: w0 = V sin(alpha0) couples u and w through the kinematics; the Euler
    rates see theta = alpha0; the elevator trims Cm = 0 (the moment about alpha0 is linear in w)."""
    V, a0 = 100.0, math.radians(3.0)
    u0, w0 = V * math.cos(a0), V * math.sin(a0)
    d = dims(veh, V)
    A, B, C, D, _ = linear_model(veh, V, 0.0, alpha0=a0)
    assert A[0, 4] == pytest.approx(-w0, rel=1e-6)          # du/dt = X/m - q w + r v
    assert A[2, 4] == pytest.approx(u0, rel=1e-6)           # dw/dt = ... + q u
    assert A[1, 3] == pytest.approx(w0, rel=1e-6) and A[1, 5] == pytest.approx(-u0, rel=1e-6)
    assert A[6, 5] == pytest.approx(math.tan(a0), rel=1e-6)  # dphi/dt = p + tan(theta) (q sin phi + r cos phi)
    assert A[8, 5] == pytest.approx(1.0 / math.cos(a0), rel=1e-6)
    assert A[6, 3] == pytest.approx(1.0, rel=1e-9) and A[7, 4] == pytest.approx(1.0, rel=1e-9)
    assert A[7, 5] == pytest.approx(0.0, abs=1e-6) and A[6, 4] == pytest.approx(0.0, abs=1e-6)
    # alpha = atan2(w, u): dM/dw = qbar S c Cm_alpha u0/V^2, dM/du = -qbar S c Cm_alpha w0/V^2 (Cm = 0 at trim)
    assert A[4, 2] == pytest.approx(d["Mw"] * math.cos(a0), rel=1e-6)
    assert A[4, 0] == pytest.approx(-d["Mw"] * math.sin(a0), rel=1e-6)
    assert C[9, 0] == pytest.approx(-w0 / V ** 2, rel=1e-6) and C[9, 2] == pytest.approx(u0 / V ** 2, rel=1e-6)
    assert B[4, 1] == pytest.approx(d["Mde"], rel=1e-6)


def short_period(d, V):
    den = [1.0, -(d["Zw"] + d["Mq"]), d["Zw"] * d["Mq"] - V * d["Mw"]]
    w_num = np.array([d["Zde"], V * d["Mde"] - d["Mq"] * d["Zde"]])
    return {"q_de": ([d["Mde"], d["Mw"] * d["Zde"] - d["Zw"] * d["Mde"]], den),
            "alpha_de": (w_num / V, den),
            "nz_de": (np.polyadd(d["Zw"] * w_num, d["Zde"] * np.array(den)), den)}


def yaw(d, V):
    den = [1.0, -(d["Yv"] + d["Nr"]), d["Yv"] * d["Nr"] + V * d["Nv"]]
    v_num = np.array([d["Ydr"], -d["Nr"] * d["Ydr"] - V * d["Ndr"]])
    return {"r_dr": ([d["Ndr"], d["Nv"] * d["Ydr"] - d["Yv"] * d["Ndr"]], den),
            "beta_dr": (v_num / V, den),
            "ny_dr": (np.polyadd(d["Yv"] * v_num, d["Ydr"] * np.array(den)), den)}


def roll(d):
    return {"p_da": ([d["Lda"]], [1.0, -d["Lp"]]), "phi_da": ([d["Lda"]], [1.0, -d["Lp"], 0.0])}


def check(tfs, ref):
    assert set(tfs) == set(ref)
    for key, (num, den) in ref.items():
        n, dd = tfs[key]
        np.testing.assert_allclose(dd, den, rtol=1e-6, atol=1e-6, err_msg=key)
        num = np.trim_zeros(np.asarray(num, float), "f")
        assert len(n) == len(num), key
        np.testing.assert_allclose(n, num, rtol=1e-6, atol=1e-6 * max(1.0, np.abs(num).max()), err_msg=key)


def test_transfer_functions_are_the_subsystems_closed_forms(veh):
    V = 80.0
    d = dims(veh, V)
    check(free_vehicle_tfs(veh, speed_mps=V), {**short_period(d, V), **yaw(d, V), **roll(d)})


def test_scenario_supplies_the_tug_speed_and_the_altitude(veh):
    # the air is the ISA at the tug's altitude (docs/physics.md "Air"): the altitude comes from the tug
    cfg = load_scenario(BASE, ["tug.speed_mps=90.0", "tug.initial_altitude_m=2000.0"])
    cfg = dataclasses.replace(cfg, vehicle=veh)
    d = dims(veh, 90.0, 2000.0)
    check(free_vehicle_tfs(cfg), {**short_period(d, 90.0), **yaw(d, 90.0), **roll(d)})
    d = dims(veh, 70.0, 2000.0)
    assert free_vehicle_tfs(cfg, speed_mps=70.0)["q_de"][1] == pytest.approx(short_period(d, 70.0)["q_de"][1], rel=1e-6)


def test_describe_gives_gain_zeros_and_poles():
    r = describe([2.0, 8.0], [1.0, 3.0, 2.0])       # 2 (s + 4) / ((s + 1)(s + 2))
    assert r["gain"] == 2.0 and r["num"] == [2.0, 8.0] and r["den"] == [1.0, 3.0, 2.0]
    assert r["zeros"] == [pytest.approx(-4.0)]
    assert sorted(p.real for p in r["poles"]) == pytest.approx([-2.0, -1.0])
    r = describe([5.0], [2.0, 1.0])
    assert r["gain"] == 2.5 and r["zeros"] == [] and r["poles"] == [pytest.approx(-0.5)]


def test_nonzero_trim_alpha_heave_damping_speed_and_defaults(veh):
    """At alpha0 = 3 deg (linear aerodynamics: the nonlinear option is switched off for the
    linearisation): dZ/dw = -qbar S CL_alpha u0/V^2 - rho w0 S C_Z0 with C_Z0 = CL_alpha alpha0 + CL_de de0,
    beta = asin(v/V) with V the full speed; the defaults are the paper's 100 m/s at sea level."""
    V, a0 = 100.0, math.radians(3.0)
    u0, w0 = V * math.cos(a0), V * math.sin(a0)
    rho = isa(0.0)[0]
    qs = 0.5 * rho * V * V * veh.ref_area_m2
    de0 = -veh.Cm_alpha * a0 / veh.Cm_de
    cz0 = veh.CL_alpha * a0 + veh.CL_de * de0
    A, B, C, D, _ = linear_model(veh, V, 0.0, alpha0=a0)
    assert A[2, 2] == pytest.approx((-qs * veh.CL_alpha * u0 / V ** 2 - rho * w0 * veh.ref_area_m2 * cz0) / veh.mass_kg,
                                    rel=1e-6)
    assert C[10, 1] == pytest.approx(1.0 / V, rel=1e-7)
    for got, want in zip(linear_model(veh), linear_model(veh, 100.0, 0.0)):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(free_vehicle_tfs(veh)["q_de"][1], free_vehicle_tfs(veh, speed_mps=100.0)["q_de"][1])


def test_vehicle_without_roll_control_has_a_zero_aileron_transfer(veh):
    tfs = free_vehicle_tfs(dataclasses.replace(veh, Cl_da=0.0), speed_mps=100.0)
    for key in ("p_da", "phi_da"):
        np.testing.assert_array_equal(tfs[key][0], [0.0])
