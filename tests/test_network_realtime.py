"""Real-time mode: the plant paces the simulation to the wall clock and never waits.

One 1.5 s run (4 nodes) of the free-flight SCAS scenario with a 1 g pull-up command at 0.3 s,
and the headless run of the same scenario.  Timing figures are printed by bench/, not asserted
here; what is checked is that the run is paced (not faster than real time), that every tick is
integrated and recorded, that the timing and deadline fields are reported, and that the
autopilot's commands are really applied (the elevator follows the headless run's, where a
plant that held or ignored the commands would stay at trim).  Wall time ~15 s.
"""
import numpy as np
import pytest

from test_network_support import SCENARIOS, rosbags_read, run_tow_sil, shared, summary
from tow_msgs_py import topics as TP

PULL_UP = str(SCENARIOS / "pitch_accel_step.yaml")
SETS = ["--set", "sim.duration_s=1.5", "--set",
        "autopilot.mission=[{t_s: 0.0, mode: scas, nz_cmd_mps2: -9.80665}, "
        "{t_s: 0.3, mode: scas, nz_cmd_mps2: -19.6133}]"]


def _make_rt(d):
    r = run_tow_sil("run", PULL_UP, "--mode", "realtime", "--out", d / "rt", "--quiet", *SETS)
    h = run_tow_sil("run", PULL_UP, "--mode", "headless", "--out", d / "headless", "--quiet", *SETS)
    assert h.returncode == 0, h.stderr
    return {"returncode": r.returncode, "stderr": r.stderr}, summary(d / "rt"), summary(d / "headless")


@pytest.fixture(scope="module")
def rt_run(tmp_path_factory):
    return shared(tmp_path_factory, "realtime", _make_rt)


def test_realtime_run_is_paced_to_the_wall_clock(rt_run):
    r, s, _h = rt_run
    assert r["returncode"] == 0, r["stderr"]
    assert s["ok"] and s["mode"] == "realtime" and s["sim_time_s"] == pytest.approx(1.5)
    # 150 periods of 10 ms: the loop cannot take less than 1.5 s of wall time
    assert s["loop_wall_time_s"] >= 1.5 - 0.011
    t = s["timing"]
    assert {"jitter_ms_p50", "jitter_ms_p99", "jitter_ms_max", "overruns"} <= set(t)
    # a tick is never published before its wall time (the plant waits for it): jitter >= 0
    assert t["jitter_ms_p50"] >= 0.0 and np.isfinite(t["jitter_ms_max"])
    # missing commands are held, never waited for: every one of them is a failsafe tick
    assert s["failsafe_ticks"] == s["missed_deadlines"]
    assert 0 <= s["missed_deadlines"] < 150 and 0 <= s["late_commands"] <= 150


def test_realtime_run_records_every_tick(rt_run):
    _r, s, _h = rt_run
    bag = rosbags_read(s["bag"])
    assert len(bag[TP.TARGET_ODOM]) == 151 and len(bag[TP.CLOCK]) == 151
    assert s["recorder_complete"] is True
    # the command of a tick may come late (then held): at most one per tick was applied
    assert len(bag[TP.SURFACE_CMD]) == 150


def test_realtime_run_applies_the_autopilots_commands(rt_run):
    """The pull-up moves the elevator by several mrad; in real time the applied deflections follow
    the headless run's (the same commands, a few possibly one tick late or held)."""
    _r, s, h = rt_run
    de = lambda bag: np.array([m.position[1] for _t, m in rosbags_read(bag)[TP.TARGET_SURFACES]])
    rt, ref = de(s["bag"]), de(h["bag"])
    assert len(rt) == len(ref) == 151
    swing = np.max(np.abs(ref - ref[0]))
    assert swing > 0.003                         # the command matters: > 3 mrad of elevator
    # each held command shifts the response by about one tick of its rate (< 1 % of the swing)
    assert np.max(np.abs(rt - ref)) < 0.15 * swing + 0.01 * swing * s["missed_deadlines"], \
        (np.max(np.abs(rt - ref)), swing, s["missed_deadlines"])
    assert abs(rt[-1] - rt[0]) > 0.5 * swing     # it moved: neither held at trim nor ignored


