"""tow_autopilot_node: the flight computer of the SIL network (thin rclpy shell).

Subscribes ONLY the four sensor topics (/tow/sensors/imu, vertical_gyro, tension, cable_angle)
and /tow/autopilot/command; publishes /tow/autopilot/surface_cmd (every tick) and
/tow/autopilot/status.  Per tick k it waits for the four sensor messages stamped t_k, rebuilds
the measurement, calls the autopilot core (``Autopilot.step(t_k, meas, operator_cmd)``, the same
object the headless runner calls) and publishes the command stamped t_k.  With
``controls.mode`` trim / fixed it publishes the fixed command each tick instead (triggered by
the sensor messages when a sensors node runs, else by /clock).

This package may not import tow_sim: the autopilot section is built from the scenario YAML tree
with tow_msgs_py.config, and what the headless runner derives from the plant (the initial trim)
comes in as the parameter ``trim_json`` computed by the launcher.

The first half of this module is the node runtime shared by every tow-sil node
(``tow_sim.nodes.common`` re-exports it): it lives here because tow_autopilot is the lowest
package of the dependency chain that holds node code (tow_sim depends on tow_autopilot).

Run alone:  tow_autopilot_node --ros-args --params-file DIR/params/autopilot.yaml
"""
from __future__ import annotations

import gc
import json
import os
import signal
import sys
import threading
import time
from types import SimpleNamespace

import numpy as np

# ============================================================================ node runtime
CTRL_PREFIX = "@towsil "
NAMES = {"plant": "tow_plant", "tug": "tow_tug", "sensors": "tow_sensors",
         "autopilot": "tow_autopilot", "recorder": "tow_recorder"}


def emit(event: str, **fields) -> None:
    """One control line on stdout for the launcher (``@towsil {json}``).  A launcher that is
    gone (broken pipe) is no error here: stdin's end-of-file stops the node."""
    try:
        sys.stdout.write(CTRL_PREFIX + json.dumps({"event": event, **fields}, default=_jsonable) + "\n")
        sys.stdout.flush()
    except (OSError, ValueError):
        pass


def _jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return str(o)


def log(msg: str) -> None:
    try:
        sys.stderr.write(msg.rstrip("\n") + "\n")
        sys.stderr.flush()
    except (OSError, ValueError):
        pass


class StopFlag:
    """A stop flag a signal handler may set: a plain attribute.  ``threading.Event.set`` takes a
    lock, and a signal arriving while the main thread is inside it re-enters the handler, which
    then waits forever on that lock (seen: plants left deadlocked with 3-4 nested handler frames
    after their launcher was SIGKILLed, ignoring every later SIGTERM)."""
    __slots__ = ("_set",)

    def __init__(self):
        self._set = False

    def set(self) -> None:
        self._set = True

    def is_set(self) -> bool:
        return self._set


#: monotonic time by which the process must be gone (SIGALRM at its default action), or None
_HARD_DEADLINE = [None]


def hard_deadline(seconds: float) -> None:
    """Make sure the process ends within ``seconds`` from now, whatever it is doing (a C call
    holding the GIL included): SIGALRM at its default action (set to SIG_DFL by Runtime in the
    main thread; setitimer itself works from any thread).  Only ever moves the deadline earlier;
    ``_arm_exit_backstop`` respects it."""
    now = time.monotonic()
    d = now + max(0.001, float(seconds))
    if _HARD_DEADLINE[0] is None or d < _HARD_DEADLINE[0]:
        _HARD_DEADLINE[0] = d
    try:
        signal.setitimer(signal.ITIMER_REAL, max(0.001, _HARD_DEADLINE[0] - now))
    except (ValueError, OSError, AttributeError):
        pass


#: the launcher is gone (stdin closed): every node ends within this many seconds
LAUNCHER_LOST_EXIT_S = 5.0
#: a node that got SIGINT/SIGTERM ends within this many seconds (it first reports 'done' and,
#: under a live launcher, waits for 'exit' so its last samples stay deliverable); a second
#: signal: within 1 s
SIGNAL_EXIT_S = 30.0


def fail(msg: str, code: int = 2) -> None:
    """One-line error and exit (bad parameters / configuration)."""
    log(f"error: {msg}")
    emit("error", message=msg)
    sys.stdout.flush()
    os._exit(code)


