"""The plant node's loop parts, without DDS (pure: no rclpy; tests/test_plantloop.py).

* :class:`CommandGate`: every surface command the plant receives goes through it - validation
  of the stamp (bad_stamp past / future), the content reasons of tow_msgs_py.convert
  (bad_names, bad_length, non_finite, counted as given), clamping to the actuator limits
  (out_of_range), late commands in real time, and per tick the command applied: the tick's
  valid command, the held command (the tick was answered with a rejected command: the last
  valid one, the trim deflections before the first) or the failsafe (``network.failsafe``:
  neutral | hold) when nothing valid came; the counts summary.json reports.
* :class:`LockstepWait`: the lockstep wait for the tick's answer (and the tug's trajectory),
  watching the flight computer's writer (a writer gone = "flight computer lost").
* :class:`RealtimePacer`: real-time pacing (publish at the wall time of t_k, collect commands
  until just before the next tick minus a compute budget; jitter and overruns).
* :class:`RecorderBackpressure`: lockstep keeps within ``network.recorder_lag_ticks`` of the
  recorder's progress reports.

Each takes its clock and its wait function (``spin(cond, timeout_s) -> bool``) from the node, so
a test drives it with a fake clock.
"""
from __future__ import annotations

import time

import numpy as np

from tow_msgs_py.topics import REJECT_REASONS   # docs/interfaces.md 6.2

#: a diagnostic for the same reason at most once per this many ticks (the periodic diagnostic
#: carries the counts)
REPORT_EVERY_TICKS = 10


