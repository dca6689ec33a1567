"""Fault injection: the scenario's ``faults:`` schedule and the fault models (no rclpy, no I/O).

A fault is ``{id, target, kind, start_s, end_s (optional: open-ended), ...parameters}``.  The
table :data:`KINDS` (target group, kind) -> (required, optional parameters) is the one source of
truth of what exists; the schema (:class:`FaultConfig`), the ``--fault`` parser, the docs table
(docs/faults.md) and the tests are derived from it.

Timing: a fault acts on the control ticks t_k = k / f_c with ``start_s <= t_k < end_s``
(first tick at or after start_s, up to the last tick before end_s); the schedule is a pure
function of the simulation time, so every process of a SIL run (plant, sensors, autopilot node)
and the headless runner see the same active set at the same tick.

Where each group acts (the same core code in headless and SIL runs):
  * ``sensors.*``: :class:`SensorFaults`, called by ``tow_sim.core.sensors.Sensors.sample`` on
    the output of the sensor pipeline (after scale, bias, noise, hold, latency);
  * ``actuators.*``, ``reel``: :class:`PlantFaults`, called by ``tow_sim.closedloop.ClosedLoop``
    at each tick (the surface command into the actuator model, the actuator state, the vehicle's
    control derivatives, the reel profile parameters);
  * ``link.<topic>``, ``node.<name>``: SIL runs only, applied by the nodes / the launcher.
"""
from __future__ import annotations

import copy
import math
import zlib
from dataclasses import dataclass
from types import MappingProxyType
from typing import Optional

import numpy as np

from tow_runtime.config import spec

# ----------------------------------------------------------------------------- the table
#: sensor targets -> (Sensors channel, axis names, sensor topic key)
SENSOR_TARGETS = {
    "sensors.imu.gyro": ("rate_gyro", ("p", "q", "r"), "imu"),
    "sensors.imu.accel": ("accelerometer", ("x", "y", "z"), "imu"),
    "sensors.vertical_gyro": ("vertical_gyro", ("phi", "theta"), "vertical_gyro"),
    "sensors.tension": ("tension", ("x", "y", "z"), "tension"),
    "sensors.cable_angle": ("cable_angle", ("phi_t", "theta_t"), "cable_angle"),
}
#: the four sensor topics by key (Measurements.missing holds these keys)
SENSOR_TOPIC_KEYS = ("imu", "vertical_gyro", "tension", "cable_angle")
ACTUATOR_TARGETS = {"actuators.aileron": 0, "actuators.elevator": 1, "actuators.rudder": 2}
#: node names a ``node.<name>`` fault may kill (the flight-computer slot and the sensors, tug)
KILLABLE_NODES = ("autopilot", "sensors", "tug")

#: (group, kind) -> (required parameters, optional parameters)
KINDS: dict[tuple[str, str], tuple[tuple[str, ...], tuple[str, ...]]] = {
    ("sensors", "bias"): (("value",), ("axis",)),
    ("sensors", "drift"): (("rate",), ("axis",)),
    ("sensors", "scale"): (("factor",), ("axis",)),
    ("sensors", "stuck"): ((), ("axis",)),
    ("sensors", "noise"): (("sigma",), ("axis",)),
    ("sensors", "dropout"): ((), ()),
    ("sensors", "delay"): (("ticks",), ("axis",)),
    ("sensors", "nan"): ((), ("axis",)),
    ("actuators", "stuck"): ((), ("position_rad",)),
    ("actuators", "hardover"): (("direction",), ()),
    ("actuators", "effectiveness"): (("factor",), ()),
    ("actuators", "bias"): (("value",), ()),
    ("reel", "jam"): ((), ()),
    ("reel", "runaway"): (("rate_m_s",), ()),
    ("cable", "break"): ((), ()),
    ("link", "drop"): (("probability",), ()),
    ("link", "delay"): (("ticks",), ()),
    ("link", "duplicate"): ((), ()),
    ("node", "kill"): ((), ()),
}
PARAMS = ("value", "rate", "factor", "sigma", "ticks", "axis", "position_rad", "direction",
          "rate_m_s", "probability")
#: groups applied by the SIL nodes only (a headless run does not have them)
SIL_ONLY_GROUPS = ("link", "node")
#: groups implemented in this build (a valid entry of another group is refused with exit 2)
IMPLEMENTED_GROUPS = ("sensors", "actuators", "reel", "cable", "link")
#: node.<name> kills implemented in this build (the launcher's kill_at_tick parameter)
IMPLEMENTED_KILLS = ("node.autopilot", "node.sensors", "node.tug")


def group_of(target: str) -> str:
    if target in SENSOR_TARGETS:
        return "sensors"
    if target in ACTUATOR_TARGETS:
        return "actuators"
    if target in ("reel", "cable"):
        return target
    if target.startswith("link./"):
        return "link"
    if target.startswith("node."):
        return "node"
    return ""


def target_names() -> list[str]:
    return [*SENSOR_TARGETS, *ACTUATOR_TARGETS, "reel", "cable", "link./<topic>", "node.<name>"]


