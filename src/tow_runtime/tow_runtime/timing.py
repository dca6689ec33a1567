"""Timing helpers of the node network (pure): the tick of a stamp and the rate dividers, the same
rules as the headless runner."""
from __future__ import annotations

import json
import os
import time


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




class TickTrace:
    """Per-tick event times of one node (TOW_SIL_TRACE=1; bench/bench_network.py --trace): for
    each event name, [tick, CLOCK_MONOTONIC ns] pairs (one clock for every process of the
    machine, so the nodes' events line up into the tick's timeline).  ``mark(event, k)``
    costs one clock read; a node without tracing has ``trace = None``."""

    def __init__(self):
        self.events: dict = {}

    def mark(self, event: str, k: int) -> None:
        self.events.setdefault(event, []).append((k, time.monotonic_ns()))

    def write(self, path: str) -> None:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w", encoding="utf-8") as fh:
            json.dump(self.events, fh)

    @staticmethod
    def from_env():
        return TickTrace() if os.environ.get("TOW_SIL_TRACE") == "1" else None