class Control:
    """Commands from the launcher on stdin (``control: stdio``): ``go`` (start), ``stop`` (end the
    run now), ``exit`` (leave after ``done``: the recorder has everything), ``expect {json}``
    (recorder: the message counts to wait for).  stdin closing (launcher gone) means stop+exit."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.go = threading.Event()
        self.stop = threading.Event()
        self.exit = threading.Event()
        self.expect = None
        self.expect_evt = threading.Event()
        self.lost = False
        if not enabled:
            self.go.set()
        else:
            threading.Thread(target=self._read, name="towsil-control", daemon=True).start()

    def _read(self):
        try:
            for line in sys.stdin:
                line = line.strip()
                if line == "go":
                    self.go.set()
                elif line == "stop":
                    self.stop.set()
                elif line == "exit":
                    self.exit.set()
                elif line.startswith("expect "):
                    self.expect = json.loads(line[7:])
                    self.expect_evt.set()
        except (OSError, ValueError):
            pass
        # end of file: the launcher is gone (or closed the pipe); end soon whatever happens
        self.lost = True
        self.stop.set()
        self.exit.set()
        hard_deadline(LAUNCHER_LOST_EXIT_S)


class Runtime:
    """rclpy context, node, parameters, executor, stop flag and helpers for one tow-sil node.

    Common parameters (all nodes; the launcher writes them into DIR/params/<node>.yaml):
      scenario (str), overrides_json (JSON list of --set strings), seed (int, -1 = scenario),
      mode (lockstep|realtime), control (none|stdio), expect_json ({"pub": {topic: n},
      "sub": {topic: n}}: matches to wait for before starting), executor, out_dir,
      lockstep_timeout_s, startup_timeout_s, diagnostics_rate_hz, use_sim_time, faults_json
      (JSON list of ``tow-sil run --fault`` strings), link_faults_json (the link faults of the
      run in ticks, ``tow_msgs_py.linkfaults``; applied by :meth:`publish`).
    """

    link = None          # tow_msgs_py.linkfaults.LinkFaults of the run's link faults, if any

    def __init__(self, role: str, argv=None, extra_params: dict | None = None):
        import rclpy
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        self.rclpy = rclpy
        self.role = role
        argv = sys.argv if argv is None else argv
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
        # no parameter services / rosout: fewer entities in every wait set (parameters come
        # from the params file only)
        self.node = Node(NAMES.get(role, role), start_parameter_services=False,
                         enable_rosout=False)
        base = {"scenario": "", "overrides_json": "[]", "seed": -1, "mode": "lockstep",
                "control": "none", "expect_json": "{}", "executor": "waitset",
                "out_dir": "", "lockstep_timeout_s": 2.0, "startup_timeout_s": 60.0,
                "diagnostics_rate_hz": 1.0, "faults_json": "[]", "link_faults_json": "{}"}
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
        from tow_msgs_py.linkfaults import LinkFaults
        try:
            self.link = LinkFaults.from_json(self.p["link_faults_json"])
        except (ValueError, KeyError, TypeError) as exc:
            fail(f"parameter link_faults_json: {exc}")
        if not self.p["scenario"]:
            fail("parameter scenario: required (the scenario YAML file)")
        self.lockstep = self.p["mode"] == "lockstep"
        self.stop = StopFlag()
        #: the first SIGINT/SIGTERM received (reported in 'done': a node stopped by a signal
        #: before the end of the scenario fails the run), and how many came
        self.signal_num = None
        self.signal_count = 0
        signal.signal(signal.SIGALRM, signal.SIG_DFL)     # the backstop (hard_deadline)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)
        self.control = Control(self.p["control"] == "stdio")
        self._ws = None
        if self.p["executor"] not in ("waitset", "events", "single_threaded"):
            fail(f"parameter executor: waitset, events or single_threaded (got {self.p['executor']!r})")
        if self.p["executor"] in ("waitset", "events"):
            # waitset: the subscriptions are served by spin_until's own wait set (the executor
            # stays empty; see _drain_once); events: rclpy's EventsExecutor
            from rclpy.experimental import EventsExecutor
            self.executor = EventsExecutor()
        else:
            from rclpy.executors import SingleThreadedExecutor
            self.executor = SingleThreadedExecutor()
        self.pubs: dict[str, object] = {}
        self.subs: dict[str, object] = {}
        self.sent: dict[str, int] = {}
        self._diag_pub = None
        self.sim_ns = 0
        self.cpu_at_go = time.process_time()
        # TOW_SIL_NODE_PROFILE=1: CPU-time accounting of the main thread (publish, callbacks,
        # executor) reported in 'done' (bench/bench_network.py --breakdown); off by default
        # (it costs ~4 clock reads per message)
        self.prof = None
        if os.environ.get("TOW_SIL_NODE_PROFILE") == "1":
            self.prof = {"pub_s": 0.0, "pub_n": 0, "cb_s": 0.0, "cb_n": 0, "pub_in_cb_s": 0.0,
                         "spin_s": 0.0, "spin_n": 0, "spin_active_n": 0}
            self._in_cb = False

    def _on_signal(self, signum, _frame):
        """Re-entrant safe: plain attribute writes and a setitimer, no lock."""
        self.signal_count += 1
        if self.signal_num is None:
            self.signal_num = signum
        self.stop.set()
        hard_deadline(SIGNAL_EXIT_S if self.signal_count == 1 else 1.0)

    @property
    def stopping(self) -> bool:
        return self.stop.is_set() or self.control.stop.is_set()

    # -- entities
    def publisher(self, topic: str):
        from tow_msgs_py import qos as Q
        from tow_msgs_py import topics as TP
        row = TP.topic(topic)
        pub = self.node.create_publisher(row.msg_class, topic, Q.profile(row.qos))
        self.pubs[topic] = pub
        self.sent.setdefault(topic, 0)
        return pub

    def subscription(self, topic: str, callback, raw: bool = False):
        from tow_msgs_py import qos as Q
        from tow_msgs_py import topics as TP
        row = TP.topic(topic)
        if self._ws is not None:
            raise RuntimeError("executor 'waitset': create every subscription before start()")
        if self.prof is not None:
            callback = self._profiled(callback)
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

    def _spin_once(self, timeout_s: float) -> None:
        prof = self.prof
        if prof is None:
            if self._ws is not None:
                self._drain_once(timeout_s)
            else:
                self.executor.spin_once(timeout_sec=timeout_s)
            return
        n0 = prof["cb_n"]
        t0 = time.thread_time()
        if self._ws is not None:
            self._drain_once(timeout_s)
        else:
            self.executor.spin_once(timeout_sec=timeout_s)
        prof["spin_s"] += time.thread_time() - t0
        prof["spin_n"] += 1
        prof["spin_active_n"] += prof["cb_n"] > n0

    def diag(self, level: str, message: str, values: dict | None = None,
             name: str | None = None) -> None:
        """One DiagnosticArray on /diagnostics stamped with the current simulation time."""
        from tow_msgs_py import fastcdr as X
        from tow_msgs_py import topics as TP
        if TP.DIAGNOSTICS not in self.pubs:
            return
        self.publish(TP.DIAGNOSTICS, X.diagnostic_array_cdr(self.sim_ns, [
            {"name": name or self.node.get_name(), "level": level, "message": message,
             "values": values or {}}]))

    # -- spinning
    def start(self) -> None:
        if self.p["executor"] != "waitset":
            self.executor.add_node(self.node)
            return
        # every subscription of the node: ours and rclpy's own (the TimeSource's /clock reader
        # with use_sim_time), so the node's ROS clock follows /clock here too.  rclpy's private
        # wait set API: isolated, version-checked, in tow_msgs_py.internals
        from tow_msgs_py.internals import SubscriptionWaitSet
        self._ws = SubscriptionWaitSet(self.node)

    def _drain_once(self, timeout_s: float) -> int:
        """executor 'waitset': wait (<= timeout_s) until a subscription has data, then take
        everything every subscription holds, subscription by subscription in creation order,
        message by message in arrival order, calling each callback.  One wake-up serves a
        burst of messages (the EventsExecutor wakes and dispatches once per message)."""
        return self._ws.drain(int(timeout_s * 1e9))

    def spin_until(self, cond, timeout_s: float | None) -> bool:
        """Process callbacks until ``cond()`` holds, the node is stopping or the timeout ends."""
        if cond():
            return True
        end = None if timeout_s is None else time.monotonic() + timeout_s
        while not self.stopping:
            rem = 0.05 if end is None else min(0.05, end - time.monotonic())
            if rem <= 0:
                break
            self._spin_once(rem)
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
        ok = self.spin_until(lambda: self.matched()[0], float(self.p["startup_timeout_s"]))
        if not ok:
            if self.stopping:
                return False
            _, missing = self.matched()
            from tow_msgs_py.external import type_mismatches
            wrong = [w for t in self.subs for w in type_mismatches(self.node, t)]
            fail(f"not matched after {self.p['startup_timeout_s']} s: {missing}"
                 + (f"; wrong type: {'; '.join(wrong)}" if wrong else ""), code=3)
        emit("ready")
        ok = self.spin_until(self.control.go.is_set, None) if not self.stopping else False
        if ok and os.environ.get("TOW_SIL_FAULT_DEADLOCK_AFTER_GO") == self.node.get_name():
            _deadlock_releasing_the_gil()   # fault injection for tests/test_network_reliability.py
        # start-up garbage (imports, numba, config) collected once and frozen: the collector's
        # full passes during the run then scan only what the run allocates (shorter pauses)
        gc.collect()
        gc.freeze()
        self.cpu_at_go = time.process_time()
        self.thread_cpu_at_go = time.thread_time()
        if self.prof is not None:
            for k in self.prof:
                self.prof[k] = 0 * self.prof[k]
        return ok

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until every reader acknowledged what this node published (reliable topics)."""
        from rclpy.duration import Duration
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
        """Report ``done`` with the publication counts, then release everything.

        Under the launcher (``control: stdio``) the node stays up until the launcher's ``exit``
        (sent once the recorder holds every message: the DDS writers must live until their
        readers have everything); alone it waits until its readers acknowledged (<= 5 s)."""
        fields["cpu_s"] = time.process_time()      # user+system CPU of this process so far
        try:    # the node's ROS time (= the last /clock received with use_sim_time)
            fields["ros_time_s"] = self.node.get_clock().now().nanoseconds * 1e-9
        except Exception:  # noqa: BLE001
            fields["ros_time_s"] = None
        fields["cpu_run_s"] = fields["cpu_s"] - self.cpu_at_go   # ... since 'go'
        if self.prof is not None:
            fields["profile"] = {**self.prof, "main_thread_run_s":
                                 time.thread_time() - getattr(self, "thread_cpu_at_go", 0.0),
                                 "gc_collections": [g["collections"] for g in gc.get_stats()]}
        if self.signal_num is not None:
            fields["signal"] = self.signal_num     # stopped by a signal before 'done'
        if self.link is not None:
            fields["link_faults"] = self.link.finish()  # per fault id: seen, dropped, delayed, ...
        n_signals = self.signal_count
        if self.control.enabled:
            emit("done", sent=self.sent, **fields)
            # wait for 'exit' (the recorder must get what this node published), also after a
            # signal while the launcher is there; a (further) signal after 'done' or the
            # launcher gone (stdin closed: exit is set) end the wait
            end = time.monotonic() + 120.0
            while not self.control.exit.is_set() and self.signal_count == n_signals \
                    and time.monotonic() < end:
                _arm_exit_backstop(10.0)    # dead-man switch: fires only if this loop stalls 10 s
                self.control.exit.wait(0.05)
        else:
            acked = self.flush()
            emit("done", sent=self.sent, acked=acked, **fields)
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
        #    reader holds what this node published, so the process leaves with os._exit (no
        #    entity destruction, no interpreter teardown with its DDS thread joins);
        #  - alone, the release runs under a 3 s watchdog thread that exits with the code.
        _arm_exit_backstop(4.0)
        if os.environ.get("TOW_SIL_FAULT_HANG_AFTER_DONE") == self.node.get_name():
            _hang_holding_the_gil()     # fault injection for the test of this path only
        # a signal after 'done' ends the process by that signal (exit -N: the launcher's
        # "ended by a signal after done", a warning); one before 'done' too (reported in 'done')
        sig = self.signal_num if self.signal_count else None
        if self.control.enabled:
            _leave(code, sig)
        def _force_exit():
            try:
                log(f"{self.node.get_name()}: DDS shutdown hung for 3 s after 'done'; exiting")
            finally:
                _leave(code)
        watchdog = threading.Timer(3.0, _force_exit)
        watchdog.daemon = True
        watchdog.start()
        try:
            self.executor.shutdown(timeout_sec=0.5)
        except Exception:  # noqa: BLE001
            pass
        try:
            self.node.destroy_node()
            self.rclpy.try_shutdown()
        except Exception:  # noqa: BLE001
            pass
        watchdog.cancel()
        _arm_exit_backstop(0.0)
        return code


