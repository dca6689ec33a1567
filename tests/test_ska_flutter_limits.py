"""SKA extension: limits against a fluttering cable (stationkeeping.py, docs/autopilot.md
"Slack-cable deployment").

e_T = T* - T is limited to [-tension_error_limit_above_N, +tension_error_limit_below_N] in both
the proportional and the integral tension term, and the azimuth derivative term to
+-derivative_limit_rad.  0 (the default) means no limit: the law is then unchanged bit for bit.
"""
import math
import os

import numpy as np
import pytest

from tow_autopilot.core.config import AutopilotConfig, StationkeepingConfig
from tow_autopilot.core.stationkeeping import Stationkeeper
from tow_runtime.config import ConfigError, assumptions

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DT = 0.01
BASE = dict(K_PhiT_rad_per_rad=0.15, K_T_rad_per_N=4e-4, K_PhiT_i_rad_per_rad_s=0.3,
            K_PhiT_d_rad_per_radps=0.3, derivative_filter_s=0.2, integral_limit_rad=0.25,
            K_T_i_rad_per_N_s=1.5e-4, tension_integral_limit_rad=0.1)


def drive(cfg, seq, g=1.0):
    """Feed (phi_meas, T_meas) pairs against the target (0, 246 N); return the corrections."""
    sk = Stationkeeper(cfg, DT)
    out = [sk.corrections2(phi, T, 0.0, 246.0, g) for phi, T in seq]
    return sk, out


def random_seq(n=600, seed=5):
    rng = np.random.default_rng(seed)
    return list(zip(rng.uniform(-0.3, 0.3, n), rng.uniform(50.0, 1500.0, n)))


def test_zero_limits_are_the_previous_law_bit_for_bit():
    d = StationkeepingConfig()
    assert d.tension_error_limit_below_N == d.tension_error_limit_above_N == d.derivative_limit_rad == 0.0
    seq = random_seq()
    sk0, a = drive(StationkeepingConfig(**BASE), seq)
    # "no limit" set explicitly and limits so large they never act: the same numbers exactly
    sk1, b = drive(StationkeepingConfig(**BASE, tension_error_limit_below_N=1e9,
                                        tension_error_limit_above_N=1e9, derivative_limit_rad=1e9), seq)
    assert a == b and sk0.i_T == sk1.i_T and sk0.i_phi == sk1.i_phi


@pytest.mark.parametrize("phi_deg", [0.0, 40.0, -120.0])
def test_tension_error_is_limited_on_each_side_and_keeps_its_sign(phi_deg):
    phi = math.radians(phi_deg)
    cfg = StationkeepingConfig(K_T_rad_per_N=4e-4, tension_error_limit_below_N=150.0,
                               tension_error_limit_above_N=80.0)
    sk = Stationkeeper(cfg, DT)
    for T, want in ((246.0 - 500.0, 150.0), (246.0 - 100.0, 100.0), (246.0 + 50.0, -50.0), (246.0 + 2000.0, -80.0)):
        d_e, d_r = sk.corrections2(phi, T, phi, 246.0, 1.0)
        assert sk.e_T == 246.0 - T                      # the status keeps the raw error
        assert sk.e_T_used == want
        # outward component = K_T * e_T,used (n = (-sin, cos); +rudder -> +Y, +elevator -> -Z)
        outward = d_r * -math.sin(phi) + (-d_e) * math.cos(phi)
        assert outward == pytest.approx(4e-4 * want, rel=1e-12, abs=1e-15)


def test_tension_integral_integrates_the_limited_error():
    """A flutter-like tension (mean above T*, peaks of 1.5 kN): unlimited, the integrator runs
    to its clamp on the wrong side (lifting the vehicle); limited, it stays near zero."""
    seq = [(0.0, 246.0 + (1300.0 if k % 10 == 0 else -60.0)) for k in range(3000)]   # mean e_T = -76 N
    cfg = StationkeepingConfig(**BASE)
    sk, _ = drive(cfg, seq)
    assert sk.i_T < -0.9 * cfg.tension_integral_limit_rad        # at its clamp, lifting the vehicle
    sk_l, _ = drive(StationkeepingConfig(**BASE, tension_error_limit_below_N=150.0, tension_error_limit_above_N=80.0), seq[:1000])
    # mean of the limited error: (-80 + 9 * 60) / 10 = +46 N: the true deficit between the peaks
    # (60 N) dominates, the integral grows outward, at K_T_i * 46 N over 10 s
    assert sk_l.i_T == pytest.approx(1.5e-4 * 46.0 * 10.0, rel=0.02)


