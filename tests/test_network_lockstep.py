"""Lockstep SIL network: a closed-loop run of 5 node processes against the headless reference.

One fixture starts two lockstep runs of Case 1 (3 s: the mission's maneuver starts at 2 s) with
the same seed at the same time, one in each network.composition (a: processes, every node its
own process; b: bench, tug/plant/sensors/recorder in one process), on the two domains their
launchers lease, samples every socket of their processes while they run, and makes the headless
run of the same scenario.  Both agree with the headless run, and with each other message for
message (determinism across the compositions).
Wall time: ~15-25 s for the fixture (2 cores), the checks are instantaneous.
"""
import math
import threading
import time

import numpy as np
import pytest

from test_network_support import (CASE1, inet_sockets, is_loopback, node_pids, raw_by_topic,
                                  rosbags_read, run_tow_sil, shared, start_tow_sil, summary)
from tow_msgs_py import convert as C
from tow_msgs_py import topics as TP

DURATION = 3.0
# faults (docs/faults.md) of every place they act: sensor outputs (a seeded noise, a bias, a
# dropout: the topic is not published for 10 ticks), the actuator command and the vehicle's
# control derivatives, and a cable break at P for the last 0.5 s (the plant core changes its
# chain); headless and lockstep must agree with them too
FAULTS = ["id=gn,target=sensors.imu.gyro,kind=noise,sigma=0.002,start_s=0.5",
          "id=vg,target=sensors.vertical_gyro,kind=bias,axis=phi,value=0.005,start_s=1.0,end_s=2.5",
          "id=cd,target=sensors.cable_angle,kind=dropout,start_s=1.5,end_s=1.6",
          "id=eb,target=actuators.elevator,kind=bias,value=0.002,start_s=1.2,end_s=2.0",
          "id=re,target=actuators.rudder,kind=effectiveness,factor=0.5,start_s=0.8,end_s=3.0",
          "id=cb,target=cable,kind=break,start_s=2.5"]
DROPPED = {TP.SENSOR_CABLE_ANGLE: 10}
COMPOSITIONS = ("processes", "bench")       # run a, run b
SETS = ["--set", f"sim.duration_s={DURATION}"] + [a for f in FAULTS for a in ("--fault", f)]


def _make_runs(base):
    dirs = [base / "a", base / "b"]
    procs = [start_tow_sil("run", CASE1, "--mode", "lockstep", "--out", d, "--seed", 7, "--quiet",
                           *SETS, "--set", f"network.composition={comp}")
             for d, comp in zip(dirs, COMPOSITIONS)]
    sockets = {}
    done = threading.Event()

    def sample():
        pids = {}
        while not done.is_set():
            for d in dirs:
                if d not in pids and (d / "nodes.json").exists():
                    try:
                        info = node_pids(d, timeout=1.0)
                    except (TimeoutError, ValueError):
                        continue
                    pids[d] = [info["launcher"], *info["nodes"].values()]
            for d, plist in pids.items():
                for pid in plist:
                    for s in inet_sockets(pid):
                        sockets.setdefault((str(d), pid), set()).add(s)
            time.sleep(0.2)
        sockets["_pids"] = pids

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    head = base / "headless"
    # truth topics at every tick, as the network (with a sensors node) publishes them: the verdict
    # signals of both bags then have the same samples (test_verdicts_agree_with_headless)
    hres = run_tow_sil("run", CASE1, "--mode", "headless", "--out", head, "--seed", 7, "--quiet", *SETS,
                       "--set", "record.cable_rate_hz=100")
    outs = [p.communicate(timeout=240) for p in procs]
    done.set()
    th.join(timeout=5)
    assert hres.returncode == 0, hres.stderr
    for p, (o, e) in zip(procs, outs):
        assert p.returncode == 0, e
    pids = sockets.pop("_pids")
    return {"dirs": [str(d) for d in dirs], "summaries": [summary(d) for d in dirs],
            "headless": str(head), "headless_summary": summary(head),
            "sockets": [[list(k), sorted(map(list, v))] for k, v in sockets.items()],
            "pids": {str(k): v for k, v in pids.items()}}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    return shared(tmp_path_factory, "lockstep", _make_runs)


