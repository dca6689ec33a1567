"""Autopilot mode logic: MA cosine blend (Eq. 21), SKA geometry, washout, phase-in, transitions,
trim table, and the rule that the autopilot consumes only Measurements."""
import ast
import dataclasses
import json
import math
import os
import pathlib

import numpy as np
import pytest

from tow_autopilot.core.autopilot import Autopilot
from tow_autopilot.core.config import AutopilotConfig, StationkeepingConfig
from tow_autopilot.core.maneuver import CosineBlend, phase_in
from tow_autopilot.core.stationkeeping import Stationkeeper
from tow_autopilot.core.trimtable import TrimTable
from tow_runtime.types import AutopilotCommand, Measurements

PHI = [-0.2, 0.0, 0.4, 0.8]
THETA = [0.3, 0.5, 0.7]


def _f(phi, th, k):
    return k * (0.01 + 0.02 * phi - 0.03 * th)


def table_dict():
    fields = {}
    for name, k in (("aileron_rad", 0.1), ("elevator_rad", 1.0), ("rudder_rad", -2.0), ("alpha_rad", 0.5),
                    ("beta_rad", -0.5), ("tension_tug_N", 1e4), ("tension_vehicle_N", 0.9e4)):
        fields[name] = [[[_f(p, t, k) for t in THETA] for p in PHI]]
    fields["elevator_rad"][0][3][2] = None        # no trim at (0.8, 0.7)
    return {"speeds_mps": [100.0], "phi_t_rad": PHI, "theta_t_rad": THETA, "fields": fields, "meta": {"synthetic": True}}


@pytest.fixture
def table(tmp_path):
    p = tmp_path / "trim.json"
    p.write_text(json.dumps(table_dict()))
    return TrimTable.load(str(p))


def meas(t=0.0, **kw):
    d = dict(t=t, p=0.0, q=0.0, r=0.0, fx=0.0, fy=0.0, fz=0.0, phi=0.0, theta=0.0, tension_N=0.0, phi_t=0.0, theta_t=0.5)
    d.update(kw)
    return Measurements(**d)


def test_trim_table_interpolation(table):
    # multilinear interpolation of a multilinear function is exact
    assert table.lookup(100.0, 0.1, 0.4, "elevator_rad") == pytest.approx(_f(0.1, 0.4, 1.0))
    assert table.lookup(130.0, 0.1, 0.4, "rudder_rad") == pytest.approx(_f(0.1, 0.4, -2.0))
    assert table.lookup(100.0, 1.0, 0.4, "elevator_rad") is None            # outside the grid
    assert table.lookup(100.0, 0.79, 0.69, "elevator_rad") is None          # nearest corner has no trim
    v = table.lookup(100.0, 0.5, 0.6, "elevator_rad")                       # one far corner missing
    assert v is not None and abs(v - _f(0.5, 0.6, 1.0)) < 0.01
    assert table.trim(100.0, 0.79, 0.69) is None


def test_trim_table_rejects_bad_shape(tmp_path):
    d = table_dict()
    d["fields"]["aileron_rad"] = [[[0.0]]]
    with pytest.raises(ValueError):
        TrimTable(d)


def test_ma_cosine_blend_equals_eq21(table):
    # SKA gains 0: after the maneuver delta_c2 is exactly the new trim delta_2
    cfg = AutopilotConfig(stationkeeping=StationkeepingConfig(K_PhiT_rad_per_rad=0.0, K_T_rad_per_N=0.0))
    ap = Autopilot(cfg, trim_table=table)
    off = dict(scas_roll=False, scas_pitch=False, scas_yaw=False)
    cmd0 = AutopilotCommand(mode="scas", **off)
    m0 = meas(phi_t=0.0, theta_t=0.5)
    ap.step(0.0, m0, cmd0)
    d1 = np.array([_f(0.0, 0.5, k) for k in (0.1, 1.0, -2.0)])
    assert ap.last.as_array() == pytest.approx(d1)                # initial trim from the table at the measured point
    t_cmd, t0, tM = 1.0, 0.5, 4.0
    cmd = AutopilotCommand(mode="maneuver", phi_t_rad=0.4, theta_t_rad=0.3, maneuver_time_s=tM, delay_s=t0, **off)
    d2 = np.array([_f(0.4, 0.3, k) for k in (0.1, 1.0, -2.0)])
    t1 = t_cmd + t0
    for k in range(100, 800):
        t = k * 0.01
        sc = ap.step(t, m0, cmd if t >= t_cmd else cmd0)
        if t < t_cmd:
            continue
        if t <= t1:
            expect = d1
        elif t >= t1 + tM:
            expect = d2
        else:
            expect = 0.5 * (d2 - d1) * (1 - math.cos(math.pi * (t - t1) / tM)) + d1     # Eq. (21)
        assert sc.as_array() == pytest.approx(expect, abs=1e-12), t
    st = ap.status()
    assert st.values["ma_t1_s"] == pytest.approx(t1) and st.values["ma_tM_s"] == tM


def test_cosine_blend_and_phase_in():
    b = CosineBlend([0.0], [2.0], 1.0, 4.0)
    assert b.value(0.0)[0] == 0.0 and b.value(3.0)[0] == pytest.approx(1.0) and b.value(9.0)[0] == 2.0
    assert phase_in(0.5, 0.0, 1.0) == pytest.approx(0.5) and phase_in(2.0, 0.0, 1.0) == 1.0