class CommandGate:
    """Validation, clamping, held command and failsafe of the plant's surface command.

    ``report(level, message, values)``: a /diagnostics status (the node's ``Runtime.diag``)."""

    def __init__(self, limits_rad, trim_cmd, failsafe: str, lockstep: bool, rate_hz: float,
                 report=None, explain=None, silent_after_s=None, silent_first_s=None):
        if failsafe not in ("neutral", "hold"):
            raise ValueError(f"failsafe: neutral or hold (got {failsafe!r})")
        self.lim = np.asarray(limits_rad, float)
        self.trim_cmd = np.asarray(trim_cmd, float).copy()
        self.failsafe = failsafe
        self.lockstep = bool(lockstep)
        self.rate = float(rate_hz)
        self._report = report or (lambda level, message, values: None)
        #: k -> the id of the scheduled fault that explains a timeout at tick k, or None
        #: (tow_sim.core.faults.SilenceExplainer); a timeout nothing explains is a silent
        #: flight computer (``silent``: the first one)
        self.explain = explain or (lambda k: None)
        self.tick_ns = 0
        self.cmd = None              # the valid command stamped t_k (None: none yet)
        self.answered = False        # lockstep: the tick got its answer (valid or rejected)
        self.last_valid = None
        self.last_valid_ns = -1
        self.rejected = {r: 0 for r in REJECT_REASONS}
        self.stamp_past = 0
        self.stamp_future = 0
        self.clamped = 0
        self.late = 0
        self.missing = 0
        self.timeouts = 0
        self.timeouts_faulted = 0
        self.silent = None           # {"t_s", "tick"} of the first unexplained timeout
        #: real time: a flight computer from which nothing came for ``silent_after_s`` (s of
        #: the plant's time = wall time; before its first command ``silent_first_s``, at least
        #: the former) is silent too, unless a scheduled fault explains the ticks without a
        #: command (None: not checked; lockstep has its own rule, ``timeout``)
        ns = (lambda s: None if s is None else int(round(float(s) * 1e9)))
        self.silent_after_ns = ns(silent_after_s)
        self.silent_first_ns = ns(max(silent_after_s, silent_first_s or 0.0)) \
            if silent_after_s is not None else None
        self._heard_ns = None        # the tick at which something last came or was explained
        self.failsafe_ticks = 0
        self.held_ticks = 0
        self._reported: dict = {}

    # -- per tick
    def begin_tick(self, tick_ns: int) -> None:
        """Tick t_k starts: nothing stamped t_k can have been accepted before this point."""
        self.tick_ns = int(tick_ns)
        self.cmd = None
        self.answered = False

    def tick(self) -> int:
        return int(round(self.tick_ns * self.rate / 1e9))

    # -- diagnostics
    def report(self, reason: str, message: str, count: int) -> None:
        """A WARN per event, at most one per reason every REPORT_EVERY_TICKS ticks."""
        k = self.tick()
        last = self._reported.get(reason)
        if last is None or k - last >= REPORT_EVERY_TICKS:
            self._reported[reason] = k
            self._report("WARN", message, {"reason": reason, "count": count, "tick": k})

    def _reject(self, reason: str, detail: str) -> None:
        self.rejected[reason] += 1
        self.report(reason, f"rejected surface command ({reason}): {detail}", self.rejected[reason])

    # -- what arrives
    def reject(self, reason: str, detail: str, stamp_ns: int | None = None) -> None:
        """A command whose content is invalid (``reason`` of tow_msgs_py.convert.SurfaceCmdError).
        Lockstep: one stamped with the tick the plant waits for is that tick's answer even so
        (docs/interfaces.md 6.2): the wait ends at once and the held command applies."""
        self._heard_ns = self.tick_ns
        self._reject(reason, detail)
        if self.lockstep and not self.answered and stamp_ns is not None and stamp_ns == self.tick_ns:
            self.answered = True

    def undecodable(self, detail: str) -> None:
        """Bytes that are not a JointState at all (counted on /diagnostics only)."""
        self._heard_ns = self.tick_ns
        self.report("undecodable", f"undecodable surface command: {detail}", 1)

    def offer(self, t_cmd: int, defl) -> None:
        """A decoded command stamped ``t_cmd`` with deflections ``defl`` (rad)."""
        self._heard_ns = self.tick_ns
        if self.lockstep and self.answered and t_cmd == self.tick_ns:
            # a second command for a tick already answered: the plant no longer waits for
            # that tick, so its stamp is a past one (the first answer decides, whatever the
            # arrival timing: deterministic)
            self.stamp_past += 1
            self._reject("bad_stamp", f"stamp {t_cmd} ns of a tick already answered (past)")
            return
        if t_cmd > self.tick_ns:
            self.stamp_future += 1
            self._reject("bad_stamp", f"stamp {t_cmd} ns ahead of the tick {self.tick_ns} ns (future)")
            return
        lim = self.lim
        if np.any(np.abs(defl) > lim):
            self.clamped += 1
            self.report("out_of_range", f"surface command {np.asarray(defl).tolist()} beyond "
                                        f"+-{lim.tolist()} rad: clamped (out_of_range)", self.clamped)
            defl = np.clip(defl, -lim, lim)
        if t_cmd < self.tick_ns:
            if self.lockstep:
                self.stamp_past += 1
                self._reject("bad_stamp", f"stamp {t_cmd} ns behind the tick {self.tick_ns} ns (past)")
                return
            self.late += 1                      # realtime: late, but the newest we have
            if t_cmd > self.last_valid_ns:
                self.last_valid, self.last_valid_ns = defl, t_cmd
            return
        self.cmd = defl
        self.answered = True
        self.last_valid, self.last_valid_ns = defl, t_cmd

    # -- the command applied
    def failsafe_cmd(self) -> np.ndarray:
        if self.failsafe == "neutral":
            return np.zeros(3)
        return (self.last_valid if self.last_valid is not None else self.trim_cmd).copy()

    def held_cmd(self) -> np.ndarray:
        return (self.last_valid if self.last_valid is not None else self.trim_cmd).copy()

    def lockstep_command(self):
        """After the lockstep wait: (command, outcome); outcome "ok" (the tick's valid command),
        "held" (answered with a rejected command: the held command) or "failsafe" (nothing:
        a timeout, the failsafe command; counted)."""
        if self.cmd is not None:
            return self.cmd, "ok"
        if self.answered:
            self.held_ticks += 1
            return self.held_cmd(), "held"
        self.timeout()
        return self.failsafe_cmd(), "failsafe"

    def timeout(self) -> bool:
        """Tick k got no answer in time: counted; True if a scheduled fault on the command path
        explains it (``timeouts_faulted``), False for a silent flight computer (the first such
        tick in ``silent``)."""
        self.timeouts += 1
        self.missing += 1
        self.failsafe_ticks += 1
        k = self.tick()
        if self.explain(k) is not None:
            self.timeouts_faulted += 1
            return True
        if self.silent is None:
            self.silent = {"t_s": k / self.rate, "tick": k}
        return False

    def realtime_command(self) -> np.ndarray:
        """At the end of a real-time period: the tick's command, else the newest valid one
        (failsafe hold) or the failsafe."""
        if self.cmd is not None:
            return self.cmd
        self.missing += 1
        self.failsafe_ticks += 1
        self._realtime_silence()
        if self.last_valid is not None and self.failsafe == "hold":
            return self.last_valid.copy()
        return self.failsafe_cmd()

    def _realtime_silence(self) -> None:
        """Real time, a tick without its command: silent (``silent`` set, the first time) when
        nothing came for ``silent_after_ns`` (before the first command: ``silent_first_ns``)
        and no scheduled fault explains this tick; an explained tick restarts the count (the
        flight computer gets the full time after the fault's window)."""
        if self.silent_after_ns is None:
            return
        k = self.tick()
        if self.explain(k) is not None:
            self._heard_ns = self.tick_ns
            return
        if self._heard_ns is None:                  # nothing yet: the start-up allowance
            since, limit = 0, self.silent_first_ns
        else:
            since, limit = self._heard_ns, self.silent_after_ns
        if self.silent is None and self.tick_ns - since >= limit:
            self.silent = {"t_s": k / self.rate, "tick": k}

    def counts(self) -> dict:
        """The plant's ``commands`` results (tow_sim.runsummary.command_keys maps them to
        summary.json)."""
        return {"rejected": {**self.rejected, "bad_stamp_past": self.stamp_past,
                             "bad_stamp_future": self.stamp_future},
                "rejected_total": sum(self.rejected.values()), "out_of_range": self.clamped,
                "late": self.late, "missing": self.missing, "lockstep_timeouts": self.timeouts,
                "lockstep_timeouts_faulted": self.timeouts_faulted, "silent": self.silent,
                "failsafe_ticks": self.failsafe_ticks, "held_ticks": self.held_ticks}

    def diag_values(self) -> dict:
        return {**self.rejected, "out_of_range": self.clamped, "timeouts": self.timeouts,
                "late": self.late, "missing": self.missing}


