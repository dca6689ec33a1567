"""tow_msgs_py.fastcdr_block (compiled per-tick encoder) against tow_msgs_py.fastcdr, byte for byte,
and the headless Recorder's compiled path against its per-message path (same bag content)."""
from __future__ import annotations

import os
import struct

import numpy as np
import pytest
from mcap.reader import make_reader

from tow_msgs_py import fastcdr as X
from tow_msgs_py import fastcdr_block as B
from tow_msgs_py import topics as TP

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _random_inputs(rng, n):
    """A src buffer laid out as INPUTS back to back, its imap, msrc and cmd."""
    sizes = [c if name != "nodes" else 3 * n for name, c in B.INPUTS]
    starts, off = {}, 7                      # not at 0: the map must be honoured
    for (name, _), k in zip(B.INPUTS, sizes):
        starts[name] = off
        off += k
    scale = 10.0 ** rng.uniform(-3, 4, size=off)
    src = rng.normal(size=off) * scale
    for name in ("tug_quat", "veh_quat"):        # not unit, as in a state vector
        i = starts[name]
        src[i:i + 4] = rng.normal(size=4) * rng.uniform(0.5, 2.0)
    src[starts["reel_length"]] = -0.0 if rng.uniform() < 0.1 else src[starts["reel_length"]]
    msrc = rng.normal(size=len(B.MEAS)) * 10.0 ** rng.uniform(-3, 3, size=len(B.MEAS))
    msrc[B.M_PHI], msrc[B.M_THETA] = rng.uniform(-4, 4, size=2)
    cmd = rng.normal(size=3) * 0.1
    return src, B.imap_layout(**starts), starts, msrc, cmd


def _expected(src, st, n, msrc, cmd, t_ns):
    """The fastcdr encoding of every slot from the same inputs."""
    g = lambda name, k: src[st[name]:st[name] + k]        # noqa: E731
    nodes = src[st["nodes"]:st["nodes"] + 3 * n].reshape(n, 3)
    return {
        B.S_CLOCK: X.clock_cdr(t_ns),
        B.S_TUG: X.odometry_cdr(t_ns, g("tug_pos", 3), g("tug_vel", 3), g("tug_quat", 4),
                                g("tug_omega", 3), TP.MAP, TP.TUG_BASE),
        B.S_ODOM: X.odometry_cdr(t_ns, g("veh_pos", 3), g("veh_vel", 3), g("veh_quat", 4),
                                 g("veh_omega", 3), TP.MAP, TP.TARGET_BASE),
        B.S_ACC: X.accel_cdr(t_ns, g("veh_acc", 3), g("veh_omega_dot", 3)),
        B.S_TEN: X.wrench_cdr(t_ns, g("force_on_tug", 3)),
        B.S_REEL: X.reel_state_cdr(t_ns, float(g("reel_length", 1)[0]), float(g("reel_rate", 1)[0])),
        B.S_SURF: X.surfaces_cdr(t_ns, g("surfaces", 3)),
        B.S_PTS: X.cable_points_cdr(t_ns, g("p_pos", 3), nodes, g("veh_quat", 4)),
        B.S_IMU: X.imu_cdr(t_ns, msrc[0:3], msrc[3:6]),
        B.S_VG: X.vertical_gyro_cdr(t_ns, msrc[B.M_PHI], msrc[B.M_THETA]),
        B.S_STEN: X.wrench_cdr(t_ns, msrc[8:11], None, TP.TUG_BASE),
        B.S_ANG: X.cable_angle_cdr(t_ns, msrc[B.M_PHIT], msrc[B.M_THT]),
        B.S_CMD: X.surface_cmd_cdr(t_ns, cmd),
    }