def _arm_exit_backstop(seconds: float) -> None:
    """SIGALRM at its default action (terminate) after ``seconds`` (0 disarms): ends the process
    from the kernel even when a C call holds the GIL.  Main thread only (signal module rule).
    Never later than a :func:`hard_deadline` already set."""
    if threading.current_thread() is not threading.main_thread():
        return
    try:
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        s = max(0.0, float(seconds))
        if _HARD_DEADLINE[0] is not None:
            s = max(0.001, min(s if s > 0 else float("inf"), _HARD_DEADLINE[0] - time.monotonic()))
        signal.setitimer(signal.ITIMER_REAL, s)
    except (ValueError, OSError, AttributeError):
        pass


def _hang_holding_the_gil() -> None:
    """Deadlock in a C call that keeps the GIL, as the DDS release hangs seen in CI did: a
    default pthread mutex locked twice by one thread, called through ctypes.PyDLL (which does not
    release the GIL).  Unlike pause() or sleep(), a futex wait is not ended by a caught signal
    (SIGINT), so only SIGALRM's default action or SIGKILL end it.  Used by
    tests/test_network_faults.py through the environment variable
    TOW_SIL_FAULT_HANG_AFTER_DONE=<node name>; nothing else sets it."""
    import ctypes
    libc = ctypes.PyDLL(None)
    mutex = ctypes.create_string_buffer(64)      # zeroed = PTHREAD_MUTEX_INITIALIZER (glibc)
    libc.pthread_mutex_lock(mutex)
    libc.pthread_mutex_lock(mutex)


