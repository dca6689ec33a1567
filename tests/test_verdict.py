"""Verdicts (issue 13): the expect: criteria, their evaluation, `tow-sil check` and `tow-sil run`'s verdict.

Analytic signals check every test's measured value and margin; a real 3 s headless Case 1 run
(~4 s CPU) checks the catalogue on a bag, criteria that must fail, verdict.json, exit codes 0/1/2,
truncated and empty bags.  The headless = lockstep equality is in tests/test_network_lockstep.py.
"""
from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from tow_runtime.config import ConfigError
from tow_sim.verdict import CATALOGUE, Signals, evaluate, parse_criteria

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASE1 = os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml")


def crit(**kw):
    kw.setdefault("id", "c")
    return parse_criteria([kw], "test")[0]


def ev(c, arrays, **kw):
    v = evaluate([c], Signals.from_arrays(arrays), **kw)
    return v, v.results[0]


# ------------------------------------------------------------------ evaluation on analytic signals
T = np.linspace(0.0, 10.0, 1001)


def test_within_max_min_final_rms_measure_and_margin():
    y = 45.0 + 3.0 * np.sin(T)                       # 42 .. 48
    a = {"phi_t_deg": (T, y)}
    v, r = ev(crit(signal="phi_t_deg", within=[40, 50]), a)
    assert r.passed and v.status == "pass"
    assert r.measured[0] == pytest.approx(42.0, abs=1e-3) and r.measured[1] == pytest.approx(48.0, abs=1e-3)
    assert r.margin == pytest.approx(2.0, abs=1e-3)
    v, r = ev(crit(signal="phi_t_deg", within=[43, 50]), a)          # must fail, by ~1 deg
    assert not r.passed and v.status == "fail" and r.margin == pytest.approx(-1.0, abs=1e-3)
    assert "first outside at t = " in r.detail
    # the first sample below 43: sin(t) < -2/3 from t = pi + asin(2/3)
    t_first = float(re.search(r"t = ([0-9.]+) s", r.detail).group(1))
    assert t_first == pytest.approx(math.pi + math.asin(2 / 3), abs=0.011)
    _, r = ev(crit(signal="phi_t_deg", max=47.0), a)
    assert not r.passed and r.measured == pytest.approx(48.0, abs=1e-3) and r.margin == pytest.approx(-1.0, abs=1e-3)
    _, r = ev(crit(signal="phi_t_deg", min=41.0), a)
    assert r.passed and r.margin == pytest.approx(1.0, abs=1e-3)
    _, r = ev(crit(signal="phi_t_deg", final=[45, 46]), a)
    assert r.measured == pytest.approx(45 + 3 * math.sin(10.0)) and not r.passed   # 43.37
    # windows are closed, in simulation time
    _, r = ev(crit(signal="phi_t_deg", from_s=2.0, to_s=4.0, max=100), a)
    assert r.window_s == [2.0, 4.0]
    # RMS of a sine over whole periods: amplitude / sqrt(2)
    tt = np.linspace(0, 2 * math.pi, 100001)
    _, r = ev(crit(signal="roll_deg", rms_max=1.0), {"roll_deg": (tt, 1.2 * np.sin(tt))})
    assert r.measured == pytest.approx(1.2 / math.sqrt(2), rel=1e-4) and r.passed


def test_settles_first_order_settling_time():
    tau = 0.8
    y = 10.0 * (1 - np.exp(-T / tau))                 # |y - 10| <= 0.2 from tau ln 50
    t_set = tau * math.log(50.0)
    _, r = ev(crit(signal="theta_t_deg", settles={"target": 10.0, "tol": 0.2, "by_s": 4.0}), {"theta_t_deg": (T, y)})
    assert r.passed and r.measured == pytest.approx(t_set, abs=1e-3) and r.margin == pytest.approx(4.0 - t_set, abs=1e-3)
    _, r = ev(crit(signal="theta_t_deg", settles={"target": 10.0, "tol": 0.2, "by_s": 3.0}), {"theta_t_deg": (T, y)})
    assert not r.passed and r.margin < 0
    # never inside at the end: "never"
    _, r = ev(crit(signal="theta_t_deg", settles={"target": 11.0, "tol": 0.2, "by_s": 3.0}), {"theta_t_deg": (T, y)})
    assert not r.passed and r.measured is None and "outside" in r.detail


