"""Every use of a dependency's private API, in one module, behind a version check.

Two fast paths need internals that their libraries do not publish:

* **mcap** (``Writer``'s name-mangled chunk builder, statistics and ``finalize``; the chunk
  builder's record buffer): :class:`tow_msgs_py.bag.BagWriter` appends Message records to the
  open chunk directly (``write_raw_many``, ``write_block``) - what ``Writer.add_message`` does,
  without its per-message Python overhead.  Without them the writer falls back to
  ``add_message`` (same file, slower).
* **rclpy** (``_rclpy.WaitSet`` and ``Subscription.handle.take_message``): the node runtime's
  ``waitset`` executor waits once and takes every message of every subscription in one pass
  (``tow_runtime.node.Runtime._drain_once``), one wake-up per burst instead of
  one per message.  rclpy 7 (Jazzy) has no public wait set; ``network.executor: events`` is the
  public alternative.

:data:`PINNED` are the versions these were written and checked against (requirements.txt pins the
same; tests/test_internals.py fails loudly when either side moves, so an upgrade re-checks this
file).  With another installed version the mcap path is not used (fallback) and the rclpy wait
set still is, if the internals exist, with one warning on stderr; if they do not exist the
runtime fails with a message naming this module.

Not a core (imports mcap / rclpy only when called).
"""
from __future__ import annotations

import sys
import time
from functools import lru_cache
from importlib import metadata

__all__ = ["PINNED", "installed_version", "version_mismatches", "mcap_fast_path",
           "mcap_chunk_buffer", "SubscriptionWaitSet"]

#: distribution -> version whose internals this module uses (= requirements.txt)
PINNED = {"mcap": "1.6.0", "ros-jazzy-rclpy": "7.1.6"}

_MCAP_WRITER_ATTRS = ("_Writer__chunk_builder", "_Writer__statistics", "_Writer__finalize_chunk",
                      "_Writer__chunk_size")


@lru_cache(maxsize=None)
def installed_version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def version_mismatches() -> dict:
    """{distribution: (pinned, installed)} for every distribution that differs from PINNED."""
    out = {}
    for dist, want in PINNED.items():
        have = installed_version(dist)
        if have != want:
            out[dist] = (want, have)
    return out


_warned: set = set()


def _warn_once(dist: str) -> None:
    if dist not in _warned:
        _warned.add(dist)
        want, have = PINNED[dist], installed_version(dist)
        sys.stderr.write(f"tow_msgs_py.internals: {dist} {have} installed, private API checked "
                         f"against {want} only\n")


# --------------------------------------------------------------------------- mcap
def mcap_fast_path(writer):
    """(chunk builder, statistics, finalize_chunk, chunk_size) of an ``mcap.writer.Writer`` of the
    pinned version with an open chunk builder; False otherwise (then use ``add_message``)."""
    if installed_version("mcap") != PINNED["mcap"]:
        return False
    if not all(hasattr(writer, a) for a in _MCAP_WRITER_ATTRS):
        return False
    cb = writer._Writer__chunk_builder
    if cb is None or not hasattr(cb, "record_writer") or not hasattr(cb.record_writer, "_buffer"):
        return False
    return (cb, writer._Writer__statistics, writer._Writer__finalize_chunk,
            writer._Writer__chunk_size)


def mcap_chunk_buffer(chunk_builder):
    """The BytesIO the chunk builder's records go to (replaced when a chunk is finalised)."""
    return chunk_builder.record_writer._buffer