def _deadlock_releasing_the_gil() -> None:
    """The state of the plants found orphaned after their launcher was SIGKILLed: the main
    thread waits forever on a lock (a futex; the GIL is free, so the other threads run, and a
    caught signal's handler runs but cannot end the wait).  A lock acquired twice by one thread.
    Used by tests/test_network_reliability.py through TOW_SIL_FAULT_DEADLOCK_AFTER_GO=<node
    name>; nothing else sets it."""
    lock = threading.Lock()
    lock.acquire()
    while True:
        lock.acquire()


def _leave(code: int, sig: int | None = None) -> None:
    """Flush stdio and leave now (os._exit: no entity release, no interpreter teardown); with
    ``sig``, by that signal at its default action (exit status -sig, as if not caught)."""
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    finally:
        if sig:
            try:
                signal.setitimer(signal.ITIMER_REAL, 0)
                signal.signal(sig, signal.SIG_DFL)
                signal.pthread_sigmask(signal.SIG_UNBLOCK, [sig])
                os.kill(os.getpid(), sig)
                time.sleep(1.0)
            except (OSError, ValueError):
                pass
            os._exit(128 + sig)
        os._exit(code)


def run_main(fn) -> int:
    """Entry wrapper: a one-line error instead of a traceback (TOW_SIL_DEBUG=1 re-raises)."""
    try:
        return int(fn() or 0)
    except KeyboardInterrupt:
        return 130
    except SystemExit:
        raise
    except Exception as exc:  # noqa: BLE001
        if os.environ.get("TOW_SIL_DEBUG"):
            raise
        msg = f"{type(exc).__name__}: {exc}"
        log(f"error: {msg}")
        emit("error", message=msg)
        return 1