class LockstepWait:
    """The lockstep wait of one tick: until ``have()`` (the tick's answer and the trajectory),
    the wait limit, or a stop.  Past the first slice of FC_CHECK_S it also watches the flight
    computer's writer: one that was matched and is gone cannot answer (``on_lost(k)``, once).

    ``writers()``: the surface-command writers matched now; ``spin(cond, timeout_s)``: serve
    messages until cond() or the timeout; ``stopping()``: the node is stopping."""

    FC_CHECK_S = 0.25

    def __init__(self, spin, writers, stopping, on_lost, clock=time.perf_counter):
        self.spin = spin
        self.writers = writers
        self.stopping = stopping
        self.on_lost = on_lost
        self.clock = clock
        self.had_writer = False
        self.lost = None            # {"t_s", "tick"} once the flight computer is lost
        self.wait_s = 0.0

    def still_lost(self) -> bool:
        return self.lost is not None and self.writers() == 0

    def wait(self, k: int, have, wait_limit: float, gone: bool) -> bool:
        """``have(gone)``: the condition, given whether the writer is known gone."""
        tw0 = self.clock()
        st = {"gone": gone}

        def cond():
            return have(st["gone"])
        ok = self.spin(cond, min(wait_limit, self.FC_CHECK_S))
        while not ok and not self.stopping() and self.clock() - tw0 < wait_limit:
            if not st["gone"] and self.had_writer and self.writers() == 0:
                st["gone"] = True
                self.on_lost(k)
            ok = self.spin(cond, min(self.FC_CHECK_S, wait_limit - (self.clock() - tw0)))
        if not self.had_writer:
            self.had_writer = self.writers() > 0
        self.wait_s += self.clock() - tw0
        return ok


