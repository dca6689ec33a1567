"""Link faults in a lockstep run (docs/faults.md, tow_msgs_py.linkfaults): one 1 s run of Case 1
with a seeded drop and a duplicate of the surface command and a delay of the autopilot status.
The pure filter: tests/test_link_faults.py."""

import numpy as np
import pytest

from test_network_support import CASE1, run_tow_sil, summary
from tow_msgs_py import topics as TP
from tow_msgs_py.bag import read_raw

DROP = "id=cmd_drop,target=link./tow/autopilot/surface_cmd,kind=drop,probability=0.25,start_s=0.2,end_s=0.4"
DUP = "id=cmd_dup,target=link./tow/autopilot/surface_cmd,kind=duplicate,start_s=0.5,end_s=0.6"
DELAY = "id=status_delay,target=link./tow/autopilot/status,kind=delay,ticks=5,start_s=0.55,end_s=0.95"


@pytest.fixture(scope="module")
def link_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("link")
    r = run_tow_sil("run", CASE1, "--mode", "lockstep", "--out", out, "--quiet",
                    "--set", "sim.duration_s=1.0", "--set", "network.lockstep_timeout_s=0.2",
                    "--fault", DROP, "--fault", DUP, "--fault", DELAY)
    return r, out


def test_link_drop_duplicate_delay_act_as_scheduled(link_run):
    r, out = link_run
    assert r.returncode == 0, r.stderr[-3000:]
    s = summary(out)
    rows = {f["id"]: f for f in s["faults"]}
    # drop: the messages of ticks 20..39 whose draw from the fault's seeded generator is < p
    # (the launcher's seed: faults.fault_rng(run seed, id)); each a lockstep timeout + failsafe
    from tow_sim.core.faults import fault_rng
    draws = np.random.default_rng(int(fault_rng(s["seed"], "cmd_drop").integers(0, 2**63 - 1))).random(20)
    n_drop = int(np.sum(draws < 0.25))
    assert n_drop > 0
    assert rows["cmd_drop"]["link"]["dropped"] == n_drop and rows["cmd_drop"]["link"]["seen"] == 20
    assert s["lockstep_timeouts"] == n_drop and s["failsafe_ticks"] == n_drop
    # the scheduled drop explains every one of them: counted apart, the run stays ok (the
    # verdict judges the flight computer's response), no silent flight computer
    assert s["ok"] and s["lockstep_timeouts_faulted"] == n_drop and s["flight_computer_silent"] is None
    # duplicate: 10 ticks, each second copy rejected by the plant as a past stamp
    assert rows["cmd_dup"]["link"]["duplicated"] == 10
    assert s["rejected_by_reason"].get("bad_stamp_past") == 10
    # the bag: the surface commands the plant's tick got (dropped ticks missing), the
    # duplicates recorded twice; the delayed status written 5 ticks late (after /clock t_k+5)
    cmd_ticks, clocks, status_pos = [], 0, []
    for topic, _ty, lt, _pt, _d in read_raw(str(out / "run.mcap"), [TP.SURFACE_CMD, TP.CLOCK, TP.AUTOPILOT_STATUS]):
        k = int(round(lt / 1e7))
        if topic == TP.CLOCK:
            clocks += 1
        elif topic == TP.SURFACE_CMD:
            cmd_ticks.append(k)
        else:
            status_pos.append((k, clocks))
    dropped = {20 + i for i in range(20) if draws[i] < 0.25}
    want = sorted([k for k in range(100) if k not in dropped] + list(range(50, 60)))
    assert sorted(cmd_ticks) == want
    for k, n_clock in status_pos:
        if 55 <= k < 95:      # released with the autopilot's tick k + 5 (after /clock k + 5)
            assert n_clock >= k + 5, (k, n_clock)
        else:
            assert n_clock <= k + 2, (k, n_clock)
    assert rows["status_delay"]["link"]["delayed"] == 4 and rows["status_delay"]["link"]["lost_at_end"] == 0
    assert rows["status_delay"]["activated_s"] == pytest.approx(0.55)