@pytest.mark.parametrize("zeta", [0.3, 0.6])
def test_step_overshoot_and_rise_time_second_order(zeta):
    wn, t0 = 4.0, 1.0
    t = np.linspace(0.0, 12.0, 24001)
    tau = np.clip(t - t0, 0, None)
    wd = wn * math.sqrt(1 - zeta ** 2)
    z = 1 - np.exp(-zeta * wn * tau) * (np.cos(wd * tau) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * tau))
    y = -9.80665 - 1.0 * z                           # f_z from -g to -g - 1
    want = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2))
    a = {"f_z_sensed_mps2": (t, y)}
    _, r = ev(crit(signal="f_z_sensed_mps2", from_s=t0, overshoot_max_pct=want + 1), a)
    assert r.passed and r.measured == pytest.approx(want, abs=0.05)
    _, r = ev(crit(signal="f_z_sensed_mps2", from_s=t0, overshoot_max_pct=want - 1), a)
    assert not r.passed and r.margin == pytest.approx(-1.0, abs=0.05)
    # 10-90 % rise time by root finding on the analytic response
    from scipy.optimize import brentq
    f = lambda s, lev: 1 - math.exp(-zeta * wn * s) * (math.cos(wd * s) + zeta / math.sqrt(1 - zeta ** 2) * math.sin(wd * s)) - lev
    tr = brentq(f, 1e-6, math.pi / wd, args=(0.9,)) - brentq(f, 1e-6, math.pi / wd, args=(0.1,))
    _, r = ev(crit(signal="f_z_sensed_mps2", from_s=t0, rise_time_max_s=tr + 0.01, step_to=-10.80665), a)
    assert r.passed and r.measured == pytest.approx(tr, abs=2e-3)


def test_counters():
    a = {"failsafe_ticks": 0, "rejected_commands": 3}
    v = evaluate(parse_criteria([{"id": "a", "signal": "failsafe_ticks", "equals": 0},
                                 {"id": "b", "signal": "rejected_commands", "max": 2}], "t"), Signals.from_arrays(a))
    assert [r.passed for r in v.results] == [True, False] and v.results[1].measured == 3
    assert v.status == "fail" and v.results[1].margin == -1


def test_evaluation_errors_are_not_failures():
    a = {"phi_t_deg": (T, np.zeros_like(T))}
    # a window outside the signal, a truncated signal (t_end), a signal the bag lacks
    v = evaluate(parse_criteria([{"id": "late", "signal": "phi_t_deg", "from_s": 12.0, "within": [-1, 1]},
                                 {"id": "gap", "signal": "phi_t_deg", "from_s": 3.001, "to_s": 3.002, "within": [-1, 1]},
                                 {"id": "missing", "signal": "tension_tug_N", "max": 1.0}], "t"),
                 Signals.from_arrays(a))
    assert v.status == "error" and [bool(r.error) for r in v.results] == [True, True, True]
    assert "after the signal ends (10 s" in v.results[0].error
    assert "no samples in the window" in v.results[1].error
    v = evaluate([crit(signal="phi_t_deg", within=[-1, 1])], Signals.from_arrays(a), t_end=20.0)
    assert v.status == "error" and "before the end of the run" in v.results[0].error
    # a run that did not complete never passes
    v = evaluate([crit(signal="phi_t_deg", within=[-1, 1])], Signals.from_arrays(a), run_error="node plant died")
    assert v.results[0].passed and v.status == "fail"


