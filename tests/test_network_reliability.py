"""Reliability of the SIL network (issue 10): a rejected command answers its tick, a node stopped
by a signal never makes a run ok, nodes never outlive their launcher, no shared memory is left.

Every failure is caused for real (an outside flight computer sending NaN, SIGTERM to a node,
SIGKILL to the launcher) and the bench's answer checked: summary.json, exit code, console.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from test_network_support import (external_run, finish_external, CASE1, FC, TRIM, node_pids, rosbags_read, run_tow_sil,
                                  start_tow_sil, summary,
                                  wait_for_file_text)
from tow_msgs_py import dds
from tow_msgs_py import topics as TP


def test_rejected_command_answers_its_tick_without_a_timeout(tmp_path):
    """A flight computer sending NaN in every 7th command over 3 s of Case 1 (the default 2 s
    lockstep timeout): before, each NaN cost a 2 s timeout and a failsafe tick (42 of them, a
    90 s run); now the rejected command ends the tick's wait and the held command is applied."""
    lease, launcher, fc = external_run(tmp_path, 3.0, ["--nan-every", "7", "--duplicate-at", "22"])
    r = finish_external(lease, launcher, fc)
    s = summary(tmp_path)
    assert r["rc"] == 0, r["stderr"][-2000:]
    assert "FC NAN 42" in r["fc_out"], r["fc_out"]
    assert s["ok"] and s["sim_time_s"] == pytest.approx(3.0)
    assert s["rejected_by_reason"]["non_finite"] == 42
    # the second command for tick 22 comes after the tick was answered: a past stamp, whatever
    # its arrival timing (the first decides)
    assert s["rejected_by_reason"]["bad_stamp_past"] == 1 and s["rejected_commands"] == 43
    assert s["held_command_ticks"] == 42
    assert s["lockstep_timeouts"] == 0 and s["failsafe_ticks"] == 0 and s["missed_deadlines"] == 0


def test_flight_computer_that_disappears_fails_the_run_loudly(tmp_path):
    """An outside flight computer that leaves after tick 49 (its node destroyed: the writer of
    /tow/autopilot/surface_cmd disappears): an ERROR on /diagnostics, a console line, ok false,
    flight_computer_lost in summary.json; with network.on_timeout=continue the run goes on with
    the failsafe and without waiting a timeout per tick for a writer that is gone."""
    lease, launcher, fc = external_run(tmp_path, 1.0, ["--exit-after", "50"])
    r = finish_external(lease, launcher, fc)
    s = summary(tmp_path)
    assert r["rc"] == 1
    assert "error: flight computer lost" in r["stderr"]
    assert not s["ok"] and "flight computer lost" in s["error"]
    # declared once DDS has seen the writer go (the participant's removal: usually at tick 50;
    # later on a loaded machine); ticks 50..99 fly on the failsafe either way
    assert 50 <= s["flight_computer_lost"]["tick"] <= 60
    assert s["sim_time_s"] == pytest.approx(1.0) and s["failsafe_ticks"] == 50
    bag = rosbags_read(s["bag"])
    errs = [st.message for _t, m in bag[TP.DIAGNOSTICS] for st in m.status
            if st.level in (2, b"\x02") and "flight computer lost" in st.message]
    assert len(errs) == 1


# ----------------------------------------------------------------------------- signals to nodes
def _signal_run(out_dir, key, results):
    role, _, how = key.partition(":")
    sig = signal.SIGKILL if how == "KILL" else signal.SIGTERM
    proc = start_tow_sil("run", TRIM, "--mode", "lockstep", "--out", out_dir,
                         "--set", "sim.duration_s=60", "--set", "network.lockstep_timeout_s=0.05",
                         "--set", "network.composition=processes")      # a signal to one node's process
    try:
        info = node_pids(out_dir, timeout=120)
        assert wait_for_file_text(out_dir / "logs" / "plant.log", '"event": "progress"', 120, proc)
        os.kill(info["nodes"][role], sig)
        t_sig = time.monotonic()
        out, err = proc.communicate(timeout=120)
        results[key] = {"rc": proc.returncode, "stderr": err, "summary": summary(out_dir),
                        "end_s": time.monotonic() - t_sig}
    except Exception as exc:  # noqa: BLE001 - reported by the tests
        proc.kill()
        results[key] = {"exception": repr(exc)}


@pytest.fixture(scope="module")
def sigterm_runs(tmp_path_factory):
    import threading
    base = tmp_path_factory.mktemp("sigterm")
    results = {}
    threads = [threading.Thread(target=_signal_run, args=(base / r.replace(":", "_"), r, results))
               for r in ("plant", "tug", "autopilot", "recorder", "plant:KILL", "recorder:KILL")]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    return results


