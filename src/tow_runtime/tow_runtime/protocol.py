"""The launcher's stdio protocol, written once: every control line a node prints and every command
the launcher sends, as typed messages (pure: no ROS, no I/O).

Node -> launcher: one line ``@towsil {"event": NAME, "node": NODE, ...fields}`` on the node's
stdout per :class:`Event` (the other lines of stdout/stderr are its log).  ``node`` is the ROS
node name (``tow_plant`` ...): with ``network.composition: bench`` several nodes share one
process and one stdout, and the launcher tells their lines apart by it.

Launcher -> node (stdin, one per line): ``go`` (start), ``stop`` (end the run now), ``exit``
(leave after ``done``: the recorder has everything), ``expect {json}`` (recorder: the message
counts to wait for).  Closing stdin means stop + exit (the launcher is gone).

The launcher (tow_sim.launch) parses with :func:`parse_line`, the nodes write with
:func:`format_line` (tow_runtime.process.emit); tests/test_runtime_protocol.py round-trips every
event.
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any, ClassVar, Optional

import numpy as np

#: the prefix of a control line on a node's stdout
CTRL_PREFIX = "@towsil "

#: role (the launcher's name for a node) -> ROS node name
NAMES = {"plant": "tow_plant", "tug": "tow_tug", "sensors": "tow_sensors",
         "autopilot": "tow_autopilot", "recorder": "tow_recorder"}
#: ROS node name -> role
ROLE_OF = {v: k for k, v in NAMES.items()}

# commands (launcher -> node)
GO, STOP, EXIT, EXPECT = "go", "stop", "exit", "expect"


# --------------------------------------------------------------------------- events
@dataclass
class Event:
    """Base of the node -> launcher messages: ``node`` = the ROS node name of the sender."""
    NAME: ClassVar[str] = ""
    node: Optional[str] = None


@dataclass
class Ready(Event):
    """Every publisher and subscription has the matches the launcher asked for (``expect_json``)."""
    NAME: ClassVar[str] = "ready"


@dataclass
class Started(Event):
    """The plant starts tick 0 (after ``go``)."""
    NAME: ClassVar[str] = "started"


@dataclass
class Progress(Event):
    """The plant's simulated time ``t`` (s) after ``wall`` seconds of its loop."""
    NAME: ClassVar[str] = "progress"
    t: float = 0.0
    wall: float = 0.0


@dataclass
class Error(Event):
    """A one-line error (bad parameters, configuration, an exception); the node exits."""
    NAME: ClassVar[str] = "error"
    message: str = ""
    #: start-up: the topics still without their matches ({"sub /topic": "0/1", ...}) when the
    #: node gave up (exit code 3); the launcher names the missing peer from it
    unmatched: Optional[dict] = None


@dataclass
class FaultKill(Event):
    """The scheduled ``node.<name>`` kill fault acts now: the node dies by SIGKILL next."""
    NAME: ClassVar[str] = "fault_kill"
    fault: str = ""
    tick: int = 0
    t_s: float = 0.0
    sent: dict = field(default_factory=dict)


@dataclass
class FcLost(Event):
    """The plant lost the flight computer's surface-command writer."""
    NAME: ClassVar[str] = "fc_lost"
    t: float = 0.0
    tick: int = 0
    message: str = ""


@dataclass
class FcSilent(Event):
    """A matched flight computer that does not answer, and no scheduled fault explains it: the
    plant's first such lockstep timeout, or in real time the first tick after
    network.lockstep_timeout_s without anything from it.  The run fails."""
    NAME: ClassVar[str] = "fc_silent"
    t: float = 0.0
    tick: int = 0
    message: str = ""