def test_link_fault_on_a_topic_no_bench_node_publishes_is_refused(tmp_path):
    r = run_tow_sil("run", CASE1, "--mode", "lockstep", "--out", tmp_path, "--quiet", "--autopilot", "external",
                    "--fault", DUP)
    err = r.stderr.strip()
    assert r.returncode == 2 and "\n" not in err and "faults[0].target" in err and "external" in err, err
    # the bench kills only its own autopilot node; a headless run has no nodes
    r = run_tow_sil("run", CASE1, "--mode", "lockstep", "--out", tmp_path, "--quiet", "--autopilot", "external",
                    "--fault", KILL)
    err = r.stderr.strip()
    assert r.returncode == 2 and "\n" not in err and "faults[0].target" in err and "external" in err, err
    r = run_tow_sil("run", CASE1, "--mode", "headless", "--out", tmp_path / "h", "--quiet", "--fault", KILL)
    assert r.returncode == 2 and "SIL node network only" in r.stderr, r.stderr


KILL = "id=fc_kill,target=node.autopilot,kind=kill,start_s=0.5"


@pytest.mark.parametrize("on_timeout", ["continue", "stop"])
def test_scheduled_autopilot_kill_is_the_fault_and_the_failsafe_takes_over(tmp_path, on_timeout):
    r = run_tow_sil("run", CASE1, "--mode", "lockstep", "--out", tmp_path, "--quiet",
                    "--set", "sim.duration_s=1.0", "--set", "network.lockstep_timeout_s=0.05",
                    "--set", f"network.on_timeout={on_timeout}", "--fault", KILL)
    s = summary(tmp_path)
    kills = s["node_kills"]
    assert [(k["fault"], k["node"], k["tick"], k["exit_code"]) for k in kills] == [("fc_kill", "autopilot", 50, -9)]
    row = {f["id"]: f for f in s["faults"]}["fc_kill"]
    assert row["killed_at_s"] == pytest.approx(0.5) and row["activated_s"] == pytest.approx(0.5)
    assert s["nodes"]["autopilot"]["exit_code"] == -9 and s["failed_node"] is None
    cmd_ticks = [int(round(lt / 1e7)) for _t, _ty, lt, _pt, _d in read_raw(str(tmp_path / "run.mcap"), [TP.SURFACE_CMD])]
    assert cmd_ticks == list(range(50))            # the flight computer's last command: tick 49
    if on_timeout == "continue":
        # the planned death is not a crash: the rest of the run flies on the failsafe, ok
        assert r.returncode == 0 and s["ok"], (r.stderr[-2000:], s["error"])
        assert s["sim_time_s"] == pytest.approx(1.0) and s["failsafe_ticks"] == 50
        assert s["lockstep_timeouts_faulted"] == s["lockstep_timeouts"] == 50
        assert s["flight_computer_silent"] is None
    else:
        # network.on_timeout=stop: the first tick without a command ends the run, not ok
        assert r.returncode == 1 and not s["ok"] and "on_timeout=stop" in s["error"], s["error"]
        assert s["sim_time_s"] == pytest.approx(0.5, abs=0.011)


S_KILL = "id=s_kill,target=node.sensors,kind=kill,start_s=0.5"
T_KILL = "id=t_kill,target=node.tug,kind=kill,start_s=0.5"


def _ticks(bag, topic):
    return [int(round(lt / 1e7)) for _t, _ty, lt, _pt, _d in read_raw(str(bag), [topic])]


def test_scheduled_sensors_kill_starves_the_flight_computer_and_the_failsafe_flies_on(tmp_path):
    """node.sensors kill at 0.5 s (Case 1, 1 s, default composition bench, default 2 s lockstep
    timeout): the sensors node runs in its own process (out of the composed bench process, which
    the kill would take down) and SIGKILLs itself before tick 50's samples; no sensor data ->
    no command (the flight computer answers sensor data only): ticks 50..99 fly on the failsafe,
    explained by the kill (the run is ok, no silent flight computer), and the plant does not
    wait 2 s per tick for a command that cannot come."""
    r = run_tow_sil("run", CASE1, "--mode", "lockstep", "--out", tmp_path, "--quiet",
                    "--set", "sim.duration_s=1.0", "--fault", S_KILL)
    s = summary(tmp_path)
    assert r.returncode == 0 and s["ok"], (r.stderr[-2000:], s["error"])
    assert [(k["fault"], k["node"], k["tick"], k["exit_code"]) for k in s["node_kills"]] == \
        [("s_kill", "sensors", 50, -9)]
    assert s["nodes"]["sensors"]["process"] == "sensors" and s["nodes"]["plant"]["process"] == "bench"
    assert s["failed_node"] is None and s["flight_computer_silent"] is None
    assert s["sim_time_s"] == pytest.approx(1.0)
    assert s["failsafe_ticks"] == s["lockstep_timeouts"] == s["lockstep_timeouts_faulted"] == 50
    assert s["timing"]["lockstep_wait_s"] < 30          # 50 x 2 s if the plant had waited
    for topic in TP.SENSOR_TOPICS:
        assert _ticks(tmp_path / "run.mcap", topic) == list(range(50)), topic
    assert _ticks(tmp_path / "run.mcap", TP.SURFACE_CMD) == list(range(50))
    assert {f["id"]: f for f in s["faults"]}["s_kill"]["killed_at_s"] == pytest.approx(0.5)


