"""Process-level pieces of every tow-sil node process (pure: no ROS): control lines and log
output, the one-line failure, the stop flag a signal handler may set, the hard deadlines that
end a process whatever it is doing (the exit backstop), the launcher's commands on stdin
(:class:`Control`) and the entry wrapper :func:`run_main`.

The fault-injection helpers at the end (a hang holding the GIL, a deadlock releasing it) are
used only by the tests of the failure handling, through environment variables.
"""
from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

from . import protocol as P

#: the ROS node name control lines are sent for when the caller names none (set by the Host of
#: a one-node process; a composed process names the node in every line)
DEFAULT_NODE = [None]
#: the node whose code runs now in a composed process (its callbacks: the wait set's drain; its
#: configure, warm-up, run and summary: tow_sim.nodes.bench_node): a line that names no node
#: (fail(), run_main's error) is that node's.  Left as it is when its code raises, so the error
#: of the exception names it.
CURRENT_NODE = [None]


class acting_as:
    """``with acting_as(name):`` the code inside is node ``name``'s (:data:`CURRENT_NODE`); the
    previous node is restored when it ends normally, not when it raises."""

    def __init__(self, name: str):
        self.name = name
        self.prev = None

    def __enter__(self):
        self.prev, CURRENT_NODE[0] = CURRENT_NODE[0], self.name
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            CURRENT_NODE[0] = self.prev
        return False


def emit(event: str, node: str | None = None, **fields) -> None:
    """One control line on stdout for the launcher (tow_runtime.protocol).  A launcher that is
    gone (broken pipe) is no error here: stdin's end-of-file stops the node."""
    line = P.format_line(P.event(event, node=node or CURRENT_NODE[0] or DEFAULT_NODE[0], **fields))
    try:
        sys.stdout.write(line + "\n")
        sys.stdout.flush()
    except (OSError, ValueError):
        pass


def die_by_fault(fault: str, tick: int, t_s: float, sent: dict, node: str | None = None) -> None:
    """A scheduled ``node.<name>`` kill fault (docs/faults.md): tell the launcher (the
    ``fault_kill`` line, so that it takes this death as the fault, not as a crash), then die as
    a crashed node does: SIGKILL, no ``done``.  The node is alone in its process (the launcher
    takes a node with a scheduled kill out of a composed process)."""
    emit("fault_kill", node=node, fault=fault, tick=tick, t_s=t_s, sent=sent)
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        pass
    os.kill(os.getpid(), signal.SIGKILL)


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
    ``arm_exit_backstop`` respects it."""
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


def fail(msg: str, code: int = 2, **fields) -> None:
    """One-line error and exit (bad parameters / configuration); ``fields``: the Error event's
    typed extras (tow_runtime.protocol.Error)."""
    log(f"error: {msg}")
    emit("error", message=msg, **fields)
    sys.stdout.flush()
    os._exit(code)


class Control:
    """Commands from the launcher on stdin (``control: stdio``; tow_runtime.protocol): ``go``
    (start), ``stop`` (end the run now), ``exit`` (leave after ``done``: the recorder has
    everything), ``expect {json}`` (recorder: the message counts to wait for).  stdin closing
    (launcher gone) means stop+exit."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.go = threading.Event()
        self.stop = threading.Event()
        self.exit = threading.Event()
        self.expect = None
        self.expect_evt = threading.Event()
        self.stopped: set = set()    # nodes told to stop by name (``stop NODE ...``)
        self.lost = False
        if not enabled:
            self.go.set()
        else:
            threading.Thread(target=self._read, name="towsil-control", daemon=True).start()

    def _read(self):
        try:
            for line in sys.stdin:
                cmd = P.parse_command(line)
                if cmd is None:
                    continue
                if cmd.kind == P.GO:
                    self.go.set()
                elif cmd.kind == P.STOP and cmd.nodes:
                    self.stopped = self.stopped | set(cmd.nodes)     # one assignment: no lock
                elif cmd.kind == P.STOP:
                    self.stop.set()
                elif cmd.kind == P.EXIT:
                    self.exit.set()
                elif cmd.kind == P.EXPECT:
                    self.expect = cmd.expect
                    self.expect_evt.set()
        except (OSError, ValueError):
            pass
        # end of file: the launcher is gone (or closed the pipe); end soon whatever happens
        self.lost = True
        self.stop.set()
        self.exit.set()
        hard_deadline(LAUNCHER_LOST_EXIT_S)