@dataclass(frozen=True, kw_only=True)
class FaultConfig:
    """One entry of the scenario's ``faults:`` list (docs/faults.md)."""

    id: str = spec(doc="name of the fault (unique; the status name on /tow/faults)")
    target: str = spec(doc="what fails: sensors.imu.gyro, sensors.imu.accel, sensors.vertical_gyro, sensors.tension, "
                           "sensors.cable_angle, actuators.aileron|elevator|rudder, reel, cable, link./<topic>, node.<name>")
    kind: str = spec(doc="failure mode (depends on the target; docs/faults.md)")
    start_s: float = spec(ge=0.0, doc="simulation time the fault starts (s): from the first control tick t_k >= start_s")
    end_s: Optional[float] = spec(None, gt=0.0, doc="simulation time it ends (s; ticks t_k < end_s); absent = to the end of the run")
    value: Optional[float] = spec(None, doc="bias: offset in the signal's SI unit (rad, rad/s, m/s^2, N)")
    rate: Optional[float] = spec(None, doc="drift: rate of the offset (signal unit per s)")
    factor: Optional[float] = spec(None, doc="scale: gain factor of the signal; effectiveness: factor on the surface's aerodynamic derivatives")
    sigma: Optional[float] = spec(None, ge=0.0, doc="noise: std of the extra white noise per sample (signal unit)")
    ticks: Optional[int] = spec(None, ge=1, le=100000, doc="delay: control periods")
    axis: Optional[str] = spec(None, doc="sensor axis (gyro p|q|r, accel x|y|z, vertical gyro phi|theta, tension x|y|z in tug body FRD, "
                                         "cable angle phi_t|theta_t); absent = every axis")
    position_rad: Optional[float] = spec(None, doc="actuator stuck: the position it sticks at (rad); absent = where it is at start_s")
    direction: Optional[int] = spec(None, doc="hardover: +1 or -1, the limit the surface runs to")
    rate_m_s: Optional[float] = spec(None, doc="reel runaway: reel rate (m/s, + pays out) until the reel's length bound")
    probability: Optional[float] = spec(None, ge=0.0, le=1.0, doc="link drop: probability a message is dropped (seeded)")

    def validate(self):
        who = f"fault {self.id!r}"
        if not self.id or not self.id.strip():
            raise ValueError(f"id: {who}: must be a non-empty name ({self.id!r})")
        grp = group_of(self.target)
        if not grp:
            raise ValueError(f"target: {who}: unknown target (known: {', '.join(target_names())}) ({self.target!r})")
        kinds = sorted(k for g, k in KINDS if g == grp)
        if (grp, self.kind) not in KINDS:
            raise ValueError(f"kind: {who}: target {self.target} has the kinds {kinds} ({self.kind!r})")
        req, opt = KINDS[(grp, self.kind)]
        for p in PARAMS:
            v = getattr(self, p)
            if p in req and v is None:
                raise ValueError(f"{p}: {who}: {self.target} {self.kind} needs {p} (missing)")
            if v is not None and p not in req and p not in opt:
                allowed = ", ".join(req + opt) or "no parameters"
                raise ValueError(f"{p}: {who}: {self.target} {self.kind} takes {allowed} ({v!r})")
        if self.end_s is not None and not self.end_s > self.start_s:
            raise ValueError(f"end_s: {who}: must be after start_s = {self.start_s} ({self.end_s})")
        if self.axis is not None:
            axes = SENSOR_TARGETS[self.target][1]
            if self.axis not in axes:
                raise ValueError(f"axis: {who}: {self.target} has the axes {list(axes)} ({self.axis!r})")
        if grp == "cable" and self.end_s is not None:
            raise ValueError(f"end_s: {who}: a cable break is permanent (the cable does not mend): no end_s ({self.end_s})")
        if self.direction is not None and self.direction not in (-1, 1):
            raise ValueError(f"direction: {who}: must be +1 or -1 ({self.direction})")
        if self.rate_m_s is not None and self.rate_m_s == 0.0:
            raise ValueError(f"rate_m_s: {who}: a runaway needs a non-zero rate ({self.rate_m_s})")
        if grp == "link":
            from tow_msgs_py import topics as TP
            name = self.target[len("link."):]
            if name not in TP.CONTRACT_TOPICS:
                raise ValueError(f"target: {who}: link.<topic> needs a contract topic ({self.target!r})")
        if grp == "node" and self.target[len("node."):] not in KILLABLE_NODES:
            raise ValueError(f"target: {who}: node.<name> may kill {list(KILLABLE_NODES)} ({self.target!r})")
        if grp == "node" and self.end_s is not None:
            raise ValueError(f"end_s: {who}: a killed node stays dead (no end_s) ({self.end_s})")


def parse_fault_option(text: str) -> dict:
    """``--fault`` text -> the mapping of one ``faults:`` entry.

    Syntax: comma-separated ``key=value`` pairs, values parsed as YAML scalars, e.g.
    ``id=vg,target=sensors.vertical_gyro,kind=bias,axis=phi,value=0.0175,start_s=2``."""
    import yaml

    from tow_runtime.config import yaml_load
    out: dict = {}
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "=" not in part:
            raise ValueError(f"expected key=value, got {part!r}")
        k, _, v = part.partition("=")
        k = k.strip()
        if not k:
            raise ValueError(f"empty key in {part!r}")
        if k in out:
            raise ValueError(f"key {k!r} given twice")
        try:
            val = yaml_load(v) if v.strip() else ""
        except yaml.YAMLError:
            raise ValueError(f"value of {k!r} is not a YAML scalar ({v!r})") from None
        if isinstance(val, (dict, list)):
            raise ValueError(f"value of {k!r} must be a scalar ({v!r})")
        out[k] = val
    if not out:
        raise ValueError("empty fault")
    return out


