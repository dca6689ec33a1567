"""Cross-field checks of the autopilot configuration (tow_autopilot.core.config ``validate``) and
the mission item -> AutopilotCommand conversion.

The checks are tried through the scenario loader: a bad value fails naming the key (from the
``key: problem (value)`` form of the message) and the value, as the guide's config rule asks."""
from __future__ import annotations

import math
import os

import pytest

from tow_autopilot.core.config import AutopilotConfig, MissionItemConfig, RollScasConfig
from tow_sim.core.config import load_scenario

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")


def load_error(*overrides) -> str:
    with pytest.raises(Exception) as ei:
        load_scenario(BASE, list(overrides))
    assert type(ei.value).__name__ == "ConfigError"
    return str(ei.value)


@pytest.mark.parametrize("value", [0.6, 0.7])     # 1/(alpha T_c) must stay below 1/T_c = 0.6 (alpha > 1: a lag)
def test_lag_lead_compensator_needs_a_lag_below_the_lead(value):
    msg = load_error(f"autopilot.roll.inv_alpha_Tc_radps={value}")
    assert msg == f"--set: autopilot.roll.inv_alpha_Tc_radps: alpha > 1 needs 1/(alpha T_c) < 1/T_c ({value})"


@pytest.mark.parametrize("value", [5.35, 4.0])    # 1/(beta T_b) must stay above 1/T_b = 5.35 (beta < 1: a lead)
def test_lag_lead_compensator_needs_a_lead_above_the_roll_mode(value):
    msg = load_error(f"autopilot.roll.inv_beta_Tb_radps={value}")
    assert msg == f"--set: autopilot.roll.inv_beta_Tb_radps: beta < 1 needs 1/(beta T_b) > 1/T_b ({value})"


def test_compensator_values_are_free_with_the_unity_compensator():
    """G_c1 = 1 does not use T_c, T_b: the same values are accepted (and the default ones are too)."""
    RollScasConfig().validate()
    RollScasConfig(compensator="unity", inv_alpha_Tc_radps=0.7, inv_beta_Tb_radps=4.0).validate()
    cfg = load_scenario(BASE, ["autopilot.roll.compensator=unity", "autopilot.roll.inv_alpha_Tc_radps=0.7",
                               "autopilot.roll.inv_beta_Tb_radps=4.0"])
    assert cfg.autopilot.roll.gc1() == ([1.0], [1.0])


@pytest.mark.parametrize("mode", ["maneuver", "stationkeep"])
@pytest.mark.parametrize("given", ["phi_t_deg: 5.0", "theta_t_deg: 30.0", ""])
def test_maneuver_and_stationkeep_items_need_both_targets(mode, given):
    item = "{t_s: 1.0, mode: %s%s}" % (mode, f", {given}" if given else "")
    msg = load_error(f"autopilot.mission=[{item}]")
    phi = "5.0" if given.startswith("phi") else "None"
    assert msg == f"--set: autopilot.mission[0].phi_t_deg: mode {mode} needs phi_t_deg and theta_t_deg ({phi})"
    MissionItemConfig(t_s=0.0, mode=mode, phi_t_deg=5.0, theta_t_deg=30.0).validate()
    MissionItemConfig(t_s=0.0, mode="scas").validate()


def test_mission_items_in_time_order_and_the_initial_mode_needs_no_target():
    msg = load_error("autopilot.mission=[{t_s: 2.0, mode: scas}, {t_s: 1.5, mode: scas}]")
    assert msg == "--set: autopilot.mission[1].t_s: mission items must be in time order (1.5)"
    # two items at the same time are in order (the second wins)
    cfg = load_scenario(BASE, ["autopilot.mission=[{t_s: 2.0, mode: scas}, {t_s: 2.0, mode: maneuver, "
                               "phi_t_deg: 10.0, theta_t_deg: 30.0}]"])
    assert [m.mode for m in cfg.autopilot.mission] == ["scas", "maneuver"]
    for mode in ("maneuver", "stationkeep"):
        msg = load_error(f"autopilot.initial_mode={mode}")
        assert msg == f"--set: autopilot.initial_mode: {mode} needs a target; use a mission item at t_s=0 ({mode})"
    for mode in ("off", "scas"):
        AutopilotConfig(initial_mode=mode).validate()


def test_mission_item_to_command_converts_degrees_and_carries_every_field():
    item = MissionItemConfig(t_s=3.0, mode="maneuver", phi_t_deg=45.0, theta_t_deg=30.0, maneuver_time_s=6.0,
                             delay_s=0.5, scas_roll=False, scas_pitch=False, scas_yaw=False, phi_cmd_deg=-10.0,
                             nz_cmd_mps2=-2.5, ny_cmd_mps2=1.5)
    c = item.to_command()
    assert c.mode == "maneuver"
    assert c.phi_t_rad == pytest.approx(math.pi / 4, rel=1e-15) and c.theta_t_rad == pytest.approx(math.pi / 6, rel=1e-15)
    assert c.phi_cmd_rad == pytest.approx(-math.pi / 18, rel=1e-15)
    assert (c.maneuver_time_s, c.delay_s, c.nz_cmd_mps2, c.ny_cmd_mps2) == (6.0, 0.5, -2.5, 1.5)
    assert (c.scas_roll, c.scas_pitch, c.scas_yaw) == (False, False, False)
    on = MissionItemConfig(t_s=0.0, mode="scas").to_command()
    assert (on.scas_roll, on.scas_pitch, on.scas_yaw) == (True, True, True)
    assert on.phi_t_rad is None and on.theta_t_rad is None