def test_transitions_recorded(table):
    ap = Autopilot(AutopilotConfig(phase_in_s=1.0), trim_table=table)
    m = meas()
    ap.step(0.0, m)
    ap.step(0.5, m, AutopilotCommand(mode="scas", scas_pitch=False))
    ap.step(1.0, m, AutopilotCommand(mode="maneuver", phi_t_rad=0.4, theta_t_rad=0.5, maneuver_time_s=2.0))
    for k in range(101, 600):
        ap.step(k * 0.01, m, AutopilotCommand(mode="maneuver", phi_t_rad=0.4, theta_t_rad=0.5, maneuver_time_s=2.0))
    tr = ap.status().transitions
    kinds = [(x["what"], x["from"], x["to"]) for x in tr]
    assert ("scas_pitch", "on", "off") in kinds
    assert ("scas_pitch", "off", "on") in kinds
    assert ("mode", "scas", "maneuver") in kinds
    assert ("mode", "maneuver", "stationkeep") in kinds
    assert any(k[0] == "phase_in" for k in kinds)
    t_ms = [x["t"] for x in tr if x["to"] == "stationkeep"][0]
    assert t_ms == pytest.approx(3.0, abs=0.011)
    assert ap.status().mode == "stationkeep"
    assert ap.status().as_flat_dict()["phase_in_factor"] == 1.0


def test_mission_from_yaml(tmp_path, table):
    from tow_runtime.config import load_config
    p = tmp_path / "ap.yaml"
    p.write_text("rate_hz: 100\nmission:\n  - {t_s: 0.0, mode: scas}\n"
                 "  - {t_s: 0.2, mode: maneuver, phi_t_deg: 20, theta_t_deg: 30, maneuver_time_s: 0.5}\n")
    cfg = load_config(AutopilotConfig, str(p))
    ap = Autopilot(cfg, trim_table=table)
    for k in range(100):
        ap.step(k * 0.01, meas())
    tos = [x["to"] for x in ap.status().transitions if x["what"] == "mode"]
    assert tos == ["maneuver", "stationkeep"]
    p.write_text("mission:\n  - {t_s: 0.0, mode: maneuver}\n")
    with pytest.raises(ValueError):
        load_config(AutopilotConfig, str(p))


def test_ska_geometry_signs():
    sk = Stationkeeper(StationkeepingConfig(K_PhiT_rad_per_rad=1.0, K_T_rad_per_N=1.0))
    # below the tug (Phi_T = 0), target further clockwise (towards -y): push left -> negative rudder
    c = sk.corrections(0.0, 100.0, 0.1, 100.0)
    assert c[2] == pytest.approx(-0.1) and c[1] == pytest.approx(0.0)
    # at Phi_T = 90 deg (left side), increasing Phi_T means moving up: positive elevator (lift up)
    c = sk.corrections(math.pi / 2, 100.0, math.pi / 2 + 0.1, 100.0)
    assert c[1] == pytest.approx(0.1) and abs(c[2]) < 1e-12
    # below the tug with too little tension: pull outward = down: negative elevator
    c = sk.corrections(0.0, 90.0, 0.0, 100.0)
    assert c[1] == pytest.approx(-10.0) and abs(c[2]) < 1e-12
    # on the left side (Phi_T = 90 deg) outward is -y: negative rudder
    c = sk.corrections(math.pi / 2, 90.0, math.pi / 2, 100.0)
    assert c[2] == pytest.approx(-10.0)


def test_washout_stops_scas_fighting_a_steady_acceleration():
    cfg = AutopilotConfig()
    m = meas(fz=-30.0)                    # the cable-towed vehicle pulls a steady N_z
    a = Autopilot(cfg)
    for k in range(500):
        a.step(k * 0.01, m, AutopilotCommand(mode="scas"))
    grow = abs(a.delta_c1[1])
    b = Autopilot(cfg)
    for k in range(500):
        b.step(k * 0.01, m, AutopilotCommand(mode="stationkeep", phi_t_rad=0.0, theta_t_rad=0.5))
    assert grow > 0.05                    # raw integral action fights the steady N_z
    assert abs(b.delta_c1[1]) < 1e-3     # washed out: no long-term response


def test_antiwindup_freezes_integrator():
    cfg = AutopilotConfig()
    ap = Autopilot(cfg)
    for k in range(3000):
        ap.step(k * 0.01, meas(fz=0.0), AutopilotCommand(mode="scas", nz_cmd_mps2=-500.0))
    st = ap.status().values
    assert st["saturated_pitch"] == 1.0 and st["pitch_integrator_frozen"] == 1.0
    assert ap.last.elevator == pytest.approx(cfg.limits.elevator_max_rad)
    x = st["pitch_integrator"]
    # reverse the error: the command leaves the limit without a long unwinding delay
    for k in range(3000, 3050):
        ap.step(k * 0.01, meas(fz=0.0), AutopilotCommand(mode="scas", nz_cmd_mps2=+500.0))
    assert ap.last.elevator < cfg.limits.elevator_max_rad
    assert abs(x) < 1.0


def test_autopilot_consumes_only_measurements():
    from tow_sim.core.types import PlantOutputs
    ap = Autopilot(AutopilotConfig())
    with pytest.raises(TypeError):
        ap.step(0.0, object.__new__(PlantOutputs))
    # the autopilot package never imports the plant (or rclpy) in its cores
    core = pathlib.Path(__file__).resolve().parents[1] / "src/tow_autopilot/tow_autopilot/core"
    for f in core.glob("*.py"):
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for n in names:
                assert not n.startswith(("tow_sim", "rclpy")), (f.name, n)


def test_initial_trim_argument_is_delta_c2():
    off = dict(scas_roll=False, scas_pitch=False, scas_yaw=False)
    ap = Autopilot(AutopilotConfig(), initial_trim_rad=(0.0, 0.033, -0.001))
    sc = ap.step(0.0, meas(), AutopilotCommand(mode="scas", **off))
    assert sc.as_array() == pytest.approx([0.0, 0.033, -0.001])
    assert ap.status().values["trim_source"] == "initial_trim_rad"