def check_schedule(faults, cfg) -> list[tuple[int, str, str]]:
    """Cross-checks of the whole schedule against the run: [(index, key, problem)]:
    unique ids, windows inside the run, targets the run has."""
    errs = []
    seen = set()
    dur = cfg.sim.duration_s
    for i, f in enumerate(faults):
        who = f"fault {f.id!r}"
        if f.id in seen:
            errs.append((i, "id", f"{who}: id used twice"))
        seen.add(f.id)
        if not f.start_s < dur:
            errs.append((i, "start_s", f"{who}: starts at or after the end of the run (sim.duration_s = {dur}) ({f.start_s})"))
        if f.end_s is not None and f.end_s > dur + 1e-9:
            errs.append((i, "end_s", f"{who}: ends after the end of the run (sim.duration_s = {dur}) ({f.end_s})"))
        grp = group_of(f.target)
        if grp == "sensors" and cfg.sensors is None:
            errs.append((i, "target", f"{who}: the scenario has no sensors section ({f.target})"))
        if f.target == "node.sensors" and cfg.sensors is None:
            errs.append((i, "target", f"{who}: the scenario has no sensors section (no sensors node to kill) "
                                      f"({f.target})"))
        if grp == "cable" and not cfg.cable.attached:
            errs.append((i, "target", f"{who}: the run has no cable (cable.attached = false) ({f.target})"))
        if grp == "actuators" and f.kind == "stuck" and f.position_rad is not None:
            lim = cfg.actuator.limits_rad[ACTUATOR_TARGETS[f.target]]
            if abs(f.position_rad) > lim:
                errs.append((i, "position_rad", f"{who}: beyond the surface's position limit "
                                                f"(actuator.limits_rad) {lim} ({f.position_rad})"))
        if grp not in IMPLEMENTED_GROUPS and f.target not in IMPLEMENTED_KILLS:
            errs.append((i, "kind", f"{who}: {f.target} {f.kind} is not implemented in this build"))
    # a tick with every sensor topic dropped leaves the flight computer nothing to answer (in a
    # SIL run it could not even tell the tick came): refused.  If the four windows overlap, the
    # latest of the starts of the overlapping windows is such a tick.
    drops = [(i, f) for i, f in enumerate(faults) if f.kind == "dropout" and f.target in SENSOR_TARGETS]
    if drops:
        sched = FaultSchedule([f for _i, f in drops], cfg.sim.control_rate_hz)
        for j, (i, f) in enumerate(drops):
            k = sched.k_on[j]
            gone = {SENSOR_TARGETS[g.target][2] for m, (_n, g) in enumerate(drops) if sched.active(m, k)}
            if len(gone) == len(SENSOR_TOPIC_KEYS):
                errs.append((i, "start_s", f"fault {f.id!r}: at t = {k / cfg.sim.control_rate_hz:g} s every sensor "
                                           f"topic is in a dropout (nothing for the flight computer to answer)"))
                break
    kills = [(i, f) for i, f in enumerate(faults) if group_of(f.target) == "node"]
    for i, f in kills[1:]:
        if f.target in {g.target for _j, g in kills[:kills.index((i, f))]}:
            errs.append((i, "target", f"fault {f.id!r}: {f.target} is killed twice"))
    return errs


def kill_tick(faults, target: str, rate_hz: float) -> tuple[int, str]:
    """(first tick at or after start_s, fault id) of the ``node.<name>`` kill of ``target``;
    (-1, "") if none (the node parameter kill_at_tick / kill_fault_id)."""
    for f in faults:
        if f.target == target and f.kind == "kill":
            return tick_on(f.start_s, rate_hz), f.id
    return -1, ""


#: link-fault kinds that can keep a message from its reader at its tick (a duplicate cannot)
SILENCING_LINK_KINDS = ("drop", "delay")


def command_path_topics(sensors: bool) -> tuple[str, ...]:
    """The topics a lockstep tick's surface command depends on: the command itself, what the
    flight-computer slot waits for (the four sensor topics, or /clock without a sensors
    section) and, with sensors, the truth topics the sensors node waits for (from the
    contract's tables: tow_msgs_py.topics.subscribed_by)."""
    from tow_msgs_py import topics as TP
    path = [TP.SURFACE_CMD, *TP.subscribed_by("autopilot", sensors=sensors)]
    if sensors:
        path += TP.subscribed_by("sensors")
    return tuple(dict.fromkeys(t for t in path if t != TP.AUTOPILOT_COMMAND))


class SilenceExplainer:
    """Which scheduled fault explains that lockstep tick k got no surface command in time
    (docs/network.md, failure table): a ``link./<topic>`` drop or delay on the command path
    (:func:`command_path_topics`) whose window holds tick k, a sensor ``dropout`` (a flight
    computer that waits for the missing topic), or a ``node.autopilot`` / ``node.sensors`` kill
    at or before tick k.  A timeout nothing explains is a flight computer gone silent: the run
    fails.  ``__call__(k)``: the fault's id, or None."""

    def __init__(self, faults, rate_hz: float, sensors: bool):
        path = set(command_path_topics(sensors))
        sched = FaultSchedule(faults, rate_hz)
        self.windows = [(sched.k_on[i], sched.k_off[i], f.id) for i, f in enumerate(sched.faults)
                        if (group_of(f.target) == "link" and f.kind in SILENCING_LINK_KINDS
                            and f.target[len("link."):] in path)
                        or (f.target in SENSOR_TARGETS and f.kind == "dropout")]
        for node in ("node.autopilot", "node.sensors"):
            k_kill, kid = kill_tick(sched.faults, node, rate_hz)
            if k_kill >= 0:
                self.windows.append((k_kill, FaultSchedule.OPEN, kid))

    def __bool__(self):
        return bool(self.windows)

    def __call__(self, k: int):
        for k_on, k_off, fid in self.windows:
            if k_on <= k < k_off:
                return fid
        return None


