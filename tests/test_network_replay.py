"""tow-sil replay (issue 13): open-loop lockstep replay of a bag's sensor topics.

Reuses the 3 s Case 1 lockstep and headless runs of tests/test_network_lockstep.py (one shared
fixture; five faults, among them a cable-angle dropout: the replay takes the run's --fault
entries from summary.json).  Our autopilot node replayed against its own lockstep bag and against the headless bag
reproduces the recorded commands bit for bit; a changed gain (--scenario --set) and an external
flight computer (tests/fc_minimal.py) differ, exit 1, with the first tick beyond the tolerance.
~4 replays of 300 ticks, ~10 s wall each."""
import sys
import shlex
import json
import os

import numpy as np

from test_network_lockstep import _make_runs
from test_network_support import CASE1, FC, rosbags_read, run_tow_sil, shared
from tow_msgs_py import topics as TP


def _runs(tmp_path_factory):
    return shared(tmp_path_factory, "lockstep", _make_runs)


def _replay(bag_dir, out, *args):
    r = run_tow_sil("replay", bag_dir, "--out", out, *args, timeout=300)
    res = json.load(open(os.path.join(out, "replay.json"))) if os.path.isfile(os.path.join(out, "replay.json")) else None
    return r, res


def test_our_autopilot_reproduces_its_own_commands_bit_for_bit(tmp_path_factory, tmp_path):
    """Against its own lockstep bag: bit for bit (the node saw these very bytes).  Against the
    headless bag of the same run: within 1e-15 rad, not bit for bit - the headless autopilot got
    the sensor values before they were put on the wire, and the vertical gyro's roll and pitch
    cross it as a quaternion (the ~1 ulp of tests/test_network_lockstep.py)."""
    runs = _runs(tmp_path_factory)
    for name, d, tol in (("lockstep", runs["dirs"][0], "0"), ("headless", runs["headless"], "1e-15")):
        r, res = _replay(d, tmp_path / name, "--tol", tol)
        assert r.returncode == 0, r.stdout + r.stderr
        assert "open loop" in r.stdout
        assert res["ticks"] == res["compared"] == 300 and res["missing_answers"] == 0, res
        for s in res["surfaces"].values():
            if name == "lockstep":
                assert s["bit_identical"] and s["max_abs_diff_rad"] == 0.0, (name, res["surfaces"])
            else:
                assert s["max_abs_diff_rad"] <= 1e-15, res["surfaces"]
        # replay.mcap: the new commands beside the recorded ones, the same values, decoded independently
        got = rosbags_read(tmp_path / name / "replay.mcap")
        new = [list(m.position) for _t, m in got[TP.SURFACE_CMD]]
        old = [list(m.position) for _t, m in got["/tow/replay/recorded_surface_cmd"]]
        assert len(new) == len(old) == 300
        if name == "lockstep":
            assert np.array_equal(np.array(new), np.array(old))
        else:
            assert np.allclose(new, old, rtol=0, atol=1e-15)
        assert max(abs(x[2]) for x in new) > 1e-3        # the maneuver's rudder command is in there
        assert [list(m.position) for _t, m in rosbags_read(os.path.join(d, "run.mcap"))[TP.SURFACE_CMD]] == old
        assert os.path.getsize(tmp_path / name / "replay.png") > 10000


def test_a_changed_gain_and_another_flight_computer_differ(tmp_path_factory, tmp_path):
    runs = _runs(tmp_path_factory)
    d = runs["dirs"][0]
    r, res = _replay(d, tmp_path / "gain", "--scenario", CASE1, "--set", "sim.duration_s=3",
                     "--set", "autopilot.stationkeeping.K_T_rad_per_N=5e-4")
    assert r.returncode == 1 and "beyond the tolerance: elevator" in r.stderr, r.stdout + r.stderr
    el = res["surfaces"]["elevator"]
    # the tension loop acts from the first tick that has a tension error
    assert el["first_tick_beyond_tol"] <= 2 and 1e-6 < el["max_abs_diff_rad"] < 1e-2, el
    # the roll channel does not see K_T; the yaw channel only through the SKA's coupling (this run's
    # gyro noise from 0.5 s): 7.5e-8 rad measured, against 3e-4 rad of elevator
    assert res["surfaces"]["aileron"]["bit_identical"]
    assert res["surfaces"]["rudder"]["max_abs_diff_rad"] < 1e-2 * el["max_abs_diff_rad"]
    r, res = _replay(d, tmp_path / "fc", "--autopilot", "external", "--fc-cmd", f"{shlex.quote(sys.executable)} {FC} --idle-exit 3",
                     "--tol", "1e-4")
    assert r.returncode == 1, r.stdout + r.stderr
    # fc_minimal holds no trim elevator: beyond 1e-4 rad from the first tick (the trim elevator
    # of Case 1 is 1.5e-4 rad in the tug-fixed cable axes; it was 6.2e-3 with heading axes)
    assert res["surfaces"]["elevator"]["first_tick_beyond_tol"] == 0, res["surfaces"]
    assert res["surfaces"]["aileron"]["max_abs_diff_rad"] < 1e-3          # but damps roll about as we do
    # fc_minimal waits for all four sensor topics of a tick: at the recorded cable-angle dropout
    # (1.5 s) it answers no more and leaves (idle exit); the replay ends there, the rest unanswered
    assert res["answered"] == 150 and res["first_missing_s"] == 1.5 and res["missing_answers"] == 150, res
    assert "FC DONE 150" in open(tmp_path / "fc" / "logs" / "fc.log").read()


def test_bad_input(tmp_path):
    from tow_msgs_py.bag import BagWriter
    with BagWriter(str(tmp_path / "run.mcap")) as w:
        w.add_topic(TP.REEL_STATE, "sensor_msgs/msg/JointState")
    r = run_tow_sil("replay", tmp_path, "--out", tmp_path / "o")
    assert r.returncode == 2 and "no sensor messages" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = run_tow_sil("replay", tmp_path, "--out", tmp_path / "o", "--autopilot", "external")
    assert r.returncode == 2 and "--fc-cmd" in r.stderr
    r = run_tow_sil("replay", tmp_path, "--out", tmp_path / "o", "--tol", "nan")
    assert r.returncode == 2 and "--tol" in r.stderr
