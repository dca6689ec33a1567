"""The rclpy side of a tow-sil node: :class:`Runtime` (context, node, parameters, executor, stop
flag, publishers and subscriptions with the contract's QoS, matching, flushing, the end of a
node's life).  Every tow-sil node uses it (tow_sim's nodes and the autopilot's).
"""
from __future__ import annotations

import gc
import json
import os
import signal
import sys
import threading
import time

import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from tow_msgs_py import fastcdr as X
from tow_msgs_py import qos as Q
from tow_msgs_py import topics as TP
from tow_msgs_py.external import type_mismatches
from tow_msgs_py.internals import SubscriptionWaitSet
from tow_msgs_py.linkfaults import LinkFaults

from . import process as PR
from .process import (SIGNAL_EXIT_S, Control, StopFlag, arm_exit_backstop, emit, fail,
                      hard_deadline, leave, log, run_main)
from .protocol import NAMES
from .timing import TickTrace


class Host:
    """One node process: the rclpy context, signal handling, the launcher's control (stdin), the
    executor, and the node runtimes it holds - one (every node alone: ``processes``) or several
    (``network.composition: bench``: tug, plant, sensors and recorder as separate rclpy nodes in
    one process and one executor, ROS 2 manual composition).

    Control, executor kind and exit behaviour come from the first node's parameters (the
    launcher gives every node of a process the same values)."""

    def __init__(self, argv=None):
        argv = sys.argv if argv is None else argv
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
        self.rclpy = rclpy
        self.runtimes: list = []
        self.stop = StopFlag()
        #: the first SIGINT/SIGTERM received (reported in 'done': a node stopped by a signal
        #: before the end of the scenario fails the run), and how many came
        self.signal_num = None
        self.signal_count = 0
        signal.signal(signal.SIGALRM, signal.SIG_DFL)     # the backstop (hard_deadline)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)
        self.control = None
        self.executor = None
        self.kind = None
        self._ws = None
        #: per node name, the main thread's CPU time (s) in that node's subscription callbacks
        #: since 'go' (a composed process; the wait set's drain or a wrapper accounts it)
        self.cpu: dict = {}
        self.thread_cpu_at_go = time.thread_time()

    def _on_signal(self, signum, _frame):
        """Re-entrant safe: plain attribute writes and a setitimer, no lock."""
        self.signal_count += 1
        if self.signal_num is None:
            self.signal_num = signum
        self.stop.set()
        hard_deadline(SIGNAL_EXIT_S if self.signal_count == 1 else 1.0)

    def setup(self, p: dict) -> None:
        """Control and executor from the first node's parameters."""
        if self.control is not None:
            return
        self.control = Control(p["control"] == "stdio")
        if p["executor"] not in ("waitset", "events", "single_threaded"):
            fail(f"parameter executor: waitset, events or single_threaded (got {p['executor']!r})")
        self.kind = p["executor"]
        if self.kind in ("waitset", "events"):
            # waitset: the subscriptions are served by spin's own wait set (the executor stays
            # empty; see drain); events: rclpy's EventsExecutor
            self.executor = EventsExecutor()
        else:
            self.executor = SingleThreadedExecutor()

    @property
    def stopping(self) -> bool:
        return self.stop.is_set() or self.control.stop.is_set()

    @property
    def names(self) -> list:
        return [rt.name for rt in self.runtimes]

    def start(self) -> None:
        """Every node's subscriptions are created: serve them."""
        if self.kind != "waitset":
            for rt in self.runtimes:
                if rt.node not in self.executor.get_nodes():
                    self.executor.add_node(rt.node)
            return
        # every subscription of every node: ours and rclpy's own (the TimeSource's /clock reader
        # with use_sim_time), so the nodes' ROS clocks follow /clock here too.  rclpy's private
        # wait set API: isolated, version-checked, in tow_msgs_py.internals.  rclpy's own
        # /clock readers are passive: taken with the process's other /clock readers (or, with
        # none, in every drain), never a wake-up of their own
        ours = {id(s) for rt in self.runtimes for s in rt.subs.values()}
        passive = [s for rt in self.runtimes for s in rt.node.subscriptions
                   if id(s) not in ours and s.topic_name == TP.CLOCK]
        self._ws = SubscriptionWaitSet([rt.node for rt in self.runtimes], cpu=self.cpu,
                                       current=PR.CURRENT_NODE, passive=passive)

    @property
    def composed(self) -> bool:
        return len(self.runtimes) > 1

    def node_cpu(self, rt) -> tuple[float, float]:
        """(the node's CPU s since 'go', the process's other threads' CPU s since 'go').

        The node's: in a process of one node, the main thread's CPU; in a composed process, the
        main thread's CPU in the node's own subscription callbacks (with their takes), and for
        the node driving the loop (the first: the plant) the rest of the main thread (its loop,
        its publishes, the executor's waits).  The other threads (Fast DDS's receive and event
        threads, the launcher's control reader) serve every node of the process: no node's."""
        main = time.thread_time() - self.thread_cpu_at_go
        other = time.process_time() - rt.cpu_at_go - main
        if not self.composed:
            return main, other
        if rt is self.runtimes[0]:
            return main - sum(v for k, v in self.cpu.items() if k != rt.name), other
        return self.cpu.get(rt.name, 0.0), other

    @property
    def started(self) -> bool:
        return self._ws is not None

    def spin_once(self, timeout_s: float, until=None) -> None:
        """``until``: the waiter's condition (the waitset drain may end early once it holds)."""
        if self._ws is not None:
            # executor 'waitset': wait (<= timeout_s) until a subscription has data, then take
            # everything every subscription holds, node by node, subscription by subscription in
            # creation order, message by message in arrival order, calling each callback.  One
            # wake-up serves a burst of messages (the EventsExecutor wakes once per message)
            self._ws.drain(int(timeout_s * 1e9), until)
        else:
            self.executor.spin_once(timeout_sec=timeout_s)

    def wait_ready(self, runtimes=None) -> bool:
        """Spin until every node matched (startup timeout), report ``ready`` for each, then wait
        for ``go``."""
        rts = list(runtimes or self.runtimes)
        lead = rts[0]
        timeout = float(lead.p["startup_timeout_s"])
        ok = lead.spin_until(lambda: all(rt.matched()[0] for rt in rts), timeout)
        if not ok:
            if self.stopping:
                return False
            for rt in rts:
                good, missing = rt.matched()
                if not good:
                    wrong = [w for t in rt.subs for w in type_mismatches(rt.node, t)]
                    fail(f"{rt.name + ': ' if len(rts) > 1 else ''}not matched after "
                         f"{timeout} s: {missing}"
                         + (f"; wrong type: {'; '.join(wrong)}" if wrong else ""), code=3,
                         unmatched=dict(missing), node=rt.name)
        for rt in rts:
            emit("ready", node=rt.name)
        ok = lead.spin_until(self.control.go.is_set, None) if not self.stopping else False
        if ok and os.environ.get("TOW_SIL_FAULT_DEADLOCK_AFTER_GO") in self.names:
            PR.deadlock_releasing_the_gil()   # fault injection for tests/test_network_reliability.py
        # start-up garbage (imports, numba, config) collected once and frozen: the collector's
        # full passes during the run then scan only what the run allocates (shorter pauses)
        gc.collect()
        gc.freeze()
        if any(rt.p.get("memlock") for rt in rts):
            why = PR.lock_memory()
            if why is not None:
                PR.log(f"note: memory not locked ({why}); real-time periods may wait for page faults")
        for rt in rts:
            rt.went()
        self.thread_cpu_at_go = time.thread_time()
        for k in self.cpu:
            self.cpu[k] = 0.0
        PR.start_cprofile()
        return ok

    def exit_after_done(self, code: int = 0, n_signals: int | None = None) -> int:
        """Every node of the process has reported ``done``: leave.

        Under the launcher (``control: stdio``) the process stays up until the launcher's
        ``exit`` (sent once the recorder holds every message: the DDS writers must live until
        their readers have everything); alone the nodes have flushed (readers acknowledged)."""
        n_signals = self.signal_count if n_signals is None else n_signals
        if self.control.enabled:
            # wait for 'exit' (the recorder must get what this process published), also after a
            # signal while the launcher is there; a (further) signal after 'done' or the
            # launcher gone (stdin closed: exit is set) end the wait
            end = time.monotonic() + 120.0
            while not self.control.exit.is_set() and self.signal_count == n_signals \
                    and time.monotonic() < end:
                arm_exit_backstop(10.0)    # dead-man switch: fires only if this loop stalls 10 s
                self.control.exit.wait(0.05)
        # Everything is reported and persisted: what is left is releasing DDS entities, which
        # rclpy/Fast DDS can deadlock on (ros2/rclpy#944, #1646 and relatives).  Seen here in CI
        # under load: tug, autopilot and recorder, done and with their results in, hung in the
        # release until the launcher's SIGKILL; a hang inside the C extension keeps the GIL, so
        # neither a Python watchdog thread nor the SIGINT handler can run.  Hence:
        #  - a kernel-level backstop first: SIGALRM with its default action terminates the
        #    process after 4 s whatever holds the GIL (exit -14, which the launcher reports as
        #    a warning for a node that had reported 'done'; the launcher itself waits 5 s, then
        #    SIGINT, 5 s, SIGKILL).  It is already armed, as a dead-man switch re-armed every
        #    50 ms, while the node waits for 'exit';
        #  - under the launcher nothing is released at all: the launcher's 'exit' means every
        #    reader holds what this process published, so it leaves with os._exit (no entity
        #    destruction, no interpreter teardown with its DDS thread joins);
        #  - alone, the release runs under a 3 s watchdog thread that exits with the code.
        arm_exit_backstop(4.0)
        if os.environ.get("TOW_SIL_FAULT_HANG_AFTER_DONE") in self.names:
            PR.hang_holding_the_gil()     # fault injection for the test of this path only
        # a signal after 'done' ends the process by that signal (exit -N: the launcher's
        # "ended by a signal after done", a warning); one before 'done' too (reported in 'done')
        sig = self.signal_num if self.signal_count else None
        if self.control.enabled:
            leave(code, sig)

        def _force_exit():
            try:
                log(f"{', '.join(self.names)}: DDS shutdown hung for 3 s after 'done'; exiting")
            finally:
                leave(code)
        watchdog = threading.Timer(3.0, _force_exit)
        watchdog.daemon = True
        watchdog.start()
        try:
            self.executor.shutdown(timeout_sec=0.5)
        except Exception:  # noqa: BLE001
            pass
        try:
            for rt in self.runtimes:
                rt.node.destroy_node()
            self.rclpy.try_shutdown()
        except Exception:  # noqa: BLE001
            pass
        watchdog.cancel()
        arm_exit_backstop(0.0)
        return code