def test_closed_loop_run_of_five_nodes_completes(runs):
    s = runs["summaries"][0]
    assert s["ok"] and s["error"] is None and s["mode"] == "lockstep"
    assert set(s["nodes"]) == {"recorder", "plant", "tug", "sensors", "autopilot"}
    assert all(n["exit_code"] == 0 and n["done"] for n in s["nodes"].values())
    assert s["sim_time_s"] == pytest.approx(DURATION)
    assert s["missed_deadlines"] == 0 and s["rejected_commands"] == 0 and s["lockstep_timeouts"] == 0
    assert s["tug_trajectory"] == {"missing": 0, "mismatch": 0, "max_deviation": 0.0}
    assert s["recorder_complete"] is True


def test_every_node_clock_is_the_simulation_clock(runs):
    """use_sim_time (the default): each node's ROS time at the end is the last /clock stamp,
    i.e. the simulation time (t_N, or t_(N-1) for a node that stopped reading just before)."""
    for s in runs["summaries"]:
        for name, n in s["nodes"].items():
            assert n["ros_time_s"] is not None, name
            assert DURATION - 0.0201 <= n["ros_time_s"] <= DURATION + 1e-9, (name, n["ros_time_s"])


def test_each_node_reports_its_own_cpu(runs):
    """summary.json nodes.<n>.node_cpu_s: a node's own share of its process's main thread
    (composed: its callbacks; the plant, which drives the loop, the rest), threads_cpu_s: the
    process's other (DDS) threads.  In the bench process the shares differ per node and add up,
    with the threads, to the process's CPU; in one-node processes the share is the process's
    main thread."""
    a, b = runs["summaries"]
    for name, n in a["nodes"].items():
        assert 0 < n["node_cpu_s"] <= n["cpu_run_s"] + 1e-6, name
        assert n["node_cpu_s"] + n["threads_cpu_s"] == pytest.approx(n["cpu_run_s"], abs=1e-3)
    bench = {r: n for r, n in b["nodes"].items() if n["process"] == "bench"}
    assert set(bench) == {"plant", "tug", "sensors", "recorder"}
    shares = {r: n["node_cpu_s"] for r, n in bench.items()}
    assert all(v > 0 for v in shares.values()) and len(set(shares.values())) == 4, shares
    proc = bench["recorder"]["cpu_run_s"]          # the process's last report (its last node)
    total = sum(shares.values()) + bench["recorder"]["threads_cpu_s"]
    assert 0.7 * proc <= total <= proc + 1e-3, (shares, proc)
    # the node's work is its own: the tug's 1 message per tick costs less than the sensors' 4
    assert shares["tug"] < shares["sensors"], shares


def test_bag_holds_every_topic_at_its_rate(runs):
    s = runs["summaries"][0]
    bag = rosbags_read(s["bag"])
    n = int(round(DURATION * 100))
    # published by someone in this run (the network's topology: this run has sensors, our
    # autopilot and faults): every contract topic but the operator command
    from tow_sim.launch import topology
    published = {t for ent in topology(True, True, faults=True).values() for t in ent["pub"]}
    assert published == set(TP.CONTRACT_TOPICS) - {TP.AUTOPILOT_COMMAND}
    assert set(bag) == published
    assert {t.name for t in TP.TOPICS if t.when == "faults"} == {TP.FAULTS}
    for topic, rate in s["published_rates_hz"].items():
        stamps = [t for t, _m in bag[topic]]
        per_tick = topic in (TP.TUG_TRAJECTORY, TP.SURFACE_CMD, TP.AUTOPILOT_STATUS) \
            or topic in TP.SENSOR_TOPICS
        # the truth at t_0..t_N (N+1), per-period topics at t_0..t_N-1
        expected = int(round(DURATION * rate)) + (0 if per_tick else 1) - DROPPED.get(topic, 0)
        assert len(stamps) == expected, topic
        assert len(set(stamps)) == len(stamps), topic
        step = int(round(1e9 / rate))
        assert all(t % step == 0 for t in stamps), topic
    assert len(bag[TP.CLOCK]) == n + 1
    # every message is stamped with its log time
    for _t, m in bag[TP.TARGET_ODOM][:3]:
        assert m.header.frame_id == TP.MAP


def _series(bag_path, topic, parse):
    rows = raw_by_topic(bag_path)[topic]
    cls = TP.topic(topic).msg_class
    from rclpy.serialization import deserialize_message
    return {t: parse(deserialize_message(d, cls)) for t, d in rows}