@pytest.mark.parametrize("n", [1, 2, 10, 37])
def test_every_slot_is_fastcdr_byte_for_byte(n):
    rng = np.random.default_rng(100 + n)
    chans = {}
    enc = B.TickEncoder(lambda topic: chans.setdefault(topic, 3 + len(chans)), n)
    flags = np.ones(B.NSLOT, np.uint8)
    for it in range(300):
        src, imap, st, msrc, cmd = _random_inputs(rng, n)
        t_ns = int(rng.integers(0, 2**31 - 1)) * 1_000_000_000 + int(rng.integers(0, 10**9))
        if it % 7 == 0:
            flags = (rng.uniform(size=B.NSLOT) < 0.6).astype(np.uint8)
        elif it % 7 == 1:
            flags = np.ones(B.NSLOT, np.uint8)
        offs = enc.encode(flags, t_ns, src, imap, n, msrc, cmd).tolist()
        blk = bytes(enc.take())
        want = _expected(src, st, n, msrc, cmd, t_ns)
        pos = 0
        for s in range(B.NSLOT):
            if not flags[s]:
                assert offs[s] == -1
                continue
            assert offs[s] == pos
            op, length, cid, seq, t_log, t_pub = struct.unpack_from("<BQHIQQ", blk, pos)
            data = blk[pos + 31:pos + 9 + length]
            assert (op, cid, seq, t_log, t_pub) == (5, chans[B.SLOT_TOPICS[s]], 0, t_ns, t_ns)
            assert data == want[s], f"slot {B.SLOT_TOPICS[s]} (n = {n}) differs from fastcdr"
            pos += 9 + length
        assert pos == len(blk)


def test_marker_search_rejects_an_ambiguous_layout():
    with pytest.raises(RuntimeError):
        B._marker_offset(bytes(24), struct.pack("<4xdd4x", 1.5, 1.5), 1.5)


def _records(path):
    with open(path, "rb") as fh:
        r = make_reader(fh)
        chans = {c.id: c.topic for c in r.get_summary().channels.values()}
        out = [(chans[m.channel_id], m.log_time, m.publish_time, bytes(m.data))
               for _s, _c, m in r.iter_messages(log_time_order=False)]
    return out


@pytest.mark.parametrize("scenario,overrides", [
    ("case1_lateral_maneuver.yaml", ["sim.duration_s=0.6"]),
    ("case2_retrieval.yaml", ["sim.duration_s=3.0"]),   # masses merge from ~2 s
])
def test_recorder_tick_writes_the_bag_of_the_per_message_path(tmp_path, scenario, overrides):
    """Same scenario, same ticks: rec.tick() (compiled, buffered) and truth()/sensors()/
    surface_cmd() (per message) give the same records in the same file order."""
    from tow_msgs_py.bag import BagWriter
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    from tow_sim.recording import Recorder

    cfg = load_scenario(os.path.join(ROOT, "config", "scenarios", scenario), overrides)
    paths = []
    for mode in ("tick", "scalar"):
        loop = ClosedLoop(cfg, None)
        path = str(tmp_path / f"{mode}.mcap")
        rec = Recorder(BagWriter(path))
        ns = set()
        while not loop.done():
            k = loop.k
            t_ns = k * 10_000_000
            out = loop.observe()
            ns.add(out.n_masses)
            meas = loop.sense(out)
            cmd, status = loop.control(meas)
            flags = dict(clock=True, state=k % 2 == 0, cable=k % 5 == 0)
            if mode == "tick":
                rec.tick(out, meas, cmd, t_ns, **flags)
            else:
                rec.truth(out, t_ns, **flags)
                rec.sensors(meas, t_ns)
                rec.surface_cmd(cmd, t_ns)
            if status is not None:
                rec.status(status, t_ns)
            loop.advance(cmd)
        rec.close()
        paths.append(path)
        counts = rec.counts
    a, b = (_records(p) for p in paths)
    assert len(a) == len(b) > 0
    assert a == b
    assert counts[TP.CLOCK] == loop.n_ticks
    if "case2" in scenario:
        assert len(ns) > 1, "the retrieval case must change the number of masses"