@pytest.mark.parametrize("role", ["plant", "tug", "autopilot", "recorder"])
def test_node_stopped_by_sigterm_mid_run_fails_the_run(sigterm_runs, role):
    """SIGTERM to one node of a 60 s run (lockstep timeout 0.05 s, so a run without its
    autopilot would race on through the failsafe): before, the plant's and the recorder's ended
    the run ok, the autopilot's let it continue on the failsafe and end ok.  Now the run fails at
    once, naming the node and the signal; the bag is readable."""
    r = sigterm_runs[role]
    assert "exception" not in r, r.get("exception")
    s = r["summary"]
    assert r["rc"] == 1, r["stderr"][-2000:]
    assert not s["ok"] and s["failed_node"] == role
    assert f"node {role}" in s["error"] and "signal 15 (SIGTERM)" in s["error"]
    assert s["nodes"][role]["exit_code"] == -signal.SIGTERM
    assert f"error: node {role}" in r["stderr"] and "run failed" in r["stderr"]
    assert 0 < s["sim_time_s"] < 30
    # the run ended at once: not flown on to the end on the failsafe
    assert s["failsafe_ticks"] < 20
    if role != "recorder":
        assert s["recorder_complete"] is True
        bag = rosbags_read(s["bag"])
        assert len(bag[TP.CLOCK]) == round(s["sim_time_s"] * 100) + 1


