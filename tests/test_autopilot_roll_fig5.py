"""Fig. 5 cases on the linear roll model: steady states against Eqs. (16)-(17) within 5 %."""
import math

import control as ct
import pytest

from tow_autopilot.core import design
from tow_autopilot.core.config import AutopilotConfig
from tow_autopilot.core.linsim import simulate
from tow_runtime.types import AutopilotCommand

A_PAPER = 498.42


def test_eq16_17_dimensions_and_values():
    c = AutopilotConfig()
    ss = design.roll_steady_states(c, A_PAPER, L_ext_Nm=1.0, n_rad=math.radians(1.0))
    # 1 N m: phi = L/(I_x a K_L) = 1/(1.2558*498.42*0.5) rad = 0.183 deg
    assert math.degrees(ss["dist"]) == pytest.approx(math.degrees(1.0 / (1.2558 * A_PAPER * 0.5)), rel=1e-3)
    # Eq. (16b): phi = phi_c/(K_c2 K'_VG) with K_c2 = 0.1 deg/V, K'_VG = 10 V/deg (Table 2, by hand)
    assert ss["cmd"] == pytest.approx(math.radians(1.0) / (0.1 * 10.0), rel=1e-12)
    assert math.degrees(ss["offset"]) == pytest.approx(-0.1)       # -n/K'_VG with n = K_VG * 1 deg


def test_closed_loop_dc_gains_match_eqs():
    c = AutopilotConfig()
    loops = design.roll_loops(c)
    ss = design.roll_steady_states(c, loops["a"])
    assert ct.dcgain(loops["dist"]) == pytest.approx(ss["dist"], rel=0.05)
    assert ct.dcgain(loops["cmd"]) * math.radians(1.0) == pytest.approx(ss["cmd"], rel=0.05)
    assert ct.dcgain(loops["offset"]) * math.radians(1.0) == pytest.approx(ss["offset"], rel=0.05)


def test_fig5a_disturbance_discrete_autopilot():
    c = AutopilotConfig()
    r = simulate(c, 60.0, lambda t: AutopilotCommand(mode="scas"), L_ext_Nm=1.0)
    ss = design.roll_steady_states(c, A_PAPER)["dist"]
    print(f"Fig. 5a: phi_ss = {math.degrees(r['phi'][-1]):.4f} deg, Eq. (16a) {math.degrees(ss):.4f} deg")
    assert r["phi"][-1] == pytest.approx(ss, rel=0.05)


def test_fig5b_gyro_offset_discrete_autopilot():
    c = AutopilotConfig()
    r = simulate(c, 60.0, lambda t: AutopilotCommand(mode="scas"), gyro_offset_rad=math.radians(1.0))
    ss = design.roll_steady_states(c, A_PAPER)["offset"]
    print(f"Fig. 5b: phi_ss = {math.degrees(r['phi'][-1]):.4f} deg, Eq. (17) {math.degrees(ss):.4f} deg")
    assert r["phi"][-1] == pytest.approx(ss, rel=0.05)


def test_roll_command_following():
    c = AutopilotConfig()
    r = simulate(c, 60.0, lambda t: AutopilotCommand(mode="scas", phi_cmd_rad=math.radians(10.0)))
    assert r["phi"][-1] == pytest.approx(math.radians(10.0), rel=0.05)