# --------------------------------------------------------------------------- rclpy
class SubscriptionWaitSet:
    """One rclpy wait set over every subscription of ``node`` (or of a list of nodes in one
    context: a composed process; node by node), ours and rclpy's own (e.g. the TimeSource's
    /clock reader with use_sim_time), in creation order.

    ``drain(timeout_ns)``: wait (<= timeout) until a subscription has data, then take one
    message from each subscription that the wait found ready (the others are not touched: a
    take costs ~2.5 us, and a composed process has ~30 subscriptions), subscription by
    subscription in creation order, calling each callback; returns the number of messages.  A
    reader holding more stays ready, and data that arrives during the drain (a callback's own
    publications included) is ready too: the next drain's wait returns at once and takes them,
    each reader's messages in arrival order.

    ``passive``: subscriptions that are not waited on (no wake-up of their own) and are taken in
    a drain where a waited-on subscription of the same topic was ready, or, if none has their
    topic, in every drain that took something: rclpy's TimeSource /clock readers (depth 1, best
    effort; the node's ROS clock follows /clock a tick later at worst, and the autopilot no
    longer wakes once per tick for /clock).

    Accounting (a composed process: whose work was it): ``cpu`` {node name: s} gets the main
    thread's CPU time (``time.thread_time``) of each node's takes and callbacks, one clock read
    per node with messages per drain; ``current`` (a one-element list) names the node whose
    callback runs (then back to what it was; left as it is when a callback raises, so the error
    names that node)."""

    def __init__(self, node, cpu: dict | None = None, current: list | None = None,
                 passive=()):
        if installed_version("ros-jazzy-rclpy") != PINNED["ros-jazzy-rclpy"]:
            _warn_once("ros-jazzy-rclpy")
        try:
            # here, not at the top: bag.py imports this module for the mcap part only
            from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
            nodes = list(node) if isinstance(node, (list, tuple)) else [node]
            passive_ids = {id(s) for s in passive}
            names = [n.get_name() for n in nodes]       # one str object per node (``is``)
            subs = [(name, s) for name, n in zip(names, nodes) for s in n.subscriptions]
            # entries in creation order: (node name, take, type, raw, callback)
            self._entries = [(name, s.handle.take_message, s.msg_type, s.raw, s.callback)
                             for name, s in subs]
            waited = [(i, s) for i, (_n, s) in enumerate(subs) if id(s) not in passive_ids]
            self._handles = [s.handle for _i, s in waited]
            self._index = {s.handle.pointer: i for i, s in waited}
            self._ws = _rclpy.WaitSet(len(waited), 0, 0, 0, 0, 0, nodes[0].context.handle)
            self._ready = _rclpy.WaitSet.get_ready_entities
            topic = [s.topic_name for _n, s in subs]
            # per passive entry: the waited-on entries of its topic (None: take in every drain)
            self._passive = []
            for i, (_n, s) in enumerate(subs):
                if id(s) in passive_ids:
                    same = frozenset(j for j, _s in waited if topic[j] == topic[i])
                    self._passive.append((i, same or None))
                    fast = _time_source_callback(s)
                    if fast is not None:        # the TimeSource's /clock: raw bytes, no message
                        name, take, _t, _raw, _cb = self._entries[i]
                        self._entries[i] = (name, take, s.msg_type, True, fast)
        except (ImportError, AttributeError, TypeError) as exc:
            raise RuntimeError(
                f"executor 'waitset' uses rclpy internals (tow_msgs_py/internals.py, checked "
                f"with rclpy {PINNED['ros-jazzy-rclpy']}) that this rclpy "
                f"({installed_version('ros-jazzy-rclpy')}) does not have ({exc}); "
                f"use network.executor: events") from None
        self.cpu = cpu if cpu is not None else {}
        for n in nodes:
            self.cpu.setdefault(n.get_name(), 0.0)
        self.current = current if current is not None else [None]

    def drain(self, timeout_ns: int, until=None) -> int:
        """``until``: a condition checked after each node's messages; once it holds the drain
        ends there and leaves what the other nodes' ready readers hold to the next drain (whose
        wait returns at once): the plant's command ends the drain that takes it, the
        recorder's and the tug's takes of that drain wait until the plant waits again."""
        ws = self._ws
        if not self._handles:               # nothing to wait on (rcl_wait refuses an empty set)
            time.sleep(max(0, int(timeout_ns)) / 1e9)
            return 0
        ws.clear_entities()
        for h in self._handles:
            ws.add_subscription(h)
        ws.wait(max(0, int(timeout_ns)))
        index = self._index
        todo = [index[p] for p in self._ready(ws, "subscription")]
        if not todo:
            return 0
        todo.sort()
        if self._passive:
            # after the waited-on ones (the ROS clocks are not on any tick's critical path)
            ready = set(todo)
            todo += [i for i, same in self._passive if same is None or not same.isdisjoint(ready)]
        n = 0
        clock, cpu, current, entries = time.thread_time, self.cpu, self.current, self._entries
        prev = current[0]
        name, t0 = None, 0.0
        for i in todo:
            node, take, msg_type, raw, cb = entries[i]
            if node is not name:
                t = clock()
                if name is not None:
                    cpu[name] += t - t0
                    if until is not None and until():
                        name = None
                        break
                name, t0 = node, t
                current[0] = node
            # one message per ready reader and drain: a reader holding more stays ready and the
            # next drain (its wait returns at once) takes the next one, in order; the take that
            # would find a reader empty (~2.5 us, ~25 per tick in the bench process) is saved
            got = take(msg_type, raw)
            if got is not None:
                cb(got[0])
                n += 1
        if name is not None:
            cpu[name] += clock() - t0
        current[0] = prev
        return n


def _time_source_callback(sub):
    """For the /clock subscription of an rclpy TimeSource (``use_sim_time``), a callback of the
    raw CDR bytes doing what ``TimeSource.clock_callback`` does with the deserialized message
    (the time, in nanoseconds, set on every clock the TimeSource drives, and kept as its last
    time), without building a rosgraph_msgs/Clock and a Time.from_msg: ~15 -> ~5 us per take,
    4 takes per tick in the composed process.  None when ``sub`` is not such a subscription or
    this rclpy's TimeSource lacks the private attributes used (then rclpy's own callback)."""
    cb = sub.callback
    ts = getattr(cb, "__self__", None)
    try:
        from rclpy.clock import ClockType
        from rclpy.time import Time
        from rclpy.time_source import TimeSource
    except ImportError:
        return None
    if not isinstance(ts, TimeSource) or getattr(cb, "__func__", None) is not TimeSource.clock_callback \
            or not hasattr(ts, "_associated_clocks") or not hasattr(ts, "_last_time_set"):
        return None
    import struct
    ros_time = ClockType.ROS_TIME
    le, be = struct.Struct("<iI").unpack_from, struct.Struct(">iI").unpack_from

    def clock_callback(data) -> None:
        sec, nsec = (le if data[1] == 1 else be)(data, 4)    # builtin_interfaces/Time first
        t = Time(seconds=sec, nanoseconds=nsec, clock_type=ros_time)    # = Time.from_msg
        ts._last_time_set = t
        for clock in ts._associated_clocks:
            clock.set_ros_time_override(t)
    return clock_callback