# ----------------------------------------------------------------------------- launcher killed
def _alive(pid: int) -> bool:
    """Running (a zombie waiting for its reaper counts as gone)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


BURST = 30


def _kill_launcher_after_match(out_dir, results, key):
    proc = start_tow_sil("run", TRIM, "--mode", "lockstep", "--out", out_dir,
                         "--set", "sim.duration_s=60", "--set", "network.composition=processes")
    try:
        end = time.monotonic() + 180
        for line in proc.stderr:                         # blocks until the launcher says it
            if "all nodes matched" in line or time.monotonic() > end:
                break
        pids = node_pids(out_dir, timeout=10)["nodes"]
        time.sleep(0.6)                                  # the fault's timing: mid-run
        proc.kill()
        proc.wait(timeout=10)
        t_kill = time.monotonic()
        # and what a user does next to a network that lost its launcher: SIGTERM, repeatedly
        # (a signal arriving while the handler of the previous one runs must not deadlock it)
        for _ in range(BURST):
            for pid in pids.values():
                try:
                    os.kill(pid, signal.SIGTERM)
                except OSError:
                    pass
        left = dict(pids)
        while left and time.monotonic() - t_kill < 15.0:
            left = {r: p for r, p in left.items() if _alive(p)}
            time.sleep(0.1)
        results[key] = {"left": left, "stacks": {}}
        for role, pid in left.items():
            try:
                results[key]["stacks"][role] = Path(f"/proc/{pid}/stack").read_text()[:500]
            except OSError:
                pass
            try:
                os.kill(pid, signal.SIGKILL)             # never leave an orphan on the machine
            except OSError:
                pass
    except Exception as exc:  # noqa: BLE001
        proc.kill()
        results[key] = {"exception": repr(exc)}


def test_no_node_outlives_its_sigkilled_launcher(tmp_path):
    """SIGKILL the launcher 0.6 s after "all nodes matched", 10 times (2 waves of 5 runs at
    once), then SIGTERM every node 30 times in a row: every node process ends within 15 s
    (parent-death SIGTERM, stdin closing, a re-entrant-safe signal handler and the SIGALRM
    backstop).  Before, 3 of 12 plants were left
    deadlocked in their signal handler (Event.set re-entered)."""
    import threading
    results = {}
    for wave in range(2):
        threads = [threading.Thread(target=_kill_launcher_after_match,
                                    args=(tmp_path / f"r{wave}{i}", results, f"{wave}{i}"))
                   for i in range(5)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=300)
    assert len(results) == 10
    for key, r in sorted(results.items()):
        assert "exception" not in r, (key, r)
    left = {k: r for k, r in results.items() if r["left"]}
    assert not left, left


def test_node_deadlocked_when_its_launcher_dies_is_ended(tmp_path):
    """The orphans' state, made on purpose: the tug's main thread waits forever on a lock (a
    futex, the GIL free: its signal handler runs but cannot end the wait) when the launcher is
    SIGKILLed.  Before, such a node lived on (only SIGKILL ended it); now stdin's end of file
    arms the SIGALRM backstop: every node is gone within 15 s."""
    env = dict(os.environ, TOW_SIL_FAULT_DEADLOCK_AFTER_GO="tow_tug")
    proc = start_tow_sil("run", TRIM, "--mode", "lockstep", "--out", tmp_path / "run",
                         "--set", "sim.duration_s=60", "--set", "network.composition=processes",
                         env=env)
    pids = {}
    try:
        assert wait_for_file_text(tmp_path / "run" / "logs" / "plant.log", '"event": "started"',
                                  180, proc)
        pids = node_pids(tmp_path / "run", timeout=10)["nodes"]
        time.sleep(0.6)                                  # the fault's timing: mid-run
        proc.kill()
        proc.wait(timeout=10)
        t_kill = time.monotonic()
        left = dict(pids)
        while left and time.monotonic() - t_kill < 15.0:
            left = {r: p for r, p in left.items() if _alive(p)}
            time.sleep(0.1)
        assert not left, left
    finally:
        if proc.poll() is None:
            proc.kill()
        for pid in pids.values():
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


# ----------------------------------------------------------------------------- shared memory
def _owned(base: str) -> bool:
    """Fast DDS file ``base`` is owned by a living process (it holds flock on ``base_el``, as
    tow_sim.launch.remove_zombie_shm judges)."""
    import fcntl
    try:
        fd = os.open(os.path.join("/dev/shm", base + "_el"), os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)         # closing the descriptor releases a lock it took
    return False


def test_a_run_leaves_none_of_its_shared_memory_behind(tmp_path):
    """Fast DDS's /dev/shm files of the run's own node processes (segments, port queues, their
    lock files and semaphores), seen in /proc/<pid>/maps and fds while the run goes on, are all
    gone after it (other runs on this machine may create and leak their own meanwhile: only
    this run's files count).  Before, every clean run left ~33 files (~3 MB)."""
    from tow_sim.launch import shm_files_of
    out = tmp_path / "run"
    proc = start_tow_sil("run", TRIM, "--mode", "lockstep", "--out", out, "--quiet",
                         "--set", "sim.duration_s=3", "--set", "network.composition=processes")
    seen = set()
    try:
        pids = node_pids(out, timeout=120)["nodes"]
        wait_for_file_text(out / "logs" / "plant.log", '"event": "started"', 120, proc)
        while proc.poll() is None:
            for pid in pids.values():
                seen |= shm_files_of(pid)
            time.sleep(0.1)
        proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0 and summary(out)["ok"]
    companions = set()
    for n in seen:
        base = n[:-3] if n.endswith("_el") else n
        companions |= {base, base + "_el", "sem." + base + "_mutex"}
    assert len({n for n in seen if not n.endswith("_el")}) >= 8      # segments and ports seen
    # a file this run used that a living process of another run still owns (Fast DDS shares
    # some ports between the participants of a machine, e.g. fastrtps_port7000) is not left
    # behind: only files nobody owns are
    left = sorted(n for n in companions if os.path.exists(os.path.join("/dev/shm", n))
                  and not _owned(n[:-3] if n.endswith("_el") else n[len("sem."):-len("_mutex")]
                                 if n.startswith("sem.") else n))
    assert not left, left
    assert summary(out)["shm_files_removed"] >= len(seen)


def test_a_sigkilled_launcher_leaves_shared_memory_the_next_run_sweeps(tmp_path):
    """SIGKILL the launcher once its nodes are matched: its clean-up at the end never runs, and
    the nodes (ended by parent-death SIGTERM, no DDS release) leave their Fast DDS files in
    /dev/shm, owned by nobody.  The next run's start sweeps them (tow_sim.launch.remove_stale_shm:
    no living owner, the lock file at least 10 s old), says so on the console and counts them
    in summary.json."""
    from tow_sim.launch import SHM_DIR, shm_files_of
    out = tmp_path / "killed"
    proc = start_tow_sil("run", TRIM, "--mode", "lockstep", "--out", out, "--set", "sim.duration_s=60",
                         "--set", "network.composition=processes")
    seen = set()
    try:
        end = time.monotonic() + 180
        for line in proc.stderr:
            if "all nodes matched" in line or time.monotonic() > end:
                break
        pids = node_pids(out, timeout=10)["nodes"]
        for pid in pids.values():
            seen |= shm_files_of(pid)
        t_seen = time.time()
        proc.kill()
        proc.wait(timeout=10)
        end = time.monotonic() + 30
        while any(_alive(p) for p in pids.values()) and time.monotonic() < end:
            time.sleep(0.1)
        assert not any(_alive(p) for p in pids.values())
    finally:
        if proc.poll() is None:
            proc.kill()
    bases = {n[:-3] if n.endswith("_el") else n for n in seen}
    left = {b for b in bases if os.path.exists(os.path.join(SHM_DIR, b)) and not _owned(b)}
    assert len(left) >= 4, (len(bases), left)             # the leak: segments nobody owns
    time.sleep(max(0.0, 10.5 - (time.time() - t_seen)))    # the sweep's age threshold
    nxt = tmp_path / "next"
    r = run_tow_sil("run", TRIM, "--mode", "lockstep", "--out", nxt, "--set", "sim.duration_s=1")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "stale Fast DDS shared-memory files" in r.stderr
    still = sorted(b for b in left if os.path.exists(os.path.join(SHM_DIR, b)) and not _owned(b))
    assert not still, still
    assert summary(nxt)["shm_stale_files_removed"] >= 2 * len(left)      # each with its _el


def test_summary_of_a_killed_plant_gives_the_simulated_time_reached(sigterm_runs):
    """SIGKILL to the plant: no 'done' from it, yet summary.json says how far the run got (the
    last /clock the recorder wrote; before: sim_time_s 0.0 while the bag reached 1.7 s)."""
    r = sigterm_runs["plant:KILL"]
    assert "exception" not in r, r.get("exception")
    s = r["summary"]
    assert r["rc"] == 1 and s["failed_node"] == "plant"
    assert s["sim_time_source"] == "recorder"
    clocks = [t for t, _m in rosbags_read(s["bag"])[TP.CLOCK]]
    assert s["sim_time_s"] > 0 and s["sim_time_s"] == pytest.approx(max(clocks) / 1e9)


def test_killed_recorder_tells_how_to_finalise_the_bag(sigterm_runs):
    r = sigterm_runs["recorder:KILL"]
    assert "exception" not in r, r.get("exception")
    s = r["summary"]
    assert r["rc"] == 1 and s["failed_node"] == "recorder" and s["bag_finalised"] is False
    assert "tow_msgs_py.bag import recover" in r["stderr"]
    assert any("recover(" in w for w in s["warnings"])
    assert s["sim_time_source"] == "plant" and s["sim_time_s"] > 0


def test_external_flight_computer_that_never_comes_is_named_not_the_recorder(tmp_path):
    """An external flight computer that exits before it matches (here: the slot left empty, which
    DDS cannot tell apart) fails the run naming the flight computer and the domain, not the
    recorder that gave up waiting for its commands (before: 'node recorder exited with code 3')."""
    r = run_tow_sil("run", CASE1, "--mode", "lockstep", "--autopilot", "external", "--out", tmp_path / "r",
                    "--quiet", "--set", "sim.duration_s=1", "--set", "network.startup_timeout_s=4")
    assert r.returncode == 1, r.stderr
    s = summary(tmp_path / "r")
    assert not s["ok"] and s["failed_node"] == "flight_computer" and s["failed_process"] is None, s
    assert s["error"].startswith(f"no external flight computer: nothing published {TP.SURFACE_CMD} "
                                 f"on ROS_DOMAIN_ID={s['domain_id']} within network.startup_timeout_s = 4 s")
    assert "no external flight computer" in r.stderr and "recorder exited" not in r.stderr


@pytest.mark.parametrize("composition", ["processes", "bench"])
def test_plant_hung_mid_run_is_detected_and_fails_the_run(tmp_path, composition):
    """SIGSTOP to the plant mid-run (alive, holding its DDS entities, silent): before, the launcher
    waited for it forever.  Now no progress line for network.hang_timeout_s (3 s here) fails the
    run naming the plant, the nodes are ended (the stopped plant by SIGKILL) and the bag stays
    readable.  With composition bench the stopped process is the plant's with the tug, sensors and
    recorder: the same, its bag read up to its last complete chunk."""
    out = tmp_path / "r"
    proc = start_tow_sil("run", TRIM, "--mode", "lockstep", "--out", out, "--set", "sim.duration_s=60",
                         "--set", "network.hang_timeout_s=3", "--set", "network.end_timeout_s=3",
                         "--set", f"network.composition={composition}")
    try:
        info = node_pids(out, timeout=120)
        log = out / "logs" / ("plant.log" if composition == "processes" else "bench.log")
        assert wait_for_file_text(log, '"event": "progress"', 120, proc)
        os.kill(info["nodes"]["plant"], signal.SIGSTOP)
        t_stop = time.monotonic()
        _out, err = proc.communicate(timeout=120)
        took = time.monotonic() - t_stop
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    s = summary(out)
    assert not s["ok"] and s["failed_node"] == "plant", s
    assert "made no progress for" in s["error"] and "hang_timeout_s = 3 s" in s["error"], s["error"]
    assert "made no progress" in err
    assert 3.0 <= took < 60.0                      # detected after the timeout, not at the run's end
    assert s["nodes"]["plant"]["exit_code"] == -signal.SIGKILL
    assert s["sim_time_s"] < 60.0
    for pid in info["nodes"].values():             # no node left behind
        assert not os.path.exists(f"/proc/{pid}") or open(f"/proc/{pid}/stat").read().split()[2] == "Z"
    if composition == "processes":
        assert len(rosbags_read(s["bag"])[TP.CLOCK]) > 0
    else:
        assert s["failed_process"]["name"] == "bench" and "plant" in s["failed_process"]["nodes"], s
