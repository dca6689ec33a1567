"""Link faults of a SIL run (``link./<topic>``: drop, delay, duplicate): applied by the publishing
node to what it sends on the topic (no rclpy here; docs/faults.md).

The launcher gives every node the windows in control ticks (parameter ``link_faults_json``,
built by ``tow_sim.launch.link_fault_windows`` from the scenario's schedule); the node's
``Runtime.publish`` passes each message of a faulted topic through :meth:`LinkFaults.outgoing`,
with the tick of the stamp it is publishing (``Runtime.sim_ns``):

* ``drop``: each message of the topic published at a tick inside the window is lost with
  ``probability``: one uniform draw per message from the fault's own generator (seeded by the
  launcher from the run's seed and the fault's id, ``tow_sim.core.faults.fault_rng``), so the
  same seed drops the same messages;
* ``delay``: a message published at tick k inside the window is held and sent with the node's
  first publication at a tick >= k + ticks (every node publishes at every tick), before that
  publication; messages keep their order and their stamps.  Messages still held when the run
  ends are lost (counted);
* ``duplicate``: each message inside the window is sent twice, back to back.

Several faults on one topic act in the order of the schedule.  Counts per fault id
(``counts``) go into the node's ``done`` line and summary.json's ``faults`` rows.
"""
from __future__ import annotations

import json

import numpy as np

KINDS = ("drop", "delay", "duplicate")


def tick_of(t_ns: int, rate_hz: float) -> int:
    return int(round(t_ns * rate_hz / 1e9))


class LinkFaults:
    """``windows``: [{id, topic, kind, k_on, k_off, probability?, ticks?, seed?}, ...]."""

    def __init__(self, windows, rate_hz: float):
        self.rate = float(rate_hz)
        self.windows = [dict(w) for w in windows]
        for w in self.windows:
            if w.get("kind") not in KINDS:
                raise ValueError(f"link fault {w.get('id')!r}: kind must be one of {KINDS} ({w.get('kind')!r})")
            if w["kind"] == "drop":
                p = float(w["probability"])
                if not 0.0 <= p <= 1.0:
                    raise ValueError(f"link fault {w['id']!r}: probability in [0, 1] ({p})")
                w["rng"] = np.random.default_rng(int(w["seed"]))
            if w["kind"] == "delay" and int(w["ticks"]) < 1:
                raise ValueError(f"link fault {w['id']!r}: ticks >= 1 ({w['ticks']})")
        self.topics = frozenset(w["topic"] for w in self.windows)
        self.counts = {w["id"]: {"seen": 0, "dropped": 0, "delayed": 0, "duplicated": 0, "lost_at_end": 0}
                       for w in self.windows}
        #: held messages of delay faults: [(due tick, topic, message)], in publication order
        self.held: list = []

    @classmethod
    def from_json(cls, text: str):
        """The node parameter ``{"rate_hz": f_c, "faults": [window, ...]}``; None when there is no
        link fault."""
        d = json.loads(text or "{}") or {}
        windows = d.get("faults") or []
        return cls(windows, float(d["rate_hz"])) if windows else None

    def tick(self, t_ns: int) -> int:
        return tick_of(t_ns, self.rate)

    def due(self, k: int) -> list:
        """The held (topic, message) pairs due at tick k (removed from the hold)."""
        if not self.held or self.held[0][0] > k:
            return []
        out = [(tp, m) for d, tp, m in self.held if d <= k]
        self.held = [h for h in self.held if h[0] > k]
        return out

    def outgoing(self, topic: str, k: int, msg) -> list:
        """The messages to send now for ``msg`` published on ``topic`` at tick ``k``."""
        msgs = [msg]
        for w in self.windows:
            if w["topic"] != topic or not w["k_on"] <= k < w["k_off"]:
                continue
            c = self.counts[w["id"]]
            c["seen"] += len(msgs)
            kind = w["kind"]
            if kind == "drop":
                keep = [m for m in msgs if not w["rng"].random() < w["probability"]]
                c["dropped"] += len(msgs) - len(keep)
                msgs = keep
            elif kind == "duplicate":
                c["duplicated"] += len(msgs)
                msgs = [m for m in msgs for _ in (0, 1)]
            else:
                c["delayed"] += len(msgs)
                due = k + int(w["ticks"])
                self.held.extend((due, topic, m) for m in msgs)
                self.held.sort(key=lambda h: h[0])       # stable: keeps the publication order
                msgs = []
            if not msgs:
                break
        return msgs

    def finish(self) -> dict:
        """At the end of the run: count what is still held as lost; the counts per fault id."""
        ids = {}
        for _d, tp, _m in self.held:
            for w in self.windows:
                if w["kind"] == "delay" and w["topic"] == tp:
                    ids[w["id"]] = ids.get(w["id"], 0) + 1
                    break
        for i, n in ids.items():
            self.counts[i]["lost_at_end"] += n
        self.held = []
        return self.counts
