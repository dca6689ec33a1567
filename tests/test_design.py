"""The continuous-time design models (tow_autopilot.core.design) against closed forms: step
metrics of first- and second-order systems, the paper's plant in its printed factored form,
N_z/de and N_y/dr from Table 1 against the project's own linearisation, the actuator, ZOH delay
and accelerometer factors, the roll loop's disturbance/offset maps against Eqs. (16)-(17), and
gain margins that shift by exactly 20 log10(k) when the plant gain is scaled by k."""
from __future__ import annotations

import dataclasses
import math
import os

import control as ct
import numpy as np
import pytest

from tow_autopilot.core import design as D
from tow_autopilot.core.config import AutopilotConfig, DesignConfig

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CFG = AutopilotConfig()
LN9, LN50 = math.log(9.0), math.log(50.0)


def val(T, s):
    return complex(T(s))


# --------------------------------------------------------------------------- step metrics
@pytest.mark.parametrize("k", [1.0, 0.5, 2.0, -3.0])
def test_step_metrics_of_a_first_order_lag(k):
    """k/(s+1): 10-90 % rise ln 9, 2 % settling ln 50 (grid 1 ms: the first sample inside),
    no overshoot, final value k."""
    m = D.step_metrics(ct.tf([k], [1.0, 1.0]))
    dt = 1e-3
    assert m["final"] == pytest.approx(k, rel=1e-12)
    assert abs(m["rise_s"] - LN9) <= dt
    assert LN50 <= m["settling_2pct_s"] <= LN50 + dt
    assert m["overshoot_pct"] == pytest.approx(0.0, abs=1e-6)
    assert m["t"][-1] == 20.0 and len(m["t"]) == 20001 and m["t"][0] == 0.0      # default horizon 20 s, 1 ms
    assert m["y_end"] == pytest.approx(k * (1.0 - math.exp(-20.0)), rel=1e-12)
    np.testing.assert_allclose(m["y"], k * (1.0 - np.exp(-m["t"])), atol=1e-12 * abs(k))


def test_step_metrics_of_a_second_order_system():
    """wn = 2, zeta = 0.5, gain 2: overshoot exp(-pi zeta/sqrt(1-zeta^2)) = 16.30 %."""
    wn, z = 2.0, 0.5
    m = D.step_metrics(ct.tf([2.0 * wn * wn], [1.0, 2 * z * wn, wn * wn]))
    assert m["final"] == pytest.approx(2.0)
    assert m["overshoot_pct"] == pytest.approx(100.0 * math.exp(-math.pi * z / math.sqrt(1 - z * z)), abs=1e-4)
    # settling: the last time the analytic response leaves the 2 % band, from a dense grid
    t = np.linspace(0.0, 20.0, 200001)
    wd = wn * math.sqrt(1 - z * z)
    y = 1 - np.exp(-z * wn * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t))
    t_last = t[np.nonzero(np.abs(y - 1) > 0.02)[0][-1]]
    assert t_last <= m["settling_2pct_s"] <= t_last + 1e-3
    t10, t90 = t[np.argmax(y >= 0.1)], t[np.argmax(y >= 0.9)]
    assert abs(m["rise_s"] - (t90 - t10)) <= 1.1e-3


def test_step_metrics_when_not_settled_settled_from_the_start_and_zero_gain():
    slow = D.step_metrics(ct.tf([0.1], [1.0, 0.1]))             # tau = 10 s: 86.5 % at 20 s
    assert slow["settling_2pct_s"] == math.inf
    assert slow["y_end"] == pytest.approx(1.0 - math.exp(-2.0), rel=1e-10)
    short = D.step_metrics(ct.tf([0.1], [1.0, 0.1]), t_end=50.0, n=5001)
    assert 10 * LN50 <= short["settling_2pct_s"] <= 10 * LN50 + 0.01
    static = D.step_metrics(ct.tf([1.5], [1.0]))
    assert static["settling_2pct_s"] == 0.0 and static["rise_s"] == 0.0 and static["final"] == 1.5
    washout = D.step_metrics(ct.tf([1.0, 0.0], [1.0, 1.0]))     # s/(s+1): no final value
    assert washout["final"] == 0.0 and washout["overshoot_pct"] == 0.0