def tick_index(t_ns: int, rate_hz: float) -> int:
    """The control tick k whose stamp is t_ns (nearest; see tow_msgs_py.convert.tick_ns)."""
    return int(round(t_ns * rate_hz / 1e9))


class Every:
    """True on ticks where a topic of rate r (<= control rate) is due: k % round(f_c / r) == 0
    (the same rule as the headless runner)."""

    def __init__(self, rate_hz: float, control_rate_hz: float):
        self.div = max(1, int(round(control_rate_hz / rate_hz)))

    def __call__(self, k: int) -> bool:
        return k % self.div == 0


# ============================================================================ autopilot node
def measurement_from_messages(t: float, imu: dict, vg: dict, ten: dict, ang: dict,
                              missing: tuple = ()):
    """The autopilot core's Measurements from the four parsed sensor messages (inverse of
    tow_sim.wire.sensor_messages: only the wire-axis maps of tow_msgs_py, no model).
    ``missing``: the sensor topic keys without a message this tick (their dicts are NaN)."""
    from tow_autopilot.core.types import Measurements
    g = imu["gyro_frd"]
    f = imu["specific_force_frd"]
    F = np.asarray(ten["force"], float)
    tn = float(np.linalg.norm(F))
    return Measurements(t=t, p=float(g[0]), q=float(g[1]), r=float(g[2]),
                        fx=float(f[0]), fy=float(f[1]), fz=float(f[2]),
                        phi=float(vg["phi"]), theta=float(vg["theta"]),
                        tension_body_N=F, tension_N=tn,
                        phi_t=float(ang["phi_t"]), theta_t=float(ang["theta_t"]), missing=missing)


