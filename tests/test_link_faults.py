"""Link faults (``link./<topic>``: drop, delay, duplicate; tow_msgs_py.linkfaults, applied by the
publishing node's Runtime.publish; docs/faults.md).  The pure filter in-process; the network
tests are 1 s lockstep runs of Case 1."""
import json

import numpy as np
import pytest

from tow_msgs_py import topics as TP
from tow_msgs_py.linkfaults import LinkFaults


def _run_filter(windows, n=100, topic="/t"):
    lf = LinkFaults(windows, 100.0)
    out = []                         # (tick sent, message)
    for k in range(n):
        for tp, m in lf.due(k):
            out.append((k, m))
        for m in lf.outgoing(topic, k, k):
            out.append((k, m))
    return out, lf.finish()


def test_filter_drop_delay_duplicate():
    # drop: exactly the messages whose draw from the seeded generator is < p, inside the window
    w = {"id": "d", "topic": "/t", "kind": "drop", "k_on": 10, "k_off": 90, "probability": 0.3, "seed": 1234}
    out, counts = _run_filter([w])
    draws = np.random.default_rng(1234).random(80)
    want = [k for k in range(100) if not (10 <= k < 90 and draws[k - 10] < 0.3)]
    assert [m for _k, m in out] == want
    assert counts["d"]["dropped"] == int(np.sum(draws < 0.3)) == 100 - len(want) > 0
    assert _run_filter([w])[0] == out                                  # same seed, same drops
    assert _run_filter([{**w, "seed": 99}])[0] != out                  # another seed, others
    # delay: the message of tick k in the window goes out at tick k + 3, in order, before k+3's own
    out, counts = _run_filter([{"id": "l", "topic": "/t", "kind": "delay", "k_on": 20, "k_off": 30, "ticks": 3}])
    sent = dict((m, k) for k, m in out)
    assert all(sent[m] == m + 3 for m in range(20, 30)) and all(sent[m] == m for m in range(20)) \
        and all(sent[m] == m for m in range(30, 100))
    held = [m for _k, m in out if 20 <= m < 30]
    assert held == sorted(held) and counts["l"]["delayed"] == 10       # in order among themselves
    # held at the end of the run: lost, counted
    out, counts = _run_filter([{"id": "l", "topic": "/t", "kind": "delay", "k_on": 95, "k_off": 101, "ticks": 10}])
    assert len(out) == 95 and counts["l"]["lost_at_end"] == 5
    # duplicate: twice, back to back; another topic untouched
    out, counts = _run_filter([{"id": "u", "topic": "/t", "kind": "duplicate", "k_on": 5, "k_off": 7}])
    assert [m for _k, m in out][:9] == [0, 1, 2, 3, 4, 5, 5, 6, 6] and counts["u"]["duplicated"] == 2
    assert _run_filter([{"id": "u", "topic": "/x", "kind": "duplicate", "k_on": 5, "k_off": 7}])[0] == \
        [(k, k) for k in range(100)]
