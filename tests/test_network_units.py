"""Pieces of the SIL network that need no running network (a few seconds in all).

* the recorder reads each message's stamp from its CDR bytes;
* the truth the sensors node rebuilds from the truth topics equals the plant's outputs, and the
  sensor models give the same measurements on it;
* stage times of the tow point trajectory; matching expectations of the launcher;
* one-line errors for bad network options and bad node parameters.
"""
import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from test_network_support import CASE1, REPO, TRIM, run_tow_sil
from tow_msgs_py import convert as C
from tow_msgs_py import topics as TP
from tow_sim import wire
from tow_sim.closedloop import ClosedLoop
from tow_sim.core.atmosphere import G0
from tow_sim.core.config import load_scenario
from tow_sim.launch import expectations, published_rates, topology
from tow_sim.nodes.common import WireTruth, stage_times, truth_from_messages, tug_samples
from tow_sim.nodes.plant_node import scene_message
from tow_sim.nodes.recorder_node import stamp_reader


@pytest.fixture(scope="module")
def loop():
    cfg = load_scenario(CASE1, ["sim.duration_s=0.2"])
    lp = ClosedLoop(cfg)
    for _ in range(7):                      # a non-trivial state, off the trim
        out = lp.observe()
        lp.advance(lp.control(lp.sense(out))[0] + np.array([0.01, -0.02, 0.015]))
    return lp


def test_recorder_reads_the_stamp_of_every_contract_type(loop):
    out = loop.observe()
    t_ns = 1_234_567_891               # seconds and nanoseconds both non-zero
    t7 = C.tick_ns(7, 100)
    msgs = [wire.clock_message(t_ns), *wire.tug_messages(out.tug, t_ns),
            *wire.plant_state_messages(out, t_ns), wire.cable_points_message(out, t_ns),
            *wire.sensor_messages(loop.sense(out), t_ns), wire.surface_cmd_message([0.1, 0, 0], t_ns),
            wire.status_message({"mode": "x"}, t_ns),
            (TP.TUG_TRAJECTORY, C.tow_point_trajectory_msg(t7, tug_samples(loop.plant.tug, loop.cfg, 7))),
            (TP.SCENE, scene_message(out, t_ns, 1.76)),
            (TP.DIAGNOSTICS, C.diagnostic_array_msg(t_ns, [{"name": "a", "level": "OK"}])),
            (TP.FAULTS, C.diagnostic_array_msg(t_ns, [{"name": "f1", "level": "WARN"}]))]
    seen = set()
    for topic, m in msgs:
        read = stamp_reader(TP.topic(topic).type)
        assert read(serialize_message(m)) == (t7 if topic == TP.TUG_TRAJECTORY else t_ns), topic
        seen.add(topic)
    assert seen == set(TP.CONTRACT_TOPICS) - {TP.AUTOPILOT_COMMAND}
    # no stamp in the operator command: the recorder uses the latest /clock
    assert stamp_reader("std_msgs/msg/String")(serialize_message(C.autopilot_command_msg("scas"))) is None
    from visualization_msgs.msg import MarkerArray
    assert stamp_reader("visualization_msgs/msg/MarkerArray")(serialize_message(MarkerArray())) is None


def test_cdr_groups_decode_to_the_wire_messages(loop):
    """The nodes publish tow_msgs_py.fastcdr bytes; they decode to what tow_sim.wire builds."""
    from rclpy.serialization import deserialize_message

    from tow_sim.nodes.common import cable_points_cdr, plant_state_cdr, sensor_cdr, tug_cdr
    out = loop.observe()
    meas = loop.sense(out)
    t_ns = C.tick_ns(7, 100)
    pairs = [(tug_cdr(out.tug, t_ns), wire.tug_messages(out.tug, t_ns)),
             (plant_state_cdr(out, t_ns), wire.plant_state_messages(out, t_ns)),
             ([cable_points_cdr(out, t_ns)], [wire.cable_points_message(out, t_ns)]),
             (sensor_cdr(meas, t_ns), wire.sensor_messages(meas, t_ns))]
    n = 0
    for fast, slow in pairs:
        assert [t for t, _ in fast] == [t for t, _ in slow]
        for (topic, data), (_t, msg) in zip(fast, slow):
            assert deserialize_message(data, TP.topic(topic).msg_class) == msg, topic
            n += 1
    assert n == 11


def _truth_via_wire(loop, out):
    t_ns = C.tick_ns(loop.k, loop.rate)
    msgs = dict(wire.plant_state_messages(out, t_ns) + [wire.cable_points_message(out, t_ns)])
    return truth_from_messages(
        out.t, loop.plant.tug.state(out.t), C.parse_odometry(msgs[TP.TARGET_ODOM]),
        C.parse_accel(msgs[TP.TARGET_ACCEL]), C.parse_wrench(msgs[TP.CABLE_TENSION]),
        C.parse_cable_points(msgs[TP.CABLE_POINTS]), C.parse_reel_state(msgs[TP.REEL_STATE]),
        C.parse_surfaces(msgs[TP.TARGET_SURFACES]), loop.cfg.vehicle.attach_point_body_m, G0)


