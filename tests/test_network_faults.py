"""Faults of a lockstep run: a node killed, Ctrl-C at the launcher, the recorder SIGKILLed, the
recorder stalled.

Four runs of the trim scenario (4 nodes; 60 s of simulated time, so they never end by
themselves, except the stall run: 30 s) start at once on their own domains; once each plant has
started, one fault is injected.  Wall time: ~20-30 s on 2 cores.
"""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from test_network_support import (REPO, TRIM, node_pids, rosbags_read, run_tow_sil, shared,
                                  start_tow_sil, summary, wait_for_file_text)
from tow_msgs_py import topics as TP
from tow_msgs_py.bag import read_messages, recover


def _recorded_ticks(bag) -> int:
    """/clock samples already in the (growing) bag file; 0 while it has none."""
    from tow_msgs_py.bag import read_raw
    try:
        return sum(1 for topic, *_r in read_raw(str(bag)) if topic == TP.CLOCK)
    except Exception:  # noqa: BLE001 - not written yet, or cut mid-chunk: not enough yet
        return 0


def _run_with_fault(out_dir, fault, results):
    # long enough that the run is still going when the fault comes (~1.5 s of wall time after
    # the start; a lockstep run is ~5-10x real time)
    duration = 30 if fault == "stall_recorder" else 60
    bench = fault == "kill_bench"          # network.composition: bench (one process for 4 nodes)
    # the stalled recorder's shared-memory port holds 64 messages (test hook; shipped: 2048), so
    # the ~25-35 ticks (~330 messages) in flight during the stop overflow it for certain and the
    # reliable repair must recover them before the writers' KEEP_LAST 100 histories move on
    env = dict(os.environ, TOW_SIL_FAULT_SHM_PORT_QUEUE="64") if fault == "stall_recorder" else None
    proc = start_tow_sil("run", TRIM, "--mode", "lockstep", "--out", out_dir, "--quiet",
                         "--set", f"sim.duration_s={duration}",
                         # the other faults act on one node's own process
                         "--set", f"network.composition={'bench' if bench else 'processes'}",
                         env=env)
    log = out_dir / "logs" / ("bench.log" if bench else "plant.log")
    try:
        info = node_pids(out_dir, timeout=120)
        started = wait_for_file_text(log, '"event": "started"', 120, proc)
        assert started, "plant did not start"
        # let some ticks pass and reach the disk: wait until the bag holds >= 50 recorded ticks
        # (at least one flushed chunk; the recorder writes one every 0.25 s), not a fixed time
        wait_for_file_text(log, '"event": "progress"', 30, proc)
        end = time.monotonic() + 60.0
        while time.monotonic() < end and proc.poll() is None and _recorded_ticks(out_dir / "run.mcap") < 50:
            time.sleep(0.05)
        if fault in ("kill_tug", "kill_bench"):
            os.kill(info["nodes"]["tug"], signal.SIGKILL)       # bench: the process of 4 nodes
        elif fault == "sigint":
            proc.send_signal(signal.SIGINT)
        elif fault == "kill_recorder":
            os.kill(info["nodes"]["recorder"], signal.SIGKILL)
        elif fault == "stall_recorder":
            # the recorder is not scheduled for 2 s (a loaded machine, a slow disk); the sleep is
            # the fault's duration (the stimulus), not a synchronisation
            os.kill(info["nodes"]["recorder"], signal.SIGSTOP)
            time.sleep(2.0)
            os.kill(info["nodes"]["recorder"], signal.SIGCONT)
        out, err = proc.communicate(timeout=120)
        results[fault] = {"rc": proc.returncode, "stderr": err, "summary": summary(out_dir),
                          "dir": str(out_dir)}
    except Exception as exc:  # noqa: BLE001 - reported by the tests
        proc.kill()
        results[fault] = {"exception": repr(exc)}


def _make_faults(base):
    results = {}
    threads = [threading.Thread(target=_run_with_fault, args=(base / f, f, results))
               for f in ("kill_tug", "sigint", "kill_recorder", "stall_recorder", "kill_bench")]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    return results


@pytest.fixture(scope="module")
def faults(tmp_path_factory):
    return shared(tmp_path_factory, "faults", _make_faults)


def _get(faults, name):
    r = faults[name]
    assert "exception" not in r, r.get("exception")
    return r


def test_killed_node_ends_the_run_naming_it(faults):
    r = _get(faults, "kill_tug")
    s = r["summary"]
    assert r["rc"] == 1
    assert not s["ok"] and s["failed_node"] == "tug" and "node tug" in s["error"]
    assert s["nodes"]["tug"]["exit_code"] == -signal.SIGKILL
    assert s["nodes"]["tug"]["last_log_lines"], "last log lines of the dead node"
    assert "node tug died" in r["stderr"]
    # the other nodes were stopped cleanly, the recorder closed a finalised bag
    assert all(s["nodes"][n]["exit_code"] == 0 for n in ("plant", "autopilot", "recorder"))
    bag = rosbags_read(s["bag"])
    assert len(bag[TP.TARGET_ODOM]) > 1 and len(bag[TP.CLOCK]) == len(bag[TP.TARGET_ODOM])