# ----------------------------------------------------------------------------- schedule
def tick_on(t_s: float, rate_hz: float) -> int:
    """First tick k with k / rate >= t_s (up to 1e-9 s of round-off)."""
    return max(0, int(math.ceil(t_s * rate_hz - 1e-6)))


#: a fault's phase (before, in, after its window) -> DiagnosticStatus level and message
_PHASES = (("OK", "scheduled"), ("WARN", "active"), ("OK", "ended"))


class FaultSchedule:
    """The active windows of a fault list in control ticks: fault i is active on the ticks
    ``k_on[i] <= k < k_off[i]`` (k_off = a huge number for an open-ended fault)."""

    OPEN = 1 << 62

    def __init__(self, faults, rate_hz: float):
        self.faults = tuple(faults)
        self.rate = float(rate_hz)
        self.k_on = [tick_on(f.start_s, self.rate) for f in self.faults]
        self.k_off = [self.OPEN if f.end_s is None else tick_on(f.end_s, self.rate) for f in self.faults]
        self._desc = [describe(f) for f in self.faults]     # the statuses' values (constant)
        #: the ticks where some fault starts or ends (O(1) test per tick)
        self.change_ticks = frozenset(self.k_on) | frozenset(k for k in self.k_off if k != self.OPEN)
        self.last_tick = None          # the last tick that ran (note): the summary's times
        self._status_lists: dict = {}  # phases of the faults -> the statuses (statuses())

    def __len__(self):
        return len(self.faults)

    def __deepcopy__(self, memo):
        # the nodes warm up on deep copies of their cores: the status sets are read-only
        # (mapping proxies, which do not copy) and shared; the copy has its own table of them
        # and its own last tick
        new = copy.copy(self)
        new._status_lists = dict(self._status_lists)
        memo[id(self)] = new
        return new

    def active(self, i: int, k: int) -> bool:
        return self.k_on[i] <= k < self.k_off[i]

    def changes_at(self, k: int) -> bool:
        return k in self.change_ticks

    def note(self, k: int) -> None:
        """Record that tick k ran (for the activation/end times of the summary)."""
        self.last_tick = k

    # -- /tow/faults (due: ClosedLoop.fault_statuses)
    def status_sets(self) -> tuple:
        """Every distinct status set the run can publish (one per span between changes), built
        now: the owner of /tow/faults calls it at setup, so that no tick of the loop builds one."""
        sets = {id(s): s for s in (self.statuses(k) for k in sorted({0} | self.change_ticks))}
        return tuple(sets.values())

    def statuses(self, k: int) -> tuple:
        """One DiagnosticStatus per fault (tow_msgs_py.fastcdr.diagnostic_array_cdr dicts):
        WARN while active, OK before ('scheduled') and after ('ended').  Built once per distinct
        set of phases and the same object returned for it, read-only (a tuple of read-only
        mappings: a caller cannot change what later calls return); Recorder.faults reuses its
        encoding for the same object."""
        phases = tuple(0 if k < on else (1 if k < off else 2) for on, off in zip(self.k_on, self.k_off))
        out = self._status_lists.get(phases)
        if out is None:
            ro = MappingProxyType
            out = self._status_lists[phases] = tuple(
                ro({"name": f.id, "level": _PHASES[ph][0], "message": _PHASES[ph][1],
                    "hardware_id": f.target, "values": ro(dict(self._desc[i]))})
                for i, (f, ph) in enumerate(zip(self.faults, phases)))
        return out

    def summary(self) -> tuple[list[dict], list[str]]:
        """(summary.json 'faults' list, warnings): each fault with its activation and end times
        (simulation s, tick resolution); a fault that never became active is a warning."""
        rows, warns = [], []
        last = -1 if self.last_tick is None else self.last_tick
        for i, f in enumerate(self.faults):
            on, off = self.k_on[i], self.k_off[i]
            ran = on <= last and on < off
            a = on if ran else None
            b = min(off - 1, last) if ran else None
            row = {"id": f.id, "target": f.target, "kind": f.kind, "start_s": f.start_s, "end_s": f.end_s,
                   "parameters": {p: getattr(f, p) for p in PARAMS if getattr(f, p) is not None},
                   "activated_s": None if a is None else a / self.rate,
                   "ended_s": None if (b is None or off == self.OPEN or b + 1 < off) else off / self.rate,
                   "active_ticks": 0 if a is None else b - a + 1}
            rows.append(row)
            if a is None:
                warns.append(f"fault {f.id!r} ({f.target} {f.kind}) never became active "
                             f"(window [{f.start_s}, {f.end_s}) s)")
        return rows, warns