@pytest.mark.parametrize("i", [0, 1], ids=COMPOSITIONS)
def test_lockstep_agrees_with_headless(runs, i):
    """Vehicle position and Phi_T of the lockstep run (either composition) against the headless
    run.  Not bit-exact: the vehicle attitude crosses the wire as an ENU/FLU quaternion (a
    product with sqrt(2)/2 terms, ~1 ulp), so the sensors node's specific force and attitude
    differ from the headless ones by ~1e-16 relative; the closed loop carries that along.
    Bound: 1e-6 relative."""
    assert runs["summaries"][i]["composition"] == COMPOSITIONS[i]
    lk = runs["summaries"][i]["bag"]
    hd = runs["headless_summary"]["bag"]
    pos_l = _series(lk, TP.TARGET_ODOM, lambda m: C.parse_odometry(m)["pos_ned"])
    pos_h = _series(hd, TP.TARGET_ODOM, lambda m: C.parse_odometry(m)["pos_ned"])
    assert set(pos_l) == set(pos_h) and len(pos_l) == int(DURATION * 100) + 1
    worst = max(np.linalg.norm(pos_l[t] - pos_h[t]) / np.linalg.norm(pos_h[t]) for t in pos_h)
    assert worst < 1e-6
    ang_l = _series(lk, TP.SENSOR_CABLE_ANGLE, lambda m: C.parse_cable_angle(m)["phi_t"])
    ang_h = _series(hd, TP.SENSOR_CABLE_ANGLE, lambda m: C.parse_cable_angle(m)["phi_t"])
    assert set(ang_l) == set(ang_h)
    span = max(abs(v) for v in ang_h.values()) + math.radians(1.0)
    assert max(abs(ang_l[t] - ang_h[t]) for t in ang_h) < 1e-6 * span
    # the faults: the same activation times and /tow/faults messages in both runs; the dropout
    # reached the autopilot core as missing samples (held) in both
    assert sl_faults(runs["summaries"][i]) == sl_faults(runs["headless_summary"])
    assert [f["activated_s"] for f in runs["headless_summary"]["faults"]] == [0.5, 1.0, 1.5, 1.2, 0.8, 2.5]
    fa = _series(lk, TP.FAULTS, repr)
    assert fa == _series(hd, TP.FAULTS, repr) and len(fa) == 9          # 2.5 s: vg ends, cb starts
    # the cable break: no force on the tug from 2.5 s in both runs, before it the cable pulls
    ten_l = _series(lk, TP.CABLE_TENSION, lambda m: (C.parse_wrench(m)["t_ns"], C.parse_wrench(m)["force"]))
    ten_h = _series(hd, TP.CABLE_TENSION, lambda m: (C.parse_wrench(m)["t_ns"], C.parse_wrench(m)["force"]))
    assert set(ten_l) == set(ten_h)
    brk = [k for k, (t_ns, _f) in ten_h.items() if t_ns >= 2_500_000_000]
    assert len(brk) >= 50 and all(not ten_l[k][1].any() and not ten_h[k][1].any() for k in brk)
    assert all(np.linalg.norm(f) > 200.0 for t_ns, f in ten_h.values() if t_ns < 2_500_000_000)
    st_l = _series(lk, TP.AUTOPILOT_STATUS, lambda m: {kv.key: kv.value for kv in m.status[0].values})
    st_h = _series(hd, TP.AUTOPILOT_STATUS, lambda m: {kv.key: kv.value for kv in m.status[0].values})
    last = max(st_h)
    assert st_l[last]["held_samples_cable_angle"] == st_h[last]["held_samples_cable_angle"] == "10.0"
    # the maneuver has started (the comparison covers a moving closed loop)
    assert max(abs(v) for v in ang_h.values()) > math.radians(0.05)
    # final state in the summaries
    sl, sh = runs["summaries"][i], runs["headless_summary"]
    assert sl["final_phi_t_deg"] == pytest.approx(sh["final_phi_t_deg"], rel=1e-6, abs=1e-6)
    assert sl["n_masses_final"] == sh["n_masses_final"] == 11       # 10 + the free end
    # the cable statistics (tow_sim.runstats) are the headless runner's, with the same keys
    assert sl["tension_model"] == sh["tension_model"] == "bilateral"
    for k in ("peak_tension_tug_N", "min_segment_tension_N"):
        assert sl[k] == pytest.approx(sh[k], rel=1e-6), k
    assert sh["min_segment_tension_N"] > 0.0         # taut until 2.5 s (> 100 N) and the free chain after
    for k in ("compression_ticks", "slack_ticks", "max_slack_segments", "snap_steps",
              "lcp_not_converged"):
        assert sl[k] == sh[k] == 0, k
    for k in ("alpha_range_deg", "beta_range_deg"):
        assert sl[k] == pytest.approx(sh[k], rel=1e-6, abs=1e-9), k