def test_killed_composed_process_ends_the_run_naming_the_process_and_its_nodes(faults):
    """network.composition: bench - tug, plant, sensors and recorder share one process; SIGKILL
    to it fails the run loudly, naming the process, its pid and the nodes in it."""
    r = _get(faults, "kill_bench")
    s = r["summary"]
    assert r["rc"] == 1 and s["composition"] == "bench"
    fp = s["failed_process"]
    pid = s["nodes"]["plant"]["pid"]
    assert not s["ok"] and s["failed_node"] == "plant"
    assert fp["name"] == "bench" and fp["pid"] == pid and set(fp["nodes"]) >= {"plant", "tug", "recorder"}
    assert f"process bench (pid {pid}; nodes " in s["error"] and "exited with code -9" in s["error"]
    for n in fp["nodes"]:
        assert s["nodes"][n]["process"] == "bench" and s["nodes"][n]["exit_code"] == -signal.SIGKILL
    assert s["nodes"]["autopilot"]["process"] == "autopilot" and s["nodes"]["autopilot"]["exit_code"] == 0
    assert s["nodes"]["plant"]["last_log_lines"] and "process bench" in r["stderr"]
    # the recorder died with it: the bag is not finalised but readable, and says so
    assert s["bag_finalised"] is False
    assert sum(1 for _ in read_messages(s["bag"], [TP.CLOCK])) > 1


def test_sigint_stops_cleanly_with_a_readable_bag(faults):
    r = _get(faults, "sigint")
    s = r["summary"]
    assert r["rc"] == 1 and s["interrupted"] and s["error"] == "interrupted"
    assert all(n["exit_code"] == 0 for n in s["nodes"].values())
    assert s["recorder_complete"] is True
    bag = rosbags_read(s["bag"])
    # everything the nodes published is in the bag: one command per integrated period
    n_truth = len(bag[TP.TARGET_ODOM])
    assert n_truth > 1 and len(bag[TP.CLOCK]) == n_truth
    assert len(bag[TP.SURFACE_CMD]) in (n_truth - 1, n_truth)
    assert s["sim_time_s"] == pytest.approx((n_truth - 1) / 100.0)


def test_sigkilled_recorder_leaves_a_readable_bag(faults, tmp_path):
    r = _get(faults, "kill_recorder")
    s = r["summary"]
    assert r["rc"] == 1 and s["failed_node"] == "recorder"
    # not finalised (no footer), but readable as it is and recoverable into a finalised bag
    got = list(read_messages(s["bag"]))
    assert got and {t for t, _lt, _m in got} >= {TP.CLOCK, TP.TARGET_ODOM, TP.SURFACE_CMD}
    fixed = tmp_path / "recovered.mcap"
    info = recover(s["bag"], str(fixed))
    assert not info["complete"] and info["messages"] == len(got)
    bag = rosbags_read(fixed)
    assert sum(len(v) for v in bag.values()) == len(got)
    # the recorder died mid-run: the file ends with whole ticks up to about its death
    clocks = [lt for t, lt, _m in got if t == TP.CLOCK]
    assert clocks == sorted(clocks) and len(clocks) > 1


def test_stalled_recorder_holds_the_plant_back_and_misses_nothing(faults):
    """SIGSTOP the recorder for 2 s: without back-pressure the plant would run hundreds of
    ticks ahead and the writers' KEEP_LAST 100 histories would drop samples the recorder never
    got.  The lockstep plant waits for the recorder's progress reports instead.

    The recorder's port queue is cut to 64 messages here, so samples are dropped during the stop
    and must be repaired after it: with Fast DDS's default 3 s heartbeat period (before the
    shipped profile set 50 ms) the repair came after the writers had published 100 more
    samples, and 2 of 4 such runs lost 1-11 messages (CI once lost a /tug/odom this way with
    the default 512-message queue); with 50 ms, 4 of 4 complete (load 11).  The comparison is
    `python bench/bench_dds_repair.py`."""
    r = _get(faults, "stall_recorder")
    s = r["summary"]
    assert r["rc"] == 0, r["stderr"]
    assert s["ok"] and s["recorder_complete"] is True
    assert s["timing"]["recorder_gave_up"] == 0
    # held back: normally by the progress reports (recorder_waits); once in ~10 runs the plant
    # instead waited ~2 s for its command/trajectory (presumably the tick chain's writers blocked
    # on the stopped recorder's shared-memory port): either way the plant runs slower than real
    # time for about the 2 s stop (it runs 5-10x real time otherwise; without the back-pressure
    # it would keep that pace through the stop), and nothing is lost.  The plant reports every
    # 0.5 s of wall time while it runs, so the stop is one long gap between two reports, which
    # may include the ticks it ran before it was held (seen in CI: 1.16 s simulated in a 2.14 s
    # gap)
    prog = [json.loads(ln[len("@towsil "):]) for ln in
            (Path(r["dir"]) / "logs" / "plant.log").read_text().splitlines()
            if ln.startswith("@towsil ") and '"progress"' in ln]
    held = max((b["wall"] - a["wall"] for a, b in zip(prog, prog[1:])
                if b["t"] - a["t"] < 0.75 * (b["wall"] - a["wall"])), default=0.0)
    assert s["timing"]["recorder_wait_s"] > 1.0 or held > 1.5, (s["timing"], prog)
    assert s["messages"][TP.CLOCK] == 3001 and s["messages"][TP.SURFACE_CMD] == 3000


