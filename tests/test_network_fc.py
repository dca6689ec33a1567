"""An outside flight computer (tests/fc_minimal.py, rclpy + message packages only) in the loop.

Runs (``--autopilot external``, Case 1 scenario, our autopilot node not started):
  * good: fc_minimal answers every tick;
  * bad: fc_minimal sends one malformed command of each class (ticks 10..60) before the good one,
    then goes stale at tick 75 (lockstep timeout 0.5 s, failsafe hold, continue);
  * stop: fc_minimal stale from tick 5 with network.on_timeout=stop.
good and bad run at the same time on two domains.  Wall time: ~20-30 s on 2 cores.
"""
import subprocess
import sys

import numpy as np
import pytest

from test_network_support import external_run, finish_external, CASE1, FC, rosbags_read, shared, start_tow_sil, summary
from tow_msgs_py import convert as C
from tow_msgs_py import dds
from tow_msgs_py import topics as TP


def _make_good_and_bad(base):
    g = external_run(base / "good", 1.0, [])
    # timeout 1.0 s: far above a tick's latency even on a loaded machine, 5 stale ticks
    b = external_run(base / "bad", 0.8, ["--bad-commands", "--stale-after", "75"],
                      ["--set", "network.lockstep_timeout_s=1.0"])
    rg, rb = finish_external(*g), finish_external(*b)
    rg["summary"], rb["summary"] = summary(base / "good"), summary(base / "bad")
    return rg, rb


@pytest.fixture(scope="module")
def good_and_bad(tmp_path_factory):
    rg, rb = shared(tmp_path_factory, "fc", _make_good_and_bad)
    rb["bag"] = rosbags_read(rb["summary"]["bag"])
    return rg, rb


def _diag(bag, needle):
    out = []
    for _t, m in bag.get(TP.DIAGNOSTICS, []):
        for st in m.status:
            if needle in st.message:
                out.append((st.level, st.message, {kv.key: kv.value for kv in st.values}))
    return out


def test_external_flight_computer_closes_the_loop(good_and_bad):
    r, _ = good_and_bad
    s = r["summary"]
    assert r["rc"] == 0, r["stderr"]
    assert "FC READY" in r["fc_out"] and "FC DONE 100" in r["fc_out"], r["fc_out"] + r["fc_err"]
    assert s["ok"] and s["autopilot"] == "external" and "autopilot" not in s["nodes"]
    assert s["messages"][TP.SURFACE_CMD] == 100
    assert s["rejected_commands"] == 0 and s["lockstep_timeouts"] == 0 and s["missed_deadlines"] == 0


@pytest.mark.parametrize("reason,detail", [("bad_names", None), ("bad_length", None),
                                           ("non_finite", None), ("bad_stamp", "bad_stamp_past"),
                                           ("bad_stamp", "bad_stamp_future")])
def test_each_class_of_bad_command_is_rejected_counted_and_reported(good_and_bad, reason, detail):
    _, r = good_and_bad
    s = r["summary"]
    by = s["rejected_by_reason"]
    # on a loaded machine a tick can also time out by itself; the flight computer's late reply to
    # it is then rejected as a stamp from the past: count those extras, never fewer
    extra = s["lockstep_timeouts"] - 5
    assert extra >= 0
    if detail is None:
        assert by[reason] == 1
    elif detail == "bad_stamp_future":
        assert by[detail] == 1
    else:
        assert 1 <= by[detail] <= 1 + extra
    assert by["bad_stamp"] == by.get("bad_stamp_past", 0) + by.get("bad_stamp_future", 0)
    assert 5 <= s["rejected_commands"] <= 5 + extra
    reports = _diag(r["bag"], f"({reason})")
    assert reports and all(lv in (1, b"\x01") for lv, _m, _v in reports)   # WARN
    if detail is not None:
        word = "past" if detail.endswith("past") else "future"
        assert any(word in m for _l, m, _v in reports)


def test_out_of_range_command_is_clamped_and_applied(good_and_bad):
    _, r = good_and_bad
    s = r["summary"]
    assert s["clamped_commands"] == 1
    assert _diag(r["bag"], "(out_of_range)")
    # the clamped command is the tick's command: the actuator runs to its limit, no timeout then
    surf = [C.parse_surfaces(m)["defl"][0] for _t, m in r["bag"][TP.TARGET_SURFACES]]
    from tow_sim.core.config import load_scenario
    # the command is the tick's command for one 10 ms tick: the 10 Hz actuator moves toward the
    # aileron's own limit (0.04458 rad, the paper actuator) by ~0.012 rad in that tick, never past it
    lim = load_scenario(CASE1).actuator.limits_rad[0]
    assert 0.2 * lim < max(surf) <= lim + 1e-12, (max(surf), lim)


def test_bad_commands_leave_the_state_finite_and_the_run_going(good_and_bad):
    _, r = good_and_bad
    s = r["summary"]
    # it flies to its end (on_timeout=continue); not ok only because the flight computer went
    # silent at tick 75 (below), not for the rejected commands
    assert s["sim_time_s"] == pytest.approx(0.8)
    assert not s["ok"] and s["failed_node"] == "flight_computer" and "silent" in s["error"]
    odom = r["bag"][TP.TARGET_ODOM]
    assert len(odom) == 81
    for _t, m in odom:
        p = m.pose.pose.position
        assert np.all(np.isfinite([p.x, p.y, p.z, m.twist.twist.angular.x]))


