"""Contract of the discrete autopilot core (tow_autopilot.core.autopilot) that the SCAS/MA/SKA
law tests do not reach: the input screening (an invalid value is replaced by the last valid
value of the same quantity, 0 before any; one count per sensor topic and period), the status
values (each one against the quantity it reports) and the transition log of command()."""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from tow_autopilot.core.autopilot import Autopilot
from tow_autopilot.core.config import AutopilotConfig, MissionItemConfig
from tow_autopilot.core.trimtable import TrimTable
from tow_runtime.types import AutopilotCommand, Measurements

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
    assert [e for e in log if e[1] == "scas_integrators"] == [(0.05, "scas_integrators", "held", "reset", "entering stationkeep")]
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


LIMITS = (0.05, 0.1, 0.15)


@pytest.mark.parametrize("trim,out,sat", [
    ((0.2, -0.3, 0.4), (0.05, -0.1, 0.15), (1.0, -1.0, 1.0)),
    ((-0.2, 0.3, -0.4), (-0.05, 0.1, -0.15), (-1.0, 1.0, -1.0)),
    ((0.05, -0.1, 0.15), (0.05, -0.1, 0.15), (0.0, 0.0, 0.0)),       # exactly at the limit: not saturated
    ((-0.05, 0.1, -0.15), (-0.05, 0.1, -0.15), (0.0, 0.0, 0.0)),
    ((0.01, 0.02, -0.03), (0.01, 0.02, -0.03), (0.0, 0.0, 0.0)),
    # between the limits of two axes: each axis uses its own
    ((0.07, -0.12, 0.12), (0.05, -0.1, 0.12), (1.0, -1.0, 0.0)),
    ((-0.07, 0.12, -0.12), (-0.05, 0.1, -0.12), (-1.0, 1.0, 0.0))])
def test_each_axis_is_clamped_to_its_own_limit_and_the_saturation_sign_reported(trim, out, sat):
    from tow_autopilot.core.config import LimitsConfig
    cfg = AutopilotConfig(initial_mode="off", limits=LimitsConfig(*LIMITS))
    ap = Autopilot(cfg, initial_trim_rad=trim)          # off: the command is the held trim part
    c = ap.step(0.0, Measurements(**sample(0)))
    assert (c.aileron, c.elevator, c.rudder) == out
    v = ap.status().values
    assert tuple(v[f"saturated_{ax}"] for ax in ("roll", "pitch", "yaw")) == sat


def test_first_step_integrators_are_not_frozen_and_the_discretisation_reaches_every_block():
    from tow_autopilot.core.scas import AxisScas
    cfg = AutopilotConfig()
    ap = Autopilot(cfg)
    m = Measurements(**dict(sample(3), fz=-12.0, fy=3.0))   # accelerations away from the (zero) commands
    ap.step(0.0, m)
    for ax, rate, acc in (("pitch", m.q, m.fz), ("yaw", m.r, m.fy)):
        ref = AxisScas(getattr(cfg, ax), 1.0 / cfg.rate_hz, cfg.washout_tau_s, cfg.discretization)
        ref.step(rate, acc, 0.0, 1.0, 0)
        assert getattr(ap, ax).u == ref.u != 0.0
    outs = {}
    for method in ("tustin", "zoh"):
        a = Autopilot(dataclasses.replace(cfg, discretization=method))
        outs[method] = [a.step(0.01 * k, Measurements(**sample(k))) for k in range(5)]
    for k in range(1, 5):
        for f in ("aileron", "elevator", "rudder"):
            assert getattr(outs["tustin"][k], f) != getattr(outs["zoh"][k], f), (k, f)


def test_phase_factor_and_washout_per_mode_and_back_to_scas():
    tt = table()
    cfg = AutopilotConfig(phase_in_s=0.05, mission=(
        MissionItemConfig(t_s=0.02, mode="maneuver", phi_t_deg=-5.0, theta_t_deg=25.0, maneuver_time_s=0.05),
        MissionItemConfig(t_s=0.2, mode="scas", scas_roll=False),
        MissionItemConfig(t_s=0.25, mode="stationkeep", phi_t_deg=5.0, theta_t_deg=30.0)))
    ap = Autopilot(cfg, trim_table=tt)
    for k in range(40):
        ap.step(0.01 * k, Measurements(**sample(k)))
        v = ap.status().values
        if ap.mode == "maneuver":
            assert v["phase_in_factor"] == 0.0                 # acceleration errors phased out
        elif ap.mode == "scas":
            assert v["phase_in_factor"] == 1.0 and v["pitch_washout"] == "off" and v["yaw_washout"] == "off"
            if k >= 20:
                assert v["scas_roll"] == "off" and "ma_t1_s" not in v and ap.blend is None
        else:
            assert 0.0 <= v["phase_in_factor"] <= 1.0 and v["pitch_washout"] == "on"
    log = [(e["what"], e["from"], e["to"], e["reason"]) for e in ap.transitions]
    # the integrators are reset on leaving scas only (scas -> maneuver, scas -> stationkeep)
    assert [e for e in log if e[0] == "scas_integrators"] == [
        ("scas_integrators", "held", "reset", "entering maneuver"),
        ("scas_integrators", "held", "reset", "entering stationkeep")]
    # one phase-in completion per stationkeep entry, from a factor below 1
    ph = [e for e in log if e[0] == "phase_in"]
    assert len(ph) == 2 and all(float(e[1]) < 1.0 and e[2:] == ("1.000", "gains phased in") for e in ph)
    assert ("scas_roll", "on", "off", "mission[1]") in log


def test_trim_table_path_of_the_config_is_loaded(tmp_path):
    p = tmp_path / "t.json"
    tt = table()
    p.write_text(json.dumps({"speeds_mps": [90.0, 110.0], "phi_t_rad": [-0.2, 0.0, 0.2], "theta_t_rad": [0.3, 0.5, 0.7],
                             "fields": {k: v.tolist() for k, v in tt.fields.items()}}))
    ap = Autopilot(AutopilotConfig(trim_table=str(p)))
    m = Measurements(**sample(0))
    ap.step(0.0, m)
    np.testing.assert_allclose(ap.delta_c2, tt.deflections(100.0, m.phi_t, m.theta_t), rtol=1e-15)
    # a table passed in wins over the configured path
    other = Autopilot(AutopilotConfig(trim_table=str(tmp_path / "missing.json")), trim_table=tt)
    assert other.table is tt
