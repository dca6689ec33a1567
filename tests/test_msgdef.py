"""tow_msgs_py.msgdef: CDR layouts derived from the installed message definitions, checked
against rclpy's own serializer for every type of the contract (and the types nested in them),
on random messages.  The codecs built on it are checked value by value in tests/test_fastcdr*.py."""
import math
import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from test_fastcdr import assert_same
from tow_msgs_py import msgdef as M
from tow_msgs_py import topics as TP
from tow_msgs_py.fastcdr_decode import View

TYPES = sorted({t.type for t in TP.TOPICS} | {"geometry_msgs/msg/Pose", "builtin_interfaces/msg/Time",
                                              "trajectory_msgs/msg/MultiDOFJointTrajectoryPoint",
                                              "visualization_msgs/msg/Marker"})
TEXT = ["", "a", "map", "élan", "x" * 7, "tow_target/base_link", "日本"]
_RANGES = {"b": (-128, 127), "B": (0, 255), "h": (-2 ** 15, 2 ** 15 - 1), "H": (0, 2 ** 16 - 1),
           "i": (-2 ** 31, 2 ** 31 - 1), "I": (0, 2 ** 32 - 1), "q": (-2 ** 63, 2 ** 63 - 1),
           "Q": (0, 2 ** 64 - 1)}


def _prim(rng, code):
    if code in "df":
        v = float(rng.normal() * 10.0 ** rng.integers(-5, 5))
        return float(np.float32(v)) if code == "f" else v
    if code == "?":
        return bool(rng.integers(0, 2))
    if code == "c":
        return bytes([int(rng.integers(0, 256))])
    lo, hi = _RANGES[code]
    return int(rng.integers(lo, hi, endpoint=True, dtype=np.int64 if code != "Q" else np.uint64))


def random_msg(type_str, rng, depth=0, seq_msgs=True):
    """A message of ``type_str`` with every field random (sequences of 0-3 elements)."""
    msg = M._cls(type_str)()
    for f in M.fields(type_str):
        if f.kind == "prim":
            v = _prim(rng, f.code)
        elif f.kind == "string":
            v = TEXT[int(rng.integers(len(TEXT)))]
        elif f.kind == "msg":
            v = random_msg(f.type, rng, depth + 1, seq_msgs)
        else:
            n = f.n if f.kind == "array" else int(rng.integers(0, 4))
            if f.elem == "msg":
                if f.kind == "seq" and (not seq_msgs or depth > 2):
                    n = 0
                v = [random_msg(f.type, rng, depth + 1, seq_msgs) for _ in range(n)]
            elif f.elem == "string":
                v = [TEXT[int(rng.integers(len(TEXT)))] for _ in range(n)]
            elif f.code == "c":
                v = [bytes([int(rng.integers(0, 256))]) for _ in range(n)]
            elif f.code == "B":
                v = bytes(int(rng.integers(0, 256)) for _ in range(n)) if f.kind == "seq" \
                    else [int(rng.integers(0, 256)) for _ in range(n)]
            else:
                v = [_prim(rng, f.code) for _ in range(n)]
        setattr(msg, f.name, v)
    return msg


def consts_of(msg, type_str, prefix=""):
    """The Template constants that make ``msg`` (no sequences of messages)."""
    out = {}
    for f in M.fields(type_str):
        p = prefix + f.name
        v = getattr(msg, f.name)
        if f.kind == "msg":
            out.update(consts_of(v, f.type, p + "."))
        elif f.kind == "array" and f.elem == "msg":
            for i, x in enumerate(v):
                out.update(consts_of(x, f.type, f"{p}[{i}]."))
        elif f.kind == "seq" and f.elem == "msg":
            assert len(v) == 0
        elif f.kind in ("array", "seq") and f.elem == "prim":
            out[p] = list(v)
        else:
            out[p] = v
    return out


@pytest.mark.parametrize("type_str", TYPES)
def test_reader_and_viewer_equal_rclpy_on_random_messages(type_str):
    rng = np.random.default_rng(TYPES.index(type_str))
    read, view = M.reader(type_str), M.viewer(type_str, View)
    for _ in range(25):
        msg = random_msg(type_str, rng)
        data = serialize_message(msg)
        ref = deserialize_message(data, type(msg))
        assert_same(ref, view(read(data)), type_str)