def test_truth_rebuilt_from_the_truth_topics_equals_the_plant_outputs(loop):
    out = loop.observe()
    tr = _truth_via_wire(loop, out)
    # exact: signed permutations of the wire (positions, velocities, forces, rates)
    for f in ("veh_pos_ned", "veh_acc_ned", "veh_omega_body", "veh_omega_dot_body", "node_pos_ned",
              "force_on_tug_ned", "surfaces"):
        assert np.array_equal(getattr(tr, f), getattr(out, f)), f
    assert tr.cable_phi_t == out.cable_phi_t and tr.cable_theta_t == out.cable_theta_t
    assert tr.reel_length == out.reel_length and tr.n_masses == out.n_masses
    # through the ENU/FLU quaternion (products with sqrt(2)/2): round-off only
    for f in ("veh_quat", "veh_euler", "veh_vel_ned", "specific_force_body"):
        a, b = getattr(tr, f), getattr(out, f)
        assert np.max(np.abs(a - b)) <= 1e-13 * max(1.0, np.max(np.abs(b))), f
    assert abs(out.cable_phi_t) + abs(out.veh_omega_body).sum() > 0     # a moving state
    with pytest.raises(AttributeError, match="not carried by the truth topics"):
        _ = tr.alpha


def test_sensor_models_measure_the_same_on_the_wire_truth(loop):
    out = loop.observe()
    from tow_sim.core.sensors import Sensors
    a = Sensors(loop.cfg.sensors, loop.rate, 3)
    b = Sensors(loop.cfg.sensors, loop.rate, 3)
    ma, mb = a.sample(out), b.sample(_truth_via_wire(loop, out))
    for f in dataclasses.fields(ma):
        x, y = np.asarray(getattr(ma, f.name), float), np.asarray(getattr(mb, f.name), float)
        assert np.allclose(x, y, rtol=1e-12, atol=1e-12), f.name


def test_stage_times_cover_the_period_in_order():
    cfg = load_scenario(TRIM)
    for k in (0, 1, 37):
        st = stage_times(cfg, k)
        ns = [a for a, _t in st]
        assert len(st) == 2 * 5 + 1 and ns == sorted(set(ns))
        assert ns[0] == C.tick_ns(k, 100) and ns[-1] == C.tick_ns(k + 1, 100)
        assert all(b - a == 1_000_000 for a, b in zip(ns, ns[1:]))      # h/2 = 1 ms
    eu = load_scenario(TRIM, ["sim.integrator=euler"])
    assert len(stage_times(eu, 3)) == 6


def test_tow_point_samples_cross_the_wire_exactly_and_a_deviation_is_seen():
    """The plant compares the tug node's samples with its own: equal after the ENU round trip,
    and any change (value or time) is detected."""
    cfg = load_scenario(str(REPO / "config" / "scenarios" / "tug_turn.yaml"))
    from tow_sim.core.tug import Tug
    from tow_sim.nodes.common import trajectory_deviation
    tug = Tug(cfg.tug, G0)
    k = int(round(3.3 * cfg.sim.control_rate_hz))           # inside the turn transition (2-5 s)
    mine = tug_samples(tug, cfg, k)
    wire_back = C.parse_tow_point_trajectory(C.tow_point_trajectory_msg(C.tick_ns(k, 100), mine))["samples"]
    assert trajectory_deviation(mine, wire_back) == (True, 0.0)
    assert np.any(np.abs(mine[3][3]) > 0)                    # a non-trivial acceleration
    bent = [(t, p.copy(), v, a) for t, p, v, a in wire_back]
    bent[5][1][1] += 1e-9
    ok, dev = trajectory_deviation(mine, bent)
    assert ok and 0 < dev < 2e-9
    shifted = [(t + 1, p, v, a) for t, p, v, a in wire_back]
    assert trajectory_deviation(mine, shifted)[0] is False
    assert trajectory_deviation(mine, wire_back[:-1])[0] is False