def test_scheduled_tug_kill_ends_the_tug_telemetry_and_the_plant_flies_the_prescribed_tug(tmp_path):
    """node.tug kill at 0.5 s: /tug/odom and the tow-point trajectory end at tick 49; the tug's
    motion is prescribed, so the plant flies it on its own tug core (the one it cross-checks the
    trajectory against) without waiting for the trajectory: the physics is that of the run
    without the kill (the headless run's final state, bit for bit), the flight computer answers
    every tick, the run is ok."""
    r = run_tow_sil("run", CASE1, "--mode", "lockstep", "--out", tmp_path / "k", "--quiet",
                    "--set", "sim.duration_s=1.0", "--fault", T_KILL)
    s = summary(tmp_path / "k")
    assert r.returncode == 0 and s["ok"], (r.stderr[-2000:], s["error"])
    assert [(k["fault"], k["node"], k["tick"], k["exit_code"]) for k in s["node_kills"]] == \
        [("t_kill", "tug", 50, -9)]
    assert s["nodes"]["tug"]["process"] == "tug"
    assert s["lockstep_timeouts"] == 0 and s["failsafe_ticks"] == 0
    assert s["tug_trajectory"]["missing"] == 50 and s["tug_trajectory"]["mismatch"] == 0
    assert s["timing"]["lockstep_wait_s"] < 30
    assert _ticks(tmp_path / "k" / "run.mcap", TP.TUG_TRAJECTORY) == list(range(50))
    assert max(_ticks(tmp_path / "k" / "run.mcap", TP.TUG_ODOM)) < 50
    assert _ticks(tmp_path / "k" / "run.mcap", TP.SURFACE_CMD) == list(range(100))
    h = run_tow_sil("run", CASE1, "--mode", "headless", "--out", tmp_path / "h", "--quiet",
                    "--set", "sim.duration_s=1.0")
    assert h.returncode == 0, h.stderr[-2000:]
    sh = summary(tmp_path / "h")
    assert s["final_vehicle_pos_ned_m"] == sh["final_vehicle_pos_ned_m"]
    assert s["final_phi_t_deg"] == sh["final_phi_t_deg"] and s["final_theta_t_deg"] == sh["final_theta_t_deg"]


def test_sensor_topic_drop_on_the_command_path_explains_its_timeouts(tmp_path):
    """A link drop (p = 1) of /tow/sensors/imu over ticks 20..29: the autopilot node has no IMU
    sample for those ticks and cannot answer them (it waits for the four sensor topics), so each
    is a lockstep timeout -- explained by the scheduled drop on the command path (the run is ok,
    counted in lockstep_timeouts_faulted, no silent flight computer); from tick 30 it answers
    again (no timeout outside the window)."""
    drop = "id=imu_drop,target=link./tow/sensors/imu,kind=drop,probability=1,start_s=0.2,end_s=0.3"
    r = run_tow_sil("run", CASE1, "--mode", "lockstep", "--out", tmp_path, "--quiet",
                    "--set", "sim.duration_s=0.6", "--set", "network.lockstep_timeout_s=0.2",
                    "--fault", drop)
    s = summary(tmp_path)
    assert r.returncode == 0 and s["ok"], (r.stderr[-2000:], s["error"])
    assert {f["id"]: f for f in s["faults"]}["imu_drop"]["link"]["dropped"] == 10
    assert s["lockstep_timeouts"] == s["lockstep_timeouts_faulted"] == 10
    assert s["flight_computer_silent"] is None and s["failed_node"] is None
    ticks = _ticks(tmp_path / "run.mcap", TP.SURFACE_CMD)
    assert ticks == [k for k in range(60) if not 20 <= k < 30]