class RealtimePacer:
    """Real-time pacing of the plant: tick k is published at t_wall0 + k * period (a coarse
    wait, then a busy wait for the last 0.3 ms), and commands are collected until the next
    tick's wall time minus a compute budget (twice the smoothed observe+advance time, + 0.3 ms,
    at most a quarter period)."""

    SPIN_MARGIN_S = 0.0003

    def __init__(self, period_s: float, spin, clock=time.perf_counter):
        self.period = float(period_s)
        self.spin = spin
        self.clock = clock
        self.t0 = None
        self.budget = 0.0005
        self.ema = 0.0
        self.tc0 = None
        self.jitter: list = []
        self.overruns = 0

    def start(self, t0: float) -> None:
        self.t0 = t0
        self.tc0 = t0

    def compute_started(self) -> None:
        """Called just before advance(): the compute budget measures from here."""
        self.tc0 = self.clock()

    def until_tick(self, k: int) -> None:
        """Wait for the wall time of tick k; account the jitter."""
        if k > 0:
            used = self.clock() - self.tc0
            self.ema = used if k == 1 else 0.95 * self.ema + 0.05 * used
            self.budget = min(0.25 * self.period, 2.0 * self.ema + self.SPIN_MARGIN_S)
        target = self.t0 + k * self.period
        now = self.clock()
        if now < target:
            self.spin(lambda: self.clock() >= target - self.SPIN_MARGIN_S,
                      max(0.0, target - self.SPIN_MARGIN_S - now))
            while self.clock() < target:
                pass
        now = self.clock()
        self.jitter.append(now - target)
        if now - target > self.period:
            self.overruns += 1

    def collect(self, k: int) -> None:
        """Serve commands until just before tick k+1 (minus the budget)."""
        target_next = self.t0 + (k + 1) * self.period - self.budget
        self.spin(lambda: self.clock() >= target_next, max(0.0, target_next - self.clock()))

    def timing(self) -> dict | None:
        if not self.jitter:
            return None
        jit = np.asarray(self.jitter) * 1e3
        return {"jitter_ms_p50": float(np.percentile(jit, 50)),
                "jitter_ms_p99": float(np.percentile(jit, 99)),
                "jitter_ms_max": float(np.max(jit)), "overruns": self.overruns}


class RecorderBackpressure:
    """Lockstep: the plant does not start tick k while the recorder's last progress report
    (``recorded_clock``: /clock messages written) is more than ``lag_max`` ticks behind (it would
    lose samples once a writer's KEEP_LAST 100 history wraps).  A wait that ends by its timeout
    is counted and the run goes on."""

    def __init__(self, lag_max: int, timeout_s: float, spin, clock=time.perf_counter):
        self.lag_max = int(lag_max)
        self.timeout_s = float(timeout_s)
        self.spin = spin
        self.clock = clock
        self.recorded = 0
        self.waits = 0
        self.wait_s = 0.0
        self.gave_up = 0

    @property
    def enabled(self) -> bool:
        return self.lag_max > 0

    def progress(self, recorded_clock: int) -> None:
        self.recorded = max(self.recorded, int(recorded_clock))

    def behind(self, k: int) -> bool:
        return self.enabled and (k + 1) - self.recorded > self.lag_max

    def wait(self, k: int, stopping) -> str:
        """Before tick k: "ok" (no wait needed, or the recorder caught up), "gave_up" (the
        timeout; counted) or "stopped" (the node is stopping)."""
        if not self.behind(k):
            return "ok"
        tw0 = self.clock()
        self.waits += 1
        ok = self.spin(lambda: (k + 1) - self.recorded <= self.lag_max, self.timeout_s)
        dt = self.clock() - tw0
        self.wait_s += dt
        self.last_wait_s = dt
        if ok:
            return "ok"
        if stopping():
            return "stopped"
        self.gave_up += 1
        return "gave_up"

    def timing(self) -> dict:
        return {"recorder_waits": self.waits, "recorder_wait_s": self.wait_s,
                "recorder_gave_up": self.gave_up}
