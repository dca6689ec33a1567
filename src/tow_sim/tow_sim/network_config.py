"""The optional ``network:`` section of a scenario: options of the ROS 2 SIL node network.

These are run options, not physics, so every field has a default (see docs/network.md).
``load_scenario`` builds this dataclass when the section is present; the launcher uses
``NetworkConfig()`` (all defaults) when it is absent.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Optional

from tow_runtime.config import spec


@dataclass(frozen=True, kw_only=True)
class NetworkConfig:
    lockstep_timeout_s: float = spec(
        2.0, gt=0.0, le=600.0,
        doc="lockstep: wall time the plant waits for the surface command (and the tug trajectory) "
            "stamped with the current tick before it applies the failsafe (s); real time: a "
            "flight computer from which nothing came for this long is silent (the run fails)")
    failsafe: Literal["hold", "neutral"] = spec(
        "hold", doc="command applied when the surface command of a tick is missing or rejected: "
                    "hold the last valid command, or neutral (all deflections 0)")
    on_timeout: Literal["continue", "stop"] = spec(
        "continue", doc="after a lockstep timeout: continue with the failsafe command, or stop the "
                        "run (summary ok=false)")
    startup_timeout_s: float = spec(
        60.0, gt=0.0, le=3600.0,
        doc="wall time the launcher waits for every node (and an external flight computer) to be "
            "up and matched before the plant starts (s)")
    hang_timeout_s: Optional[float] = spec(
        None, gt=0.0, le=7200.0,
        doc="wall time without a progress line of the plant (it sends one every 0.5 s of its loop) "
            "after which the launcher takes the plant as hung (stopped by SIGSTOP, deadlocked, "
            "stuck in a call), fails the run (failed_node plant) and ends the nodes (s).  Default "
            "(null): max(startup_timeout_s, lockstep_timeout_s) + end_timeout_s + 10, longer "
            "than the longest wait a working plant makes in one tick (its first command, a "
            "command timeout, the recorder's back-pressure)")
    end_timeout_s: float = spec(
        20.0, gt=0.0, le=600.0,
        doc="wall time the launcher waits at the end for the nodes to finish and the recorder to "
            "hold every published message (s)")
    status_rate_hz: float = spec(
        10.0, gt=0.0, le=2000.0, doc="/tow/autopilot/status rate (sim time; at most the control rate)")
    diagnostics_rate_hz: float = spec(
        1.0, gt=0.0, le=100.0, doc="periodic /diagnostics rate of every node (sim time); events "
                                   "(failsafe, rejected commands) are reported at once")
    scene_rate_hz: float = spec(
        10.0, gt=0.0, le=2000.0, doc="/tow/scene (visualization MarkerArray) rate (sim time)")
    recorder_lag_ticks: int = spec(
        25, ge=1, le=90,
        doc="lockstep: the plant does not run more than this many ticks ahead of the recorder's "
            "progress reports (the writers keep 100 samples, the recorder's shared-memory port "
            "queues 512 messages, ~15 per tick: a lag beyond that would lose messages)")
    composition: Literal["processes", "bench"] = spec(
        "bench",
        doc="bench (default): the tug, plant, sensors and recorder as separate rclpy nodes (same "
            "names, topics, QoS, DDS) in ONE process with one executor (ROS 2 composition; "
            "tow_bench_node), the autopilot or an external flight computer in its own process "
            "(~40 % less CPU per tick, bench/bench_network.py); processes: every node its own "
            "process")
    executor: Literal["waitset", "events", "single_threaded"] = spec(
        "waitset",
        doc="how the nodes serve their subscriptions: waitset (default: one rcl wait set, every "
            "message available taken after each wake-up), rclpy's experimental EventsExecutor "
            "(one wake-up and dispatch per message) or SingleThreadedExecutor")
    use_sim_time: bool = spec(
        True, doc="the nodes' ROS clocks follow /clock (ROS 2 use_sim_time), so their ROS time is "
                  "the simulation time.  The lockstep protocol itself uses message stamps only; "
                  "false saves one /clock reader and one wake-up per node per tick (~0.4 ms CPU "
                  "per tick over the five nodes, bench/bench_network.py) at the price of node "
                  "clocks on wall time")
    realtime_speed: float = spec(
        1.0, gt=0.0, le=100.0, doc="realtime mode: simulated seconds per wall second")
    realtime_memlock: bool = spec(
        True,
        doc="realtime mode: the plant, tug, sensors and autopilot processes lock their memory at "
            "go (mlockall MCL_CURRENT|MCL_FUTURE: no page faults in a period; 1.1-1.3 GB locked "
            "per process, bench/bench_realtime.py; with composition bench the recorder shares "
            "the locked process).  Missed deadlines, realtime Case 1, 7 runs of 2000 ticks each on the "
            "shared 2-core machine: 4.3 per run unlocked, 1.7 locked (docs/network.md).  Without "
            "CAP_IPC_LOCK and a large enough RLIMIT_MEMLOCK a node prints a note and runs unlocked "
            "(summary.json: scheduling.ROLE.locked_kib)")
    realtime_priority: int = spec(
        10, ge=0, le=99,
        doc="realtime mode: SCHED_FIFO priority of the plant, tug, sensors and autopilot node "
            "processes (every thread: set before exec); 0 = no change.  Without the privilege "
            "(CAP_SYS_NICE / RLIMIT_RTPRIO) the launcher falls back to nice -10, then to no "
            "change, and says so (summary.json: scheduling)")
