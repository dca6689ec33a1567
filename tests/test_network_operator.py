"""The operator command /tow/autopilot/command over the network (docs/interfaces.md §5).

One lockstep run of the free-flight SCAS scenario (Fig. 7's, 1 g held) on a leased domain.  Once
the plant has made progress (and while its process is held: a lockstep run is faster than an
operator's start-up), an operator node (rclpy, the contract's latched QoS) sends an invalid
command (unknown mode), then a valid one that switches the pitch SCAS off.  Checked: the invalid
one is ignored and reported (a WARN on /diagnostics, counted by the autopilot node), the valid
one is applied (the status shows the pitch loop off; the pitch SCAS stops moving the elevator,
which stays at its last value while the roll/yaw loops run on) and the command is recorded.
Wall time ~20-30 s.
"""
import json
import os
import re
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from test_network_support import (SCENARIOS, node_pids, rosbags_read, shared, start_tow_sil, summary,
                                  wait_for_file_text)
from tow_msgs_py import dds
from tow_msgs_py import qos as Q
from tow_msgs_py import topics as TP
from tow_sim.network_config import NetworkConfig

SCEN = str(SCENARIOS / "pitch_accel_step.yaml")
BAD = '{"mode": "fly"}'
GOOD = '{"mode": "scas", "scas": {"roll": true, "pitch": false, "yaw": true}}'


def _operator(domain_id: int, texts, stop: threading.Event, sent: list, matched: threading.Event,
              go: threading.Event, all_sent: threading.Event):
    import os
    os.environ.update(dds.ros_env(domain_id))
    import rclpy
    from std_msgs.msg import String
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("test_operator", context=ctx)
    pub = node.create_publisher(String, TP.AUTOPILOT_COMMAND, Q.profile("latched"))
    try:
        # wait (on the condition) until the autopilot and the recorder have matched
        end = time.monotonic() + 60.0
        while pub.get_subscription_count() < 2 and time.monotonic() < end and not stop.is_set():
            time.sleep(0.02)
        matched.set()
        go.wait(60.0)
        for text in texts:
            pub.publish(String(data=text))
            sent.append((time.monotonic(), text))
            time.sleep(0.3)              # two separate samples of a depth-1 latched topic
        all_sent.set()
        while not stop.is_set():
            time.sleep(0.05)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def _make(base):
    lease = dds.allocate_domain_id()
    out = base / "run"
    try:
        # the operator starts first: its rclpy start-up and discovery (~1-4 s) would otherwise
        # race the run itself (30 s of Case-1-like lockstep is ~3 s at 10x: a CI run once ended
        # before the operator had matched, and no command arrived)
        stop, sent = threading.Event(), []
        matched, go, all_sent = threading.Event(), threading.Event(), threading.Event()
        th = threading.Thread(target=_operator, args=(lease.domain_id, [BAD, GOOD], stop, sent,
                                                      matched, go, all_sent), daemon=True)
        th.start()
        proc = start_tow_sil("run", SCEN, "--mode", "lockstep", "--domain-id", lease.domain_id,
                             "--out", out, "--quiet", "--set", "sim.duration_s=30.0")
        # the plant's output: its own log, or the bench process's (network.composition default)
        plant_log = "bench.log" if NetworkConfig().composition == "bench" else "plant.log"
        assert wait_for_file_text(out / "logs" / plant_log, '"event": "progress"', 120, proc), "no start"
        # a lockstep run is faster than the operator's start-up: the plant's process is held
        # (SIGSTOP) from its first progress line (the pitch SCAS on in the first statuses) until
        # both commands are out, so that the run goes on long after the switch whatever the speed
        plant = node_pids(out)["nodes"]["plant"]
        assert matched.wait(90.0), "operator not matched"
        os.kill(plant, signal.SIGSTOP)
        try:
            go.set()
            assert all_sent.wait(60.0), "operator did not send"
        finally:
            os.kill(plant, signal.SIGCONT)
        o, e = proc.communicate(timeout=240)
        stop.set()
        th.join(timeout=10)
    finally:
        lease.release()
    log = (out / "logs" / "autopilot.log").read_text()
    done = [json.loads(ln[len("@towsil "):]) for ln in log.splitlines()
            if ln.startswith("@towsil ") and '"done"' in ln]
    return {"rc": proc.returncode, "stderr": e, "summary": summary(out), "sent": [t for _w, t in sent],
            "done": done[-1] if done else None}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    r = shared(tmp_path_factory, "operator", _make)
    r["bag"] = rosbags_read(r["summary"]["bag"])
    return r


def test_operator_commands_are_received_and_counted(run):
    assert run["rc"] == 0, run["stderr"]
    assert run["sent"] == [BAD, GOOD]
    d = run["done"]
    assert d is not None and d.get("operator_commands") == 1 and d.get("rejected_operator_commands") == 1, d
    rec = [m.data for _t, m in run["bag"].get(TP.AUTOPILOT_COMMAND, [])]
    assert GOOD in rec                                   # the recorder keeps the operator's command


def test_invalid_command_is_reported(run):
    warns = [(st.level, st.message) for _t, m in run["bag"][TP.DIAGNOSTICS] for st in m.status
             if "rejected operator command" in st.message]
    assert len(warns) == 1 and warns[0][0] in (1, b"\x01") and "fly" in warns[0][1], warns


def test_valid_command_switches_the_pitch_scas_off(run):
    st = []
    for t, m in run["bag"][TP.AUTOPILOT_STATUS]:
        kv = {v.key: v.value for s in m.status for v in s.values}
        st.append((t, kv))
    keys = [k for k in st[-1][1] if re.search(r"scas.*pitch|pitch.*(on|enabled)", k)]
    assert keys, sorted(st[-1][1])
    k = keys[0]
    on, off = ("on", "true", "1", "1.0"), ("off", "false", "0", "0.0")
    assert st[0][1][k].lower() in on and st[-1][1][k].lower() in off, (k, st[0][1][k], st[-1][1][k])
    # after the switch the elevator command no longer moves (the pitch SCAS is its only source in
    # scas mode); before it, the 1 g pull-up keeps the SCAS working
    t_off = next(t for t, kv in st if kv[k].lower() in off)
    cmd = [(t, m.position[1]) for t, m in run["bag"][TP.SURFACE_CMD]]
    after = np.array([e for t, e in cmd if t > t_off + 50_000_000])
    assert after.size > 10 and np.ptp(after) < 1e-12, np.ptp(after) if after.size else None