# ----------------------------------------------------------------------------- hold on a miss
def _run_with_fc(d, name, *fc_args):
    """Real time with an outside flight computer (tests/fc_minimal.py) holding an elevator
    offset of 0.08 rad."""
    import subprocess
    import sys
    from test_network_support import FC, start_tow_sil
    from tow_msgs_py import dds
    lease = dds.allocate_domain_id()
    try:
        launcher = start_tow_sil("run", PULL_UP, "--mode", "realtime", "--autopilot", "external",
                                 "--domain-id", lease.domain_id, "--out", d / name, "--quiet", *SETS)
        fc = subprocess.Popen([sys.executable, FC, "--idle-exit", "3", *fc_args,
                               "--offset", "0.0", "0.08", "0.0"], env=dds.ros_env(lease.domain_id),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        _lo, le = launcher.communicate(timeout=240)
        fo, fe = fc.communicate(timeout=60)
    finally:
        lease.release()
    return {"returncode": launcher.returncode, "stderr": le, "fc": fo + fe}, summary(d / name)


def _make_stale(d):
    """The flight computer answers ticks 0..49, then goes silent."""
    return _run_with_fc(d, "stale", "--stale-after", "50")


@pytest.fixture(scope="module")
def stale_run(tmp_path_factory):
    return shared(tmp_path_factory, "realtime_stale", _make_stale)


def test_realtime_holds_the_last_command_when_the_flight_computer_goes_silent(stale_run):
    """§6.1: on a miss the plant holds the newest valid command and never waits: the run ends on
    the wall clock with every tick integrated, the 100 silent ticks are missed deadlines, and
    the surfaces settle on the flight computer's last command, not on the trim."""
    r, s = stale_run
    assert r["returncode"] == 0, r["stderr"]
    assert s["ok"] and s["sim_time_s"] == pytest.approx(1.5)
    bag = rosbags_read(s["bag"])
    assert len(bag[TP.CLOCK]) == 151                     # never waited: every tick integrated
    cmds = bag[TP.SURFACE_CMD]
    assert 40 <= len(cmds) <= 50                         # ticks 0..49 (a late one may be lost)
    assert s["missed_deadlines"] >= 100 and s["failsafe_ticks"] == s["missed_deadlines"]
    last = cmds[-1][1].position[1]
    trim = s["trim"]["commands_rad"]["elevator"]
    assert abs(last - trim) > 0.02                       # the held command is not the trim
    surf = [m.position[1] for _t, m in bag[TP.TARGET_SURFACES]]
    # the 10 Hz actuator has 1 s after tick 50 to reach the held command
    assert surf[-1] == pytest.approx(last, abs=2e-3), (surf[-1], last, trim)


# ----------------------------------------------------------------------------- late commands used
def _make_late(d):
    """The flight computer answers every tick 25 ms (2.5 periods) after its sensor samples."""
    return _run_with_fc(d, "late", "--late", "0.025")


@pytest.fixture(scope="module")
def late_run(tmp_path_factory):
    return shared(tmp_path_factory, "realtime_late", _make_late)


def test_realtime_uses_late_commands_as_the_newest_valid_one(late_run):
    """§6.1: a command stamped before the current tick is late and, if it is the newest valid
    one, used.  Every answer of this flight computer comes after its deadline (it sleeps 2.5
    periods first; a load only delays it more), so no tick has its own command: a plant that
    dropped late commands would hold the trim (the failsafe before any valid command), one that
    used them follows the flight computer's 0.08 rad elevator."""
    r, s = late_run
    assert r["returncode"] == 0, r["stderr"]
    assert s["ok"] and s["sim_time_s"] == pytest.approx(1.5)
    bag = rosbags_read(s["bag"])
    assert len(bag[TP.CLOCK]) == 151                     # never waited for the slow computer
    assert s["late_commands"] >= 5, s                    # ~60 answers in 1.5 s at 25 ms each
    # no answer came in time: every tick held the newest late command (or the trim before it)
    assert s["failsafe_ticks"] == s["missed_deadlines"] and s["missed_deadlines"] >= 140, s
    trim = s["trim"]["commands_rad"]["elevator"]
    cmds = [m.position[1] for _t, m in bag[TP.SURFACE_CMD]]
    assert cmds and all(abs(c - trim) > 0.02 for c in cmds)          # the computer's elevator
    surf = [m.position[1] for _t, m in bag[TP.TARGET_SURFACES]]
    # the applied deflection left the trim for the late commands: at the end within 2 mrad of
    # the last one received before it (the 10 Hz actuator had the run to get there)
    assert abs(surf[-1] - trim) > 0.02, (surf[-1], trim)
    assert min(abs(surf[-1] - c) for c in cmds) < 2e-3, (surf[-1], cmds[-5:])


def test_realtime_tick_chain_processes_lock_their_memory(rt_run):
    """network.realtime_memlock (default on): the plant, tug, sensors and autopilot processes
    locked their memory at go (VmLck read by the launcher before 'exit'), or, where the machine
    does not allow it, each said so in its log; the recorder is never locked."""
    from pathlib import Path
    _r, s, _h = rt_run
    sched = s["scheduling"]
    assert set(sched) == {"plant", "tug", "sensors", "autopilot"}
    for role, v in sched.items():
        if v["locked_kib"] == 0:        # the node's own log (bench.log for a composed process)
            assert "memory not locked" in Path(s["nodes"][role]["log"]).read_text(), role
        else:
            assert v["locked_kib"] > 10_000, (role, v)    # a Python + rclpy process: >> 10 MB