#: mlockall(2) flags: every page mapped now and every page mapped later
MCL_CURRENT, MCL_FUTURE = 1, 2


def lock_memory() -> str | None:
    """Lock the process's memory (mlockall MCL_CURRENT | MCL_FUTURE): no page of it is paged
    out, and pages mapped later are faulted in when mapped rather than on first touch, so a
    real-time period never waits for a page fault.  Returns None, or why it failed (no
    CAP_IPC_LOCK and RLIMIT_MEMLOCK below the process's size: ENOMEM / EPERM); the caller logs
    a note, the run goes on unlocked.  Measured (realtime Case 1, 20 s = 2000 deadlines, 7 runs
    each, interleaved, load 5-11): missed deadlines 4.3 per run without, 1.7 with
    (docs/network.md, Real time)."""
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE) == 0:
            return None
        err = ctypes.get_errno()
        return f"mlockall failed: {os.strerror(err)} (errno {err})"
    except (OSError, AttributeError) as exc:
        return f"mlockall unavailable: {exc}"


def locked_kib(pid: int) -> int | None:
    """VmLck of a process (KiB, /proc/PID/status), None if unreadable."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmLck:"):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return None


def arm_exit_backstop(seconds: float) -> None:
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


def hang_holding_the_gil() -> None:
    """Deadlock in a C call that keeps the GIL, as the DDS release hangs seen in CI did: a
    default pthread mutex locked twice by one thread, called through ctypes.PyDLL (which does not
    release the GIL).  Unlike pause() or sleep(), a futex wait is not ended by a caught signal
    (SIGINT), so only SIGALRM's default action or SIGKILL end it.  Used by
    tests/test_network_faults.py through the environment variable
    TOW_SIL_FAULT_HANG_AFTER_DONE=<node name>; nothing else sets it."""
    libc = ctypes.PyDLL(None)
    mutex = ctypes.create_string_buffer(64)      # zeroed = PTHREAD_MUTEX_INITIALIZER (glibc)
    libc.pthread_mutex_lock(mutex)
    libc.pthread_mutex_lock(mutex)


def deadlock_releasing_the_gil() -> None:
    """The state of the plants found orphaned after their launcher was SIGKILLed: the main
    thread waits forever on a lock (a futex; the GIL is free, so the other threads run, and a
    caught signal's handler runs but cannot end the wait).  A lock acquired twice by one thread.
    Used by tests/test_network_reliability.py through TOW_SIL_FAULT_DEADLOCK_AFTER_GO=<node
    name>; nothing else sets it."""
    lock = threading.Lock()
    lock.acquire()
    while True:
        lock.acquire()


#: TOW_SIL_CPROFILE=DIR: from 'go' on the process runs under cProfile and writes
#: DIR/<program>-<pid>.prof when it leaves (bench/bench_network.py --cprofile; a diagnostic, it slows the Python parts ~2x)
_CPROFILE = [None]


def start_cprofile() -> None:
    out = os.environ.get("TOW_SIL_CPROFILE")
    if out and _CPROFILE[0] is None:
        import cProfile
        _CPROFILE[0] = (cProfile.Profile(), out)
        _CPROFILE[0][0].enable()


def dump_cprofile() -> None:
    if _CPROFILE[0] is None:
        return
    prof, out = _CPROFILE[0]
    _CPROFILE[0] = None
    prof.disable()
    try:
        os.makedirs(out, exist_ok=True)
        prof.dump_stats(os.path.join(out, f"{os.path.basename(sys.argv[0])}-{os.getpid()}.prof"))
    except OSError as exc:
        log(f"note: cProfile not written ({exc})")


def leave(code: int, sig: int | None = None) -> None:
    """Flush stdio and leave now (os._exit: no entity release, no interpreter teardown); with
    ``sig``, by that signal at its default action (exit status -sig, as if not caught)."""
    dump_cprofile()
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