def test_node_hung_in_dds_release_after_done_is_ended_and_the_run_is_ok(tmp_path):
    """rclpy/Fast DDS can hang while releasing entities (seen in CI under load: tug, autopilot,
    recorder, each done with its results in, were SIGKILLed by the launcher 10 s later, and the
    run failed).  Inject the hang where it happened, inside a C call that keeps the GIL, so no
    Python watchdog or signal handler can run: the node's SIGALRM backstop ends it from the
    kernel 4 s later (before the launcher's own SIGINT/SIGKILL), and the run is ok with a warning
    and a complete bag."""
    env = dict(os.environ, TOW_SIL_FAULT_HANG_AFTER_DONE="tow_tug")
    proc = start_tow_sil("run", TRIM, "--mode", "lockstep", "--out", tmp_path / "run", "--quiet",
                         "--set", "sim.duration_s=1.0", "--set", "network.composition=processes",
                         env=env)
    out, err = proc.communicate(timeout=240)
    s = summary(tmp_path / "run")
    assert proc.returncode == 0, err
    assert s["ok"] and s["error"] is None and s["recorder_complete"] is True
    assert s["nodes"]["tug"]["exit_code"] == -signal.SIGALRM     # the backstop, not the launcher
    assert s["nodes"]["tug"]["done"]
    assert any("node tug was ended by signal" in w for w in s["warnings"]), s["warnings"]
    assert "warning: node tug was ended by signal" in err
    assert all(s["nodes"][n]["exit_code"] == 0 for n in ("plant", "autopilot", "recorder"))
    bag = rosbags_read(s["bag"])
    assert len(bag[TP.CLOCK]) == 101 and len(bag[TP.TUG_ODOM]) > 0


def test_exception_in_a_composed_node_names_that_node(tmp_path):
    """network.composition: bench - an exception in the tug's callback (injected at its 20th
    /clock) ends the shared process; the run fails naming the tug, not the process's first node
    (the plant), and the tug's own error line says why."""
    env = dict(os.environ, TOW_SIL_FAULT_RAISE_IN_CALLBACK="tow_tug:20")
    r = run_tow_sil("run", TRIM, "--mode", "lockstep", "--out", tmp_path / "run", "--quiet",
                    "--set", "sim.duration_s=1.0", "--set", "network.composition=bench", env=env)
    s = summary(tmp_path / "run")
    assert r.returncode == 1 and not s["ok"]
    assert s["failed_node"] == "tug" and s["failed_process"]["name"] == "bench"
    assert "node tug exited with code 1" in s["error"] and "injected fault: tow_tug" in s["error"]
    assert "injected fault" in s["nodes"]["tug"]["error"] and s["nodes"]["plant"]["error"] is None


def test_fail_in_the_configure_of_a_composed_node_names_that_node(tmp_path):
    """fail() inside a node of a composed process (here the recorder's configure: no out_dir)
    is that node's error line, not the plant's (tow_bench_node run by hand, no launcher)."""
    from tow_sim.launch import write_params
    from tow_runtime.protocol import NAMES, parse_line
    p = tmp_path / "bench.yaml"
    base = {"scenario": TRIM, "seed": 1}
    write_params(str(p), {}, by_node={NAMES[r]: {**base, **({"out_dir": str(tmp_path)} if r != "recorder" else {})}
                                      for r in ("plant", "tug", "recorder")})
    proc = subprocess.run([sys.executable, "-m", "tow_sim.nodes.bench_node", "plant", "tug", "recorder",
                           "--ros-args", "--params-file", str(p)], capture_output=True, text=True,
                          timeout=120, cwd=str(REPO))
    assert proc.returncode == 2, proc.stderr
    errors = [ev for ev in map(parse_line, proc.stdout.splitlines()) if ev is not None and ev.NAME == "error"]
    assert len(errors) == 1 and errors[0].node == "tow_recorder", proc.stdout
    assert "out_dir" in errors[0].message
