"""tow_recorder_node: records every contract topic to DIR/run.mcap (tow_msgs_py.bag.BagWriter).

Raw (serialized) subscriptions with each topic's contract QoS; the CDR bytes go to the bag
unchanged (BagWriter only drops Fast CDR's trailing padding words).  Log time = the message's
own stamp (header.stamp, /clock's clock, the first marker's stamp for /tow/scene), read from the
CDR bytes without deserializing; /tow/autopilot/command (no stamp) gets the latest /clock time.

Stopping:
  * SIGINT / SIGTERM / ``stop`` on stdin: close the bag (summary, footer) and exit 0;
  * ``expect {"topic": count, ...}`` on stdin (the launcher at the end of a run): wait until
    that many messages of each topic are in the bag (or ``end_timeout_s``), then close;
  * progress: every PROGRESS_EVERY-th /clock it has written, a ``tow_recorder`` OK status on
    /diagnostics (stamped with that clock, value ``recorded_clock`` = the count): the lockstep
    plant uses it to bound the recorder's lag (deterministic: the same ticks in every run);
  * SIGKILL: the file stays readable (tow_msgs_py.bag.read_messages / recover); lost are the
    messages of the chunk being built: at most 256 KiB or CHUNK_INTERVAL_S = 0.25 s of wall
    time, whichever comes first (plus what DDS had not yet delivered).

Run alone:  tow_recorder_node --ros-args --params-file DIR/params/recorder.yaml
"""
from __future__ import annotations

import os
import struct
import sys
import time

from .common import Runtime, fail, load_cfg, run_main

_NS = 1_000_000_000
#: a chunk is handed to the kernel after this much wall time (or 256 KiB): what a SIGKILL loses
CHUNK_INTERVAL_S = 0.25
#: the recorder reports its progress on /diagnostics every this many /clock messages; the plant
#: (lockstep) keeps within network.recorder_lag_ticks of it, so no writer's history (KEEP_LAST
#: 100) is overwritten before the recorder has the sample
PROGRESS_EVERY = 10


def stamp_reader(type_str: str):
    """A function CDR bytes -> stamp ns (or None) for one message type."""
    def at(offset):
        def f(data):
            if len(data) < offset + 8:
                return None
            sec, nsec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, offset)
            return sec * _NS + nsec
        return f

    if type_str == "std_msgs/msg/String":
        return lambda data: None
    if type_str == "visualization_msgs/msg/MarkerArray":
        first = at(8)

        def marker(data):
            if len(data) < 8:
                return None
            n = struct.unpack_from("<I" if data[1] == 1 else ">I", data, 4)[0]
            return first(data) if n > 0 else None
        return marker
    return at(4)      # builtin_interfaces/Time first: Clock, and every type with a header


def main(argv=None) -> int:
    return run_main(lambda: _main(argv))


