"""SKA extension: integral action on the tension error e_T = T* - T (stationkeeping.py).

The paper's law (K_T_i = 0, the dataclass default) must be untouched bit for bit; with K_T_i > 0
a steady tension deficit must drive the correction outward (more tension, more Theta_T), the
integral must stop at its clamp, run only once the SKA is phased in, and reset with the azimuth
integrator on every maneuver/stationkeep command.
"""
import math
import os

import numpy as np
import pytest

from tow_autopilot.core.autopilot import Autopilot
from tow_autopilot.core.config import AutopilotConfig, StationkeepingConfig
from tow_autopilot.core.stationkeeping import Stationkeeper, wrap_pi
from tow_runtime.types import AutopilotCommand, Measurements
from tow_runtime.config import ConfigError, assumptions

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DT = 0.01


def outward_and_tangential(phi_t, d_e, d_r):
    """Components of the force a correction makes along the outward normal n = (-sin, cos) and
    the tangent t = (-cos, -sin) of the (y, z) plane: +rudder -> +Y, +elevator -> -Z."""
    force = np.array([d_r, -d_e])                     # (Y, Z) per unit of surface effectiveness
    n = np.array([-math.sin(phi_t), math.cos(phi_t)])
    t = np.array([-math.cos(phi_t), -math.sin(phi_t)])
    return float(force @ n), float(force @ t)


def paper_law(cfg, phi_meas, T_meas, phi_tgt, T_tgt):
    """Fig. 8 / docs/autopilot.md, written out independently of stationkeeping.py."""
    e_phi = wrap_pi(phi_tgt - phi_meas)
    e_T = T_tgt - T_meas
    s, c = math.sin(phi_meas), math.cos(phi_meas)
    u_phi = cfg.K_PhiT_rad_per_rad * e_phi          # (grouped as the code groups it, for bit equality)
    return (s * u_phi - cfg.K_T_rad_per_N * c * e_T,
            -c * u_phi - cfg.K_T_rad_per_N * s * e_T)


def test_default_is_the_papers_law_bit_for_bit():
    cfg = StationkeepingConfig(K_PhiT_rad_per_rad=0.15, K_T_rad_per_N=4e-4)
    assert StationkeepingConfig().K_T_i_rad_per_N_s == 0.0 and cfg.K_T_i_rad_per_N_s == 0.0
    sk = Stationkeeper(cfg, DT)
    rng = np.random.default_rng(3)
    for _ in range(500):
        phi, tgt = rng.uniform(-1.5, 1.5, 2)
        T, Ts = rng.uniform(100.0, 500.0, 2)
        got = sk.corrections2(phi, T, tgt, Ts, 1.0)
        assert got == paper_law(cfg, phi, T, tgt, Ts)          # exact, not approx
        assert sk.i_T == 0.0
    # a steady deficit for a long time: still purely proportional
    for _ in range(1000):
        got = sk.corrections2(0.0, 200.0, 0.0, 250.0, 1.0)
    assert got == paper_law(cfg, 0.0, 200.0, 0.0, 250.0)


@pytest.mark.parametrize("phi_deg", [0.0, 45.0, 90.0, -60.0, 150.0])
def test_steady_tension_deficit_drives_the_correction_outward(phi_deg):
    phi = math.radians(phi_deg)
    ki = 1e-4
    sk = Stationkeeper(StationkeepingConfig(K_PhiT_rad_per_rad=0.0, K_T_rad_per_N=0.0, K_T_i_rad_per_N_s=ki,
                                            tension_integral_limit_rad=1.0), DT)
    outs = []
    for k in range(200):                    # 2 s of a 20 N deficit (T = 230 N < T* = 250 N)
        d_e, d_r = sk.corrections2(phi, 230.0, phi, 250.0, 1.0)
        out, tan = outward_and_tangential(phi, d_e, d_r)
        outs.append(out)
        assert abs(tan) < 1e-15                     # purely along the cone's normal
    assert np.all(np.diff(outs) > 0.0)              # the correction keeps growing outward
    assert outs[-1] == pytest.approx(ki * 20.0 * 2.0, rel=1e-9)   # = K_T_i * e_T * t
    assert sk.i_T == pytest.approx(ki * 20.0 * 2.0, rel=1e-9)
    # below the tug, outward is down: negative elevator (force +Z), no rudder
    if phi_deg == 0.0:
        assert d_e < 0.0 and d_r == 0.0
    # a tension excess drives it back inward
    for _ in range(400):
        d_e, d_r = sk.corrections2(phi, 270.0, phi, 250.0, 1.0)
    assert outward_and_tangential(phi, d_e, d_r)[0] < 0.0


