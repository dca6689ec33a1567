"""The scenario's autopilot: and sensors: sections build into AutopilotConfig / SensorsConfig."""
import os

import pytest

from tow_autopilot.core.config import AutopilotConfig
from tow_runtime.config import ConfigError, assumptions

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "config/scenarios/towed_trim.yaml")

SECTIONS = """
autopilot:
  rate_hz: 100
  roll: {compensator: unity}
  washout_tau_s: 1.0
  phase_in_s: 2.0
  stationkeeping: {K_PhiT_rad_per_rad: 0.05, K_T_rad_per_N: 2.0e-4}
  mission:
    - {t_s: 0.0, mode: stationkeep, phi_t_deg: 0, theta_t_deg: 30}
    - {t_s: 1.0, mode: maneuver, phi_t_deg: 45, theta_t_deg: 30, maneuver_time_s: 4.0}
sensors:
  vertical_gyro: {offset_rad: 0.017453}
  rate_gyro: {noise_std_radps: 0.0005, latency_s: 0.01}
"""


@pytest.mark.skipif(not os.path.exists(BASE), reason="no base scenario")
def test_scenario_sections(tmp_path):
    from tow_sim.core.config import load_scenario
    from tow_sim.core.sensors import SensorsConfig
    p = tmp_path / "s.yaml"
    p.write_text(f"include: {BASE}\n" + SECTIONS)
    cfg = load_scenario(str(p))
    assert isinstance(cfg.autopilot, AutopilotConfig) and isinstance(cfg.sensors, SensorsConfig)
    assert cfg.autopilot.roll.compensator == "unity" and len(cfg.autopilot.mission) == 2
    assert cfg.sensors.rate_gyro.latency_s == 0.01
    with pytest.raises(ConfigError) as e:
        load_scenario(str(p), ["autopilot.roll.compensator=lead"])
    assert "autopilot.roll.compensator" in str(e.value)


def test_assumptions_are_labelled():
    keys = dict(assumptions(AutopilotConfig))
    for k in ("roll.forward_gain_V_per_rad", "pitch.forward_scale_rad", "stationkeeping.K_PhiT_rad_per_rad",
              "stationkeeping.K_T_rad_per_N", "washout_tau_s", "phase_in_s", "design.actuator_zeta"):
        assert k in keys, k
