"""Fast recorder of the contract topics: core dataclasses -> CDR bytes -> BagWriter.

``Recorder(bag_writer)`` has one method per group of :mod:`tow_sim.wire` (same inputs, same
messages, same topic order): the bytes come from :mod:`tow_msgs_py.fastcdr` (decode to exactly the
values of the rclpy messages wire.py builds) and go to ``BagWriter.write_raw_many`` (channels are
registered on first use like ``BagWriter.write`` registers contract topics).  No rclpy.

    rec = Recorder(writer)
    rec.truth(out, t_ns, clock=..., state=..., cable=...)   # = headless record_truth
    rec.sensors(meas, t_ns); rec.surface_cmd(cmd, t_ns); rec.status(status, t_ns)
    rec.counts                                              # {topic: messages written}

``rec.tick(out, meas, cmd, t_ns, clock=..., state=..., cable=...)`` writes the same messages as
``truth(...)``, ``sensors(meas)`` and ``surface_cmd(cmd)`` in that order, but through the compiled
encoder :mod:`tow_msgs_py.fastcdr_block` (same bytes), which needs the flat buffer of
``Plant.outputs`` (``out.flat``; without it the per-message path is used).  Ticks are buffered and
appended to the bag every ``BLOCK_TICKS`` ticks, before any per-message write (so the file keeps
the order of the calls) and on ``flush()``/``close()``: call ``flush()`` before closing the
BagWriter (``close()`` does both).
"""
from __future__ import annotations

import struct

import numpy as np

from tow_msgs_py import fastcdr as X
from tow_msgs_py import fastcdr_block as B
from tow_msgs_py import topics as TP

from . import wire as W
from .core import dynamics as dyn
from .core.faults import SENSOR_TOPIC_KEYS

__all__ = ["Recorder", "slot_flags", "flat_imap"]

#: Measurements.missing keys of the four sensor topics, in TP.SENSOR_TOPICS order
_SENSOR_KEYS = SENSOR_TOPIC_KEYS
#: encapsulation + builtin_interfaces/Time (the start of a message whose header comes first)
_STAMP_HEAD = struct.Struct("<4siI")