# --------------------------------------------------------------------------- the plant
def test_paper_plant_is_the_printed_factored_form():
    p = D.paper_plant()
    # Eq. (18a): 146.12 (s + 4.08) / (s^2 + 8.03 s + 291.29); wn = 17.07 rad/s, zeta = 0.235
    num, den = p["q_de"]
    assert num[0] / den[0] == pytest.approx(146.12, rel=1e-12)
    assert np.roots(num) == pytest.approx([-4.08], rel=1e-12)
    poles = np.roots(den)
    assert abs(poles[0]) == pytest.approx(17.07, rel=1e-3) and -poles[0].real / abs(poles[0]) == pytest.approx(0.235, rel=2e-3)
    np.testing.assert_allclose(np.poly(poles).real, [1.0, 8.03, 291.29], rtol=1e-12)
    np.testing.assert_allclose(den, [1.0, 8.03, 291.29], rtol=0)
    # Eq. (18b): -0.371 (s - 388.96) / (same)
    num, den2 = p["alpha_de"]
    assert num[0] == pytest.approx(-0.371, rel=1e-12) and np.roots(num) == pytest.approx([388.96], rel=1e-12)
    assert list(den2) == list(den)
    # Eq. (13): 498.42 / (s (s + 5.35))
    num, den = p["phi_da"]
    assert list(num) == [498.42] and sorted(np.roots(den).real) == pytest.approx([-5.35, 0.0], abs=1e-12)


def test_qbar_and_nz_from_alpha_by_hand():
    k = 0.5 * 1.225 * 100.0 ** 2 * 0.0324 / 30.91           # 6.4206 m/s^2 per unit C_Z
    assert D.qbar_S_over_m() == pytest.approx(k, rel=1e-14)
    nz = D.tf(D.paper_plant()["nz_de"])
    # high frequency: alpha/de -> 0, N_z/de -> -(qbar S/m) CL_de; DC: alpha/de(0) = 0.371 * 388.96 / 291.29
    assert val(nz, 1e7j).real == pytest.approx(-k * 5.66, rel=1e-6)
    assert val(nz, 0.0).real == pytest.approx(-k * (51.57 * 0.371 * 388.96 / 291.29 + 5.66), rel=1e-12)
    for w in (1.0, 17.0, 100.0):
        a = val(D.tf(D.paper_plant()["alpha_de"]), 1j * w)
        assert val(nz, 1j * w) == pytest.approx(-k * (51.57 * a + 5.66), rel=1e-12)