def test_integral_is_clamped_and_unwinds_at_once():
    lim = 0.02
    sk = Stationkeeper(StationkeepingConfig(K_PhiT_rad_per_rad=0.0, K_T_rad_per_N=0.0, K_T_i_rad_per_N_s=1e-3,
                                            tension_integral_limit_rad=lim), DT)
    for _ in range(1000):                   # 10 s of a 100 N deficit would integrate to 1 rad
        d_e, d_r = sk.corrections2(0.0, 0.0, 0.0, 100.0, 1.0)
    assert sk.i_T == lim and d_e == -lim and d_r == 0.0
    # anti-windup: nothing stored beyond the clamp, the first step of excess tension unwinds it
    d_e, _ = sk.corrections2(0.0, 200.0, 0.0, 100.0, 1.0)
    assert sk.i_T == pytest.approx(lim - 1e-3 * 100.0 * DT) and d_e > -lim
    for _ in range(1000):
        sk.corrections2(0.0, 200.0, 0.0, 100.0, 1.0)
    assert sk.i_T == -lim


def test_integral_waits_for_the_phase_in():
    sk = Stationkeeper(StationkeepingConfig(K_PhiT_rad_per_rad=0.0, K_T_rad_per_N=0.0, K_T_i_rad_per_N_s=1e-4), DT)
    for g in np.linspace(0.0, 0.999, 50):
        sk.corrections2(0.0, 200.0, 0.0, 300.0, float(g))
    assert sk.i_T == 0.0
    sk.corrections2(0.0, 200.0, 0.0, 300.0, 1.0)
    assert sk.i_T == pytest.approx(1e-4 * 100.0 * DT)


def test_reset_clears_both_integrators():
    sk = Stationkeeper(StationkeepingConfig(K_PhiT_i_rad_per_rad_s=0.3, K_T_i_rad_per_N_s=1e-4), DT)
    for _ in range(100):
        sk.corrections2(0.0, 200.0, 0.1, 300.0, 1.0)
    assert sk.i_T > 0.0 and sk.i_phi > 0.0
    sk.reset()
    assert sk.i_T == 0.0 and sk.i_phi == 0.0


def _meas(t, T):
    return Measurements(t=t, p=0.0, q=0.0, r=0.0, fx=0.0, fy=0.0, fz=-9.8, phi=0.0, theta=0.0,
                        tension_N=T, phi_t=0.0, theta_t=math.radians(45.0))


def test_autopilot_resets_the_tension_integrator_on_each_command():
    cfg = AutopilotConfig(phase_in_s=0.1, stationkeeping=StationkeepingConfig(K_T_i_rad_per_N_s=1e-4))
    ap = Autopilot(cfg)
    ap.tension_target = None
    sk_cmd = AutopilotCommand(mode="stationkeep", phi_t_rad=0.0, theta_t_rad=math.radians(45.0))
    ap.step(0.0, _meas(0.0, 200.0), sk_cmd)
    ap.tension_target = 300.0                      # no table here: set the target by hand
    t = 0.0
    for k in range(1, 100):
        t = k * ap.dt
        ap.step(t, _meas(t, 200.0))
    assert ap.ska.i_T > 0.0
    assert ap.status().values["ska_tension_integral_rad"] == ap.ska.i_T
    # a new stationkeep command (another target) starts the integrator again from zero
    ap.step(t + ap.dt, _meas(t + ap.dt, 200.0),
            AutopilotCommand(mode="stationkeep", phi_t_rad=0.0, theta_t_rad=math.radians(40.0)))
    assert ap.ska.i_T == 0.0 and ap.ska.i_phi == 0.0
    ap.tension_target = 300.0
    for k in range(100):
        ap.step(t + (k + 2) * ap.dt, _meas(t, 200.0))
    assert ap.ska.i_T > 0.0
    # and so does a maneuver command
    ap.step(t + 1.5, _meas(t, 200.0), AutopilotCommand(mode="maneuver", phi_t_rad=0.3, theta_t_rad=0.7))
    assert ap.ska.i_T == 0.0


def test_config_labels_and_validates_the_new_gains():
    keys = dict(assumptions(AutopilotConfig))
    assert "stationkeeping.K_T_i_rad_per_N_s" in keys and "stationkeeping.tension_integral_limit_rad" in keys
    from tow_sim.core.config import load_scenario
    base = os.path.join(ROOT, "config", "scenarios", "deployment.yaml")
    for ov, text in (("autopilot.stationkeeping.K_T_i_rad_per_N_s=-1e-4", ">= 0"),
                     ("autopilot.stationkeeping.K_T_i_rad_per_N_s=.nan", "finite"),
                     ("autopilot.stationkeeping.tension_integral_limit_rad=0", "> 0"),
                     ("autopilot.stationkeeping.K_T_i_gain=1", "unknown key")):
        with pytest.raises(ConfigError) as ei:
            load_scenario(base, [ov])
        msg = str(ei.value)
        assert ov.split("=")[0] in msg and text in msg, msg