class Recorder:
    """Record contract topics to a :class:`tow_msgs_py.bag.BagWriter` through the fast CDR path.

    ``counts``: dict topic -> messages written by this recorder (first-write order, like
    headless.py's ``counts``)."""

    BLOCK_TICKS = 50

    #: at most this many bytes of kept messages (~1.3 MB per simulated minute of Case 1 plus
    #: ~100 B per message of Python objects); a longer run drops them (``kept`` None) and is read
    #: back from its bag
    KEEP_MAX_BYTES = 64 << 20

    def __init__(self, bag_writer, keep=None):
        """``keep``: topics whose messages are also kept in memory, in file order, as (topic,
        log_ns, CDR bytes) in ``kept`` (``tow_sim.analysis.run.load_run(..., recorded=)``
        reads them instead of the MCAP: a campaign worker evaluating the run it just wrote);
        ``kept`` becomes None if they outgrow KEEP_MAX_BYTES."""
        self.writer = bag_writer
        self._put = bag_writer.write_raw_many
        self.keep = frozenset(keep or ())
        self.kept: list | None = []
        self._kept_bytes = 0
        self._topic_of: dict = {}                # channel id -> topic (of the channels this recorder used)
        if self.keep:
            self._put = self._put_kept
        self._groups: dict[tuple, int] = {}     # topics of one write -> times written
        self._enc = None                         # fastcdr_block.TickEncoder, on first tick()
        self._imap = None
        self._imap_n = -1
        self._combos: dict = {}
        self._pending: list = []                 # (t_ns, record offsets) of buffered ticks
        self._raw: list = []                     # (channel, t_ns, offset) of buffered others
        self._no_meas = np.zeros(len(B.MEAS))
        self._fault_bodies: dict = {}            # /tow/faults: status set -> CDR after the stamp
        self._fault_last: tuple = (None, b"")    # the last statuses list and its body

    def _cid(self, topic: str) -> int:
        cid = self.writer.channel_id(topic)
        self._topic_of[cid] = topic
        return cid

    def _put_kept(self, items, t_ns) -> None:
        self.writer.write_raw_many(items, t_ns)
        keep, t = self.keep, int(t_ns)
        new = [(topic, t, bytes(data)) for topic, data in items if topic in keep]
        if new:
            self._add_kept(new)

    def _add_kept(self, recs) -> None:
        if self.kept is None:
            return
        self._kept_bytes += sum(len(r[2]) + 100 for r in recs)
        if self._kept_bytes > self.KEEP_MAX_BYTES:          # too long a run: read it from the bag
            self.kept = None
            self.keep = frozenset()
            self._put = self.writer.write_raw_many
            return
        self.kept += recs

    def _write(self, items, t_ns: int) -> None:
        enc = self._enc
        if enc is None:
            self._put(items, t_ns)
        else:                       # buffered mode: keep the order of the calls in the file
            t = t_ns if t_ns.__class__ is int else int(t_ns)
            if t < 0:
                raise ValueError("log time must be >= 0 ns")
            for topic, data in items:
                cid = self._cid(topic)
                if not enc.room(len(data)):
                    self.flush()
                    if not enc.room(len(data)):          # larger than the whole buffer
                        self._put(((topic, data),), t)
                        continue
                self._raw.append((cid, t, enc.append_raw(cid, t, data)))
        key = tuple([topic for topic, _ in items]) if len(items) > 1 else (items[0][0],)
        g = self._groups
        g[key] = g.get(key, 0) + 1

    @property
    def counts(self) -> dict:
        """{topic: messages written}, topics in first-write order."""
        out: dict[str, int] = {}
        for key, n in self._groups.items():
            for topic in key:
                out[topic] = out.get(topic, 0) + n
        return out

    # -- wire.py groups (tow_sim.wire: the same rows, fastcdr encoders)
    def group(self, group, obj, t_ns: int) -> None:
        """Any tow_sim.wire group (``group.cdr(obj, t_ns)``) as one write."""
        self._write(group.cdr(obj, t_ns), t_ns)

    def clock(self, t_ns: int) -> None:
        """/clock (wire.clock_message)."""
        self._write(W.CLOCK.cdr(None, t_ns), t_ns)

    def tug(self, tug, t_ns: int) -> None:
        """/tug/odom (wire.tug_messages)."""
        self._write(W.TUG.cdr(tug, t_ns), t_ns)

    def plant_state(self, out, t_ns: int) -> None:
        """odom, accel, cable tension, reel, surfaces (wire.plant_state_messages)."""
        self._write(W.PLANT_STATE.cdr(out, t_ns), t_ns)

    def cable_points(self, out, t_ns: int) -> None:
        """/tow/cable/points (wire.cable_points_message)."""
        self._write(W.CABLE.cdr(out, t_ns), t_ns)

    def sensors(self, meas, t_ns: int) -> None:
        """The four sensor topics (wire.sensor_messages); a topic in ``meas.missing`` (a
        dropout fault) is not written."""
        items = W.SENSORS.cdr(meas, t_ns)
        missing = getattr(meas, "missing", ())
        if missing:
            items = [it for it, key in zip(items, _SENSOR_KEYS) if key not in missing]
            if not items:
                return
        self._write(items, t_ns)

    def faults(self, statuses: list, t_ns: int) -> None:
        """/tow/faults (one DiagnosticStatus per fault: ``FaultSchedule.statuses``).

        The bytes are ``fastcdr.diagnostic_array_cdr``'s; everything after the stamp does not
        depend on it (the header's frame_id starts 8-aligned), so the body is encoded once per
        distinct status set (~180 us for 10 faults, 1 Hz: 2 % of a Case 1 run) and the stamp
        prefixed at each tick."""
        if statuses is self._fault_last[0]:          # FaultSchedule.statuses: the same list
            body = self._fault_last[1]
        else:
            key = tuple((s["name"], s.get("level", "OK"), s.get("message", ""), s.get("hardware_id", ""),
                         tuple((s.get("values") or {}).items())) for s in statuses)
            body = self._fault_bodies.get(key)
            if body is None:
                body = self._fault_bodies[key] = X.diagnostic_array_cdr(0, statuses)[_STAMP_HEAD.size:]
            self._fault_last = (statuses, body)
        data = _STAMP_HEAD.pack(X.ENCAPSULATION, *X.stamp_parts(t_ns)) + body
        self._write(((TP.FAULTS, data),), t_ns)

    def surface_cmd(self, cmd3, t_ns: int) -> None:
        """/tow/autopilot/surface_cmd (wire.surface_cmd_message)."""
        self._write(W.SURFACE_CMD.cdr(cmd3, t_ns), t_ns)

    def status(self, status_items: dict, t_ns: int, name: str = "tow_autopilot",
               level: int = 0, message: str = "") -> None:
        """/tow/autopilot/status (wire.status_message)."""
        self._write(((TP.AUTOPILOT_STATUS,
                      X.status_cdr(t_ns, status_items, name, level, message)),), t_ns)

    # -- headless.py's record_truth
    def truth(self, out, t_ns: int, clock: bool = True, state: bool = True,
              cable: bool = True) -> None:
        """headless.py's record_truth with the three rate decisions given:
        /clock, then /tug/odom + plant state, then /tow/cable/points.

        One ``write_raw_many`` for all of them (same messages, same order, same counts as
        clock(), tug(), plant_state(), cable_points() called in turn); if an encoder raises,
        the messages encoded before it are written first, as the separate calls would have."""
        items: list = []
        try:
            if clock:
                W.CLOCK.cdr_into(items, None, t_ns)
            if state:
                W.TUG.cdr_into(items, out.tug, t_ns)
                W.PLANT_STATE.cdr_into(items, out, t_ns)
            if cable:
                W.CABLE.cdr_into(items, out, t_ns)
        except BaseException:
            if items:
                self._write(items, t_ns)
            raise
        if items:
            self._write(items, t_ns)

    # -- the compiled path
    def tick(self, out, meas, cmd3, t_ns: int, clock: bool = True, state: bool = True,
             cable: bool = True) -> None:
        """``truth(out, t_ns, clock, state, cable)``, then ``sensors(meas, t_ns)`` (if meas is not
        None), then ``surface_cmd(cmd3, t_ns)``: the same messages, encoded in one compiled call."""
        ob = getattr(out, "flat", None)
        if ob is None:
            self.truth(out, t_ns, clock=clock, state=state, cable=cable)
            if meas is not None:
                self.sensors(meas, t_ns)
            self.surface_cmd(cmd3, t_ns)
            return
        n = out.n_masses
        if n != self._imap_n:
            self._imap = flat_imap(n)
            self._imap_n = n
        enc = self._enc
        if enc is None:
            enc = self._enc = B.TickEncoder(self._cid, n)
        key = (bool(clock), bool(state), bool(cable), meas is not None,
               () if meas is None else meas.missing)
        combo = self._combos.get(key)
        if combo is None:
            combo = self._combos[key] = slot_flags(*key)
        flags, topics = combo
        if meas is None:
            ms = self._no_meas
        else:
            tb = meas.tension_body_N
            ms = np.array([meas.p, meas.q, meas.r, meas.fx, meas.fy, meas.fz, meas.phi, meas.theta,
                           tb[0], tb[1], tb[2], meas.phi_t, meas.theta_t], dtype=float)
        c = cmd3 if (cmd3.__class__ is np.ndarray and cmd3.dtype == np.float64
                     and cmd3.shape == (3,)) else np.asarray(cmd3, dtype=float).reshape(3)
        if not enc.room():
            self.flush()
        offs = enc.encode(flags, t_ns, ob, self._imap, n, ms, c)
        self._pending.append((t_ns, offs.tolist()))
        g = self._groups
        g[topics] = g.get(topics, 0) + 1
        if len(self._pending) >= self.BLOCK_TICKS:
            self.flush()

    def flush(self) -> None:
        """Append the buffered records to the bag."""
        enc = self._enc
        if enc is None or not (self._pending or self._raw):
            return
        ticks, raw = self._pending, self._raw
        self._pending, self._raw = [], []
        cids = enc.lay[:, 2].tolist()
        index: dict = {}
        count = 0
        times = []
        if ticks:
            times += (ticks[0][0], ticks[-1][0])
            for s in range(B.NSLOT):
                recs = [(t, offs[s]) for t, offs in ticks if offs[s] >= 0]
                if recs:
                    index[cids[s]] = recs
                    count += len(recs)
        if raw:
            for cid, t, o in raw:
                index.setdefault(cid, []).append((t, o))
                times.append(t)
            for cid in {c for c, _t, _o in raw}:      # file order within each channel's index
                index[cid].sort(key=lambda r: r[1])
            count += len(raw)
        block = enc.take()
        if self.keep:
            # the kept topics' records of this block in file (offset) order: MCAP Message
            # record = opcode (1), length (8) = 22 + data, channel (2), sequence (4), log and
            # publish time (8 + 8), data
            topic_of = self._topic_of
            recs = sorted((o, t, topic_of[cid]) for cid, rs in index.items() if topic_of[cid] in self.keep
                          for t, o in rs)
            self._add_kept([(topic, t, bytes(block[o + 31:o + 31 + int.from_bytes(block[o + 1:o + 9], "little") - 22]))
                            for o, t, topic in recs])
        self.writer.write_block(block, index, count, min(times), max(times))

    def close(self) -> None:
        """flush(), then close the BagWriter."""
        try:
            self.flush()
        finally:
            self.writer.close()

    @property
    def message_count(self) -> int:
        return sum(len(k) * n for k, n in self._groups.items())