def test_complete_plant_from_the_project_linearisation():
    """Given q, alpha, beta and phi only, complete_plant's N_z/de (from alpha) and N_y/dr (from
    beta, C_Y = -CL_alpha beta + CL_de dr) equal the linearisation's own specific-force outputs."""
    lin = pytest.importorskip("tow_sim.core.linearize")
    from tow_sim.core.config import load_scenario
    veh = load_scenario(os.path.join(ROOT, "config/scenarios/towed_trim.yaml")).vehicle
    # yaw derivatives unlike the pitch ones (no pitch/yaw symmetry): N_y/dr is not the -N_z/de mirror
    veh = dataclasses.replace(veh, CY_beta=-veh.CL_alpha, CY_dr=veh.CL_de, Cn_beta=50.0, Cn_r=-900.0, Cn_dr=30.0)
    tfs = lin.free_vehicle_tfs(veh, speed_mps=100.0)
    given = {k: tfs[k] for k in ("q_de", "alpha_de", "beta_dr", "phi_da")}
    p = D.complete_plant(given)
    for key in ("nz_de", "ny_dr"):
        for w in (0.5, 10.0, 80.0):
            assert val(D.tf(p[key]), 1j * w) == pytest.approx(val(D.tf(tfs[key]), 1j * w), rel=2e-4), key
    assert p["r_dr"] is given["q_de"]                              # no yaw rate model given: the pitch mirror
    assert val(D.tf(p["ny_dr"]), 3j) != pytest.approx(-val(D.tf(p["nz_de"]), 3j), rel=1e-2)
    full = D.complete_plant(dict(tfs))                             # every entry given: all kept
    for key in ("r_dr", "ny_dr", "nz_de"):
        assert full[key] is tfs[key]
    assert p["q_de"] is given["q_de"] and p["phi_da"] is given["phi_da"]
    # without beta: N_y/dr is the mirror -N_z/de; entries given are kept as they are
    mirror = D.complete_plant({"q_de": tfs["q_de"], "alpha_de": tfs["alpha_de"], "phi_da": tfs["phi_da"],
                               "nz_de": ([7.0], [1.0, 2.0])})
    assert mirror["nz_de"] == ([7.0], [1.0, 2.0]) and mirror["ny_dr"] == ([-7.0], [1.0, 2.0])
    # other parameters (a lighter vehicle): N_z scales with qbar S / m
    light = dict(D.TABLE1, mass_kg=15.455)
    nz2 = D.complete_plant({"q_de": tfs["q_de"], "alpha_de": tfs["alpha_de"], "phi_da": tfs["phi_da"]}, light)["nz_de"]
    assert val(D.tf(nz2), 3j) == pytest.approx(2.0 * val(D.tf(p["nz_de"]), 3j), rel=1e-12)
    assert D.complete_plant(None)["nz_de"] == D.paper_plant()["nz_de"]


# --------------------------------------------------------------------------- blocks
def test_actuator_delay_and_accelerometer_factors():
    act = D.actuator(CFG)
    w = 2 * math.pi * 10.0
    assert val(act, 0.0) == pytest.approx(1.0) and val(act, 1j * w) == pytest.approx(1.0 / (2j * 0.7), rel=1e-12)
    T = 0.5 / CFG.rate_hz                                        # half a sample: 5 ms
    z = D.zoh_delay(CFG)
    for wz in (10.0, 60.0):
        g = val(z, 1j * wz)
        assert abs(g) == pytest.approx(1.0, abs=1e-12) and np.angle(g) == pytest.approx(-wz * T, abs=1e-7)
    assert val(D.zoh_delay(dataclasses.replace(CFG, design=DesignConfig(include_zoh_delay=False))), 5j) == 1.0
    acc = D.accelerometer(CFG)
    assert val(acc, 0.0) == pytest.approx(1.0) and val(acc, 188.4j) == pytest.approx(1.0 / (1.0 + 1j), rel=1e-12)


def test_accelerometer_lag_enters_the_outer_loop_only():
    p = D.complete_plant()
    base = D.axis_loops(CFG, CFG.pitch, p["q_de"], p["nz_de"])
    fast = D.axis_loops(dataclasses.replace(CFG, design=DesignConfig(accelerometer_lag_radps=1e9)),
                        CFG.pitch, p["q_de"], p["nz_de"])
    for w in (2.0, 188.4):
        ratio = val(base["L_outer"], 1j * w) / val(fast["L_outer"], 1j * w)
        assert ratio == pytest.approx(188.4 / (188.4 + 1j * w), rel=1e-6)
        assert val(base["L_inner"], 1j * w) == pytest.approx(val(fast["L_inner"], 1j * w), rel=1e-9)
        # the command -> N map goes through the plant's N_z/de
        assert val(base["u_to_N"], 1j * w) == pytest.approx(
            val(base["u_to_delta"], 1j * w) * val(D.tf(p["nz_de"]), 1j * w), rel=1e-6)