def describe(f) -> dict:
    d = {"target": f.target, "kind": f.kind, "start_s": f.start_s,
         "end_s": "open" if f.end_s is None else f.end_s}
    for p in PARAMS:
        v = getattr(f, p)
        if v is not None:
            d[p] = v
    return d


def fault_rng(seed: int, fault_id: str) -> np.random.Generator:
    """The random numbers of one fault: from the run's seed and the fault's id (not its place in
    the list), independent of the sensors' own noise streams."""
    return np.random.default_rng(np.random.SeedSequence(entropy=int(seed),
                                                        spawn_key=(0xFA17, zlib.crc32(fault_id.encode()))))


# ----------------------------------------------------------------------------- sensors
_NAN = float("nan")


CHANNELS = ("rate_gyro", "accelerometer", "vertical_gyro", "tension", "cable_angle")
_TENSION = CHANNELS.index("tension")


#: the sensor topic key of each channel of CHANNELS (a dropout removes the topic's channels)
_TOPIC_OF_CHANNEL = tuple(next(t for _c, _a, t in SENSOR_TARGETS.values() if _c == ch) for ch in CHANNELS)


def _measurements_class():
    from tow_runtime.types import Measurements
    return Measurements


class SensorFaults:
    """Sensor faults on the outputs of the sensor pipeline (``Sensors.sample``), tick by tick.

    ``apply(k, vals)`` with ``vals`` the list of the five channel outputs in :data:`CHANNELS`
    order (rate_gyro (p, q, r), accelerometer (fx, fy, fz), vertical_gyro (phi, theta), tension
    (Fx, Fy, Fz, |F|), cable_angle (phi_t, theta_t)) replaces the faulted tuples in place and
    returns the sensor topic keys without a sample this tick (dropout); ``fn(k, w, f, v, T, an,
    S, H)`` (what ``Sensors.sample`` calls) returns the five tuples.  Faults of one channel act
    in the order of the list.

    Cost (issue 12: 10 active faults < 5 % of a Case 1 tick): at the ticks where the active set
    changes, the active faults are compiled into one Python function (:meth:`_compile`: straight
    -line float arithmetic on the channels' values, the parameters bound as constants; no loop,
    dict, closure call or list per fault and tick), cached per active set.  The arithmetic is the
    one of the per-fault definitions below, operation by operation, so the outputs are the same
    bits (tests/test_faults_compiled.py against the per-fault reference).  The mutable state
    (noise generator and block, stuck value, delay histories) lives in ``self.state`` /
    ``self.hist`` and is passed in, so a deepcopy of this object copies it (the nodes warm up
    on copies)."""

    def __init__(self, faults, rate_hz: float, seed: int):
        self.sched = FaultSchedule(faults, rate_hz)
        self.rate = float(rate_hz)
        self.items = []          # (index, fault, channel, axis indices, topic key, state slot)
        self.state = []          # per-item mutable state: noise [rng, block, position], stuck []
        hist_len: dict[int, int] = {}
        for i, f in enumerate(self.sched.faults):
            if f.target not in SENSOR_TARGETS:
                continue
            ch_name, axes, topic = SENSOR_TARGETS[f.target]
            ch = CHANNELS.index(ch_name)
            idx = tuple(range(len(axes))) if f.axis is None else (axes.index(f.axis),)
            # noise: [generator, iterator over the rows of the current block of draws]
            st = [fault_rng(seed, f.id), iter(())] if f.kind == "noise" else []
            self.items.append((i, f, ch, idx, topic, len(self.state)))
            self.state.append(st)
            if f.kind == "delay":
                hist_len[ch] = max(hist_len.get(ch, 0), int(f.ticks) + 1)
        from collections import deque
        #: the channels with delay faults and their last outputs (nominal, before the faults)
        self.hist_ch = tuple(sorted(hist_len))
        self.hist = [deque(maxlen=hist_len[ch]) for ch in self.hist_ch]
        self.fn = None           # the compiled stage of the active set (None: not built yet)
        self.missing = ()
        self._cache: dict = {}
        #: the ticks to (re)build the stage at: the first tick of a run and every change
        self.rebuild_ticks = self.sched.change_ticks | {0}
        # every stage the run will use is compiled here, at construction (setup), not at the
        # tick a fault starts: no ~0.3 ms compile inside a real-time tick, and the tick loop
        # only looks the stage up (build)
        for k in sorted(self.rebuild_ticks):
            self._stage_of(k)

    def __bool__(self):
        return bool(self.items)

    def build(self, k: int) -> None:
        """Compile the stage of the faults active at tick k (at the first tick and where the
        active set changes: ``sched.change_ticks``)."""
        self.fn, self.missing = self._stage_of(k)
        self.meas = self.fn.meas

    def _stage_of(self, k: int) -> tuple:
        """(compiled stage, dropped topic keys) of the faults active at tick k, cached per
        active set."""
        sched = self.sched
        act = tuple(j for j, it in enumerate(self.items) if sched.active(it[0], k))
        hit = self._cache.get(act)
        if hit is None:
            missing = []
            for j in act:
                it = self.items[j]
                if it[1].kind == "dropout" and it[4] not in missing:
                    missing.append(it[4])
            hit = self._cache[act] = (self._compile([self.items[j] for j in act]), tuple(missing))
        return hit

    def _compile(self, active):
        """One function (k, w, f, v, T, an, S, H) -> (w, f, v, T, an) for the active faults.

        Per kind, on the channel's values x_j (j in the fault's axes), in list order (x_j += c
        is the float operation the docs state):
          bias   x_j += value          drift  x_j += rate * (k / f_c - t_on)
                 (tension without an axis: along the measured force, x_j += off * x_j / |x|)
          scale  x_j *= factor         stuck  x_j = (the channel's values at the first active tick)_j
          noise  x_j += sigma * N(0, 1) (own generator, 256 samples per draw)
          delay  x_j = (the nominal output ``ticks`` periods earlier)_j     nan  x_j = NaN
        A faulted tension gets its magnitude from the faulted components."""
        ns = {"sqrt": math.sqrt, "NAN": _NAN}
        consts: list = []

        def c(v):                            # a parameter bound as a global of the function
            consts.append(v)
            name = f"c{len(consts) - 1}"
            ns[name] = v
            return name

        names = ("w", "f", "v", "T", "an")
        sizes = (3, 3, 2, 4, 2)
        body = [f"H[{h}].append({names[ch]})" for h, ch in enumerate(self.hist_ch)]
        uid = iter(range(1 << 30))           # unique names of the temporaries
        final: list = [None] * len(CHANNELS)  # per channel: the expressions of its faulted values
        for ch in range(len(CHANNELS)):
            mine = [it for it in active if it[2] == ch and it[1].kind != "dropout"]
            if not mine:
                continue
            # the arithmetic is folded into one expression per axis, evaluated when the
            # channel's tuple is built ((x + a) * b is the float operations x += a; x *= b in
            # that order: the same bits); values read more than once are materialised in
            # locals first, every temporary has its own name (no later statement reuses it)
            nm = names[ch]
            init = [f"{nm}[{j}]" for j in range(sizes[ch])]
            e = list(init)
            xs = [f"x{ch}_{j}" for j in range(sizes[ch])]

            def materialise():
                if e == init:
                    body.append(f"{', '.join(xs)} = {nm}")
                else:
                    body.extend(f"{xs[j]} = {e[j]}" for j in range(len(e)) if e[j] != xs[j])
                e[:] = xs
            for i, f, _ch, idx, _topic, slot in mine:
                kind = f.kind
                n = next(uid)
                if kind in ("bias", "drift"):
                    if kind == "bias":
                        off = c(f.value)
                    elif f.rate == 0.0:
                        off = c(0.0)
                    else:
                        t_on = self.sched.k_on[i] / self.rate
                        off = f"off{n}"
                        body.append(f"{off} = {c(f.rate)} * (k / {c(self.rate)} - {c(t_on)})")
                    if ch == _TENSION and f.axis is None:     # a load-cell offset along the force
                        materialise()
                        a, b_, d = xs[:3]
                        body += [f"mag = sqrt({a} * {a} + {b_} * {b_} + {d} * {d})",
                                 "if mag > 0:",
                                 *(f"    {x} += {off} * {x} / mag" for x in (a, b_, d))]
                    else:
                        for j in idx:
                            e[j] = f"({e[j]} + {off})"
                elif kind == "scale":
                    fac = c(f.factor)
                    for j in idx:
                        e[j] = f"({e[j]} * {fac})"
                elif kind == "stuck":
                    materialise()
                    body += [f"st = S[{slot}]",
                             "if not st:",
                             f"    st.append(({', '.join(xs)},))",
                             f"h{n} = st[0]"]
                    for j in idx:
                        e[j] = f"h{n}[{j}]"
                elif kind == "noise":
                    # the rows of a block of 256 draws, one per tick, then the next block
                    body += [f"st = S[{slot}]",
                             f"row{n} = next(st[1], None)",
                             f"if row{n} is None:",
                             f"    st[1] = it = iter((st[0].standard_normal((256, {len(idx)})) * {c(f.sigma)}).tolist())",
                             f"    row{n} = next(it)"]
                    for m, j in enumerate(idx):
                        e[j] = f"({e[j]} + row{n}[{m}])"
                elif kind == "delay":
                    h = self.hist_ch.index(ch)
                    if self.hist[h].maxlen == 1 + int(f.ticks):
                        # the channel's longest delay: its history holds exactly ticks + 1
                        # outputs, the oldest is the one ticks periods back (the first one
                        # until there is history)
                        body.append(f"old{n} = H[{h}][0]")
                    else:
                        body += [f"dq = H[{h}]",
                                 f"n = len(dq) - {1 + int(f.ticks)}",
                                 f"old{n} = dq[n if n > 0 else 0]"]    # the first one until there is history
                    for j in idx:
                        e[j] = f"old{n}[{j}]"
                elif kind == "nan":
                    for j in idx:
                        e[j] = "NAN"
                else:                                          # pragma: no cover - KINDS
                    raise AssertionError(kind)
            if ch == _TENSION:
                # the magnitude of the faulted components (x3: the sensor's, replaced here)
                body.extend(f"{xs[j]} = {e[j]}" for j in range(3) if e[j] != xs[j])
                body.append(f"{xs[3]} = sqrt({xs[0]} * {xs[0]} + {xs[1]} * {xs[1]} + {xs[2]} * {xs[2]})")
                e[:] = xs
            final[ch] = e
        # the two ends of the same body: the five tuples (apply, the tests) and the sensor
        # model's Measurements directly (Sensors.sample: no tuples built and taken apart again;
        # a dropped-out topic's values NaN, Measurements.missing the dropped topics)
        tup = [f"({', '.join(e)},)" if e is not None else names[ch] for ch, e in enumerate(final)]
        missing = tuple(dict.fromkeys(it[4] for it in active if it[1].kind == "dropout"))
        gone = {c for c in range(len(CHANNELS)) if _TOPIC_OF_CHANNEL[c] in missing}
        fe = [["NAN"] * sizes[ch] if ch in gone else
              (final[ch] if final[ch] is not None else [f"{names[ch]}[{j}]" for j in range(sizes[ch])])
              for ch in range(len(CHANNELS))]
        ns["MISSING"] = missing
        ns["Measurements"] = _measurements_class()
        ns["array"] = np.array
        w_, f_, v_, T_, an_ = fe
        meas = (f"return Measurements(t, {w_[0]}, {w_[1]}, {w_[2]}, {f_[0]}, {f_[1]}, {f_[2]}, "
                f"{v_[0]}, {v_[1]}, array(({T_[0]}, {T_[1]}, {T_[2]})), {T_[3]}, {an_[0]}, {an_[1]}, MISSING)")
        src = ("def _stage(k, w, f, v, T, an, S, H):\n" + "".join(f"    {ln}\n" for ln in body)
               + f"    return {', '.join(tup)}\n"
               + "def _meas(k, t, w, f, v, T, an, S, H):\n" + "".join(f"    {ln}\n" for ln in body)
               + f"    {meas}\n")
        exec(compile(src, "<tow_sim.core.faults sensor stage>", "exec"), ns)
        fn = ns["_stage"]
        fn.source = src                       # for debugging and the tests
        fn.meas = ns["_meas"]
        return fn

    def apply(self, k: int, vals: list) -> tuple:
        if self.fn is None or k in self.sched.change_ticks:
            self.build(k)
        vals[:] = self.fn(k, *vals, self.state, self.hist)
        return self.missing


