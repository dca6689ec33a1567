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

from test_network_support import (CASE1, FC, TRIM, node_pids, rosbags_read, start_tow_sil, summary,
                                  wait_for_file_text)
from tow_msgs_py import dds
from tow_msgs_py import topics as TP


def _external_run(out_dir, duration, fc_args, sets=()):
    lease = dds.allocate_domain_id()
    env = dds.ros_env(lease.domain_id)
    launcher = start_tow_sil("run", CASE1, "--mode", "lockstep", "--autopilot", "external",
                             "--domain-id", lease.domain_id, "--out", out_dir, "--quiet",
                             "--set", f"sim.duration_s={duration}", *sets)
    fc = subprocess.Popen([sys.executable, FC, "--idle-exit", "3", *fc_args], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return lease, launcher, fc


def _finish(lease, launcher, fc, timeout=240):
    try:
        lo, le = launcher.communicate(timeout=timeout)
        fo, fe = fc.communicate(timeout=60)
    finally:
        for p in (launcher, fc):
            if p.poll() is None:
                p.kill()
        lease.release()
    return {"rc": launcher.returncode, "stderr": le, "fc_out": fo, "fc_err": fe}


def test_rejected_command_answers_its_tick_without_a_timeout(tmp_path):
    """A flight computer sending NaN in every 7th command over 3 s of Case 1 (the default 2 s
    lockstep timeout): before, each NaN cost a 2 s timeout and a failsafe tick (42 of them, a
    90 s run); now the rejected command ends the tick's wait and the held command is applied."""
    lease, launcher, fc = _external_run(tmp_path, 3.0, ["--nan-every", "7"])
    r = _finish(lease, launcher, fc)
    s = summary(tmp_path)
    assert r["rc"] == 0, r["stderr"][-2000:]
    assert "FC NAN 42" in r["fc_out"], r["fc_out"]
    assert s["ok"] and s["sim_time_s"] == pytest.approx(3.0)
    assert s["rejected_by_reason"]["non_finite"] == 42 and s["rejected_commands"] == 42
    assert s["held_command_ticks"] == 42
    assert s["lockstep_timeouts"] == 0 and s["failsafe_ticks"] == 0 and s["missed_deadlines"] == 0