@pytest.mark.parametrize("entry, key, text", [
    ({"signal": "phi_deg", "within": [1, 2]}, "expect[0].signal", "unknown signal"),
    ({"signal": "phi_t_deg", "within": [3, 2]}, "expect[0].within", "lo > hi"),
    ({"signal": "phi_t_deg"}, "expect[0]", "exactly one test"),
    ({"signal": "phi_t_deg", "max": 1, "min": 0}, "expect[0].min", "one test per criterion"),
    ({"signal": "phi_t_deg", "within": [1, float("nan")]}, "expect[0].within[1]", "finite"),
    ({"signal": "phi_t_deg", "within": [1, 2, 3]}, "expect[0].within", "2 elements"),
    ({"signal": "phi_t_deg", "from_s": 5, "to_s": 3, "max": 1}, "expect[0].to_s", "> from_s"),
    ({"signal": "phi_t_deg", "to_s": 30, "max": 1}, "expect[0].to_s", "beyond sim.duration_s"),
    ({"signal": "phi_t_deg", "settles": {"target": 0, "tol": 1, "by_s": 25}}, "expect[0].settles.by_s", "beyond"),
    ({"signal": "phi_t_deg", "settles": {"target": 0, "tol": -1, "by_s": 5}}, "expect[0].settles.tol", "> 0"),
    ({"signal": "failsafe_ticks", "from_s": 1, "equals": 0}, "expect[0].from_s", "no window"),
    ({"signal": "failsafe_ticks", "rms_max": 1}, "expect[0].rms_max", "not a test for the counter"),
    ({"signal": "phi_t_deg", "equals": 0}, "expect[0].equals", "only for counters"),
    ({"signal": "phi_t_deg", "overshoot_max_pct": 10}, "expect[0].from_s", "time of the step"),
    ({"signal": "phi_t_deg", "max": 1, "bogus": 2}, "expect[0].bogus", "unknown key"),
])
def test_bad_criteria_name_file_entry_key_and_value(entry, key, text):
    with pytest.raises(ConfigError) as ei:
        parse_criteria([{"id": "x", **entry}], "f.yaml", duration_s=20.0)
    msg = str(ei.value)
    assert msg.startswith(f"f.yaml: {key}: ") and text in msg and "\n" not in msg, msg