# ----------------------------------------------------------------------------- plant
class PlantFaults:
    """Actuator and reel faults, applied by ``ClosedLoop`` at every tick on the plant core.

    * actuators: ``stuck`` without ``position_rad`` holds the surface where it is at the first
      active tick (the actuator's filter state is put at rest there, the command into the
      actuator model replaced by the one that keeps it there: exactly constant); with
      ``position_rad`` the command is replaced by that position: the surface runs there with the
      actuator model's dynamics and rate limit and stays (no jump of the deflection); ``hardover`` replaces
      the command by ``direction`` x the position limit (the surface runs there with the
      actuator model's dynamics and rate limit); ``bias`` adds ``value`` to the command;
      ``effectiveness`` multiplies the surface's control derivatives (aileron Cl_da; elevator
      CL_de, Cm_de; rudder CY_dr, Cn_dr) by ``factor`` (the surface moves as commanded, its
      aerodynamic effect is scaled).  The FC's command on the wire is unchanged; the actual
      deflections on /tow/target/surfaces show the fault.
    * reel: ``jam`` freezes the deployed length from the first active tick (the profile
      resumes afterwards where it stopped, i.e. shifted in time by the jam's duration);
      ``runaway`` pays out (or reels in, rate < 0) at ``rate_m_s`` from the length it had, up
      to the reel's length bound, and holds the length it reached when the window ends (the
      brake), the profile is not resumed.
    """

    _EFF = {0: ("V_CLDA",), 1: ("V_CLDE", "V_CMDE"), 2: ("V_CYDR", "V_CNDR")}

    def __init__(self, faults, rate_hz: float, plant):
        from . import dynamics as dyn
        self.sched = FaultSchedule(faults, rate_hz)
        self.rate = float(rate_hz)
        self.act = []     # [index, fault, surface, hold command]
        self.reel = []    # [index, fault]
        self.cable = []   # [index, fault]: cable break (Plant.break_cable at its first tick)
        for i, f in enumerate(self.sched.faults):
            if f.target in ACTUATOR_TARGETS:
                self.act.append([i, f, ACTUATOR_TARGETS[f.target], None])
            elif f.target == "reel":
                self.reel.append([i, f])
            elif f.target == "cable":
                self.cable.append([i, f])
        self.vehp0 = plant.vehp.copy()
        self.lim = float(plant.actp[dyn.A_MAX])
        # the position limit of each surface (the aileron has its own: actuator.limits_rad)
        self.lims = (float(plant.actp[dyn.A_MAXA]), self.lim, self.lim)
        self.has_cmd = any(f.kind in ("stuck", "hardover", "bias") for _i, f, _s, _h in self.act)
        self._cmd_act = False         # the compiled command stage of the active set (False: none)
        self._cmd_fns: dict = {}
        #: the ticks [lo, hi) between two changes that _cmd_act was selected for
        self._cmd_lo, self._cmd_hi = 0, -1
        self._changes = sorted(self.sched.change_ticks)
        # the command stages of every span between changes, compiled at construction (setup)
        # like the sensor stages (SensorFaults), not at the tick a fault starts
        if self.has_cmd:
            for k in [0, *self._changes]:
                self._select_command(k)
            self._cmd_lo, self._cmd_hi, self._cmd_act = 0, -1, False

    def __bool__(self):
        return bool(self.act or self.reel or self.cable)

    def apply(self, k: int, plant) -> None:
        """State and parameter changes at tick k (before the plant's outputs of t_k)."""
        sched = self.sched
        if k not in sched.change_ticks:
            return
        from . import dynamics as dyn
        eff = [1.0, 1.0, 1.0]
        for it in self.act:
            i, f, s, _ = it
            if f.kind == "effectiveness" and sched.active(i, k):
                eff[s] *= f.factor
            if f.kind == "stuck" and k == sched.k_on[i]:
                ap = plant.actp
                ia = 6 * plant.n + 7
                if f.position_rad is None:
                    # held where it is: the filter state at rest at the current position
                    d = plant.y[ia + s] + ap[dyn.A_EPS] * plant.cmd[s]
                    lim = self.lims[s]
                    pos = max(-lim, min(lim, float(d)))
                    c = pos / (ap[dyn.A_K] + ap[dyn.A_EPS])
                    plant.y[ia + s] = ap[dyn.A_K] * c        # at rest: K c - x = 0 exactly
                    plant.y[ia + 3 + s] = 0.0
                else:
                    # driven to position_rad by the actuator's own dynamics, and held there
                    c = float(f.position_rad) / (ap[dyn.A_K] + ap[dyn.A_EPS])
                it[3] = c
        vp = plant.vehp
        for s, names in self._EFF.items():
            for nm in names:
                j = getattr(dyn, nm)
                vp[j] = self.vehp0[j] * eff[s]
        for i, f in self.reel:
            t = k / self.rate
            if k == sched.k_on[i]:
                L = float(plant.reel(plant.t)[0])
                if f.kind == "jam":
                    self._jam_params = plant.reel.params.copy()
                    plant.reel.params[:] = [0.0, L, 0.0, 0.0, 0.0, 0.0, 0.0]
                else:
                    cfg = plant.cfg.reel
                    R = float(f.rate_m_s)
                    bound = cfg.max_length_m if R > 0 else cfg.min_length_m
                    dur = max(0.0, (bound - L) / R)
                    plant.reel.params[:] = [1.0, L, t, R, 0.0, 0.0, dur]
            elif k == sched.k_off[i]:
                if f.kind == "jam":
                    p = self._jam_params.copy()
                    p[2] += (sched.k_off[i] - sched.k_on[i]) / self.rate
                    plant.reel.params[:] = p
                else:
                    L = float(plant.reel(plant.t)[0])
                    plant.reel.params[:] = [0.0, L, 0.0, 0.0, 0.0, 0.0, 0.0]
        for i, f in self.cable:
            if k == sched.k_on[i]:
                plant.break_cable()          # permanent (no end_s)

    def command(self, k: int, cmd):
        """The command into the actuator model at tick k (the FC's command, faulted):
        in list order, ``bias`` c_s = clip(c_s + value, -lim_s, lim_s), ``hardover`` c_s =
        direction lim_s, ``stuck`` c_s = the holding command.  Compiled per active set like
        the sensor stage (one straight-line function on Python floats: the values of the same
        operations on a float64 array, np.clip's for a NaN too; tests/test_faults_compiled.py),
        selected for the span of ticks between two changes that holds k (a function of k, in
        any order of calls).  Returns ``cmd`` itself when no command fault is active, else a
        tuple of 3 floats (``Plant.set_command`` takes it without building an array twice)."""
        if not self._cmd_lo <= k < self._cmd_hi:
            if not self.has_cmd:
                return cmd
            self._select_command(k)
        fn = self._cmd_act
        return fn(cmd, self.act) if fn else cmd

    def _select_command(self, k: int) -> None:
        import bisect
        ch = self._changes
        i = bisect.bisect_right(ch, k)
        self._cmd_lo = ch[i - 1] if i > 0 else 0
        self._cmd_hi = ch[i] if i < len(ch) else FaultSchedule.OPEN
        sched = self.sched
        act = tuple(j for j, it in enumerate(self.act)
                    if it[1].kind != "effectiveness" and sched.active(it[0], k))
        fn = self._cmd_fns.get(act)
        if fn is None:
            fn = self._cmd_fns[act] = self._compile_command(act) if act else False
        self._cmd_act = fn

    def _compile_command(self, act):
        ns = {"asarray": np.asarray, "ndarray": np.ndarray, "f64": np.float64}
        body = ["if cmd.__class__ is ndarray and cmd.dtype == f64:",
                "    c0, c1, c2 = cmd.tolist()",
                "else:",
                "    c0, c1, c2 = asarray(cmd, float).tolist()"]
        for j in act:
            _i, f, s, _hold = self.act[j]
            lim = self.lims[s]
            if f.kind == "bias":
                # clip as np.clip does (a NaN stays NaN: the plant refuses it as without a fault)
                ns[f"hi{j}"], ns[f"lo{j}"], ns[f"v{j}"] = lim, -lim, f.value
                body += [f"c{s} = c{s} + v{j}",
                         f"c{s} = lo{j} if c{s} < lo{j} else (hi{j} if c{s} > hi{j} else c{s})"]
            elif f.kind == "hardover":
                ns[f"h{j}"] = float(f.direction * lim)
                body.append(f"c{s} = h{j}")
            else:                                    # stuck: the holding command (set by apply)
                body.append(f"c{s} = float(A[{j}][3])")
        body.append("return (c0, c1, c2)")
        src = "def _command(cmd, A):\n" + "".join(f"    {ln}\n" for ln in body)
        exec(compile(src, "<tow_sim.core.faults command stage>", "exec"), ns)
        return ns["_command"]
