"""SCAS loop margins against Tables 2 and 3 (design.py, continuous loops incl. the T/2 ZOH delay)."""
import dataclasses
import math

import numpy as np
import pytest

from tow_autopilot.core import design
from tow_autopilot.core.config import AutopilotConfig


@pytest.fixture(scope="module")
def margins():
    return design.all_margins(AutopilotConfig())


def test_roll_bookkeeping_gives_loop_gain_half():
    r = AutopilotConfig().roll
    # K'_ACT = 3 * 2 deg/V, K'_VG = 10 * 1 V/deg, K_c2 = 1/K'_VG (Table 2), by hand in SI
    assert math.isclose(r.K_ACT_prime_rad_per_V, 6.0 * math.pi / 180.0)
    assert math.isclose(r.K_VG_prime_V_per_rad, 10.0 * 180.0 / math.pi)     # 572.96 V/rad
    assert math.isclose(r.K_c2_rad_per_V, 0.1 * math.pi / 180.0)            # 0.1 deg/V
    # K_L = K_F K'_ACT K_c2 K'_VG = 4.7746 V/rad * 0.10472 rad/V * 1 = 0.5
    assert r.loop_gain() == pytest.approx(4.7746 * 6.0 * math.pi / 180.0, rel=1e-12)
    assert r.loop_gain() == pytest.approx(0.5, rel=1e-3)


def test_roll_margins_table2(margins):
    m = margins["roll"]
    print("roll", m)
    assert abs(m["gm_db"] - 17.0) <= 2.0
    assert abs(m["pm_deg"] - 70.0) <= 5.0


def test_roll_margins_continuous_without_delay():
    c = AutopilotConfig()
    c = dataclasses.replace(c, design=dataclasses.replace(c.design, include_zoh_delay=False))
    m = design.margins(design.roll_loops(c)["L"])
    assert abs(m["gm_db"] - 17.0) <= 1.0 and abs(m["pm_deg"] - 70.0) <= 3.0


def test_roll_unity_compensator_is_stable_but_half_gain_is_not():
    c = AutopilotConfig()
    cu = dataclasses.replace(c, roll=dataclasses.replace(c.roll, compensator="unity"))
    m = design.margins(design.roll_loops(cu)["L"])
    assert m["gm_db"] > 6.0 and m["pm_deg"] > 20.0
    # with G_c1 = 1 the lag-lead loop gain 0.5 would be unstable: the compensator matters
    bad = dataclasses.replace(cu, roll=dataclasses.replace(cu.roll, unity_forward_gain_V_per_rad=c.roll.forward_gain_V_per_rad))
    assert design.margins(design.roll_loops(bad)["L"])["gm_db"] < 0.0


def _table3(inner, outer):
    assert abs(inner["gm_db"] - 15.0) <= 3.0 and abs(inner["pm_deg"] - 110.0) <= 10.0
    assert abs(outer["gm_db"] - 25.0) <= 3.0 and abs(outer["pm_deg"] - 60.0) <= 10.0


def test_pitch_inner_outer_margins_table3(margins):
    inner, outer = margins["pitch_inner"], margins["pitch_outer"]
    print("pitch", inner, outer)
    _table3(inner, outer)


@pytest.fixture(scope="module")
def project_tfs():
    """The free-vehicle transfer functions of the project's own linearisation (Table 1 data
    through the nonlinear model): its yaw channel comes from the yaw derivatives (r/dr, beta/dr,
    N_y/dr), not from design.complete_plant's pitch mirror."""
    import os
    from tow_sim.core import linearize as lin
    from tow_sim.core.config import load_scenario
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return lin.free_vehicle_tfs(load_scenario(os.path.join(root, "config/scenarios/towed_trim.yaml")))


def test_yaw_inner_outer_margins_table3_from_the_yaw_model(project_tfs):
    assert {"r_dr", "beta_dr", "ny_dr"} <= set(project_tfs)
    m = design.all_margins(AutopilotConfig(), project_tfs)
    print("yaw", m["yaw_inner"], m["yaw_outer"])
    _table3(m["yaw_inner"], m["yaw_outer"])


def test_closed_loops_stable():
    loops = design.all_loops(AutopilotConfig())
    for name, T in loops["_closed"].items():
        assert np.all(np.real(T.poles()) < 0), name


def test_yaw_mirror_signs():
    # N_y/dr = -N_z/de: the same loop with K_y = -K_z.  design.complete_plant mirrors by
    # construction; the project's linearisation derives N_y/dr from the yaw derivatives
    # (CY_beta = -CL_alpha, CY_dr = +CL_de, Cn = Cm mirrored), so this checks the mirror claim
    from tow_sim.core import linearize as lin
    from tow_sim.core.config import load_scenario
    import os
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    p = lin.free_vehicle_tfs(load_scenario(os.path.join(root, "config/scenarios/towed_trim.yaml")))
    assert np.allclose(p["ny_dr"][0], -np.asarray(p["nz_de"][0]), rtol=1e-6)
    assert np.allclose(p["ny_dr"][1], p["nz_de"][1], rtol=1e-6)
    assert np.allclose(p["r_dr"][0], p["q_de"][0], rtol=1e-6)
    assert np.allclose(p["beta_dr"][0], -np.asarray(p["alpha_de"][0]), rtol=1e-6)
    c = AutopilotConfig()
    assert c.yaw.K_acc == -c.pitch.K_acc == 0.1
    # wrong-signed K_y destabilises the yaw loop: the sign test can fail
    bad = dataclasses.replace(c, yaw=dataclasses.replace(c.yaw, K_acc=-0.1))
    T = design.all_loops(bad)["_closed"]["yaw"]
    assert np.any(np.real(T.poles()) > 0)


def test_margins_with_project_linearization_if_present():
    lin = pytest.importorskip("tow_sim.core.linearize")
    import os
    from tow_sim.core.config import load_scenario
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    path = os.path.join(root, "config/scenarios/towed_trim.yaml")
    if not os.path.exists(path):
        pytest.skip("no towed_trim scenario")
    m = design.all_margins(AutopilotConfig(), lin.free_vehicle_tfs(load_scenario(path)))
    assert abs(m["roll"]["gm_db"] - 17.0) <= 2.0
    assert abs(m["pitch_inner"]["gm_db"] - 15.0) <= 3.0 and abs(m["pitch_outer"]["pm_deg"] - 60.0) <= 10.0