_N3 = np.full(3, np.nan)
_NAN_IMU = {"gyro_frd": _N3, "specific_force_frd": _N3}
_NAN_VG = {"phi": np.nan, "theta": np.nan}
_NAN_TEN = {"force": _N3}
_NAN_ANG = {"phi_t": np.nan, "theta_t": np.nan}


def operator_command(d: dict):
    """A parsed /tow/autopilot/command (tow_msgs_py.convert.parse_autopilot_command) as the
    core's AutopilotCommand."""
    from tow_autopilot.core.types import AutopilotCommand
    kw = {"mode": d["mode"], "phi_t_rad": d["phi_t_rad"], "theta_t_rad": d["theta_t_rad"],
          "delay_s": d["delay_s"] or 0.0, "scas_roll": d["scas"]["roll"],
          "scas_pitch": d["scas"]["pitch"], "scas_yaw": d["scas"]["yaw"]}
    if d.get("maneuver_time_s") is not None:
        kw["maneuver_time_s"] = d["maneuver_time_s"]
    cmd = AutopilotCommand(**kw)
    cmd.validate()
    return cmd


def build_autopilot(scenario: str, overrides: list, initial_trim_rad):
    """AutopilotConfig from the YAML tree (tow_msgs_py.config; the trim-table path resolved
    relative to the file naming it, as load_scenario does), then the core object."""
    from tow_msgs_py.config import ConfigError, build_section, apply_overrides, load_yaml_tree
    tree = load_yaml_tree(scenario)
    apply_overrides(tree, overrides)
    raw = tree.data.get("autopilot")
    if raw is None:
        raise ConfigError(scenario, "autopilot", "controls.mode=autopilot needs an autopilot section")
    import dataclasses

    from tow_autopilot.core.autopilot import Autopilot
    from tow_autopilot.core.config import AutopilotConfig
    from tow_autopilot.core.trimtable import TrimTable
    apcfg = build_section(AutopilotConfig, raw, tree, "autopilot")
    table = None
    if apcfg.trim_table:
        p = apcfg.trim_table
        origin = tree.origin("autopilot.trim_table")
        if not os.path.isabs(p) and origin != "--set":
            p = os.path.normpath(os.path.join(os.path.dirname(origin), p))
        if not os.path.exists(p):
            raise ConfigError(origin, "autopilot.trim_table", "file not found (make it with tow-sil trim-table)", p)
        apcfg = dataclasses.replace(apcfg, trim_table=p)
        table = TrimTable.load(p)
    return Autopilot(apcfg, trim_table=table, initial_trim_rad=initial_trim_rad)


def main(argv=None) -> int:
    return run_main(lambda: _main(argv))