def test_stale_flight_computer_triggers_failsafe_and_diagnostic(good_and_bad):
    _, r = good_and_bad
    s = r["summary"]
    # exactly the 5 stale ticks 75..79 -- plus, on a loaded machine, ticks that timed out by themselves
    n = s["lockstep_timeouts"]
    assert n >= 5 and s["failsafe_ticks"] == n and s["missed_deadlines"] == n
    fs = _diag(r["bag"], "failsafe: no valid")
    assert len(fs) == n and all("'hold'" in m for _l, m, _v in fs)
    assert set(range(75, 80)) <= {int(v["tick"]) for _l, _m, v in fs}


def test_flight_computer_that_goes_silent_mid_run_fails_the_run_loudly(good_and_bad):
    """Guide rule 10: the flight computer stays matched but stops answering at tick 75 and no
    scheduled fault explains it: the run flies on (on_timeout=continue) but fails -- exit 1, a
    console line, an ERROR on /diagnostics, summary.json error, failed_node flight_computer,
    flight_computer_silent (before: ok true with the timeouts only counted)."""
    _, r = good_and_bad
    s = r["summary"]
    assert r["rc"] == 1, r["stderr"][-2000:]
    assert not s["ok"] and s["failed_node"] == "flight_computer"
    assert "flight computer silent" in s["error"] and "external flight computer" in s["error"]
    assert "error: flight computer silent" in r["stderr"]
    # the first unexplained timeout: tick 75 (earlier only if a tick timed out by itself)
    assert s["flight_computer_silent"]["tick"] <= 75 and s["lockstep_timeouts_faulted"] == 0
    errs = [m for lv, m, _v in _diag(r["bag"], "flight computer silent") if lv in (2, b"\x02")]
    assert len(errs) == 1


def test_stale_flight_computer_with_on_timeout_stop_ends_the_run(tmp_path):
    lease, launcher, fc = external_run(tmp_path, 1.0, ["--stale-after", "5"],
                                        ["--set", "network.lockstep_timeout_s=1.0",
                                         "--set", "network.on_timeout=stop"])
    r = finish_external(lease, launcher, fc)
    s = summary(tmp_path)
    assert r["rc"] == 1
    assert not s["ok"] and "lockstep timeout" in s["error"] and "on_timeout=stop" in s["error"]
    assert s["failed_node"] == "flight_computer" and "flight computer silent" in s["error"]
    assert s["sim_time_s"] == pytest.approx(0.05)
    bag = rosbags_read(s["bag"])
    assert len(bag[TP.TARGET_ODOM]) == 6 and _diag(bag, "failsafe")


def test_flight_computer_silent_in_real_time_fails_the_run(tmp_path):
    """Real time never waits for a command, so a matched flight computer that stops answering
    (after tick 50 here) shows only as ticks without one; once nothing came for
    network.lockstep_timeout_s of real time (0.5 s) the run fails like in lockstep: exit 1,
    failed_node flight_computer, the console line, one ERROR on /diagnostics.  It still flies
    to its end (real time has no on_timeout stop)."""
    lease, launcher, fc = external_run(tmp_path, 2.0, ["--stale-after", "50"],
                                        ["--set", "network.lockstep_timeout_s=0.5"], mode="realtime")
    r = finish_external(lease, launcher, fc)
    s = summary(tmp_path)
    assert r["rc"] == 1, r["stderr"][-2000:]
    assert not s["ok"] and s["failed_node"] == "flight_computer"
    assert "flight computer silent" in s["error"] and "real time" in s["error"]
    assert "error: flight computer silent" in r["stderr"]
    assert s["sim_time_s"] == pytest.approx(2.0)
    # the last answer was for tick 49 (or a little later, a late one): silent 50 ticks on
    assert 95 <= s["flight_computer_silent"]["tick"] <= 130, s["flight_computer_silent"]
    bag = rosbags_read(s["bag"])
    errs = [m for lv, m, _v in _diag(bag, "flight computer silent") if lv in (2, b"\x02")]
    assert len(errs) == 1 and "real time" in errs[0]


def test_slow_first_answer_is_waited_for_once(tmp_path):
    """Tick 0 waits up to network.startup_timeout_s (the FC matched but is still starting):
    a 2.5 s first answer with a 1 s lockstep timeout is no timeout; later ticks keep the 1 s."""
    lease, launcher, fc = external_run(tmp_path, 0.3, ["--first-delay", "2.5"],
                                        ["--set", "network.lockstep_timeout_s=1.0"])
    r = finish_external(lease, launcher, fc)
    s = summary(tmp_path)
    assert r["rc"] == 0 and s["ok"], (r["stderr"][-2000:], s.get("error"))
    assert s["lockstep_timeouts"] == 0 and s["missed_deadlines"] == 0
    assert s["timing"]["lockstep_wait_s"] > 2.4          # it did wait for the slow first answer
