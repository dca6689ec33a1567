"""Messages from outside the bench (tow_msgs_py.external): decoded by rclpy's own deserializer
in any encapsulation Fast CDR reads (big-endian CDR, XCDR2), or rejected naming the topic, the
contract type and the encapsulation.  The bytes are written here by hand (a small CDR writer with
the byte order and the maximum alignment of each encoding: 8 for XCDR1, 4 for XCDR2), not by the
bench's encoders.  The real-transport half is tests/test_network_external.py."""
import json
import struct

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from tow_msgs_py import convert as C
from tow_msgs_py import external as E
from tow_msgs_py import fastcdr as X
from tow_msgs_py import fastcdr_decode as D
from tow_msgs_py import topics as TP

XCDR2_LE, XCDR2_BE, CDR_BE, CDR_LE = b"\x00\x07", b"\x00\x06", b"\x00\x00", b"\x00\x01"
ENCODINGS = [  # (encapsulation id, big endian, max alignment)
    pytest.param(XCDR2_LE, False, 4, id="xcdr2-le"), pytest.param(XCDR2_BE, True, 4, id="xcdr2-be"),
    pytest.param(CDR_BE, True, 8, id="cdr-be"), pytest.param(CDR_LE, False, 8, id="cdr-le")]


class W:
    """Hand-written CDR writer (final types: no DHEADER in XCDR2)."""

    def __init__(self, enc: bytes, big: bool, maxal: int):
        self.e, self.m, self.b, self.h = (">" if big else "<"), maxal, bytearray(), enc + b"\0\0"

    def p(self, fmt: str, *v) -> None:
        n = min(struct.calcsize(fmt[0]), self.m)
        self.b += bytes(-len(self.b) % n)
        self.b += struct.pack(self.e + fmt, *v)

    def s(self, txt: str) -> None:
        d = txt.encode()
        self.p("I", len(d) + 1)
        self.b += d + b"\0"

    def data(self) -> bytes:
        return self.h + bytes(self.b)


def joint_state(enc, big, maxal, t_ns, names, pos, vel=(), eff=(), frame="abcd") -> bytes:
    """sensor_msgs/JointState.  frame 'abcd' puts the doubles at 4 (mod 8): XCDR2 and XCDR1
    layouts differ there."""
    w = W(enc, big, maxal)
    sec, nsec = divmod(t_ns, 10 ** 9)
    w.p("i", sec)
    w.p("I", nsec)
    w.s(frame)
    w.p("I", len(names))
    for n in names:
        w.s(n)
    for seq in (pos, vel, eff):
        w.p("I", len(seq))
        for x in seq:
            w.p("d", x)
    return w.data()


def string_msg(enc, big, maxal, text: str) -> bytes:
    w = W(enc, big, maxal)
    w.s(text)
    return w.data()


T_NS = 1_230_000_000
NAMES = ["rudder", "aileron", "elevator"]
POS = [0.03, 0.01, -0.02]


def _ref(names=NAMES, pos=POS, vel=(), eff=()):
    """convert.parse_surface_cmd of the rclpy message with these fields."""
    m = C.joint_state_msg(T_NS, names, np.array(pos), np.array(vel), np.array(eff), frame_id="abcd")
    return C.parse_surface_cmd(m)


@pytest.mark.parametrize("enc,big,maxal", ENCODINGS)
def test_surface_command_in_every_encapsulation(enc, big, maxal):
    data = joint_state(enc, big, maxal, T_NS, NAMES, POS)
    d = E.parse_surface_cmd(data)
    ref = _ref()
    assert d["t_ns"] == ref["t_ns"] == T_NS
    assert d["defl_cmd"].tobytes() == ref["defl_cmd"].tobytes()
    assert d["defl_cmd"].tolist() == [0.01, -0.02, 0.03]     # aileron, elevator, rudder
    if enc != CDR_LE:
        if enc == CDR_BE:      # the fast path reads big-endian plain CDR too: the same values
            assert D.parse_surface_cmd(data)["defl_cmd"].tobytes() == ref["defl_cmd"].tobytes()
        else:                  # ... but not XCDR2: that is why outside bytes go through rclpy
            with pytest.raises(D.CdrDecodeError, match="plain CDR only"):
                D.parse_surface_cmd(data)


@pytest.mark.parametrize("enc,big,maxal", ENCODINGS)
def test_bad_content_keeps_its_reason_in_every_encapsulation(enc, big, maxal):
    cases = [(["aileron", "elevator"], [0.0, 0.0], "bad_names"),
             (NAMES, [0.0, 0.0], "bad_length"),
             (NAMES, [0.0, float("nan"), 0.0], "non_finite")]
    for names, pos, reason in cases:
        with pytest.raises(C.SurfaceCmdError) as ei:
            E.parse_surface_cmd(joint_state(enc, big, maxal, T_NS, names, pos))
        assert ei.value.reason == reason
    with pytest.raises(C.SurfaceCmdError) as ei:
        E.parse_surface_cmd(joint_state(enc, big, maxal, T_NS, NAMES, POS), expected_t_ns=T_NS + 1)
    assert ei.value.reason == "bad_stamp"


