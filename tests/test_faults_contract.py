"""The fault schedule's contract (tow_sim.core.faults; docs/faults.md), without a plant: the tick
windows (start_s <= t_k < end_s), the /tow/faults statuses, the summary's activation and end
times, the schema's error lines (key, fault id, value), the --fault syntax, the cross-checks of a
schedule against the run, the node-kill ticks, the command path of a lockstep tick and which
fault explains a silent tick (docs/network.md).  Every expectation is written from the
documents, not from a run (issue 15, mutation testing).  Pure Python, < 1 s."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from tow_msgs_py import topics as TP
from tow_sim.core import faults as F
from tow_sim.core.faults import FaultConfig, FaultSchedule


def fc(**kw):
    kw.setdefault("id", "x")
    kw.setdefault("start_s", 1.0)
    return FaultConfig(**kw)


# ----------------------------------------------------------------------------- ticks and windows
@pytest.mark.parametrize("rate", [100.0, 50.0, 400.0, 30.0])
def test_tick_on_is_the_first_tick_at_or_after_the_time(rate):
    for k in range(0, 400, 7):
        t = k / rate
        assert F.tick_on(t, rate) == k                         # exactly on a tick
        assert F.tick_on(k * (1.0 / rate), rate) == k          # the same time with another round-off
        assert F.tick_on(t + 1e-9 / rate, rate) == k           # within the round-off allowance
        assert F.tick_on(t + 1e-4 / rate, rate) == k + 1       # just after: the next tick
        if k:
            assert F.tick_on(t - 1e-4 / rate, rate) == k
    assert F.tick_on(0.0, rate) == 0 and F.tick_on(-1.0, rate) == 0


def test_schedule_windows_and_change_ticks():
    fs = [fc(id="a", target="reel", kind="jam", start_s=0.0051, end_s=0.02),
          fc(id="b", target="sensors.tension", kind="nan", start_s=0.5),
          fc(id="c", target="actuators.rudder", kind="bias", value=0.1, start_s=0.3, end_s=0.7)]
    s = FaultSchedule(fs, 100)
    assert len(s) == 3 and s.rate == 100.0 and isinstance(s.rate, float)
    assert s.k_on == [1, 50, 30] and s.k_off == [2, FaultSchedule.OPEN, 70]
    assert FaultSchedule.OPEN > 10 ** 18
    assert s.change_ticks == {1, 2, 50, 30, 70}
    assert [k for k in range(100) if s.changes_at(k)] == [1, 2, 30, 50, 70]
    assert [k for k in range(100) if s.active(2, k)] == list(range(30, 70))
    assert all(s.active(1, k) for k in (50, 10 ** 9)) and not s.active(1, 49)
    assert s.last_tick is None
    s.note(17)
    assert s.last_tick == 17
    assert s.faults == tuple(fs)


def test_describe_lists_the_fault_and_its_set_parameters():
    d = F.describe(fc(id="g", target="sensors.imu.gyro", kind="bias", value=0.25, axis="q", start_s=2.0, end_s=3.5))
    assert d == {"target": "sensors.imu.gyro", "kind": "bias", "start_s": 2.0, "end_s": 3.5, "value": 0.25, "axis": "q"}
    d = F.describe(fc(target="reel", kind="runaway", rate_m_s=-1.5, start_s=0.0))
    assert d == {"target": "reel", "kind": "runaway", "start_s": 0.0, "end_s": "open", "rate_m_s": -1.5}


def test_statuses_scheduled_active_ended():
    fs = [fc(id="a", target="sensors.tension", kind="bias", value=2.0, start_s=0.1, end_s=0.2),
          fc(id="b", target="cable", kind="break", start_s=0.15)]
    s = FaultSchedule(fs, 100.0)
    want = {9: ("OK", "scheduled", "OK", "scheduled"), 10: ("WARN", "active", "OK", "scheduled"),
            15: ("WARN", "active", "WARN", "active"), 19: ("WARN", "active", "WARN", "active"),
            20: ("OK", "ended", "WARN", "active"), 10 ** 6: ("OK", "ended", "WARN", "active")}
    for k, (la, ma, lb, mb) in want.items():
        a, b = s.statuses(k)
        assert (a["level"], a["message"], b["level"], b["message"]) == (la, ma, lb, mb), k
        assert a["name"] == "a" and a["hardware_id"] == "sensors.tension"
        assert b["name"] == "b" and b["hardware_id"] == "cable"
        assert a["values"] == F.describe(fs[0]) and b["values"] == F.describe(fs[1])
    # built once per set of phases, the same read-only statuses returned for each tick of it
    assert s.statuses(15) is s.statuses(19) and s.statuses(15) is not s.statuses(10)
    with pytest.raises(TypeError):
        s.statuses(15)[0]["values"]["kind"] = "changed"
    with pytest.raises(TypeError):
        s.statuses(15)[0]["level"] = "ERROR"
    assert s.statuses(15)[0]["values"]["kind"] == "bias" and s.statuses(15)[0]["level"] == "WARN"
    assert F.describe(fs[0])["kind"] == "bias"


def _summary(faults, last, rate=100.0):
    s = FaultSchedule(faults, rate)
    if last is not None:
        s.note(last)
    rows, warns = s.summary()
    return {r["id"]: r for r in rows}, warns


def test_summary_activation_and_end_times():
    fs = [fc(id="inside", target="sensors.tension", kind="bias", value=5.0, start_s=0.2, end_s=0.5),
          fc(id="open", target="reel", kind="jam", start_s=0.3),
          fc(id="cut", target="actuators.elevator", kind="hardover", direction=-1, start_s=0.8, end_s=2.0),
          fc(id="late", target="sensors.imu.gyro", kind="nan", start_s=1.5),
          fc(id="empty", target="sensors.imu.gyro", kind="stuck", start_s=0.101, end_s=0.105),
          fc(id="edge", target="sensors.imu.accel", kind="scale", factor=2.0, start_s=0.99)]
    rows, warns = _summary(fs, 99)                  # a run of 1 s at 100 Hz: ticks 0..99
    assert list(rows) == ["inside", "open", "cut", "late", "empty", "edge"]
    r = rows["inside"]
    assert (r["activated_s"], r["ended_s"], r["active_ticks"]) == (0.2, 0.5, 30)
    assert r["target"] == "sensors.tension" and r["kind"] == "bias" and r["start_s"] == 0.2 and r["end_s"] == 0.5
    assert r["parameters"] == {"value": 5.0}
    r = rows["open"]                                # open-ended: no end time
    assert (r["activated_s"], r["ended_s"], r["active_ticks"]) == (0.3, None, 70) and r["parameters"] == {}
    r = rows["cut"]                                 # the run ended inside the window: no end time
    assert (r["activated_s"], r["ended_s"], r["active_ticks"]) == (0.8, None, 20)
    assert r["parameters"] == {"direction": -1}
    r = rows["edge"]                                # the last tick only
    assert (r["activated_s"], r["ended_s"], r["active_ticks"]) == (0.99, None, 1)
    for name in ("late", "empty"):                  # after the run / a window without a tick
        assert (rows[name]["activated_s"], rows[name]["ended_s"], rows[name]["active_ticks"]) == (None, None, 0)
    assert warns == ["fault 'late' (sensors.imu.gyro nan) never became active (window [1.5, None) s)",
                     "fault 'empty' (sensors.imu.gyro stuck) never became active (window [0.101, 0.105) s)"]
    # the window ends on the last tick + 1: ended at that tick's time
    rows, _ = _summary([fc(id="e", target="reel", kind="jam", start_s=0.5, end_s=1.0)], 99)
    assert (rows["e"]["ended_s"], rows["e"]["active_ticks"]) == (1.0, 50)
    # the run's last tick is the window's second-last: not ended within the run
    rows, _ = _summary([fc(id="e", target="reel", kind="jam", start_s=0.5, end_s=1.01)], 99)
    assert (rows["e"]["ended_s"], rows["e"]["active_ticks"]) == (None, 50)
    # no tick ran at all: nothing became active
    rows, warns = _summary([fc(id="z", target="reel", kind="jam", start_s=0.0)], None)
    assert rows["z"]["activated_s"] is None and rows["z"]["active_ticks"] == 0 and len(warns) == 1
    # a fault starting at tick 0 of a run with only tick 0
    rows, warns = _summary([fc(id="z", target="reel", kind="jam", start_s=0.0)], 0)
    assert (rows["z"]["activated_s"], rows["z"]["active_ticks"], warns) == (0.0, 1, [])
    # 50 Hz: times in seconds of that rate
    rows, _ = _summary([fc(id="h", target="reel", kind="jam", start_s=0.1, end_s=0.3)], 49, rate=50.0)
    assert (rows["h"]["activated_s"], rows["h"]["ended_s"], rows["h"]["active_ticks"]) == (0.1, 0.3, 10)


def test_fault_rng_depends_on_seed_and_id_only():
    def draw(seed, fid):
        return F.fault_rng(seed, fid).standard_normal(8)
    assert np.array_equal(draw(3, "n1"), draw(3, "n1"))
    assert not np.allclose(draw(3, "n1"), draw(4, "n1"))
    assert not np.allclose(draw(3, "n1"), draw(3, "n2"))
    # not one of the sensors' own streams (SeedSequence(seed).spawn(k)) nor the bare seed's
    own = [np.random.default_rng(c).standard_normal(8) for c in np.random.SeedSequence(3).spawn(16)]
    own.append(np.random.default_rng(3).standard_normal(8))
    assert not any(np.allclose(draw(3, "n1"), o) for o in own)


# ----------------------------------------------------------------------------- the schema
def _err(**kw):
    with pytest.raises(ValueError) as ei:
        fc(**kw).validate()
    return str(ei.value)


def test_every_kind_of_the_table_validates_with_its_required_parameters():
    vals = {"value": 0.5, "rate": 0.1, "factor": 0.5, "sigma": 0.01, "ticks": 2, "direction": 1,
            "rate_m_s": 1.0, "probability": 0.2, "axis": None, "position_rad": 0.01}
    targets = {"sensors": "sensors.tension", "actuators": "actuators.rudder", "reel": "reel", "cable": "cable",
               "link": "link./tow/sensors/imu", "node": "node.tug"}
    for (grp, kind), (req, _opt) in F.KINDS.items():
        fc(target=targets[grp], kind=kind, **{p: vals[p] for p in req}).validate()
    fc(target="sensors.cable_angle", kind="bias", value=1.0, axis="theta_t", end_s=2.0).validate()
    fc(target="actuators.aileron", kind="stuck", position_rad=0.01).validate()
    fc(target="actuators.aileron", kind="hardover", direction=-1).validate()
    fc(target="reel", kind="runaway", rate_m_s=-2.0, end_s=1.5).validate()


def test_schema_errors_name_the_key_the_fault_and_the_value():
    assert _err(id="", target="reel", kind="jam") == "id: fault '': must be a non-empty name ('')"
    assert _err(id="  ", target="reel", kind="jam") == "id: fault '  ': must be a non-empty name ('  ')"
    m = _err(target="sensors.gps", kind="bias", value=1.0)
    assert m == (f"target: fault 'x': unknown target (known: {', '.join(F.target_names())}) ('sensors.gps')")
    assert F.target_names() == ["sensors.imu.gyro", "sensors.imu.accel", "sensors.vertical_gyro", "sensors.tension",
                                "sensors.cable_angle", "actuators.aileron", "actuators.elevator", "actuators.rudder",
                                "reel", "cable", "link./<topic>", "node.<name>"]
    assert _err(target="reel", kind="stuck") == "kind: fault 'x': target reel has the kinds ['jam', 'runaway'] ('stuck')"
    assert _err(target="actuators.elevator", kind="drift", rate=1.0) == (
        "kind: fault 'x': target actuators.elevator has the kinds ['bias', 'effectiveness', 'hardover', 'stuck'] ('drift')")
    assert _err(target="sensors.tension", kind="scale") == "factor: fault 'x': sensors.tension scale needs factor (missing)"
    assert _err(target="sensors.tension", kind="bias", value=1.0, sigma=0.5) == (
        "sigma: fault 'x': sensors.tension bias takes value, axis (0.5)")
    assert _err(target="sensors.tension", kind="dropout", axis="x") == (
        "axis: fault 'x': sensors.tension dropout takes no parameters ('x')")
    assert _err(target="reel", kind="jam", value=0.0) == "value: fault 'x': reel jam takes no parameters (0.0)"
    assert _err(target="reel", kind="jam", start_s=2.0, end_s=2.0) == "end_s: fault 'x': must be after start_s = 2.0 (2.0)"
    assert _err(target="reel", kind="jam", start_s=2.0, end_s=1.0) == "end_s: fault 'x': must be after start_s = 2.0 (1.0)"
    fc(target="reel", kind="jam", start_s=2.0, end_s=2.0001).validate()
    assert _err(target="sensors.vertical_gyro", kind="nan", axis="psi") == (
        "axis: fault 'x': sensors.vertical_gyro has the axes ['phi', 'theta'] ('psi')")
    for tgt, axes in F.SENSOR_TARGETS.items():
        for a in axes[1]:
            fc(target=tgt, kind="stuck", axis=a).validate()
    assert _err(target="cable", kind="break", end_s=3.0) == (
        "end_s: fault 'x': a cable break is permanent (the cable does not mend): no end_s (3.0)")
    assert _err(target="actuators.rudder", kind="hardover", direction=0) == "direction: fault 'x': must be +1 or -1 (0)"
    assert _err(target="actuators.rudder", kind="hardover", direction=2) == "direction: fault 'x': must be +1 or -1 (2)"
    assert _err(target="reel", kind="runaway", rate_m_s=0.0) == "rate_m_s: fault 'x': a runaway needs a non-zero rate (0.0)"
    assert _err(target="link./tow/nope", kind="drop", probability=0.5) == (
        "target: fault 'x': link.<topic> needs a contract topic ('link./tow/nope')")
    for t in TP.CONTRACT_TOPICS:
        fc(target=f"link.{t}", kind="duplicate").validate()
    assert _err(target="node.plant", kind="kill") == (
        "target: fault 'x': node.<name> may kill ['autopilot', 'sensors', 'tug'] ('node.plant')")
    assert _err(target="node.sensors", kind="kill", end_s=2.0) == "end_s: fault 'x': a killed node stays dead (no end_s) (2.0)"
    fc(target="actuators.aileron", kind="effectiveness", factor=0.0, end_s=2.0).validate()


def test_group_of_every_target():
    for t in F.SENSOR_TARGETS:
        assert F.group_of(t) == "sensors"
    for t in F.ACTUATOR_TARGETS:
        assert F.group_of(t) == "actuators"
    assert (F.group_of("reel"), F.group_of("cable")) == ("reel", "cable")
    assert F.group_of("link./tow/sensors/imu") == "link" and F.group_of("node.tug") == "node"
    for bad in ("link.", "link/tow", "nodes.x", "sensors", "actuators", "", "Reel"):
        assert F.group_of(bad) == "", bad
    assert F.ACTUATOR_TARGETS == {"actuators.aileron": 0, "actuators.elevator": 1, "actuators.rudder": 2}


# ----------------------------------------------------------------------------- --fault
def test_fault_option_parses_yaml_scalars_and_refuses_the_rest():
    P = F.parse_fault_option
    assert P(" id=a ,, target=reel,kind=jam ,start_s=1.5,") == {"id": "a", "target": "reel", "kind": "jam", "start_s": 1.5}
    assert P("id=n,ticks=3,sigma=1.0e-3,axis=,end_s=2") == {"id": "n", "ticks": 3, "sigma": 0.001, "axis": "", "end_s": 2}
    assert P("a=b=c") == {"a": "b=c"}
    assert math.isnan(P("value=.nan")["value"])
    for text in ("", " , ,"):
        with pytest.raises(ValueError) as ei:
            P(text)
        assert str(ei.value) == "empty fault"
    for text, msg in (("", "empty fault"), (" , ,", "empty fault"), ("id=a,start_s", "expected key=value, got 'start_s'"),
                      ("=3", "empty key in '=3'"), (" =3", "empty key in '=3'"),
                      ("id=a,id=b", "key 'id' given twice"), ("id=[1]", "value of 'id' must be a scalar ('[1]')"),
                      ("v={a: 1}", "value of 'v' must be a scalar ('{a: 1}')"),
                      ("v=[1", "value of 'v' is not a YAML scalar ('[1')"), ("v=a: b: c", "is not a YAML scalar")):
        with pytest.raises(ValueError) as ei:
            P(text)
        assert msg in str(ei.value), (text, str(ei.value))


# ----------------------------------------------------------------------------- schedule vs run
def _run(duration=10.0, rate=100.0, sensors=True, cable=True, limits=(0.04, 0.35, 0.3)):
    return SimpleNamespace(sim=SimpleNamespace(duration_s=duration, control_rate_hz=rate),
                           sensors=object() if sensors else None, cable=SimpleNamespace(attached=cable),
                           actuator=SimpleNamespace(limits_rad=limits))


def test_check_schedule_cross_checks_against_the_run():
    ok = [fc(id="a", target="sensors.tension", kind="bias", value=1.0, start_s=0.0, end_s=10.0),
          fc(id="b", target="link./tow/sensors/imu", kind="drop", probability=0.5, start_s=9.99),
          fc(id="c", target="node.autopilot", kind="kill", start_s=5.0),
          fc(id="d", target="actuators.rudder", kind="stuck", position_rad=-0.3, start_s=1.0),
          fc(id="e", target="actuators.aileron", kind="stuck", start_s=1.0),
          fc(id="f", target="cable", kind="break", start_s=2.0),
          fc(id="g", target="node.sensors", kind="kill", start_s=5.0),
          fc(id="h", target="sensors.imu.gyro", kind="bias", value=1.0, start_s=0.0, end_s=10.0 + 1e-10)]
    assert F.check_schedule(ok, _run()) == []
    bad = [fc(id="a", target="reel", kind="jam", start_s=10.0),
           fc(id="a", target="reel", kind="jam", start_s=1.0, end_s=10.001),
           fc(id="s", target="sensors.tension", kind="nan", start_s=1.0),
           fc(id="k", target="node.sensors", kind="kill", start_s=1.0),
           fc(id="c", target="cable", kind="break", start_s=1.0),
           fc(id="p", target="actuators.aileron", kind="stuck", position_rad=0.0401, start_s=1.0),
           fc(id="q", target="actuators.elevator", kind="stuck", position_rad=-0.36, start_s=1.0),
           fc(id="r", target="actuators.elevator", kind="stuck", position_rad=0.3, start_s=1.0),
           fc(id="n", target="node.plant", kind="kill", start_s=1.0)]          # not validated: not implemented
    errs = F.check_schedule(bad, _run(sensors=False, cable=False))
    assert errs == [
        (0, "start_s", "fault 'a': starts at or after the end of the run (sim.duration_s = 10.0) (10.0)"),
        (1, "id", "fault 'a': id used twice"),
        (1, "end_s", "fault 'a': ends after the end of the run (sim.duration_s = 10.0) (10.001)"),
        (2, "target", "fault 's': the scenario has no sensors section (sensors.tension)"),
        (3, "target", "fault 'k': the scenario has no sensors section (no sensors node to kill) (node.sensors)"),
        (4, "target", "fault 'c': the run has no cable (cable.attached = false) (cable)"),
        (5, "position_rad", "fault 'p': beyond the surface's position limit (actuator.limits_rad) 0.04 (0.0401)"),
        (6, "position_rad", "fault 'q': beyond the surface's position limit (actuator.limits_rad) 0.35 (-0.36)"),
        (8, "kind", "fault 'n': node.plant kill is not implemented in this build"),
    ]


def test_check_schedule_refuses_a_tick_with_every_sensor_topic_dropped():
    def drop(i, tgt, a, b=None):
        return fc(id=f"d{i}", target=tgt, kind="dropout", start_s=a, end_s=b)
    run = _run(rate=50.0)
    four = [drop(0, "sensors.imu.accel", 1.0, 3.0), drop(1, "sensors.vertical_gyro", 1.1, 3.0),
            drop(2, "sensors.tension", 1.2, 3.0), drop(3, "sensors.cable_angle", 1.3)]
    errs = F.check_schedule(four, run)
    assert errs == [(3, "start_s", "fault 'd3': at t = 1.3 s every sensor topic is in a dropout "
                                   "(nothing for the flight computer to answer)")]
    # the other faults of the list do not shift the indices
    errs = F.check_schedule([fc(id="z", target="reel", kind="jam", start_s=0.5)] + four, run)
    assert [e[0] for e in errs] == [4]
    # reported once, at the first fault whose start is such a tick (here the first of the list)
    errs = F.check_schedule([drop(9, "sensors.cable_angle", 0.5)] + four[:3], run)
    assert [(e[0], e[1]) for e in errs] == [(3, "start_s")] and "t = 1.2 s" in errs[0][2]
    # gyro and accelerometer share the IMU message: two of them are one topic
    imu2 = [drop(0, "sensors.imu.gyro", 1.0, 3.0), drop(4, "sensors.imu.accel", 1.0, 3.0)] + four[1:3]
    assert F.check_schedule(imu2, run) == []
    # no common tick: the fourth starts when the first has ended
    assert F.check_schedule(four[:3] + [drop(3, "sensors.cable_angle", 3.0)], run) == []
    assert F.check_schedule(four[:3], run) == []
    # a dropout of each but the non-dropout kinds do not count
    assert F.check_schedule(four[:3] + [fc(id="n", target="sensors.cable_angle", kind="nan", start_s=1.3)], run) == []


def test_check_schedule_refuses_a_node_killed_twice():
    ks = [fc(id="a", target="node.tug", kind="kill", start_s=1.0), fc(id="b", target="node.autopilot", kind="kill", start_s=1.0),
          fc(id="c", target="node.tug", kind="kill", start_s=2.0), fc(id="d", target="node.autopilot", kind="kill", start_s=3.0),
          fc(id="e", target="node.sensors", kind="kill", start_s=3.0)]
    assert F.check_schedule(ks, _run()) == [(2, "target", "fault 'c': node.tug is killed twice"),
                                            (3, "target", "fault 'd': node.autopilot is killed twice")]
    assert F.check_schedule(ks[:1] + ks[2:3], _run()) == [(1, "target", "fault 'c': node.tug is killed twice")]


def test_kill_tick_of_a_node():
    fs = [fc(id="l", target="link./tow/sensors/imu", kind="drop", probability=1.0, start_s=0.2),
          fc(id="k1", target="node.autopilot", kind="kill", start_s=0.255),
          fc(id="k2", target="node.tug", kind="kill", start_s=0.5)]
    assert F.kill_tick(fs, "node.autopilot", 100.0) == (26, "k1")
    assert F.kill_tick(fs, "node.tug", 50.0) == (25, "k2")
    assert F.kill_tick(fs, "node.sensors", 100.0) == (-1, "")
    assert F.kill_tick(fs, "link./tow/sensors/imu", 100.0) == (-1, "")       # not a kill


# ----------------------------------------------------------------------------- silent ticks
def test_command_path_of_a_lockstep_tick():
    with_sensors = F.command_path_topics(True)
    assert with_sensors[0] == TP.SURFACE_CMD
    assert set(with_sensors) == {TP.SURFACE_CMD, *TP.SENSOR_TOPICS, *TP.subscribed_by("sensors")}
    assert set(TP.SENSOR_TOPICS) <= set(with_sensors) and TP.TARGET_ODOM in with_sensors
    assert TP.AUTOPILOT_COMMAND not in with_sensors and len(set(with_sensors)) == len(with_sensors)
    assert F.command_path_topics(False) == (TP.SURFACE_CMD, TP.CLOCK)


def test_silence_explainer_names_the_fault_that_holds_the_tick():
    link = "link." + TP.SENSOR_TENSION
    fs = [fc(id="dup", target=link, kind="duplicate", start_s=0.1, end_s=0.9),        # never silences
          fc(id="drop", target=link, kind="drop", probability=0.5, start_s=0.2, end_s=0.3),
          fc(id="late", target="link." + TP.SURFACE_CMD, kind="delay", ticks=2, start_s=0.4, end_s=0.45),
          fc(id="off", target="link." + TP.TUG_ODOM, kind="drop", probability=1.0, start_s=0.5, end_s=0.6),  # not on the path
          fc(id="gone", target="sensors.vertical_gyro", kind="dropout", start_s=0.6, end_s=0.65),
          fc(id="nan", target="sensors.tension", kind="nan", start_s=0.7, end_s=0.75),
          fc(id="tug", target="node.tug", kind="kill", start_s=0.8),
          fc(id="ap", target="node.autopilot", kind="kill", start_s=0.95)]
    ex = F.SilenceExplainer(fs, 100.0, sensors=True)
    assert ex
    got = {k: ex(k) for k in range(0, 120)}
    want = {**{k: "drop" for k in range(20, 30)}, **{k: "late" for k in range(40, 45)},
            **{k: "gone" for k in range(60, 65)}, **{k: "ap" for k in range(95, 120)}}
    assert got == {k: want.get(k) for k in range(120)}
    assert ex(10 ** 12) == "ap"
    # a sensors-node kill, and without a sensors node the sensor topics are not on the path
    ex = F.SilenceExplainer([fc(id="s", target="node.sensors", kind="kill", start_s=0.5)], 100.0, sensors=True)
    assert (ex(49), ex(50), ex(999)) == (None, "s", "s")
    ex = F.SilenceExplainer([fs[1]], 100.0, sensors=False)
    assert not ex and ex(25) is None
    ex = F.SilenceExplainer([fc(id="c", target="link." + TP.CLOCK, kind="delay", ticks=1, start_s=0.1, end_s=0.2)],
                            100.0, sensors=False)
    assert ex and (ex(9), ex(10), ex(19), ex(20)) == (None, "c", "c", None)
    assert not F.SilenceExplainer([], 100.0, sensors=True)
    # overlapping windows: the first in the list
    ex = F.SilenceExplainer([fs[4], fc(id="ap2", target="node.autopilot", kind="kill", start_s=0.0)], 100.0, True)
    assert (ex(0), ex(60), ex(70)) == ("ap2", "gone", "ap2")


# ----------------------------------------------------------------------------- sensor faults
def _vals(rng):
    T = rng.normal(size=3) * 100.0
    return [tuple(rng.normal(size=3)), tuple(rng.normal(size=3) * 9.0), tuple(rng.normal(size=2)),
            (*T, float(np.sqrt(T @ T))), tuple(rng.normal(size=2))]


def _drive(faults, n=60, rate=100.0, seed=5, data_seed=1):
    """(nominal, faulted, missing) per tick k = 0..n-1 of SensorFaults.apply (as Sensors.sample calls it)."""
    sf = F.SensorFaults(faults, rate, seed)
    rng = np.random.default_rng(data_seed)
    nom, out, miss = [], [], []
    for k in range(n):
        v = _vals(rng)
        nom.append(v)
        w = list(v)
        miss.append(sf.apply(k, w))
        out.append(w)
    return nom, out, miss


def test_sensor_fault_kinds_are_their_definitions():
    """docs/faults.md: bias adds value, drift rate (t_k - t_on) with t_on the first active tick,
    scale multiplies, stuck holds the first active tick's output, delay gives the nominal output
    `ticks` periods earlier (the first one until there is history), nan; only in the window and
    only on the fault's axis; the tension's magnitude follows its components."""
    fs = [fc(id="b", target="sensors.imu.gyro", kind="bias", value=0.3, axis="q", start_s=0.1, end_s=0.2),
          fc(id="d", target="sensors.vertical_gyro", kind="drift", rate=2.0, start_s=0.105, end_s=0.3),
          fc(id="s", target="sensors.cable_angle", kind="scale", factor=-1.5, start_s=0.2, end_s=0.25),
          fc(id="h", target="sensors.imu.accel", kind="stuck", axis="z", start_s=0.3, end_s=0.4),
          fc(id="l", target="sensors.tension", kind="delay", ticks=3, axis="y", start_s=0.0, end_s=0.5),
          fc(id="n", target="sensors.cable_angle", kind="nan", axis="phi_t", start_s=0.4)]
    nom, out, miss = _drive(fs)
    assert all(m == () for m in miss)
    for k in range(60):
        w, f, v, T, an = nom[k]
        ow, of, ov, oT, oan = out[k]
        assert ow == ((w[0], w[1] + 0.3, w[2]) if 10 <= k < 20 else w), k
        assert ov == pytest.approx((v[0] + 2.0 * (k / 100 - 0.11), v[1] + 2.0 * (k / 100 - 0.11)), rel=1e-12, abs=1e-15) \
            if 11 <= k < 30 else ov == v, k
        assert of == ((f[0], f[1], nom[30][1][2]) if 30 <= k < 40 else f), k
        back = nom[max(k - 3, 0)][3][1] if k < 50 else T[1]
        assert oT[:3] == (T[0], back, T[2]), k
        assert oT[3] == pytest.approx(math.sqrt(T[0] ** 2 + back ** 2 + T[2] ** 2), rel=1e-15), k
        if 20 <= k < 25:
            assert oan == (-1.5 * an[0], -1.5 * an[1]), k
        elif k >= 40:
            assert math.isnan(oan[0]) and oan[1] == an[1], k
        else:
            assert oan == an, k


def test_tension_bias_and_drift_without_an_axis_act_along_the_force():
    fs = [fc(id="b", target="sensors.tension", kind="bias", value=25.0, start_s=0.0, end_s=0.1),
          fc(id="d", target="sensors.tension", kind="drift", rate=100.0, start_s=0.1, end_s=0.2),
          fc(id="z", target="sensors.tension", kind="drift", rate=0.0, start_s=0.2, end_s=0.3),
          fc(id="x", target="sensors.tension", kind="bias", value=-4.0, axis="x", start_s=0.3, end_s=0.4)]
    nom, out, _ = _drive(fs, n=40)
    for k in range(40):
        T, oT = np.array(nom[k][3][:3]), np.array(out[k][3][:3])
        mag = np.linalg.norm(T)
        off = 25.0 if k < 10 else 100.0 * (k - 10) / 100.0 if k < 20 else 0.0
        if k < 30:
            assert oT == pytest.approx(T * (1 + off / mag), rel=1e-13), k        # along the measured force
            assert np.linalg.norm(oT) == pytest.approx(mag + off, rel=1e-13), k
        else:
            assert oT == pytest.approx(T + [-4.0, 0.0, 0.0], rel=1e-15), k
        assert out[k][3][3] == pytest.approx(np.linalg.norm(oT), rel=1e-15), k
        assert out[k][:3] == nom[k][:3] and out[k][4] == nom[k][4]
    # no force, no direction: a zero reading stays zero
    sf = F.SensorFaults(fs[:1], 100.0, 0)
    w = [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0), (0.0, 0.0, 0.0, 0.0), (0.0, 0.0)]
    sf.apply(0, w)
    assert w[3] == (0.0, 0.0, 0.0, 0.0)


def test_noise_fault_adds_sigma_times_its_own_normal_stream():
    """Per active tick i and axis j: sigma * z[i n + j], z the standard normals of
    fault_rng(seed, id), n the number of faulted axes; 700 ticks (several of its draws)."""
    fs = [fc(id="g", target="sensors.imu.gyro", kind="noise", sigma=0.05, start_s=0.02, end_s=6.0),
          fc(id="c", target="sensors.cable_angle", kind="noise", sigma=0.2, axis="theta_t", start_s=0.0)]
    nom, out, _ = _drive(fs, n=700, seed=9)
    zg = F.fault_rng(9, "g").standard_normal(3 * 700)
    zc = F.fault_rng(9, "c").standard_normal(700)
    for k in range(700):
        want = [nom[k][0][j] + (0.05 * zg[3 * (k - 2) + j] if 2 <= k < 600 else 0.0) for j in range(3)]
        assert out[k][0] == pytest.approx(want, rel=1e-14, abs=1e-15), k
        assert out[k][4] == pytest.approx((nom[k][4][0], nom[k][4][1] + 0.2 * zc[k]), rel=1e-14), k
    added = np.array([np.subtract(out[k][0], nom[k][0]) for k in range(2, 600)])
    assert added.std() == pytest.approx(0.05, rel=0.1)


def test_delay_before_the_history_fills_gives_the_first_output():
    fs = [fc(id="l", target="sensors.imu.gyro", kind="delay", ticks=4, start_s=0.0),
          fc(id="m", target="sensors.imu.gyro", kind="delay", ticks=1, axis="r", start_s=0.0)]
    nom, out, _ = _drive(fs, n=12)
    for k in range(12):
        p, q, _r = nom[max(k - 4, 0)][0]
        assert out[k][0] == (p, q, nom[max(k - 1, 0)][0][2]), k      # faults of a channel in list order


def test_faults_of_one_channel_act_in_list_order_and_dropout_names_the_topic():
    a = [fc(id="b", target="sensors.vertical_gyro", kind="bias", value=1.0, start_s=0.0),
         fc(id="s", target="sensors.vertical_gyro", kind="scale", factor=3.0, start_s=0.0)]
    nom, out, _ = _drive(a, n=3)
    assert out[1][2] == pytest.approx([(x + 1.0) * 3.0 for x in nom[1][2]], rel=1e-15)
    nom, out, _ = _drive(a[::-1], n=3)
    assert out[1][2] == pytest.approx([x * 3.0 + 1.0 for x in nom[1][2]], rel=1e-15)
    d = [fc(id="g", target="sensors.imu.gyro", kind="dropout", start_s=0.05, end_s=0.1),
         fc(id="a", target="sensors.imu.accel", kind="dropout", start_s=0.07, end_s=0.12),
         fc(id="t", target="sensors.tension", kind="dropout", start_s=0.08, end_s=0.09)]
    nom, out, miss = _drive(d, n=15)
    assert miss == [()] * 5 + [("imu",)] * 3 + [("imu", "tension")] + [("imu",)] * 3 + [()] * 3
    assert out == nom                        # the values are the sensors' (Sensors.sample NaNs them)
    assert not F.SensorFaults([fc(target="reel", kind="jam")], 100.0, 0)
    assert F.SensorFaults(d, 100.0, 0)


def test_stuck_holds_every_axis_and_is_released_after_the_window():
    fs = [fc(id="s", target="sensors.imu.gyro", kind="stuck", start_s=0.03, end_s=0.06)]
    nom, out, _ = _drive(fs, n=10)
    for k in range(10):
        assert out[k][0] == (nom[3][0] if 3 <= k < 6 else nom[k][0]), k


# ----------------------------------------------------------------------------- actuator faults
@pytest.fixture
def plant():
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    # an actuator with a gain error and Eq. (14)'s feed-through (K != 1, eps != 0: the holding
    # command's algebra shows), a reel between 49 and 50.3 m around Case 1's 50 m
    sets = ["actuator.gain=1.1", "actuator.scale_error=0.05", "reel.min_length_m=49.0", "reel.max_length_m=50.3"]
    return ClosedLoop(load_scenario("config/scenarios/case1_lateral_maneuver.yaml", sets)).plant


def _lims(plant):
    from tow_sim.core import dynamics as dyn
    return float(plant.actp[dyn.A_MAXA]), float(plant.actp[dyn.A_MAX]), float(plant.actp[dyn.A_MAX])


def test_actuator_command_faults_are_their_definitions(plant):
    """docs/faults.md: bias c + value clipped to the surface's own limit (the aileron's is
    smaller), hardover direction x limit, in list order, only in the window; the command is
    accepted as any float sequence.  As ClosedLoop does: apply(k) (which selects the command
    stage at the change ticks) before command(k) at every tick."""
    la, le, lr = _lims(plant)
    assert la < le == lr
    fs = [fc(id="ab", target="actuators.aileron", kind="bias", value=0.03, start_s=0.1, end_s=0.2),
          fc(id="eh", target="actuators.elevator", kind="hardover", direction=-1, start_s=0.1, end_s=0.3),
          fc(id="eb", target="actuators.elevator", kind="bias", value=0.05, start_s=0.2, end_s=0.3),
          fc(id="rh", target="actuators.rudder", kind="hardover", direction=1, start_s=0.25),
          fc(id="rb", target="actuators.rudder", kind="bias", value=-0.1, start_s=0.0, end_s=0.26),
          fc(id="re", target="actuators.rudder", kind="effectiveness", factor=0.5, start_s=0.0)]
    pf = F.PlantFaults(fs, 100.0, plant)
    assert pf and pf.has_cmd and pf.lims == (la, le, lr)
    c = np.array([0.02, 0.1, -0.3])
    fwd = {}
    for k in range(40):
        pf.apply(k, plant)                    # first at every tick (ClosedLoop.observe)
        got = pf.command(k, c)
        a = min(la, c[0] + 0.03) if 10 <= k < 20 else c[0]
        e = (max(-le, -le + 0.05) if k >= 20 else -le) if 10 <= k < 30 else c[1]
        r = c[2]
        if k < 26:
            r = max(-lr, r - 0.1)
        if k >= 25:
            r = lr if k >= 26 else max(-lr, lr - 0.1)
        # 3 floats (Plant.set_command takes them as they are)
        assert all(x.__class__ is float for x in got) and list(got) == pytest.approx([a, e, r], rel=1e-15), k
        assert list(pf.command(k, [0.02, 0.1, -0.3])) == list(got)                 # a list
        assert pf.command(k, c.astype(np.float32)) == pytest.approx(got, rel=1e-6)   # another dtype
        fwd[k] = list(got)
    assert c.tolist() == [0.02, 0.1, -0.3]                                           # not modified
    for k in (39, 5, 25, 12, 0, 29, 30, 19, 20):                                     # a function of k
        assert list(pf.command(k, c)) == fwd[k], k
    # the command of a set without a command fault is the FC's, as given
    pf = F.PlantFaults([fs[-1]], 100.0, plant)
    assert pf and not pf.has_cmd and pf.command(5, c) is c
    pf = F.PlantFaults([fc(id="j", target="reel", kind="jam", start_s=0.1)], 100.0, plant)
    assert pf and pf.command(20, c) is c
    pf = F.PlantFaults([fc(id="b", target="actuators.rudder", kind="bias", value=0.1, start_s=0.1)], 100.0, plant)
    assert pf.command(0, c) is c                                     # before the window: the FC's command itself
    assert not F.PlantFaults([fc(id="s", target="sensors.tension", kind="nan", start_s=0.1)], 100.0, plant)
    assert F.PlantFaults([fc(id="c", target="cable", kind="break", start_s=0.1)], 100.0, plant)


def test_stuck_actuator_is_held_at_rest_where_it_is_or_driven_to_its_position(plant):
    """Without a position: at the first active tick the actuator's filter is put at rest at the
    current deflection d = x + eps c (clipped to the limit): x = K c_hold, x' = 0, and the
    holding command c_hold = d / (K + eps) keeps it there.  With one: c_hold = position / (K + eps),
    the state untouched."""
    from tow_sim.core import dynamics as dyn
    la, _le, _lr = _lims(plant)
    K, eps = float(plant.actp[dyn.A_K]), float(plant.actp[dyn.A_EPS])
    ia = 6 * plant.n + 7
    plant.y[ia:ia + 3] = [0.5 * la, 0.2, -0.5]           # the rudder beyond its limit
    plant.y[ia + 3:ia + 6] = [1.0, -2.0, 3.0]
    plant.cmd[:] = [0.01, -0.02, 0.03]
    d = plant.y[ia:ia + 3] + eps * plant.cmd
    fs = [fc(id="a", target="actuators.aileron", kind="stuck", start_s=0.0),
          fc(id="e", target="actuators.elevator", kind="stuck", position_rad=0.1, start_s=0.0, end_s=0.5),
          fc(id="r", target="actuators.rudder", kind="stuck", start_s=0.0)]
    pf = F.PlantFaults(fs, 100.0, plant)
    y_e = plant.y[[ia + 1, ia + 4]].copy()
    pf.apply(0, plant)
    lim = _lims(plant)
    for s, want in ((0, d[0]), (2, -lim[2])):
        c_hold = want / (K + eps)
        assert plant.y[ia + s] == pytest.approx(K * c_hold, rel=1e-15) and plant.y[ia + 3 + s] == 0.0
        assert plant.y[ia + s] + eps * c_hold == pytest.approx(want, rel=1e-14)     # the deflection it had
    assert plant.y[[ia + 1, ia + 4]].tolist() == y_e.tolist()
    got = pf.command(0, np.array([0.3, 0.3, 0.3]))
    assert list(got) == pytest.approx([d[0] / (K + eps), 0.1 / (K + eps), -lim[2] / (K + eps)], rel=1e-15)
    pf.apply(50, plant)
    assert pf.command(50, np.array([0.3, 0.3, 0.3]))[1] == 0.3                           # released at end_s


def test_effectiveness_scales_the_surface_s_derivatives_in_its_window(plant):
    from tow_sim.core import dynamics as dyn
    names = {0: ("V_CLDA",), 1: ("V_CLDE", "V_CMDE"), 2: ("V_CYDR", "V_CNDR")}
    v0 = plant.vehp.copy()
    fs = [fc(id="a", target="actuators.aileron", kind="effectiveness", factor=0.5, start_s=0.1, end_s=0.3),
          fc(id="a2", target="actuators.aileron", kind="effectiveness", factor=0.2, start_s=0.2, end_s=0.4),
          fc(id="e", target="actuators.elevator", kind="effectiveness", factor=-1.0, start_s=0.2),
          fc(id="r", target="actuators.rudder", kind="bias", value=0.01, start_s=0.0)]
    pf = F.PlantFaults(fs, 100.0, plant)
    want = {0: (1.0, 1.0, 1.0), 10: (0.5, 1.0, 1.0), 20: (0.1, -1.0, 1.0), 30: (0.2, -1.0, 1.0), 40: (1.0, -1.0, 1.0)}
    others = [j for j in range(len(v0)) if j not in {getattr(dyn, n) for ns in names.values() for n in ns}]
    for k, facs in want.items():
        pf.apply(k, plant)
        for s, ns in names.items():
            for n in ns:
                j = getattr(dyn, n)
                assert plant.vehp[j] == pytest.approx(v0[j] * facs[s], rel=1e-15), (k, n)
        assert plant.vehp[others].tolist() == v0[others].tolist()
        pf.apply(k + 1, plant)                 # no change between the change ticks
        assert plant.vehp[getattr(dyn, "V_CLDA")] == pytest.approx(v0[getattr(dyn, "V_CLDA")] * facs[0], rel=1e-15)


def test_plant_faults_leave_the_actuator_state_alone_but_at_a_stuck_fault_s_first_tick(plant):
    ia = 6 * plant.n + 7
    plant.y[ia:ia + 6] = [0.01, 0.02, -0.03, 0.4, -0.5, 0.6]
    plant.cmd[:] = [0.01, 0.02, -0.03]
    fs = [fc(id="b", target="actuators.aileron", kind="bias", value=0.01, start_s=0.1, end_s=0.2),
          fc(id="h", target="actuators.elevator", kind="hardover", direction=1, start_s=0.1),
          fc(id="e", target="actuators.rudder", kind="effectiveness", factor=0.5, start_s=0.1),
          fc(id="s", target="actuators.rudder", kind="stuck", start_s=0.3, end_s=0.4)]
    pf = F.PlantFaults(fs, 100.0, plant)
    y0 = plant.y.copy()
    for k in (0, 10, 20, 40):                  # the change ticks other than the stuck fault's start
        pf.apply(k, plant)
        assert plant.y.tolist() == y0.tolist(), k
    pf.apply(30, plant)
    assert plant.y[ia + 5] == 0.0 and plant.y[ia + 2] != y0[ia + 2]
    y1 = plant.y.copy()
    pf.apply(40, plant)                        # the stuck fault's end: released, not re-held
    assert plant.y.tolist() == y1.tolist()


def test_the_faulted_command_from_the_first_tick_and_a_sensor_stage_asked_first_inside_a_window(plant):
    """A fault active from tick 0 acts on the first command (the stage is selected at
    construction), one that starts later from its first tick (apply selects it there) to its
    end; a sensor stage asked first at a tick inside a window applies the fault at once."""
    fs = [fc(id="b", target="actuators.elevator", kind="bias", value=0.01, start_s=0.0, end_s=0.2),
          fc(id="h", target="actuators.aileron", kind="hardover", direction=-1, start_s=0.1, end_s=0.15)]
    c = np.array([0.0, 0.02, 0.0])
    pf = F.PlantFaults(fs, 100.0, plant)
    la = _lims(plant)[0]
    assert list(pf.command(0, c)) == pytest.approx([0.0, 0.03, 0.0])
    for k in range(25):
        pf.apply(k, plant)
        want = [-la if 10 <= k < 15 else 0.0, 0.03 if k < 20 else 0.02, 0.0]
        assert list(pf.command(k, c)) == pytest.approx(want), k
    # asked in any order, without apply (a function of k): inside, before, after the window
    pf = F.PlantFaults([fc(id="w", target="actuators.elevator", kind="bias", value=0.01, start_s=0.1, end_s=0.2)],
                       100.0, plant)
    for k, de in ((15, 0.03), (5, 0.02), (25, 0.02), (12, 0.03), (0, 0.02), (19, 0.03), (20, 0.02), (10, 0.03)):
        assert list(pf.command(k, c)) == pytest.approx([0.0, de, 0.0]), k
    # a fault from tick 1: tick 0 (not a change tick, apply does nothing there) is the FC's command
    pf = F.PlantFaults([fc(id="b1", target="actuators.rudder", kind="bias", value=0.01, start_s=0.01)], 100.0, plant)
    pf.apply(0, plant)
    assert pf.command(0, c) is c
    pf.apply(1, plant)
    assert list(pf.command(1, c)) == pytest.approx([0.0, 0.02, 0.01])
    sf = F.SensorFaults([fc(id="v", target="sensors.vertical_gyro", kind="bias", value=1.0, start_s=0.1, end_s=0.2)], 100.0, 0)
    w = [(0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.5, 0.25), (1.0, 0.0, 0.0, 1.0), (0.0, 0.0)]
    sf.apply(15, w)
    assert w[2] == (1.5, 1.25)
    # the compiled stage is straight-line code (issue 12: no loop per fault and tick)
    assert "for " not in sf.fn.source and "while " not in sf.fn.source and sf.fn.source.startswith("def _stage(")


def test_reel_runaway_to_either_bound_and_held_where_the_window_ends(plant):
    """docs/faults.md: pays out (+) or reels in (-) at rate_m_s from the length it has, up to
    reel.max_length_m / min_length_m; when the window ends the brake holds the length reached."""
    L0 = float(plant.reel(0.0)[0])
    assert L0 == 50.0
    p_before = plant.reel.params.copy()
    fs = [fc(id="out", target="reel", kind="runaway", rate_m_s=0.5, start_s=0.1, end_s=0.3)]
    pf = F.PlantFaults(fs, 100.0, plant)
    plant.t = 0.1
    pf.apply(10, plant)
    assert plant.reel(0.1)[0] == pytest.approx(50.0, rel=1e-12)
    assert plant.reel(0.2)[:2] == pytest.approx((50.05, 0.5), rel=1e-12)
    assert plant.reel(0.7)[:2] == pytest.approx((50.3, 0.0), rel=1e-12)            # the max bound
    plant.t = 0.3
    pf.apply(30, plant)                                                            # the brake
    assert plant.reel(0.3)[:2] == pytest.approx((50.1, 0.0), rel=1e-12)
    assert plant.reel(9.0)[:2] == pytest.approx((50.1, 0.0), rel=1e-12)
    plant.reel.params[:] = p_before
    pf = F.PlantFaults([fc(id="in", target="reel", kind="runaway", rate_m_s=-2.0, start_s=0.0)], 100.0, plant)
    plant.t = 0.0
    pf.apply(0, plant)
    assert plant.reel(0.25)[:2] == pytest.approx((49.5, -2.0), rel=1e-12)
    assert plant.reel(3.0)[:2] == pytest.approx((49.0, 0.0), rel=1e-12)             # the min bound
    plant.reel.params[:] = p_before
    pf = F.PlantFaults([fc(id="slow", target="reel", kind="runaway", rate_m_s=0.2, start_s=0.0)], 100.0, plant)
    pf.apply(0, plant)
    assert plant.reel(1.0)[:2] == pytest.approx((50.2, 0.2), rel=1e-12)
    assert plant.reel(5.0)[:2] == pytest.approx((50.3, 0.0), rel=1e-12)


def test_sensor_faults_after_other_faults_in_the_list_and_a_bounded_delay_history():
    fs = [fc(id="j", target="reel", kind="jam", start_s=0.0),
          fc(id="a", target="actuators.rudder", kind="bias", value=0.1, start_s=0.0),
          fc(id="b", target="sensors.vertical_gyro", kind="bias", value=1.0, start_s=0.0),
          fc(id="l", target="sensors.imu.gyro", kind="delay", ticks=3, start_s=0.0),
          fc(id="m", target="sensors.imu.gyro", kind="delay", ticks=2, axis="p", start_s=0.0)]
    nom, out, _ = _drive(fs, n=200)
    assert out[5][2] == pytest.approx([x + 1.0 for x in nom[5][2]], rel=1e-15)
    sf = F.SensorFaults(fs, 100.0, 0)
    rng = np.random.default_rng(0)
    for k in range(200):
        sf.apply(k, _vals(rng))
    assert [len(h) for h in sf.hist] == [4]          # ticks + 1 of the longest delay, not the run
