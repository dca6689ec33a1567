"""tow-sil play: a recorded bag republished in order, with its stamps, at the requested rate.

A headless run (3 s of the trim scenario) is played at 2x to a subscriber in this process (its
own rclpy context, on the test process's domain, which the player inherits).  Wall time ~10 s.
"""
import threading
import time

import numpy as np
import pytest

from test_network_support import TRIM, run_tow_sil, shared, start_tow_sil
from tow_msgs_py import convert as C
from tow_msgs_py import qos as Q
from tow_msgs_py import topics as TP
from tow_msgs_py.bag import read_messages

RATE = 2.0
START = 1.8          # --start of the second playback (s)


def _make_played(d):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    r = run_tow_sil("run", TRIM, "--mode", "headless", "--out", d, "--quiet", "--set", "sim.duration_s=3")
    assert r.returncode == 0, r.stderr
    bag = str(d / "run.mcap")
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = Node("play_probe", context=ctx)
    got = {TP.TARGET_ODOM: [], TP.CLOCK: []}
    into = {"got": got}                 # where the probe puts what arrives (one dict per playback)
    node.create_subscription(TP.topic(TP.TARGET_ODOM).msg_class, TP.TARGET_ODOM,
                             lambda m: into["got"][TP.TARGET_ODOM].append((time.perf_counter(), C.ns_from_stamp(m.header.stamp))),
                             Q.profile("lockstep"))
    node.create_subscription(TP.topic(TP.CLOCK).msg_class, TP.CLOCK,
                             lambda m: into["got"][TP.CLOCK].append((time.perf_counter(), C.ns_from_stamp(m.clock))),
                             Q.profile("clock"))
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)
    th = threading.Thread(target=spin, daemon=True)
    th.start()
    try:
        player = start_tow_sil("play", bag, "--rate", RATE, "--topics", TP.TARGET_ODOM,
                               "--wait-subscribers", "1", "--delay", "0.5", "--quiet")
        out, err = player.communicate(timeout=120)
        # the player has sent everything; wait (on the condition, not a fixed time) until the
        # last samples are in: 301 odometry samples and the clock of each
        end = time.monotonic() + 30.0
        while time.monotonic() < end and (len(got[TP.TARGET_ODOM]) < 301 or len(got[TP.CLOCK]) < 301):
            time.sleep(0.01)
        assert player.returncode == 0, err
        # the same bag from 1.8 s on (--start), at 4x: the odometry and clock of t >= 1.8 s
        late = into["got"] = {TP.TARGET_ODOM: [], TP.CLOCK: []}
        player = start_tow_sil("play", bag, "--rate", 4.0, "--start", START, "--topics", TP.TARGET_ODOM,
                               "--wait-subscribers", "1", "--delay", "0.5", "--quiet")
        out, err = player.communicate(timeout=120)
        end = time.monotonic() + 30.0
        while time.monotonic() < end and (len(late[TP.TARGET_ODOM]) < 121 or len(late[TP.CLOCK]) < 121):
            time.sleep(0.01)
        got["from_start"] = late
    finally:
        stop.set()
        th.join(timeout=5)
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    assert player.returncode == 0, err
    recorded = {t: [lt for tp, lt, _m in read_messages(bag, [t])] for t in (TP.TARGET_ODOM, TP.CLOCK)}
    return got, recorded


@pytest.fixture(scope="module")
def played(tmp_path_factory):
    return shared(tmp_path_factory, "play", _make_played)


def test_messages_arrive_in_order_with_their_stamps(played):
    got, rec = played
    stamps = [s for _w, s in got[TP.TARGET_ODOM]]
    assert stamps == rec[TP.TARGET_ODOM] and len(stamps) == 301


def test_clock_carries_the_recorded_times(played):
    got, rec = played
    assert [s for _w, s in got[TP.CLOCK]] == rec[TP.CLOCK]


def test_playback_runs_at_the_requested_rate_within_10_percent(played):
    """Paced, not a burst: a load can only slow the player down, so the checks are lower bounds
    of the wall time (no timed upper bound) and a count: in every tenth of the playback's
    scheduled wall time arrive at most the samples scheduled for it plus 10 % of all."""
    got, _rec = played
    odo = got[TP.TARGET_ODOM]
    (w0, s0), (w1, s1) = odo[0], odo[-1]
    want = (s1 - s0) / 1e9 / RATE
    assert (w1 - w0) >= 0.9 * want
    mid = len(odo) // 2
    wm, sm = odo[mid]
    assert (wm - w0) >= 0.9 * (sm - s0) / 1e9 / RATE            # the first half is paced too
    sched = np.array([(s - s0) / 1e9 / RATE for _w, s in odo])
    wall = np.array([w - w0 for w, _s in odo])
    for k in range(10):
        t = (k + 1) * want / 10.0
        assert np.sum(wall <= t) <= np.sum(sched <= t) + 0.1 * len(odo), k


def test_play_from_start_skips_the_first_seconds(played):
    """--start 1.8: exactly the messages logged at t >= bag start + 1.8 s (121 of the 301
    odometry samples, t = 1.80 ... 3.00 s), in order with their stamps, and /clock from 1.8 s."""
    got, rec = played
    late = got["from_start"]
    t0 = min(rec[TP.TARGET_ODOM][0], rec[TP.CLOCK][0])
    want = [lt for lt in rec[TP.TARGET_ODOM] if lt >= t0 + int(START * 1e9)]
    assert len(want) == 121
    assert [s for _w, s in late[TP.TARGET_ODOM]] == want
    clock = [s for _w, s in late[TP.CLOCK]]
    assert clock == [lt for lt in rec[TP.CLOCK] if lt >= t0 + int(START * 1e9)] and clock[0] == want[0]


def test_play_refuses_bad_input(tmp_path):
    r = run_tow_sil("play", tmp_path / "none.mcap", timeout=60)
    assert r.returncode == 2 and "no such bag" in r.stderr