def test_the_bench_bytes_decode_alike_on_both_paths():
    for data in (X.surface_cmd_cdr(T_NS, np.array([0.1, -0.2, 0.3])),
                 serialize_message(C.surface_cmd_msg(T_NS, np.array([0.1, -0.2, 0.3])))):
        a, b = E.parse_surface_cmd(data), D.parse_surface_cmd(data)
        assert a["t_ns"] == b["t_ns"] and a["defl_cmd"].tobytes() == b["defl_cmd"].tobytes()


def test_undecodable_bytes_name_topic_type_and_encapsulation():
    # XCDR2 header on XCDR1 alignment (the doubles 4 bytes late): Fast CDR rejects it
    bad = joint_state(XCDR2_LE, False, 8, T_NS, NAMES, POS)
    with pytest.raises(E.ExternalDecodeError) as ei:
        E.parse_surface_cmd(bad)
    msg = str(ei.value)
    assert "/tow/autopilot/surface_cmd" in msg and "sensor_msgs/msg/JointState" in msg
    assert "XCDR2 little endian" in msg
    assert isinstance(ei.value, D.CdrDecodeError) and isinstance(ei.value, ValueError)
    # another type's bytes (a std_msgs/String) on the surface command topic
    with pytest.raises(E.ExternalDecodeError, match="not a sensor_msgs/msg/JointState in plain CDR"):
        E.parse_surface_cmd(string_msg(CDR_LE, False, 8, "x" * 40))
    # an encapsulation nobody defines, a truncated buffer, a header only
    with pytest.raises(E.ExternalDecodeError, match="unknown encapsulation 0x0011"):
        E.parse_surface_cmd(b"\x00\x11\x00\x00" + bad[4:])
    with pytest.raises(E.ExternalDecodeError, match="sensor_msgs/msg/JointState"):
        E.parse_surface_cmd(bad[:30])
    with pytest.raises(E.ExternalDecodeError, match="no encapsulation header"):
        E.parse_surface_cmd(b"\x00\x07")


@pytest.mark.parametrize("enc,big,maxal", ENCODINGS)
def test_operator_command_in_every_encapsulation(enc, big, maxal):
    ref_msg = C.autopilot_command_msg("stationkeep", phi_t_rad=0.1, theta_t_rad=0.75, delay_s=1.5)
    d = E.parse_autopilot_command(string_msg(enc, big, maxal, ref_msg.data))
    assert d == C.parse_autopilot_command(ref_msg)
    assert d["mode"] == "stationkeep" and d["theta_t_rad"] == 0.75 and d["delay_s"] == 1.5
    with pytest.raises(C.CommandError):
        E.parse_autopilot_command(string_msg(enc, big, maxal, "{not json"))


def test_encapsulation_names():
    assert E.encapsulation_name(XCDR2_LE + b"\0\0") == "XCDR2 little endian"
    assert E.encapsulation_name(CDR_BE + b"\0\0") == "plain CDR big endian"
    assert all(TP.topic(t) for t in (TP.SURFACE_CMD, TP.AUTOPILOT_COMMAND))


def test_bag_stores_outside_encodings_as_plain_cdr(tmp_path):
    """BagWriter.write (the recorder's path for topics outsiders publish) re-encodes XCDR2 /
    big-endian bytes as plain little-endian CDR, so every reader (rosbags too) reads them."""
    from rosbags.highlevel import AnyReader

    from tow_msgs_py.bag import BagWriter, read_raw
    path = tmp_path / "x.mcap"
    with BagWriter(str(path)) as w:
        for i, (enc, big, al) in enumerate([(XCDR2_LE, False, 4), (XCDR2_BE, True, 4),
                                           (CDR_BE, True, 8)]):
            w.write(TP.SURFACE_CMD, joint_state(enc, big, al, T_NS + i, NAMES, POS), T_NS + i)
        w.write(TP.SURFACE_CMD, b"\x00\x07\x00\x00junk", T_NS + 9)      # undecodable: kept
    raw = [d for _t, _ty, _lt, _pt, d in read_raw(str(path))]
    assert [bytes(d[:4]) for d in raw] == [b"\x00\x01\x00\x00"] * 3 + [b"\x00\x07\x00\x00"]
    with AnyReader([path]) as r:
        conns = [c for c in r.connections if c.topic == TP.SURFACE_CMD]
        got = []
        for conn, _t, data in r.messages(connections=conns):
            if data[1] == 1:
                got.append(list(r.deserialize(data, conn.msgtype).position))
    assert got == [POS] * 3