def _main(argv) -> int:
    rt = Runtime("autopilot", argv, extra_params={
        "control_rate_hz": 100.0, "n_ticks": 0, "controls_mode": "", "fixed_cmd_json": "",
        "trim_json": "", "sensors": True, "status_rate_hz": 10.0, "dropouts_json": "[]",
        "kill_at_tick": -1, "kill_fault_id": ""})
    from tow_msgs_py import convert as C
    from tow_msgs_py import external as E
    from tow_msgs_py import fastcdr as X
    from tow_msgs_py import fastcdr_decode as D
    from tow_msgs_py import topics as TP
    from tow_msgs_py.config import ConfigError

    p = rt.p
    rate = float(p["control_rate_hz"])
    n_ticks = int(p["n_ticks"])
    mode = p["controls_mode"]
    if mode not in ("trim", "fixed", "autopilot"):
        fail(f"parameter controls_mode: must be trim, fixed or autopilot (got {mode!r})")
    if n_ticks <= 0 or not rate > 0:
        fail("parameters control_rate_hz and n_ticks: required (> 0)")
    trim_cmd = None
    if p["trim_json"]:
        trim_cmd = np.asarray(json.loads(p["trim_json"])["commands"], float)
        if trim_cmd.shape != (3,) or not np.all(np.isfinite(trim_cmd)):
            fail(f"parameter trim_json: commands must be 3 finite numbers ({p['trim_json']!r})")
    ap = None
    fixed = None
    try:
        if mode == "autopilot":
            if not p["sensors"]:
                fail("controls.mode=autopilot needs a sensors section")
            if trim_cmd is None:
                fail("parameter trim_json: required for controls.mode=autopilot (the launcher "
                     "computes the initial trim, as the headless runner does)")
            ap = build_autopilot(p["scenario"], rt.overrides, trim_cmd.copy())
        elif mode == "trim":
            if trim_cmd is None:
                fail("parameter trim_json: required for controls.mode=trim (computed by the launcher)")
            fixed = trim_cmd
        else:
            fixed = np.asarray(json.loads(p["fixed_cmd_json"]), float)
            if fixed.shape != (3,) or not np.all(np.isfinite(fixed)):
                fail(f"parameter fixed_cmd_json: 3 finite numbers (got {p['fixed_cmd_json']!r})")
    except ConfigError as exc:
        fail(f"config error: {exc}")

    every_status = Every(float(p["status_rate_hz"]), rate)
    every_diag = Every(float(p["diagnostics_rate_hz"]), rate)
    for t in TP.published_by("autopilot"):
        rt.publisher(t)

    # raw subscriptions decoded by tow_msgs_py.fastcdr_decode: the convert parsers' values on
    # rclpy messages, bit for bit, without building message objects
    parsers = {TP.SENSOR_IMU: lambda m: D.parse_imu(m, covariances=False),
               TP.SENSOR_VERTICAL_GYRO: D.parse_vertical_gyro,
               TP.SENSOR_TENSION: D.parse_wrench, TP.SENSOR_CABLE_ANGLE: D.parse_cable_angle}
    state = SimpleNamespace(next_k=0, buf={}, pending=None, done=False, dropped=0,
                            commands_ok=0, commands_bad=0, last_status=None)
    # sensor dropout faults (the launcher's dropouts_json: [[topic, first tick, end tick]]): the
    # topics the sensors node does not publish at a tick; the tick is complete without them and
    # the autopilot core gets them as missing (NaN values, Measurements.missing), as headless
    try:
        dropouts = [(str(tp), int(a), int(b)) for tp, a, b in json.loads(p["dropouts_json"])]
    except (ValueError, TypeError) as exc:
        fail(f"parameter dropouts_json: [[topic, first tick, end tick], ...] ({exc})")
    for tp, _a, _b in dropouts:
        if tp not in TP.SENSOR_TOPICS:
            fail(f"parameter dropouts_json: {tp!r} is not a sensor topic")
    topic_key = dict(zip(TP.SENSOR_TOPICS, ("imu", "vertical_gyro", "tension", "cable_angle")))

    def dropped_at(k: int) -> tuple:
        if not dropouts:
            return ()
        return tuple(dict.fromkeys(tp for tp, a, b in dropouts if a <= k < b))

    kill_at = int(p["kill_at_tick"])

    def process(k: int, t_ns: int, meas) -> None:
        rt.sim_ns = t_ns
        if 0 <= kill_at <= k:
            # the scheduled node.autopilot kill fault (docs/faults.md): say so to the launcher
            # (so that the run's verdict knows this death was planned), then die as a crashed
            # flight computer does: SIGKILL, no 'done', the tick's command never sent
            emit("fault_kill", fault=p["kill_fault_id"], tick=k, t_s=k / rate, sent=rt.sent)
            sys.stdout.flush()
            os.kill(os.getpid(), signal.SIGKILL)
        status = None
        if ap is not None:
            op = state.pending
            state.pending = None
            sc = ap.step(k / rate, meas, op)
            cmd = np.array([sc.aileron, sc.elevator, sc.rudder], float)
            if every_status(k):                  # a getter: built only when published
                status = ap.status().as_flat_dict()
        else:
            cmd = fixed
        rt.publish(TP.SURFACE_CMD, X.surface_cmd_cdr(t_ns, cmd))
        if status is not None and every_status(k):
            # the message tow_sim.wire.status_message gives the headless bag
            rt.publish(TP.AUTOPILOT_STATUS, X.status_cdr(t_ns, status))
        if every_diag(k):
            rt.diag("OK", "running", {"tick": k, "dropped_ticks": state.dropped,
                                      "operator_commands": state.commands_ok,
                                      "rejected_operator_commands": state.commands_bad})
        state.next_k = k + 1
        if state.next_k >= n_ticks:
            state.done = True

    def on_sensor(topic):
        parse = parsers[topic]

        def cb(msg):
            d = parse(msg)
            t_ns = d["t_ns"]
            k = tick_index(t_ns, rate)
            if k < state.next_k:
                return                       # a tick already given up
            slot = state.buf.setdefault(t_ns, {})
            slot[topic] = d
            gone = dropped_at(k)
            if len(slot) == 4 - len(gone):
                # ticks older than this one can never complete (reliable, in-order topics)
                for old in [s for s in state.buf if s < t_ns]:
                    del state.buf[old]
                    state.dropped += 1
                del state.buf[t_ns]
                if gone:
                    meas = measurement_from_messages(
                        k / rate, slot.get(TP.SENSOR_IMU, _NAN_IMU),
                        slot.get(TP.SENSOR_VERTICAL_GYRO, _NAN_VG), slot.get(TP.SENSOR_TENSION, _NAN_TEN),
                        slot.get(TP.SENSOR_CABLE_ANGLE, _NAN_ANG),
                        missing=tuple(topic_key[tp] for tp in TP.SENSOR_TOPICS if tp in gone))
                else:
                    meas = measurement_from_messages(k / rate, slot[TP.SENSOR_IMU],
                                                     slot[TP.SENSOR_VERTICAL_GYRO],
                                                     slot[TP.SENSOR_TENSION],
                                                     slot[TP.SENSOR_CABLE_ANGLE])
                process(k, t_ns, meas)
        return cb

    def on_clock(msg):
        t_ns = D.decode_header_stamp_ns(msg)
        k = tick_index(t_ns, rate)
        if state.next_k <= k < n_ticks:
            process(k, t_ns, None)

    def on_command(msg):
        try:
            cmd = operator_command(E.parse_autopilot_command(msg))
        except (C.CommandError, ValueError) as exc:
            state.commands_bad += 1
            rt.diag("WARN", f"rejected operator command: {exc}")
            return
        state.commands_ok += 1
        state.pending = cmd

    if ap is not None:
        # first calls (lazy imports, first-use paths) on a copy of the autopilot with a made-up
        # measurement, before 'go': not in the first period (a real-time deadline)
        try:
            import copy
            w = copy.deepcopy(ap)
            z = np.zeros(3)
            w.step(0.0, measurement_from_messages(
                0.0, {"gyro_frd": z, "specific_force_frd": np.array([0.0, 0.0, -9.8])},
                {"phi": 0.0, "theta": 0.0}, {"force": np.array([100.0, 0.0, 50.0])},
                {"phi_t": 0.0, "theta_t": 0.7}), None)
            X.status_cdr(0, w.status().as_flat_dict())
            X.surface_cmd_cdr(0, z)
        except Exception as exc:  # noqa: BLE001 - only a warm-up
            log(f"autopilot: warm-up skipped ({type(exc).__name__}: {exc})")
    # the operator command first: the waitset executor takes subscription by subscription in
    # creation order, so a command that arrived with a tick's sensor messages applies to it
    # raw: an operator's bytes are decoded by rclpy's deserializer (tow_msgs_py.external: any
    # encapsulation; undecodable bytes are a rejected command, not a crash in the executor)
    rt.subscription(TP.AUTOPILOT_COMMAND, on_command, raw=True)
    if p["sensors"]:
        for t in TP.SENSOR_TOPICS:
            rt.subscription(t, on_sensor(t), raw=True)
    else:
        rt.subscription(TP.CLOCK, on_clock, raw=True)
    rt.start()
    if not rt.wait_ready():
        return rt.finish(0, interrupted=True)
    rt.spin_until(lambda: state.done, None)
    return rt.finish(0, ticks=state.next_k, dropped_ticks=state.dropped,
                     operator_commands=state.commands_ok,
                     rejected_operator_commands=state.commands_bad)


if __name__ == "__main__":
    sys.exit(main())
