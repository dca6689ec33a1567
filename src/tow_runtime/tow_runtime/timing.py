"""Timing helpers of the node network (pure): the tick of a stamp and the rate dividers, the same
rules as the headless runner."""
from __future__ import annotations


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