def _main(argv) -> int:
    rt = Runtime("recorder", argv, extra_params={"end_timeout_s": 20.0, "bag_name": "run.mcap",
                                                 "canonical_topics_json": "[]"})
    from tow_msgs_py import topics as TP
    from tow_msgs_py.bag import BagWriter

    cfg = load_cfg(rt)
    out_dir = rt.p["out_dir"]
    if not out_dir:
        fail("parameter out_dir: required (the run directory)")
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, rt.p["bag_name"])
    writer = BagWriter(path, max_chunk_interval_s=CHUNK_INTERVAL_S, custom_data={"scenario": cfg.name, "mode": rt.p["mode"],
                                          "seed": str(cfg.seed), "recorder": "tow_recorder_node"})
    counts = {t: 0 for t in TP.CONTRACT_TOPICS}
    clock = {"ns": 0}
    state = {"last_write": time.monotonic(), "dirty": False}

    from tow_msgs_py import fastcdr as X
    rt.publisher(TP.DIAGNOSTICS)

    import json
    # topics whose every publisher encodes canonical CDR (tow_msgs_py.fastcdr: zero padding,
    # nothing after the last field) are appended as they are; the others (rclpy-built, e.g. an
    # external flight computer's) go through BagWriter.write, which drops Fast CDR's stray words
    canonical = set(json.loads(rt.p["canonical_topics_json"]))

    def make_cb(topic: str, type_str: str):
        read = stamp_reader(type_str)
        is_clock = topic == TP.CLOCK
        put = writer.write_raw if topic in canonical else writer.write

        def cb(data: bytes):
            t = read(data)
            if t is None or t < 0:
                t = clock["ns"]
            elif is_clock:
                clock["ns"] = max(clock["ns"], t)
            put(topic, data, t)
            counts[topic] += 1
            state["dirty"] = True
            state["last_write"] = time.monotonic()
            if is_clock and counts[topic] % PROGRESS_EVERY == 0:
                rt.publish(TP.DIAGNOSTICS, X.diagnostic_array_cdr(t, [
                    {"name": "tow_recorder", "level": "OK", "message": "recording",
                     "values": {"recorded_clock": counts[topic]}}]))
        return cb

    for row in TP.TOPICS:
        rt.subscription(row.name, make_cb(row.name, row.type), raw=True)
    # always rclpy's EventsExecutor here (one take per message as it arrives), whatever the
    # network.executor: with the 'waitset' drain (or a timer-driven drain), runs where a node
    # was SIGKILLed sometimes lost the last ~1-70 ticks of the other writers' samples in the
    # recorder (tests/test_network_faults.py; not seen with the EventsExecutor)
    if rt.p["executor"] == "waitset":
        rt.executor.add_node(rt.node)
    else:
        rt.start()
    events = rt.p["executor"] in ("waitset", "events")
    from rclpy.task import Future
    never = Future()

    def spin_for(seconds: float) -> None:
        """Serve messages for ``seconds``: with the EventsExecutor its own C++ loop (no Python
        round trip per message, as with spin_once), else spin_once."""
        if not events:
            rt.executor.spin_once(timeout_sec=seconds)
            return
        prof = rt.prof
        if prof is None:
            rt.executor.spin_until_future_complete(never, timeout_sec=seconds)
            return
        n0, t0 = prof["cb_n"], time.thread_time()
        rt.executor.spin_until_future_complete(never, timeout_sec=seconds)
        prof["spin_s"] += time.thread_time() - t0
        prof["spin_n"] += 1
        prof["spin_active_n"] += prof["cb_n"] - n0     # the EventsExecutor: a wake-up per message

    def idle_flush():
        if state["dirty"] and time.monotonic() - state["last_write"] > CHUNK_INTERVAL_S:
            writer.flush()
            state["dirty"] = False
        return rt.control.expect_evt.is_set()

    try:
        if rt.wait_ready():
            # record until stopped, or until the launcher says what to expect
            while not rt.stopping and not rt.control.expect_evt.is_set():
                spin_for(0.02)
                idle_flush()
        complete, missing = True, {}
        if rt.control.expect_evt.is_set():
            want = {k: int(v) for k, v in (rt.control.expect or {}).items()}

            def have_all():
                return all(counts.get(t, 0) >= n for t, n in want.items())
            end = time.monotonic() + float(rt.p["end_timeout_s"])
            while not have_all() and time.monotonic() < end and not rt.stop.is_set():
                spin_for(0.01)
            # anything still in flight (e.g. a last diagnostic)
            spin_for(0.2)
            missing = {t: f"{counts.get(t, 0)}/{n}" for t, n in want.items() if counts.get(t, 0) < n}
            complete = not missing
    finally:
        writer.close()
    return rt.finish(0, received=counts, complete=complete, missing=missing, bag=path,
                     last_clock_ns=clock["ns"],
                     messages=writer.message_count)


if __name__ == "__main__":
    sys.exit(main())