@pytest.mark.parametrize("type_str", TYPES)
def test_template_bytes_equal_rclpy(type_str):
    """All leaves constant: the template's bytes deserialize (rclpy) to the message they were
    made from, and they are rclpy's bytes up to rclpy's uninitialised padding."""
    rng = np.random.default_rng(100 + TYPES.index(type_str))
    for i in range(10):
        msg = random_msg(type_str, rng, seq_msgs=False) if i else M._cls(type_str)()
        t = M.Template(type_str, consts_of(msg, type_str))
        assert t.nargs == 0
        data = t.pack()
        assert_same(deserialize_message(serialize_message(msg), type(msg)),
                    deserialize_message(data, type(msg)), type_str)
        assert len(serialize_message(msg)) >= len(data)    # Fast CDR may add trailing padding


def test_template_varying_leaves_and_offsets():
    t = M.Template("nav_msgs/msg/Odometry", {"header.frame_id": "map", "child_frame_id": "abc"},
                   vary=("header.stamp", "pose.pose", "twist.twist"),
                   raw=("pose.covariance", "twist.covariance"))
    assert t.nargs == 2 + 7 + 1 + 6 + 1
    vals = [float(x) for x in range(1, 14)]
    cov = struct.pack("<36d", *np.arange(36.0))
    data = t.pack(5, 6, *vals[:7], cov, *vals[7:], cov)
    m = deserialize_message(data, M._cls("nav_msgs/msg/Odometry"))
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id, m.child_frame_id) == \
        (5, 6, "map", "abc")
    assert [m.pose.pose.position.x, m.pose.pose.orientation.w, m.twist.twist.angular.z] == \
        [1.0, 7.0, 13.0]
    assert list(m.pose.covariance) == list(np.arange(36.0))
    for path, value in (("pose.pose.position.x", 1.0), ("pose.pose.orientation.w", 7.0),
                        ("twist.twist.linear.x", 8.0)):
        assert struct.unpack_from("<d", data, t.offset(path))[0] == value
    with pytest.raises(KeyError, match="no such constant"):
        M.Template("nav_msgs/msg/Odometry", {"header.frame": "map"})


def test_template_start_offsets_of_a_trajectory_point():
    """A sequence element's layout depends on where it starts (mod 8): both starts give the
    bytes rclpy reads back."""
    head = M.Template("trajectory_msgs/msg/MultiDOFJointTrajectory",
                      {"header.frame_id": "map", "joint_names": ["tow_point"], "points": 2},
                      vary=("header.stamp",), raw=("points",))
    off = head.offset("points") - 4
    parts = []
    for k in range(2):
        pt = M.Template("trajectory_msgs/msg/MultiDOFJointTrajectoryPoint",
                        {"transforms": 1, "velocities": 1, "accelerations": 1},
                        vary=("transforms", "velocities", "accelerations", "time_from_start"),
                        header=False, start=off % 8)
        parts.append(pt.pack(*[float(k + i) for i in range(19)], k, 7))
        off += pt.size
    m = deserialize_message(head.pack(1, 2, b"".join(parts)),
                            M._cls("trajectory_msgs/msg/MultiDOFJointTrajectory"))
    assert [p.transforms[0].translation.x for p in m.points] == [0.0, 1.0]
    assert [p.accelerations[0].angular.z for p in m.points] == [18.0, 19.0]
    assert [p.time_from_start.sec for p in m.points] == [0, 1]


def test_reader_big_endian_and_truncation():
    msg = random_msg("sensor_msgs/msg/JointState", np.random.default_rng(3))
    msg.position, msg.velocity, msg.effort = [1.5, -2.5], [1.0], [2.0]   # ends with a double
    le = serialize_message(msg)
    read = M.reader("sensor_msgs/msg/JointState")
    vals = read(le)
    assert list(vals[4]) == [1.5, -2.5]
    be = M.Template("sensor_msgs/msg/JointState", consts_of(msg, "sensor_msgs/msg/JointState")).pack()
    cls = type(msg)
    assert len(be) == len(le) and deserialize_message(be, cls) == deserialize_message(le, cls)
    for cut in range(4, len(le) - 1, 3):
        with pytest.raises((struct.error, ValueError, IndexError)):
            read(le[:cut])
    assert math.isfinite(vals[4][0])