# --------------------------------------------------------------------------- roll loop
def test_roll_loop_disturbance_and_offset_match_eqs_16_17_for_any_scaling_of_the_plant():
    # the same a/(s(s+b)) written with den[0] = 2: a is still 498.42
    r = D.roll_loops(CFG, ([2 * 498.42], [2.0, 2 * 5.35, 0.0]))
    assert r["a"] == pytest.approx(498.42, rel=1e-12)
    ss = D.roll_steady_states(CFG, r["a"], L_ext_Nm=1.0, n_rad=1.0, phi_c_rad=1.0)
    assert ct.dcgain(r["dist"]) == pytest.approx(ss["dist"], rel=1e-6)
    assert ct.dcgain(r["offset"]) == pytest.approx(ss["offset"], rel=1e-6)
    assert ss["offset"] == pytest.approx(-1.0 / CFG.roll.K_VG_factor, rel=1e-12)     # -K_VG n / K'_VG
    assert ct.dcgain(r["cmd"]) == pytest.approx(ss["cmd"], rel=1e-6)
    # disturbance: phi = L_ext / (I_x a K_F K'_ACT) (Eq. 16 with K_c2 K'_VG = 1)
    rc = CFG.roll
    assert ss["dist"] == pytest.approx(1.0 / (D.TABLE1["Ix_kgm2"] * 498.42 * rc.forward_gain() * rc.K_ACT_prime_rad_per_V),
                                       rel=1e-12)


def test_roll_actuator_scale_error_raises_the_loop_gain():
    """Eq. (14): delta = x + epsilon delta_c: at low frequency the actuator path is K'_ACT (1 + epsilon)."""
    L0 = D.roll_loops(CFG)["L"]
    L1 = D.roll_loops(CFG, epsilon=0.1)["L"]
    assert val(L1, 0.01j) / val(L0, 0.01j) == pytest.approx(1.1, rel=1e-4)


@pytest.mark.parametrize("k", [2.0, 0.5])
def test_gain_margins_shift_by_the_plant_gain_factor(k):
    """Scaling the roll plant by k lowers the roll loop's gain margin by 20 log10(k) exactly and
    leaves the pitch/yaw loops alone; the margins carry the paper's Table 2/3 values."""
    base = D.all_margins(CFG)
    p = D.paper_plant()
    scaled = dict(p, phi_da=([k * p["phi_da"][0][0]], p["phi_da"][1]))
    m = D.all_margins(CFG, scaled)
    assert m["roll"]["gm_db"] == pytest.approx(base["roll"]["gm_db"] - 20 * math.log10(k), abs=1e-6)
    assert m["roll"]["w_phase_crossover_radps"] == pytest.approx(base["roll"]["w_phase_crossover_radps"], rel=1e-6)
    for key in ("pitch_inner", "pitch_outer", "yaw_inner", "yaw_outer"):
        assert m[key]["gm_db"] == pytest.approx(base[key]["gm_db"], rel=1e-9)
    for key, (gm, pm) in D.PAPER_MARGINS.items():
        assert (m[key]["paper_gm_db"], m[key]["paper_pm_deg"]) == (gm, pm)


def test_crossover_frequencies_are_where_gain_is_one_and_phase_is_180():
    loops = D.all_loops(CFG)
    for key in ("roll", "pitch_inner", "pitch_outer"):
        m = D.margins(loops[key])
        assert abs(val(loops[key], 1j * m["w_gain_crossover_radps"])) == pytest.approx(1.0, rel=1e-6)
        g = val(loops[key], 1j * m["w_phase_crossover_radps"])
        assert abs(g.imag) < 1e-6 * abs(g) and g.real < 0
        assert m["gm_db"] == pytest.approx(-20 * math.log10(abs(g)), abs=1e-6)
        phase = math.degrees(np.angle(val(loops[key], 1j * m["w_gain_crossover_radps"])))
        assert (phase + 360.0) % 360.0 - 180.0 == pytest.approx(m["pm_deg"], abs=1e-4)     # PM = 180 + phase
    assert D.margins(ct.tf([1.0], [1.0, 1.0]))["gm_db"] == math.inf          # a first-order lag: no phase crossover