def sl_faults(s):
    return [{k: f[k] for k in ("id", "activated_s", "ended_s", "active_ticks")} for f in s["faults"]]


def test_verdicts_agree_with_headless(runs):
    """Issue 13: criteria over every kind of signal, evaluated on the lockstep bag and on the
    headless bag of the same scenario, give the same measured values (to the 1e-6 of the test
    above: the wire quaternion's last bits) and the same verdicts."""
    from tow_sim.verdict import CATALOGUE, parse_criteria, verdict_of_bag
    items = []
    for name, spec in CATALOGUE.items():
        if spec.kind == "counter":
            items.append({"id": name, "signal": name, "equals": 0})
        else:
            items += [{"id": f"{name}.within", "signal": name, "from_s": 0.5, "within": [-1e6, 1e6]},
                      {"id": f"{name}.rms", "signal": name, "to_s": 2.9, "rms_max": 1e6},
                      {"id": f"{name}.final", "signal": name, "from_s": 1.0, "to_s": 2.5, "final": [-1e6, 1e6]}]
    items.append({"id": "phi_t_moves", "signal": "phi_t_deg", "from_s": 2.0, "settles": {"target": 0.0, "tol": 0.01, "by_s": 2.9}})
    crit = parse_criteria(items, "test", duration_s=DURATION)
    vl = verdict_of_bag(runs["summaries"][0]["bag"], crit, t_end=DURATION)
    vh = verdict_of_bag(runs["headless_summary"]["bag"], crit, t_end=DURATION)
    assert vl.status == vh.status == "fail"            # phi_t_moves fails: the maneuver has begun
    for a, b in zip(vl.results, vh.results):
        assert a.error is None and b.error is None, (a.id, a.error, b.error)
        assert a.passed == b.passed and a.window_s == b.window_s, a.id
        ma, mb = np.atleast_1d(np.asarray(a.measured if a.measured is not None else np.nan, float)), \
            np.atleast_1d(np.asarray(b.measured if b.measured is not None else np.nan, float))
        assert np.allclose(ma, mb, rtol=1e-6, atol=1e-9, equal_nan=True), (a.id, ma, mb)
    assert [r.id for r in vl.results if not r.passed] == ["phi_t_moves"]


def test_same_seed_gives_identical_messages(runs):
    """Decoded messages (CDR alignment padding is uninitialised memory, so bytes may differ),
    the one run with every node in its own process, the other with the bench composed."""
    from rclpy.serialization import deserialize_message
    a, b = (raw_by_topic(s["bag"]) for s in runs["summaries"])
    assert set(a) == set(b)
    for topic in a:
        cls = TP.topic(topic).msg_class

        def decoded(rows):
            # several nodes publish /diagnostics with the same stamp: compare as multisets
            return sorted(((t, repr(deserialize_message(d, cls))) for t, d in rows))
        assert len(a[topic]) == len(b[topic]), topic
        assert decoded(a[topic]) == decoded(b[topic]), topic


def test_runs_at_once_on_separate_domains_do_not_see_each_other(runs):
    sa, sb = runs["summaries"]
    assert sa["domain_id"] != sb["domain_id"]
    # a node that saw the other run would get every tick twice (doubled counts, stale commands)
    assert sa["messages"] == sb["messages"]
    assert sa["messages"][TP.SURFACE_CMD] == int(DURATION * 100)
    assert sa["rejected_commands"] == sb["rejected_commands"] == 0


def test_no_socket_of_a_run_is_bound_off_loopback(runs):
    pids = runs["pids"]
    assert len(pids) == 2 and all(len(p) == 6 for p in pids.values())   # launcher + 5 nodes
    seen = {tuple(k): v for k, v in runs["sockets"] if v}
    assert seen, "no socket was sampled"
    # every node process of both runs had sockets (DDS participants: UDP on 127.0.0.1): run a
    # 6 processes, run b (bench) 3 (launcher, the bench process of 4 nodes, the autopilot)
    procs = [len(set(p)) for p in pids.values()]
    assert sorted(procs) == [3, 6], procs
    assert len({k[1] for k in seen}) >= sum(procs) - 2        # (the launchers hold none)
    bad = {k: sorted(a for _p, a in v if not is_loopback(a)) for k, v in seen.items()}
    assert not any(bad.values()), bad