@dataclass
class Done(Event):
    """The node's run is over; its results (then it waits for ``exit``).

    Every node: ``sent`` (publications per topic), ``cpu_s`` / ``cpu_run_s`` (process CPU time,
    in total / since ``go``), ``node_cpu_s`` (the node's own share of its process's main thread
    since ``go``; tow_runtime.node.Host.node_cpu), ``threads_cpu_s`` (the process's other threads
    since ``go``: DDS), ``ros_time_s`` (its ROS clock), ``signal`` (the first SIGINT /
    SIGTERM it got, if one stopped it), ``link_faults`` (what its link faults did), ``profile``
    (TOW_SIL_NODE_PROFILE=1), ``acked`` (alone: its readers acknowledged), ``interrupted``,
    ``error``.  The rest is one node's: the plant's ``summary`` (tow_runtime.summary.PlantSummary
    as a dict: physics, commands, flight_computer_lost, tug_trajectory, timing), the event-driven
    nodes' tick counts, the recorder's ``received`` / ``complete`` / ``missing`` / ``bag`` /
    ``last_clock_ns`` / ``messages``."""
    NAME: ClassVar[str] = "done"
    sent: dict = field(default_factory=dict)
    cpu_s: Optional[float] = None
    cpu_run_s: Optional[float] = None
    node_cpu_s: Optional[float] = None
    threads_cpu_s: Optional[float] = None
    ros_time_s: Optional[float] = None
    signal: Optional[int] = None
    link_faults: Optional[dict] = None
    profile: Optional[dict] = None
    acked: Optional[bool] = None
    interrupted: Optional[bool] = None
    error: Optional[str] = None
    # the plant
    physics: Optional[dict] = None
    commands: Optional[dict] = None
    flight_computer_lost: Optional[dict] = None
    tug_trajectory: Optional[dict] = None
    timing: Optional[dict] = None
    # tug, sensors, autopilot
    ticks: Optional[int] = None
    skipped_ticks: Optional[int] = None
    dropped_ticks: Optional[int] = None
    operator_commands: Optional[int] = None
    rejected_operator_commands: Optional[int] = None
    # the recorder
    received: Optional[dict] = None
    complete: Optional[bool] = None
    missing: Optional[dict] = None
    bag: Optional[str] = None
    last_clock_ns: Optional[int] = None
    messages: Optional[int] = None

    @property
    def sim_time_s(self) -> Optional[float]:
        return (self.physics or {}).get("sim_time_s")


EVENTS: dict[str, type] = {c.NAME: c for c in (Ready, Started, Progress, Error, FaultKill, FcLost, FcSilent, Done)}


class ProtocolError(ValueError):
    pass


def _jsonable(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return str(o)


def format_line(ev: Event) -> str:
    """The control line of ``ev`` (no newline).  Fields left at None are not written."""
    d: dict[str, Any] = {"event": ev.NAME}
    for f in dataclasses.fields(ev):
        v = getattr(ev, f.name)
        if v is not None:
            d[f.name] = v
    return CTRL_PREFIX + json.dumps(d, default=_jsonable)


def event(name: str, **fields) -> Event:
    """The event ``name`` with ``fields`` (unknown names: ProtocolError)."""
    cls = EVENTS.get(name)
    if cls is None:
        raise ProtocolError(f"unknown event {name!r} (known: {', '.join(EVENTS)})")
    known = {f.name for f in dataclasses.fields(cls)}
    bad = sorted(set(fields) - known)
    if bad:
        raise ProtocolError(f"event {name!r}: unknown field(s) {', '.join(bad)}")
    return cls(**fields)


def parse_line(line: str) -> Optional[Event]:
    """The event of a control line; None for any other line (log output).  A line with the prefix
    that is not a valid event raises ProtocolError."""
    if not line.startswith(CTRL_PREFIX):
        return None
    try:
        d = json.loads(line[len(CTRL_PREFIX):])
    except ValueError as exc:
        raise ProtocolError(f"control line not JSON: {exc}") from None
    if not isinstance(d, dict) or "event" not in d:
        raise ProtocolError("control line without 'event'")
    name = d.pop("event")
    return event(name, **d)


# --------------------------------------------------------------------------- commands
@dataclass
class Command:
    """A launcher -> node line: ``go``, ``stop``, ``exit`` or ``expect`` with its counts.
    ``stop`` may name nodes (``stop tow_tug tow_sensors``): only those of a composed process
    stop; without names every node of the process does."""
    kind: str
    expect: Optional[dict] = None
    nodes: Optional[list] = None

    def line(self) -> str:
        if self.kind == EXPECT:
            return f"{EXPECT} " + json.dumps(self.expect or {})
        if self.kind == STOP and self.nodes:
            return " ".join([STOP, *self.nodes])
        return self.kind


def parse_command(line: str) -> Optional[Command]:
    """The command of one stdin line; None for an empty or unknown line."""
    line = line.strip()
    if line in (GO, STOP, EXIT):
        return Command(line)
    if line.startswith(EXPECT + " "):
        return Command(EXPECT, json.loads(line[len(EXPECT) + 1:]))
    if line.startswith(STOP + " "):
        return Command(STOP, nodes=line.split()[1:])
    return None


def stop_line(nodes=None) -> str:
    return Command(STOP, nodes=list(nodes) if nodes else None).line()


def expect_line(counts: dict) -> str:
    return Command(EXPECT, counts).line()