def flat_imap(n: int) -> np.ndarray:
    """fastcdr_block's input map of Plant.outputs' flat buffer (tow_sim.core.dynamics.O_*)."""
    o = dyn.O_AUX
    return B.imap_layout(
        tug_pos=0, tug_vel=3, tug_quat=27, tug_omega=12,
        veh_pos=dyn.O_FIXED, veh_vel=dyn.O_FIXED + 3 * n, veh_quat=dyn.O_Q, veh_omega=dyn.O_OM,
        veh_acc=o + dyn.X_ACC0, veh_omega_dot=o + dyn.X_WDOT, force_on_tug=o + dyn.X_FTUG,
        reel_length=dyn.O_L, reel_rate=dyn.O_LD, surfaces=o + dyn.X_DEFL, p_pos=18,
        nodes=dyn.O_FIXED)


def slot_flags(clock: bool, state: bool, cable: bool, sensors: bool, missing: tuple = ()):
    """(slot flags, topics written in slot order) of one tick; ``missing``: sensor topic keys
    not written (dropout)."""
    f = np.zeros(B.NSLOT, np.uint8)
    f[B.S_CLOCK] = clock
    for s in B.TRUTH_SLOTS:
        f[s] = state
    f[B.S_PTS] = cable
    for s, key in zip(B.SENSOR_SLOTS, _SENSOR_KEYS):
        f[s] = sensors and key not in missing
    f[B.S_CMD] = 1
    return f, tuple(B.SLOT_TOPICS[s] for s in range(B.NSLOT) if f[s])