def test_duplicate_ids_and_scenario_validation(tmp_path):
    with pytest.raises(ConfigError, match=r"expect\[1\]\.id: duplicate id"):
        parse_criteria([{"id": "a", "signal": "roll_deg", "max": 1}, {"id": "a", "signal": "roll_deg", "min": 0}], "f")
    # in a scenario file: validated with the scenario (its sim.duration_s), naming the file
    p = tmp_path / "s.yaml"
    p.write_text(f"include: {CASE1}\nexpect:\n  - {{id: a, signal: phi_t_deg, from_s: 12, to_s: 21, within: [40, 50]}}\n")
    r = subprocess.run([sys.executable, "-m", "tow_sim.cli", "run", str(p), "--mode", "headless",
                        "--out", str(tmp_path / "o")], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0, r.stderr
    assert f"{p}: expect[0].to_s: beyond sim.duration_s = 20.0 (21.0)" in r.stderr


# ------------------------------------------------------------------ on a real bag
@pytest.fixture(scope="module")
def case1_bag(tmp_path_factory):
    """3 s headless Case 1 (the maneuver starts at 2 s), through the CLI: summary.json has a verdict."""
    out = tmp_path_factory.mktemp("case1_3s")
    crit_ = ("expect=[{id: behind, signal: phi_t_deg, to_s: 2.0, within: [-0.5, 0.5]},"
             " {id: turns, signal: phi_t_deg, from_s: 2.5, min: 0.001},"
             " {id: no_failsafe, signal: failsafe_ticks, equals: 0}]")
    r = subprocess.run([sys.executable, "-m", "tow_sim.cli", "run", CASE1, "--mode", "headless", "--out", str(out),
                        "--set", "sim.duration_s=3", "--set", crit_], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "verdict: PASS (3/3 criteria passed)" in r.stdout
    return out


def check(*args):
    return subprocess.run([sys.executable, "-m", "tow_sim.cli", "check", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT)


def test_run_stores_the_verdict_in_the_summary(case1_bag):
    s = json.loads((case1_bag / "summary.json").read_text())
    v = s["verdict"]
    assert v["status"] == "pass" and v["n_criteria"] == 3
    turns = next(c for c in v["criteria"] if c["id"] == "turns")
    assert turns["measured"] > 0.001 and turns["window_s"][0] == 2.5 and turns["window_s"][1] == 3.0


def test_every_catalogue_signal_on_a_real_bag(case1_bag):
    """Each signal computed from the bag matches an independent reading of its topic with rosbags
    (the contract's ENU/FLU -> the core frames by hand)."""
    from rosbags.highlevel import AnyReader
    from pathlib import Path
    from tow_sim.analysis.run import load_run
    sig = Signals.from_run(load_run(str(case1_bag)))
    for name, spec in CATALOGUE.items():
        s = sig.get(name)
        if spec.kind == "series":
            assert s.t.size > 10 and np.all(np.isfinite(s.y)), name
    raw = {}
    with AnyReader([Path(case1_bag / "run.mcap")]) as rd:
        for con, ts, data in rd.messages():
            raw.setdefault(con.topic, []).append(rd.deserialize(data, con.msgtype))
    odo = raw["/tow/target/odom"]
    # rates: body FLU -> FRD (p, -q, -r), in deg/s
    w = np.array([[m.twist.twist.angular.x, -m.twist.twist.angular.y, -m.twist.twist.angular.z] for m in odo])
    for j, ax in enumerate("pqr"):
        assert np.allclose(sig.get(f"{ax}_deg_s").y, np.degrees(w[:, j]), atol=1e-12), ax
    # roll = REP-103 roll, pitch = -REP-103 pitch (interfaces.md 1.2)
    q = np.array([[m.pose.pose.orientation.w, m.pose.pose.orientation.x, m.pose.pose.orientation.y,
                   m.pose.pose.orientation.z] for m in odo])
    roll = np.degrees(np.arctan2(2 * (q[:, 0] * q[:, 1] + q[:, 2] * q[:, 3]), 1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2)))
    pitch = -np.degrees(np.arcsin(np.clip(2 * (q[:, 0] * q[:, 2] - q[:, 3] * q[:, 1]), -1, 1)))
    assert np.allclose(sig.get("roll_deg").y, roll, atol=1e-9)
    assert np.allclose(sig.get("pitch_deg").y, pitch, atol=1e-9)
    # vehicle below the tug: ENU z up
    tug = raw["/tug/odom"]
    dz = np.array([t.pose.pose.position.z - m.pose.pose.position.z for t, m in zip(tug, odo)])
    assert np.allclose(sig.get("vehicle_below_tug_m").y, dz, atol=1e-9)
    ten = raw["/tow/cable/tension"]
    assert np.allclose(sig.get("tension_tug_N").y,
                       [math.hypot(m.wrench.force.x, m.wrench.force.y, m.wrench.force.z) for m in ten])
    ca = raw["/tow/sensors/cable_angle"]
    assert np.allclose(sig.get("phi_t_sensed_deg").y, np.degrees([m.vector.x for m in ca]))
    assert np.allclose(sig.get("theta_t_sensed_deg").y, np.degrees([m.vector.y for m in ca]))
    # the truth cable angles from the points agree with the sensor (ideal sensors here) at common stamps
    tp, ph = sig.get("phi_t_deg").t, sig.get("phi_t_deg").y
    ts_, phs = sig.get("phi_t_sensed_deg").t, sig.get("phi_t_sensed_deg").y
    k = np.searchsorted(ts_, tp[:-1])
    assert np.allclose(ph[:-1], phs[k], atol=1e-6)
    th = sig.get("theta_t_deg").y
    assert np.allclose(th[:-1], sig.get("theta_t_sensed_deg").y[k], atol=1e-6) and abs(th[0] - 45.0) < 1e-6
    sc = raw["/tow/autopilot/surface_cmd"]
    for j, n in enumerate(("aileron", "elevator", "rudder")):
        want = [m.position[list(m.name).index(n)] for m in sc]
        assert np.allclose(sig.get(f"{n}_cmd_deg").y, np.degrees(want)), n
    L = raw["/tow/reel/state"]
    assert np.allclose(sig.get("reel_length_m").y, [m.position[0] for m in L]) and abs(sig.get("reel_length_m").y[0] - 50) < 1e-9
    nz = sig.get("n_z_g").y
    assert abs(nz[0] - math.cos(math.radians(sig.get("pitch_deg").y[0]))) < 0.05   # ~1 g in near-level trim
    assert sig.get("failsafe_ticks").value == 0 and sig.get("failsafe_ticks").source == "summary.json"


def test_check_table_verdict_json_and_exit_codes(case1_bag, tmp_path):
    # default criteria: the scenario file of summary.json with the run's overrides
    (case1_bag / "verdict.json").unlink(missing_ok=True)
    r = check(case1_bag)
    assert r.returncode == 0, r.stderr
    assert "verdict: PASS (3/3" in r.stdout and re.search(r"turns\s+phi_t_deg\s+2\.5-3\s", r.stdout)
    doc = json.loads((case1_bag / "verdict.json").read_text())
    assert doc["status"] == "pass" and len(doc["criteria"]) == 3
    # a verdict.json already there is not replaced silently: exit 2, one line, the file as it was
    before = (case1_bag / "verdict.json").read_bytes()
    r = check(case1_bag, "--expect", tmp_path / "not_read.yaml")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "already exists" in r.stderr
    assert "--overwrite" in r.stderr and (case1_bag / "verdict.json").read_bytes() == before
    r = check(case1_bag, "--overwrite")
    assert r.returncode == 0 and json.loads((case1_bag / "verdict.json").read_text())["status"] == "pass"
    # a criterion the run cannot meet fails with its measured value and exit 1
    ex = tmp_path / "expect.yaml"
    ex.write_text(yaml.safe_dump({"expect": [
        {"id": "ok", "signal": "reel_length_m", "within": [49.999, 50.001]},
        {"id": "too_soon", "signal": "phi_t_deg", "from_s": 2.5, "within": [40.0, 50.0]}]}))
    r = check(case1_bag, "--expect", ex, "--out", tmp_path / "v")
    assert r.returncode == 1, r.stdout + r.stderr
    line = next(x for x in r.stdout.splitlines() if x.startswith("too_soon"))
    doc = json.loads((tmp_path / "v" / "verdict.json").read_text())
    bad = next(c for c in doc["criteria"] if c["id"] == "too_soon")
    assert not bad["passed"] and bad["measured"][1] < 40.0 and bad["margin"] < -30 and "FAIL" in line
    assert f"{bad['measured'][0]:.5g}" in line
    assert doc["status"] == "fail" and "verdict: FAIL (1/2" in r.stdout
    # bad input: exit 2 with one line
    ex.write_text("expect:\n  - {id: a, signal: nope_deg, max: 1}\n")
    r = check(case1_bag, "--expect", ex, "--overwrite")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "expect[0].signal" in r.stderr
    ex.write_text("expect:\n  - {id: a, signal: phi_t_deg, from_s: 5.0, max: 1}\n")      # beyond the 3 s bag
    r = check(case1_bag, "--expect", ex, "--out", tmp_path / "v", "--overwrite")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "criterion a (phi_t_deg)" in r.stderr
    r = check(tmp_path / "nothing_here.mcap", "--expect", ex)
    assert r.returncode == 2 and "not found" in r.stderr


def test_check_refuses_truncated_and_empty_bags(case1_bag, tmp_path):
    from tow_msgs_py.bag import BagWriter
    data = (case1_bag / "run.mcap").read_bytes()
    d = tmp_path / "cut"
    d.mkdir()
    (d / "run.mcap").write_bytes(data[: len(data) // 2])
    r = check(d, "--scenario", CASE1, "--set", "sim.duration_s=3", "--set", "expect=[{id: a, signal: roll_deg, max: 5}]")
    assert r.returncode == 2 and "truncated bag" in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    e = tmp_path / "empty"
    e.mkdir()
    with BagWriter(str(e / "run.mcap")):
        pass
    r = check(e, "--scenario", CASE1)
    assert r.returncode == 2 and "no messages" in r.stderr, r.stderr
    # a bag without the topic a signal needs: exit 2, naming the topic
    from tow_msgs_py.bag import read_raw
    o = tmp_path / "reel_only"
    o.mkdir()
    with BagWriter(str(o / "run.mcap")) as w:
        w.add_topic("/tow/reel/state", "sensor_msgs/msg/JointState")
        for topic, _ty, t_ns, _p, raw in read_raw(str(case1_bag / "run.mcap"), topics=["/tow/reel/state"]):
            w.write_raw(topic, raw, t_ns)
    r = check(o, "--scenario", CASE1, "--set", "sim.duration_s=3",
              "--set", "expect=[{id: a, signal: reel_length_m, final: [49, 51]}, {id: b, signal: tension_tug_N, max: 1e9}]")
    assert r.returncode == 2 and "criterion b (tension_tug_N)" in r.stderr and "/tow/cable/tension" in r.stderr, r.stderr
    assert re.search(r"^a\s.*pass", r.stdout, re.M), r.stdout


def test_a_shortened_run_skips_the_criteria_beyond_its_end(case1_bag):
    """--set sim.duration_s=3 on Case 1: its criteria after 12 s are skipped (said so), the one
    over 0-2 s and the counters are evaluated; the file's own 20 s would refuse a window past 20 s."""
    r = check(case1_bag, "--scenario", CASE1, "--set", "sim.duration_s=3", "--overwrite")
    assert r.returncode == 0, r.stdout + r.stderr
    assert re.search(r"^phi_t_45_by_12s\s.*skip", r.stdout, re.M) and re.search(r"^starts_behind_p\s.*pass", r.stdout, re.M)
    assert "skipped (beyond the shortened run)" in r.stdout


def test_docs_list_the_catalogue():
    text = open(os.path.join(ROOT, "docs", "verdict.md"), encoding="utf-8").read()
    rows = {m.group(1): m.group(2) for m in re.finditer(r"^\| `([a-z_A-Z0-9]+)` \| ([^|]+) \| (series|counter) \|", text, re.M)}
    assert set(rows) == set(CATALOGUE)
    for name, spec in CATALOGUE.items():
        assert rows[name].strip() == (spec.unit or "-"), name


def test_wrapped_phi_t_reads_a_station_regained_after_a_full_turn_near_zero():
    """phi_t_sensed_wrapped_deg: the sensed Phi_T wrapped to [-180, 180); the unwrapped signal of
    the same record keeps the turn (faults_reel_jam.yaml: -360 deg on station)."""
    from types import SimpleNamespace
    from tow_sim.verdict.signals import CATALOGUE
    import numpy as np
    t = np.linspace(0.0, 3.0, 7)
    phi = np.radians([0.0, -170.0, 179.0, 10.0, -0.5, 0.8, 359.0 - 360.0 * 2])
    class Series(SimpleNamespace):
        def __len__(self):
            return len(self.t)
    run = SimpleNamespace(cable_angle=Series(t=t, phi_t=phi))
    _t, wrapped = CATALOGUE["phi_t_sensed_wrapped_deg"].fn(run)
    assert np.allclose(wrapped, [0.0, -170.0, -181.0 + 360.0, 10.0, -0.5, 0.8, -1.0])
    assert np.all((wrapped >= -180.0) & (wrapped < 180.0))
    _t, unwrapped = CATALOGUE["phi_t_sensed_deg"].fn(run)
    assert unwrapped[2] == pytest.approx(-181.0) and unwrapped[-1] == pytest.approx(-361.0)  # continuous: keeps the turns