class Runtime:
    """rclpy context, node, parameters, executor, stop flag and helpers for one tow-sil node.

    Common parameters (all nodes; the launcher writes them into DIR/params/<node>.yaml):
      scenario (str), overrides_json (JSON list of --set strings), seed (int, -1 = scenario),
      mode (lockstep|realtime), control (none|stdio), expect_json ({"pub": {topic: n},
      "sub": {topic: n}}: matches to wait for before starting), executor, out_dir,
      lockstep_timeout_s, startup_timeout_s, diagnostics_rate_hz, use_sim_time, faults_json
      (JSON list of ``tow-sil run --fault`` strings), link_faults_json (the link faults of the
      run in ticks, ``tow_msgs_py.linkfaults``; applied by :meth:`publish`), memlock (lock
      the process's memory at ``go``: realtime mode, network.realtime_memlock).
    """

    link = None          # tow_msgs_py.linkfaults.LinkFaults of the run's link faults, if any

    def __init__(self, role: str, argv=None, extra_params: dict | None = None, host: Host | None = None):
        own = host is None
        self.host = host = Host(argv) if own else host
        self.rclpy = rclpy
        self.role = role
        # no parameter services / rosout: fewer entities in every wait set (parameters come
        # from the params file only)
        self.node = Node(NAMES.get(role, role), start_parameter_services=False,
                         enable_rosout=False)
        self.name = self.node.get_name()
        if own:
            PR.DEFAULT_NODE[0] = self.name
        base = {"scenario": "", "overrides_json": "[]", "seed": -1, "mode": "lockstep",
                "control": "none", "expect_json": "{}", "executor": "waitset",
                "out_dir": "", "lockstep_timeout_s": 2.0, "startup_timeout_s": 60.0,
                "diagnostics_rate_hz": 1.0, "faults_json": "[]", "link_faults_json": "{}",
                "memlock": False}
        base.update(extra_params or {})
        self.p = {}
        for k, v in base.items():
            self.p[k] = self.node.declare_parameter(k, v).value
        # use_sim_time: rclpy declares it and, when true (the launcher's default,
        # network.use_sim_time), its TimeSource subscribes to /clock so the node's ROS clock is
        # the simulation time.  The protocol itself uses message stamps only.
        if self.p["mode"] not in ("lockstep", "realtime"):
            fail(f"parameter mode: must be lockstep or realtime (got {self.p['mode']!r})")
        try:
            self.overrides = list(json.loads(self.p["overrides_json"]))
            self.expect = json.loads(self.p["expect_json"]) or {}
            self.fault_options = list(json.loads(self.p["faults_json"]))    # tow-sil run --fault
        except ValueError as exc:
            fail(f"parameter overrides_json/expect_json/faults_json: not JSON ({exc})")
        try:
            self.link = LinkFaults.from_json(self.p["link_faults_json"])
        except (ValueError, KeyError, TypeError) as exc:
            fail(f"parameter link_faults_json: {exc}")
        if not self.p["scenario"]:
            fail("parameter scenario: required (the scenario YAML file)")
        self.lockstep = self.p["mode"] == "lockstep"
        host.setup(self.p)
        host.runtimes.append(self)
        self.stop = host.stop
        self.control = host.control
        self.executor = host.executor
        self.pubs: dict[str, object] = {}
        self.subs: dict[str, object] = {}
        self.sent: dict[str, int] = {}
        self._diag_pub = None
        self.sim_ns = 0
        self.cpu_at_go = time.process_time()
        # TOW_SIL_NODE_PROFILE=1: CPU-time accounting of the main thread (publish, callbacks,
        # executor) reported in 'done' (bench/bench_network.py --breakdown); off by default
        # (it costs ~4 clock reads per message)
        #: TOW_SIL_TRACE=1: per-tick event times (tow_runtime.timing.TickTrace), written to
        #: out_dir/trace/<node>.json at 'done'
        self.trace = TickTrace.from_env()
        self.prof = None
        if os.environ.get("TOW_SIL_NODE_PROFILE") == "1":
            self.prof = {"pub_s": 0.0, "pub_n": 0, "cb_s": 0.0, "cb_n": 0, "pub_in_cb_s": 0.0,
                         "spin_s": 0.0, "spin_n": 0, "spin_active_n": 0}
            self._in_cb = False

    @property
    def signal_num(self):
        return self.host.signal_num

    @property
    def signal_count(self) -> int:
        return self.host.signal_count

    @property
    def stopping(self) -> bool:
        """A signal, the launcher's ``stop`` (to every node of the process, or to this one)."""
        return self.host.stopping or self.name in self.control.stopped

    # -- entities
    def publisher(self, topic: str):
        row = TP.topic(topic)
        pub = self.node.create_publisher(row.msg_class, topic, Q.profile(row.qos))
        self.pubs[topic] = pub
        self.sent.setdefault(topic, 0)
        return pub

    def subscription(self, topic: str, callback, raw: bool = False):
        row = TP.topic(topic)
        if self.host.started:
            raise RuntimeError("executor 'waitset': create every subscription before start()")
        if self.prof is not None:
            callback = self._profiled(callback)
        fault = os.environ.get("TOW_SIL_FAULT_RAISE_IN_CALLBACK", "")
        if fault.split(":")[0] == self.name:
            callback = _raising(callback, self.name, topic, int((fault.split(":") + ["50"])[1]))
        if self.host.composed and self.host.kind != "waitset":
            callback = self._accounted(callback)    # the wait set's drain accounts for itself
        sub = self.node.create_subscription(row.msg_class, topic, callback, Q.profile(row.qos),
                                            raw=raw)
        self.subs[topic] = sub
        return sub

    def publish(self, topic: str, msg) -> None:
        """``msg``: a message or its CDR bytes (tow_msgs_py.fastcdr).  With link faults
        (``self.link``) the message of a faulted topic may be dropped, held or sent twice, and
        held messages that are due at this tick go out first."""
        link = self.link
        if link is not None:
            k = link.tick(self.sim_ns)
            for tp, m in link.due(k):
                self._publish(tp, m)
            if topic in link.topics:
                for m in link.outgoing(topic, k, msg):
                    self._publish(topic, m)
                return
        self._publish(topic, msg)

    def _publish(self, topic: str, msg) -> None:
        if self.prof is not None:
            t0 = time.thread_time()
            self.pubs[topic].publish(msg)
            dt = time.thread_time() - t0
            self.prof["pub_s"] += dt
            self.prof["pub_n"] += 1
            if self._in_cb:
                self.prof["pub_in_cb_s"] += dt
        else:
            self.pubs[topic].publish(msg)
        self.sent[topic] += 1

    def _profiled(self, callback):
        prof = self.prof

        def cb(msg):
            t0 = time.thread_time()
            self._in_cb = True
            try:
                callback(msg)
            finally:
                self._in_cb = False
                prof["cb_s"] += time.thread_time() - t0
                prof["cb_n"] += 1
        return cb

    def _accounted(self, callback):
        """The callback's main-thread CPU time counted as this node's (a composed process with
        the events or single-threaded executor), and the node named as the one running."""
        cpu, name, clock, current = self.host.cpu, self.name, time.thread_time, PR.CURRENT_NODE
        cpu.setdefault(name, 0.0)

        def cb(msg):
            t0 = clock()
            prev, current[0] = current[0], name
            callback(msg)
            current[0] = prev
            cpu[name] += clock() - t0
        return cb

    def _spin_once(self, timeout_s: float, until=None) -> None:
        prof = self.prof
        if prof is None:
            self.host.spin_once(timeout_s, until)
            return
        n0 = prof["cb_n"]
        t0 = time.thread_time()
        self.host.spin_once(timeout_s, until)
        prof["spin_s"] += time.thread_time() - t0
        prof["spin_n"] += 1
        prof["spin_active_n"] += prof["cb_n"] > n0

    def diag(self, level: str, message: str, values: dict | None = None,
             name: str | None = None) -> None:
        """One DiagnosticArray on /diagnostics stamped with the current simulation time."""
        if TP.DIAGNOSTICS not in self.pubs:
            return
        self.publish(TP.DIAGNOSTICS, X.diagnostic_array_cdr(self.sim_ns, [
            {"name": name or self.node.get_name(), "level": level, "message": message,
             "values": values or {}}]))

    # -- spinning
    def start(self) -> None:
        self.host.start()

    def serve_for(self, seconds: float) -> None:
        """Serve callbacks (of every node of the process) for ``seconds``."""
        end = time.monotonic() + seconds
        while True:
            rem = end - time.monotonic()
            if rem <= 0:
                return
            self._spin_once(min(rem, 0.05))

    def spin_until(self, cond, timeout_s: float | None) -> bool:
        """Process callbacks until ``cond()`` holds, the node is stopping or the timeout ends."""
        if cond():
            return True
        end = None if timeout_s is None else time.monotonic() + timeout_s
        while not self.stopping:
            rem = 0.05 if end is None else min(0.05, end - time.monotonic())
            if rem <= 0:
                break
            self._spin_once(rem, cond)
            if cond():
                return True
        return cond()

    def matched(self) -> tuple[bool, dict]:
        """Whether every publisher/subscription of ``expect_json`` has its matches."""
        missing = {}
        for topic, n in (self.expect.get("pub") or {}).items():
            have = self.pubs[topic].get_subscription_count() if topic in self.pubs else 0
            if have < n:
                missing[f"pub {topic}"] = f"{have}/{n}"
        for topic, n in (self.expect.get("sub") or {}).items():
            have = self.subs[topic].get_publisher_count() if topic in self.subs else 0
            if have < n:
                missing[f"sub {topic}"] = f"{have}/{n}"
        return not missing, missing

    def wait_ready(self) -> bool:
        """Spin until matched (startup timeout), report ``ready``, then wait for ``go``."""
        return self.host.wait_ready([self])

    def went(self) -> None:
        """'go' came: the CPU accounting starts here."""
        self.cpu_at_go = time.process_time()
        self.thread_cpu_at_go = time.thread_time()
        if self.prof is not None:
            for k in self.prof:
                self.prof[k] = 0 * self.prof[k]

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until every reader acknowledged what this node published (reliable topics)."""
        ok = True
        end = time.monotonic() + timeout_s
        for pub in self.pubs.values():
            rem = max(0.0, end - time.monotonic())
            try:
                ok &= bool(pub.wait_for_all_acked(Duration(nanoseconds=int(rem * 1e9))))
            except Exception:  # noqa: BLE001 - publisher without reliable readers
                pass
        return ok

    def finish(self, code: int = 0, **fields) -> int:
        """Report ``done`` (:meth:`report_done`), then leave (the process's last node)."""
        n_signals = self.signal_count
        self.report_done(**fields)
        return self.host.exit_after_done(code, n_signals)

    def report_done(self, **fields) -> None:
        """``done`` with the publication counts and the node's results.  Alone (no launcher) the
        node first waits until its readers acknowledged (<= 5 s)."""
        fields["cpu_s"] = time.process_time()      # user+system CPU of this process so far
        try:    # the node's ROS time (= the last /clock received with use_sim_time)
            fields["ros_time_s"] = self.node.get_clock().now().nanoseconds * 1e-9
        except Exception:  # noqa: BLE001
            fields["ros_time_s"] = None
        fields["cpu_run_s"] = fields["cpu_s"] - self.cpu_at_go   # ... since 'go'
        fields["node_cpu_s"], fields["threads_cpu_s"] = self.host.node_cpu(self)
        if self.prof is not None:
            fields["profile"] = {**self.prof, "main_thread_run_s":
                                 time.thread_time() - getattr(self, "thread_cpu_at_go", 0.0),
                                 "gc_collections": [g["collections"] for g in gc.get_stats()]}
        if self.trace is not None and self.p["out_dir"]:
            self.trace.write(os.path.join(self.p["out_dir"], "trace", f"{self.name}.json"))
        if self.signal_num is not None:
            fields["signal"] = self.signal_num     # stopped by a signal before 'done'
        if self.link is not None:
            fields["link_faults"] = self.link.finish()  # per fault id: seen, dropped, delayed, ...
        if self.control.enabled:
            emit("done", node=self.name, sent=self.sent, **fields)
        else:
            acked = self.flush()
            emit("done", node=self.name, sent=self.sent, acked=acked, **fields)


def _raising(callback, name: str, topic: str, n: int):
    """Fault injection for tests/test_network_faults.py (TOW_SIL_FAULT_RAISE_IN_CALLBACK=<node
    name>[:N]; nothing else sets it): the node's callback of ``topic`` raises at its N-th
    message, as a bug in a node's callback would."""
    count = [0]

    def cb(msg):
        count[0] += 1
        if count[0] == n:
            raise RuntimeError(f"injected fault: {name}'s callback of {topic} raised at message {n}")
        callback(msg)
    return cb


class TowNode:
    """Base of every tow-sil node: one class per node, its life in four steps, the same for all.

      ``configure()``  build the cores from the parameters and the scenario, create publishers
                       and subscriptions (before the executor starts; bad input: ``fail``);
      ``warm_up()``    first calls on throw-away copies (lazy imports, numba cache loads), so
                       that tick 0 is not slower than the others;
      ``run()``        after ``ready`` and ``go``: the node's run.  The default serves callbacks
                       until :attr:`finished` (event-driven nodes: their callbacks do the
                       ticks, ``on_tick``); the plant drives the loop itself;
      ``summary(ran)`` the fields of the node's ``done`` (tow_runtime.protocol.Done); ``ran``
                       False when the node stopped before ``go``.

    ``close()`` runs in any case before ``done`` (the recorder closes its bag there).
    :meth:`main` is the console-script entry: one node in its own process.
    """

    ROLE: str = ""
    #: the node's own parameters and their defaults (declared after the common ones of Runtime)
    PARAMS: dict = {}

    def __init__(self, rt: Runtime):
        self.rt = rt
        self.p = rt.p
        self.finished = False
        self.ran = None          # wait_ready's answer: True = 'go' came, False = stopped before

    def configure(self) -> None:
        pass

    def warm_up(self) -> None:
        pass

    def start(self) -> None:
        self.rt.start()

    def run(self) -> None:
        self.rt.spin_until(lambda: self.finished, None)

    def close(self) -> None:
        pass

    def summary(self, ran: bool) -> dict:
        return {}

    @classmethod
    def run_process(cls, argv=None) -> int:
        rt = Runtime(cls.ROLE, argv, extra_params=cls.PARAMS)
        node = cls(rt)
        try:
            node.configure()
            node.warm_up()
            node.start()
            ran = node.ran = rt.wait_ready()
            if ran:
                node.run()
        finally:
            node.close()
        if not ran:
            return rt.finish(0, **{**node.summary(False), "interrupted": True})
        return rt.finish(0, **node.summary(True))

    @classmethod
    def main(cls, argv=None) -> int:
        return run_main(lambda: cls.run_process(argv))
