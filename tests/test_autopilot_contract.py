"""Contract of the discrete autopilot core (tow_autopilot.core.autopilot) that the SCAS/MA/SKA
law tests do not reach: the input screening (an invalid value is replaced by the last valid
value of the same quantity, 0 before any; one count per sensor topic and period), the status
values (each one against the quantity it reports) and the transition log of command()."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tow_autopilot.core.autopilot import Autopilot
from tow_autopilot.core.config import AutopilotConfig, MissionItemConfig
from tow_autopilot.core.trimtable import TrimTable
from tow_autopilot.core.types import AutopilotCommand, Measurements

FIELDS = {"imu": ("p", "q", "r", "fx", "fy", "fz"), "vertical_gyro": ("phi", "theta"),
          "tension": ("tension_N",), "cable_angle": ("phi_t", "theta_t")}
SCALARS = [n for names in FIELDS.values() for n in names]


def sample(k):
    """A smooth, every-value-non-zero measurement stream."""
    t = 0.01 * k
    v = {n: 0.01 * (i + 1) * math.sin(0.7 * k + i) for i, n in enumerate(SCALARS)}
    v["tension_N"] = 900.0 + 20.0 * math.sin(0.3 * k)
    v["theta_t"] = 0.5 + 0.01 * math.cos(0.2 * k)
    v["fz"] -= 9.8
    return dict(t=t, tension_body_N=np.array([-880.0, 15.0 * math.sin(k), 60.0]), **v)


def table():
    sp, ph, th = [90.0, 110.0], [-0.2, 0.0, 0.2], [0.3, 0.5, 0.7]     # trim_speed_mps = 100 interpolates

    def f(k):
        return [[[k * (0.01 + 0.02 * p + 0.03 * t + 1e-4 * (V - 100.0)) for t in th] for p in ph] for V in sp]
    fields = {"aileron_rad": f(1.0), "elevator_rad": f(-2.0), "rudder_rad": f(0.5), "tension_tug_N": f(9e4)}
    return TrimTable({"speeds_mps": sp, "phi_t_rad": ph, "theta_t_rad": th, "fields": fields})


MISSION = (MissionItemConfig(t_s=0.05, mode="stationkeep", phi_t_deg=5.0, theta_t_deg=30.0),
           MissionItemConfig(t_s=0.2, mode="maneuver", phi_t_deg=-5.0, theta_t_deg=25.0, maneuver_time_s=0.1,
                             delay_s=0.02))


def test_invalid_values_are_held_per_quantity_and_counted_per_topic():
    cfg = AutopilotConfig(mission=MISSION)
    bad = {3: ({"q": math.nan}, ()), 4: ({"q": math.inf, "phi_t": math.nan}, ("cable_angle",)),
           8: ({n: math.nan for n in FIELDS["imu"]}, ("imu",)),
           9: ({"tension_body_N": np.array([math.nan, 0.0, 1.0]), "tension_N": math.nan}, ()),
           12: ({"theta": -math.inf, "tension_N": math.nan}, ("vertical_gyro", "tension")),
           13: ({}, ())}
    a, b = Autopilot(cfg, trim_table=table()), Autopilot(cfg, trim_table=table())
    last = {n: 0.0 for n in SCALARS}
    last["tension_body_N"] = np.zeros(3)
    for k in range(40):
        good = sample(k)
        kw, missing = bad.get(k, ({}, ()))
        faulty = dict(good, **kw)
        held = {}
        for n, v in faulty.items():
            if n == "t":
                held[n] = v
            elif n == "tension_body_N":
                ok = np.all(np.isfinite(v))
                held[n] = v if ok else last[n]
            else:
                held[n] = v if math.isfinite(v) else last[n]
        for n in last:
            last[n] = held[n]
        ca = a.step(good["t"], Measurements(**faulty, missing=missing))
        cb = b.step(good["t"], Measurements(**held))
        assert ca == cb, k
    sa, sb = a.status().values, b.status().values
    held_keys = {k: v for k, v in sa.items() if k.startswith("held_samples_")}
    # imu: periods 3, 4, 8; vertical_gyro: 12; tension: 9 (a body component), 12; cable_angle: 4
    assert held_keys == {"held_samples_imu": 3.0, "held_samples_cable_angle": 1.0,
                         "held_samples_tension": 2.0, "held_samples_vertical_gyro": 1.0}
    assert not any(k.startswith("held_samples_") for k in sb)
    for k, v in sb.items():
        assert (sa[k] == v) or (isinstance(v, float) and math.isnan(v) and math.isnan(sa[k])), k


def test_before_any_valid_sample_the_held_value_is_zero():
    cfg = AutopilotConfig()
    a, b = Autopilot(cfg), Autopilot(cfg)
    first = dict(sample(0), q=math.nan, fz=math.nan, tension_body_N=np.array([1.0, math.nan, 0.0]))
    ref = dict(sample(0), q=0.0, fz=0.0, tension_body_N=np.zeros(3))
    assert a.step(0.0, Measurements(**first, missing=("imu",))) == b.step(0.0, Measurements(**ref))
    for k in range(1, 5):
        assert a.step(0.01 * k, Measurements(**sample(k))) == b.step(0.01 * k, Measurements(**sample(k)))
    assert a.status().values["held_samples_imu"] == 1.0 and a.status().values["held_samples_tension"] == 1.0
    with pytest.raises(TypeError, match="Autopilot.step needs Measurements, got dict"):
        a.step(0.05, sample(5))


def test_status_values_report_the_quantities_they_name():
    tt = table()
    cfg = AutopilotConfig(mission=MISSION, phase_in_s=0.05)
    ap = Autopilot(cfg, trim_table=tt)
    seen_modes = set()
    for k in range(60):
        m = Measurements(**sample(k))
        c = ap.step(m.t, m)
        st = ap.status()
        v = st.values
        seen_modes.add(st.mode)
        assert st.t == m.t and st.mode == ap.mode
        total = [v[f"delta_c1_{ax}_rad"] + v[f"delta_c2_{ax}_rad"] for ax in ("roll", "pitch", "yaw")]
        lim = 0.35
        for tot, out, ax in zip(total, (c.aileron, c.elevator, c.rudder), ("roll", "pitch", "yaw")):
            assert out == pytest.approx(max(-lim, min(lim, tot)), abs=1e-15)
            assert v[f"saturated_{ax}"] == (1.0 if tot > lim else (-1.0 if tot < -lim else 0.0))
            assert v[f"scas_{ax}"] == "on"
        assert v["roll_error_rad"] == pytest.approx(ap.cmd.phi_cmd_rad - m.phi, abs=1e-15)
        assert v["phi_cmd_rad"] == ap.cmd.phi_cmd_rad and v["nz_cmd_mps2"] == ap.cmd.nz_cmd_mps2
        assert v["ny_cmd_mps2"] == ap.cmd.ny_cmd_mps2
        assert v["n_transitions"] == len(st.transitions) == len(ap.transitions)
        washout = "on" if st.mode in ("maneuver", "stationkeep") else "off"
        assert v["pitch_washout"] == washout and v["yaw_washout"] == washout
        for ax in ("pitch", "yaw"):
            sc = getattr(ap, ax)
            assert v[f"{ax}_accel_error_mps2"] == sc.acc_err and v[f"{ax}_integrator"] == sc.u
            assert v[f"{ax}_integrator_frozen"] == float(sc.integ.frozen)
        assert v["phase_in_factor"] == ap.g
        if st.mode in ("maneuver", "stationkeep"):
            d = tt.trim(cfg.trim_speed_mps, ap.cmd.phi_t_rad, ap.cmd.theta_t_rad)
            assert v["target_phi_t_rad"] == ap.cmd.phi_t_rad and v["target_theta_t_rad"] == ap.cmd.theta_t_rad
            assert v["ska_tension_target_N"] == d["tension_tug_N"]
            for i, ax in enumerate(("roll", "pitch", "yaw")):
                assert v[f"delta_trim_{ax}_rad"] == pytest.approx(d[("aileron_rad", "elevator_rad", "rudder_rad")[i]])
            assert v["ska_e_phi_t_rad"] == ap.ska.e_phi and v["ska_e_tension_N"] == ap.ska.e_T
            assert v["ska_e_tension_used_N"] == ap.ska.e_T_used and v["ska_integral_rad"] == ap.ska.i_phi
            assert v["ska_tension_integral_rad"] == ap.ska.i_T and v["ska_rate_phi_t_radps"] == ap.ska.d_phi
        if ap.blend is not None:
            assert v["ma_t1_s"] == pytest.approx(0.22) and v["ma_tM_s"] == 0.1
            assert v["ma_progress"] == pytest.approx(min(1.0, max(0.0, (m.t - 0.22) / 0.1)))
            d1 = ap.blend.d1
            d2 = tt.deflections(100.0, math.radians(-5.0), math.radians(25.0))
            for i, ax in enumerate(("roll", "pitch", "yaw")):
                assert v[f"ma_delta1_{ax}_rad"] == d1[i] and v[f"ma_delta2_{ax}_rad"] == pytest.approx(d2[i])
        else:
            assert "ma_t1_s" not in v
    assert seen_modes == {"scas", "stationkeep", "maneuver"}
    assert v["trim_source"] == "table@measured"


def test_transition_log_of_commands_and_automatic_switches():
    tt = table()
    cfg = AutopilotConfig(mission=MISSION, phase_in_s=0.05)
    ap = Autopilot(cfg, trim_table=tt)
    m0 = Measurements(**sample(0))
    ap.step(0.0, m0)
    ap.step(0.01, Measurements(**sample(1)), AutopilotCommand(mode="scas", scas_yaw=False))
    for k in range(2, 40):
        ap.step(0.01 * k, Measurements(**sample(k)), AutopilotCommand(mode="scas", scas_yaw=False)
                if k < 5 else None)
    log = [(round(e["t"], 6), e["what"], e["from"], e["to"], e["reason"]) for e in ap.transitions]
    assert log[0] == (0.01, "scas_yaw", "on", "off", "external")
    assert (0.05, "scas_integrators", "held", "reset", "entering stationkeep") in log
    assert (0.05, "mode", "scas", "stationkeep", "mission[0]") in log
    assert (0.1, "phase_in", "0.800", "1.000", "gains phased in") in log or any(
        e[1] == "phase_in" and e[3] == "1.000" and e[4] == "gains phased in" for e in log)
    assert (0.2, "mode", "stationkeep", "maneuver", "mission[1]") in log
    assert any(e[1:] == ("mode", "maneuver", "stationkeep", "maneuver complete (t_1 + t_M)") and e[0] == pytest.approx(0.32)
               for e in log)
    # the mission items carry scas_yaw = True: the yaw SCAS is switched back on by mission[0]
    assert (0.05, "scas_yaw", "off", "on", "mission[0]") in log
    assert ap.status().transitions == ap.transitions


def test_trim_sources_and_targets_without_a_trim():
    tt = table()
    m = Measurements(**sample(0))
    # the measured cable angles are in the table: delta_c2 starts at their trim
    ap = Autopilot(AutopilotConfig(), trim_table=tt)
    ap.step(0.0, m)
    np.testing.assert_allclose(ap.delta_c2, tt.deflections(100.0, m.phi_t, m.theta_t), rtol=1e-15)
    assert ap.status().values["trim_source"] == "table@measured"
    # outside the table: zeros, and the note says why
    off = dataclasses.replace(m, theta_t=1.2)
    ap = Autopilot(AutopilotConfig(), trim_table=tt)
    ap.step(0.0, off)
    assert ap.status().values["trim_source"] == "zero(no trim at measured point)"
    np.testing.assert_array_equal(ap.delta_c2, np.zeros(3))
    ap = Autopilot(AutopilotConfig())
    ap.step(0.0, m)
    assert ap.status().values["trim_source"] == "zero"
    # given initial trim wins over the table
    ap = Autopilot(AutopilotConfig(), trim_table=tt, initial_trim_rad=[0.01, -0.02, 0.03])
    ap.step(0.0, m)
    assert ap.status().values["trim_source"] == "initial_trim_rad"
    np.testing.assert_array_equal(ap.delta_trim, [0.01, -0.02, 0.03])
    # maneuver to a target without a trim: delta_2 = delta_1, and the warning is reported
    ap.step(0.01, m, AutopilotCommand(mode="maneuver", phi_t_rad=0.0, theta_t_rad=1.3, maneuver_time_s=0.1))
    v = ap.status().values
    assert v["ma_warning"] == "no trim at target: delta_2 = delta_1" and math.isnan(v["ska_tension_target_N"])
    np.testing.assert_array_equal(ap.blend.d2, ap.blend.d1)
    # then to one with a trim: the warning goes, the tension target is the table's
    ap.step(0.02, m, AutopilotCommand(mode="maneuver", phi_t_rad=0.1, theta_t_rad=0.5, maneuver_time_s=0.1))
    v = ap.status().values
    assert "ma_warning" not in v and v["ska_tension_target_N"] == pytest.approx(tt.lookup(100.0, 0.1, 0.5, "tension_tug_N"))
    # stationkeep at a target without a trim keeps the current trim part
    c2 = ap.delta_c2.copy()
    ap.step(0.03, m, AutopilotCommand(mode="stationkeep", phi_t_rad=0.0, theta_t_rad=1.3))
    np.testing.assert_array_equal(ap.delta_trim, c2)
    assert math.isnan(ap.status().values["ska_tension_target_N"])
    # off: surfaces at the held trim part, SCAS states reset
    ap.step(0.04, m, AutopilotCommand(mode="off"))
    out = ap.step(0.05, m)
    assert ap.roll.e == 0.0 and ap.pitch.u == 0.0 and ap.yaw.u == 0.0
    np.testing.assert_allclose([out.aileron, out.elevator, out.rudder], ap.delta_c2, rtol=0, atol=0)
    assert ap.status().mode == "off" and ap.status().values["scas_roll"] == "on"
    # a command without a reason is logged as "command"
    ap.command(0.06, AutopilotCommand(mode="scas"), m)
    assert ap.transitions[-1] == {"t": 0.06, "what": "mode", "from": "off", "to": "scas", "reason": "command"}