def test_the_plants_byte_check_of_the_tug_trajectory_accepts_only_the_same_samples():
    """The plant's fast cross-check (common.same_trajectory_bytes): the tug node's message of
    the same samples is accepted; a sample bent by 1e-9 m, another stamp, a truncated message
    and a NaN (equal to itself in bytes) are not (the plant then decodes and reports)."""
    from tow_msgs_py import fastcdr as X
    from tow_sim.core.tug import Tug
    from tow_sim.nodes.common import same_trajectory_bytes
    cfg = load_scenario(str(REPO / "config" / "scenarios" / "tug_turn.yaml"))
    tug = Tug(cfg.tug, G0)
    k = int(round(3.3 * cfg.sim.control_rate_hz))
    t = C.tick_ns(k, cfg.sim.control_rate_hz)
    mine = tug_samples(tug, cfg, k)
    msg = X.tow_point_trajectory_cdr(t, mine)
    assert same_trajectory_bytes(msg, t, lambda: mine)
    bent = [(ns, list(p), v, a) for ns, p, v, a in mine]
    bent[5][1][1] += 1e-9
    assert not same_trajectory_bytes(X.tow_point_trajectory_cdr(t, bent), t, lambda: mine)
    assert not same_trajectory_bytes(msg, t + 10_000_000, lambda: mine)
    assert not same_trajectory_bytes(msg[:-8], t, lambda: mine)
    assert not same_trajectory_bytes(msg[:3], t, lambda: mine)
    nan = [(ns, list(p), v, a) for ns, p, v, a in mine]
    nan[2][1][0] = math.nan
    assert not same_trajectory_bytes(X.tow_point_trajectory_cdr(t, nan), t, lambda: nan)


def test_launcher_waits_for_the_recorder_and_every_consumer():
    e = expectations(topology(True, True), external_fc=False, sensors=True)
    assert e["plant"]["pub"][TP.TARGET_ODOM] == 2           # sensors + recorder
    assert e["plant"]["pub"][TP.CLOCK] == 2                 # tug + recorder
    assert e["sensors"]["pub"][TP.SENSOR_IMU] == 2          # autopilot + recorder
    assert e["recorder"]["sub"][TP.DIAGNOSTICS] == 5         # every node, the recorder too
    assert e["recorder"]["pub"] == {TP.DIAGNOSTICS: 2}      # its progress: plant + itself
    assert e["plant"]["sub"] == {TP.SURFACE_CMD: 1, TP.TUG_TRAJECTORY: 1, TP.DIAGNOSTICS: 5}
    x = expectations(topology(True, False), external_fc=True, sensors=True)
    assert "autopilot" not in x
    assert x["sensors"]["pub"][TP.SENSOR_IMU] == 2          # external FC + recorder
    assert x["plant"]["sub"][TP.SURFACE_CMD] == 1 and x["recorder"]["sub"][TP.SURFACE_CMD] == 1
    t = expectations(topology(False, True), external_fc=False, sensors=False)
    assert t["plant"]["pub"][TP.CLOCK] == 3                 # tug + autopilot + recorder
    # with use_sim_time every node also has rclpy's TimeSource /clock reader: the count must
    # include them, or it is reached before the explicit readers are matched (tick 0 lost)
    u = expectations(topology(False, True), external_fc=False, sensors=False, use_sim_time=True)
    assert u["plant"]["pub"][TP.CLOCK] == 3 + 4             # + plant, tug, autopilot, recorder
    assert u["tug"]["sub"] == t["tug"]["sub"]               # reader side unchanged
    u = expectations(topology(True, True), external_fc=False, sensors=True, use_sim_time=True)
    assert u["plant"]["pub"][TP.CLOCK] == 2 + 5


def test_published_rates_follow_the_record_section_unless_the_sensors_need_every_tick():
    trim = load_scenario(TRIM)
    r = published_rates(trim, sensors=False)
    assert r[TP.CABLE_POINTS] == trim.record.cable_rate_hz == 20.0 and r[TP.TARGET_ODOM] == 100.0
    case1 = load_scenario(CASE1)
    r = published_rates(case1, sensors=True)
    assert r[TP.CABLE_POINTS] == 100.0 and r[TP.SCENE] == 10.0 and r[TP.AUTOPILOT_STATUS] == 10.0


@pytest.mark.parametrize("setting,key", [("network.failsafe=drop", "network.failsafe"),
                                         ("network.lockstep_timeout_s=-1", "network.lockstep_timeout_s"),
                                         ("network.bogus=1", "network.bogus")])
def test_bad_network_option_is_a_one_line_error(setting, key):
    r = run_tow_sil("run", TRIM, "--mode", "lockstep", "--out", "/tmp/tow-sil-never", "--set", setting,
                    timeout=120)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in r.stderr


def test_clock_rate_below_the_control_rate_is_refused(tmp_path):
    r = run_tow_sil("run", TRIM, "--mode", "lockstep", "--out", tmp_path, "--set",
                    "record.clock_rate_hz=50", timeout=120)
    assert r.returncode == 2 and "record.clock_rate_hz" in r.stderr and "Traceback" not in r.stderr


def test_node_with_a_bad_parameter_file_exits_with_one_line(tmp_path):
    p = tmp_path / "plant.yaml"
    p.write_text('/**:\n  ros__parameters:\n    scenario: "/nonexistent/scenario.yaml"\n')
    r = subprocess.run([sys.executable, "-m", "tow_sim.nodes.plant_node", "--ros-args",
                        "--params-file", str(p)], capture_output=True, text=True, timeout=120,
                       cwd=str(REPO))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    errs = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert len(errs) == 1 and "/nonexistent/scenario.yaml" in errs[0]
