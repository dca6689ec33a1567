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

import json
import os
import struct
import sys
import time

from rclpy.task import Future

from tow_msgs_py import fastcdr as X
from tow_msgs_py import topics as TP
from tow_msgs_py.bag import BagWriter
from tow_runtime.node import TowNode
from tow_runtime.process import fail

from .common import load_cfg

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


class RecorderNode(TowNode):
    ROLE = "recorder"
    PARAMS = {"end_timeout_s": 20.0, "bag_name": "run.mcap", "canonical_topics_json": "[]"}

    def configure(self) -> None:
        rt = self.rt
        cfg = load_cfg(rt)
        out_dir = rt.p["out_dir"]
        if not out_dir:
            fail("parameter out_dir: required (the run directory)")
        os.makedirs(out_dir, exist_ok=True)
        self.path = os.path.join(out_dir, rt.p["bag_name"])
        self.writer = BagWriter(self.path, max_chunk_interval_s=CHUNK_INTERVAL_S,
                                custom_data={"scenario": cfg.name, "mode": rt.p["mode"],
                                             "seed": str(cfg.seed), "recorder": "tow_recorder_node"})
        self.counts = {t: 0 for t in TP.CONTRACT_TOPICS}
        self.clock_ns = 0
        self.last_write = time.monotonic()
        self.dirty = False
        self.complete, self.missing = True, {}
        rt.publisher(TP.DIAGNOSTICS)
        # topics whose every publisher encodes canonical CDR (tow_msgs_py.fastcdr: zero padding,
        # nothing after the last field) are appended as they are; the others (rclpy-built, e.g.
        # an external flight computer's) go through BagWriter.write, which drops Fast CDR's
        # stray words
        self.canonical = set(json.loads(rt.p["canonical_topics_json"]))
        for row in TP.TOPICS:
            rt.subscription(row.name, self.on_message(row.name, row.type), raw=True)
        self.events = rt.p["executor"] in ("waitset", "events")
        self.never = Future()

    def start(self) -> None:
        # always rclpy's EventsExecutor here (one take per message as it arrives), whatever the
        # network.executor: with the 'waitset' drain (or a timer-driven drain), runs where a
        # node was SIGKILLed sometimes lost the last ~1-70 ticks of the other writers' samples
        # in the recorder (tests/test_network_faults.py; not seen with the EventsExecutor)
        if self.rt.p["executor"] == "waitset":
            self.rt.executor.add_node(self.rt.node)
        else:
            self.rt.start()

    def on_message(self, topic: str, type_str: str):
        read = stamp_reader(type_str)
        is_clock = topic == TP.CLOCK
        put = self.writer.write_raw if topic in self.canonical else self.writer.write
        counts = self.counts
        rt = self.rt

        def cb(data: bytes):
            t = read(data)
            if t is None or t < 0:
                t = self.clock_ns
            elif is_clock:
                self.clock_ns = max(self.clock_ns, t)
            put(topic, data, t)
            counts[topic] += 1
            self.dirty = True
            self.last_write = time.monotonic()
            if is_clock and counts[topic] % PROGRESS_EVERY == 0:
                rt.publish(TP.DIAGNOSTICS, X.diagnostic_array_cdr(t, [
                    {"name": "tow_recorder", "level": "OK", "message": "recording",
                     "values": {"recorded_clock": counts[topic]}}]))
        return cb

    def spin_for(self, seconds: float) -> None:
        """Serve messages for ``seconds``: with the EventsExecutor its own C++ loop (no Python
        round trip per message, as with spin_once), else spin_once."""
        rt = self.rt
        if len(rt.host.runtimes) > 1:      # a composed process: its one executor serves all
            rt.serve_for(seconds)
            return
        if not self.events:
            rt.executor.spin_once(timeout_sec=seconds)
            return
        prof = rt.prof
        if prof is None:
            rt.executor.spin_until_future_complete(self.never, timeout_sec=seconds)
            return
        n0, t0 = prof["cb_n"], time.thread_time()
        rt.executor.spin_until_future_complete(self.never, timeout_sec=seconds)
        prof["spin_s"] += time.thread_time() - t0
        prof["spin_n"] += 1
        prof["spin_active_n"] += prof["cb_n"] - n0     # the EventsExecutor: a wake-up per message

    def idle_flush(self) -> None:
        if self.dirty and time.monotonic() - self.last_write > CHUNK_INTERVAL_S:
            self.writer.flush()
            self.dirty = False

    def run(self) -> None:
        """Record until stopped, or until the launcher says what to expect."""
        rt = self.rt
        while not rt.stopping and not rt.control.expect_evt.is_set():
            self.spin_for(0.02)
            self.idle_flush()
        self.wait_expected()

    def wait_expected(self) -> None:
        rt = self.rt
        if not rt.control.expect_evt.is_set():
            return
        want = {k: int(v) for k, v in (rt.control.expect or {}).items()}
        counts = self.counts

        def have_all():
            return all(counts.get(t, 0) >= n for t, n in want.items())
        end = time.monotonic() + float(rt.p["end_timeout_s"])
        while not have_all() and time.monotonic() < end and not rt.stop.is_set():
            self.spin_for(0.01)
        # anything still in flight (e.g. a last diagnostic)
        self.spin_for(0.2)
        self.missing = {t: f"{counts.get(t, 0)}/{n}" for t, n in want.items() if counts.get(t, 0) < n}
        self.complete = not self.missing

    def close(self) -> None:
        if not hasattr(self, "writer"):
            return
        try:
            if self.ran is False:
                self.wait_expected()    # stopped before 'go': an 'expect' that came is honoured
        finally:
            self.writer.close()

    def summary(self, ran: bool) -> dict:
        return {"received": self.counts, "complete": self.complete, "missing": self.missing,
                "bag": self.path, "last_clock_ns": self.clock_ns,
                "messages": self.writer.message_count}


main = RecorderNode.main


if __name__ == "__main__":
    sys.exit(main())
