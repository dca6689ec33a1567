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
    s.statuses(15)[0]["values"]["kind"] = "changed"          # a copy per status
    assert s.statuses(15)[0]["values"]["kind"] == "bias"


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