def test_derivative_term_is_limited_and_keeps_its_sign():
    cfg = StationkeepingConfig(K_PhiT_rad_per_rad=0.0, K_PhiT_d_rad_per_radps=0.3,
                               derivative_filter_s=0.2, derivative_limit_rad=0.02)
    # azimuth ramping up at 1 rad/s, measured at 0 target: e = -phi, de/dt = -1 rad/s
    sk = Stationkeeper(cfg, DT)
    for k in range(200):
        d_e, d_r = sk.corrections2(k * DT, 246.0, 0.0, None, 1.0)
    phi = 199 * DT
    u_phi = d_e / math.sin(phi)                           # d_e = sin(phi) u_phi (no tension term)
    assert u_phi == pytest.approx(-0.02, rel=1e-12)
    assert sk.d_phi == pytest.approx(-1.0, rel=1e-3)       # the filter state itself is not limited
    # a slow swing stays below the limit: the term is K_D de/dt unchanged
    sk = Stationkeeper(cfg, DT)
    for k in range(300):
        d_e, d_r = sk.corrections2(0.02 * k * DT, 246.0, 0.0, None, 1.0)
    phi = 0.02 * 299 * DT
    assert d_e / math.sin(phi) == pytest.approx(0.3 * sk.d_phi, rel=1e-12)
    assert abs(0.3 * sk.d_phi) < 0.02


def test_reset_keeps_the_limits_and_clears_the_states():
    cfg = StationkeepingConfig(**BASE, tension_error_limit_below_N=150.0, tension_error_limit_above_N=80.0,
                               derivative_limit_rad=0.02)
    sk, _ = drive(cfg, random_seq(300))
    assert sk.i_T != 0.0 and sk.i_phi != 0.0 and sk.d_phi != 0.0
    sk.reset()
    assert sk.i_T == sk.i_phi == sk.d_phi == 0.0
    sk.corrections2(0.0, 2000.0, 0.0, 246.0, 1.0)
    assert sk.e_T_used == -80.0


def test_config_labels_and_validates_the_limits():
    keys = dict(assumptions(AutopilotConfig))
    for k in ("tension_error_limit_below_N", "tension_error_limit_above_N", "derivative_limit_rad"):
        assert "stationkeeping." + k in keys
    from tow_sim.core.config import load_scenario
    base = os.path.join(ROOT, "config", "scenarios", "deployment.yaml")
    sk = load_scenario(base).autopilot.stationkeeping            # off in autopilot_paper.yaml
    assert (sk.tension_error_limit_below_N, sk.tension_error_limit_above_N, sk.derivative_limit_rad) == (0.0, 0.0, 0.0)
    # deployment_slack.yaml no longer sets them (not needed with the paper's lumping, issue 16);
    # a scenario that wants them sets them in its stationkeeping section
    slack = os.path.join(ROOT, "config", "scenarios", "deployment_slack.yaml")
    sk = load_scenario(slack).autopilot.stationkeeping
    assert (sk.tension_error_limit_below_N, sk.tension_error_limit_above_N, sk.derivative_limit_rad) == (0.0, 0.0, 0.0)
    sk = load_scenario(slack, ["autopilot.stationkeeping.tension_error_limit_below_N=150.0",
                               "autopilot.stationkeeping.tension_error_limit_above_N=80.0",
                               "autopilot.stationkeeping.derivative_limit_rad=0.02"]).autopilot.stationkeeping
    assert (sk.tension_error_limit_below_N, sk.tension_error_limit_above_N, sk.derivative_limit_rad) == (150.0, 80.0, 0.02)
    for ov, text in (("autopilot.stationkeeping.tension_error_limit_below_N=-1", ">= 0"),
                     ("autopilot.stationkeeping.tension_error_limit_above_N=.nan", "finite"),
                     ("autopilot.stationkeeping.derivative_limit_rad=.inf", "finite"),
                     ("autopilot.stationkeeping.derivative_limit_rad=big", "must be a number"),
                     ("autopilot.stationkeeping.tension_error_limit_N=100", "unknown key")):
        with pytest.raises(ConfigError) as ei:
            load_scenario(base, [ov])
        msg = str(ei.value)
        assert ov.split("=")[0] in msg and text in msg, msg
