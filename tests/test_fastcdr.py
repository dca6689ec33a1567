"""tow_msgs_py.fastcdr (direct CDR of the contract's fixed types) and tow_sim.recording.Recorder.

Reference: the convert.py builders (through tow_sim.wire for the recorder) serialised by rclpy.
Every float is compared bit for bit (struct / tobytes), so -0.0 and NaN payloads count.  The byte
check ("meaningful bytes"): a byte of the fast buffer is meaningful if flipping it changes what
rosbags decodes; those bytes must equal rclpy's output, every other byte must be 0 (padding).
"""
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from tow_msgs_py import convert as C
from tow_msgs_py import fastcdr as X
from tow_msgs_py import frames as F
from tow_msgs_py import topics as T
from tow_msgs_py.bag import BagWriter, read_messages, read_raw
from tow_sim import wire
from tow_sim.recording import Recorder

ROOT = Path(__file__).resolve().parents[1]
TS = get_typestore(Stores.ROS2_JAZZY)
SPECIAL = [0.0, -0.0, math.nan, -math.nan, math.inf, -math.inf, 5e-324, -1e300, 1e-310, 1.0]


# --------------------------------------------------------------------------- comparison
def _bits(x) -> bytes:
    return struct.pack("<d", float(x))


def assert_same(ref, got, path="msg"):
    """Field-by-field, floats bitwise.  ``ref``: rclpy message; ``got``: rclpy or rosbags."""
    for name, ftype in ref.get_fields_and_field_types().items():
        a, b = getattr(ref, name), getattr(got, name)
        p = f"{path}.{name}"
        base = ftype.split("<", 1)[-1].rstrip(">").split("[")[0]
        if "/" in base:                                   # nested message(s)
            if ftype.startswith("sequence") or ftype.endswith("]"):
                assert len(a) == len(b), p
                for i, (x, y) in enumerate(zip(a, b)):
                    assert_same(x, y, f"{p}[{i}]")
            else:
                assert_same(a, b, p)
        elif ftype.startswith("sequence") or ftype.endswith("]"):
            if base in ("double", "float"):
                assert np.asarray(a, np.float64).tobytes() == np.asarray(b, np.float64).tobytes(), p
            else:
                assert list(a) == list(b), p
        elif base in ("double", "float"):
            assert _bits(a) == _bits(b), f"{p}: {a!r} != {b!r}"
        elif base in ("octet", "byte"):
            aa = a[0] if isinstance(a, bytes) else int(a)
            bb = b[0] if isinstance(b, bytes) else int(b)
            assert aa == bb, p
        else:
            assert a == b and type(a) is type(b) or (isinstance(a, int) and int(a) == int(b)), p


def type_name(msg) -> str:
    mod = type(msg).__module__.split(".")
    return f"{mod[0]}/msg/{type(msg).__name__}"


def rosbags_canonical(data: bytes, tn: str) -> bytes:
    return bytes(TS.serialize_cdr(TS.deserialize_cdr(data, tn), tn))


def meaningful(data: bytes, tn: str) -> set:
    """Byte positions whose change alters rosbags' decoding (re-encoded canonically)."""
    ref = rosbags_canonical(data, tn)
    out = set()
    for i in range(len(data)):
        b = bytearray(data)
        b[i] ^= 0xFF
        try:
            same = rosbags_canonical(bytes(b), tn) == ref
        except Exception:  # noqa: BLE001 - undecodable: the byte matters
            same = False
        if not same:
            out.add(i)
    return out


def check(ref, fast: bytes, bytes_check: bool):
    """All the equality checks of one fast buffer against its rclpy-built message."""
    tn = type_name(ref)
    cls = type(ref)
    raw = serialize_message(ref)
    ref = deserialize_message(raw, cls)   # what rclpy puts on the wire (strings cut at a NUL)
    assert fast[:4] == b"\x00\x01\x00\x00"
    assert_same(ref, deserialize_message(fast, cls), "rclpy")
    assert_same(ref, TS.deserialize_cdr(fast, tn), "rosbags")
    canon = rosbags_canonical(fast, tn)
    assert canon == fast                  # zero padding, no trailing bytes
    assert len(raw) >= len(fast)
    # rclpy's bytes up to our length, as rosbags reads and re-encodes them: our buffer.  (Not
    # canonical_cdr(raw): it keeps Fast CDR's stray words when a value is NaN, NaN != NaN.)
    assert rosbags_canonical(raw[:len(fast)], tn) == fast
    if bytes_check:
        m = meaningful(fast, tn)
        assert m, "no meaningful byte?"
        for i in range(len(fast)):
            if i in m:
                assert fast[i] == raw[i], f"{tn}: byte {i}: {fast[i]:#x} != rclpy {raw[i]:#x}"
            else:
                assert fast[i] == 0, f"{tn}: padding byte {i} = {fast[i]:#x}"


# --------------------------------------------------------------------------- inputs
def _vec(rng, i):
    if i < len(SPECIAL) // 3:
        return np.array(SPECIAL[3 * i:3 * i + 3])
    return rng.normal(size=3) * 10.0 ** rng.uniform(-6, 6)


def _quat(rng, i):
    fixed = [np.array([1.0, 0.0, 0.0, 0.0]), np.array([0.0, -0.0, 0.0, -1.0]),
             np.array([-0.3, 0.1, -0.0, 0.9]), np.array([1e-100, 3e-100, -2e-100, 1e-101]),
             np.array([1e100, -3e100, 2e100, 5e99]), np.array([0.5, 0.5, 0.5, 0.5])]
    if i < len(fixed):
        return fixed[i]
    return rng.normal(size=4)


def _stamp(rng, i):
    return [0, 1, 999_999_999, 1_000_000_000, -1, -1_500_000_001, (2 ** 31 - 1) * 10 ** 9 + 999_999_999,
            np.int64(123_456_789_012)][i] if i < 8 else int(rng.integers(0, 10 ** 12))


N = 24


def cases(name, rng):
    """(args, kwargs) lists for builder ``name``."""
    out = []
    for i in range(N):
        t = _stamp(rng, i)
        if name == "clock":
            out.append(((t,), {}))
        elif name == "odometry":
            kw = {} if i % 3 else {"frame_id": T.MAP, "child_frame_id": T.TUG_BASE}
            if i % 5 == 4:
                kw["pose_cov"] = rng.normal(size=36)
                kw["twist_cov"] = rng.normal(size=(6, 6))
            out.append(((t, _vec(rng, i), _vec(rng, i + 1), _quat(rng, i), _vec(rng, i + 2)), kw))
        elif name == "accel":
            out.append(((t, _vec(rng, i), _vec(rng, i + 1)), {}))
        elif name == "cable_points":
            n = [0, 1, 10, 3][i] if i < 4 else int(rng.integers(0, 15))
            nodes = rng.normal(size=(n, 3)) * 50
            if i == 5:
                nodes[0] = [-0.0, math.nan, math.inf]
            out.append(((t, _vec(rng, i), nodes, _quat(rng, i)), {}))
        elif name == "wrench":
            fr = [T.MAP, T.TUG_BASE, "x"][i % 3]
            tq = None if i % 2 else _vec(rng, i + 1)
            out.append(((t, _vec(rng, i), tq, fr), {}))
        elif name == "joint_state":
            names = [["a"], ["ab", "élan", "x" * 7], [], ["reel"]][i % 4]
            lens = rng.integers(0, 4, size=3) if i >= 4 else [(1, 0, 0), (0, 0, 2), (0, 0, 0), (2, 2, 2)][i]
            out.append(((t, names, rng.normal(size=lens[0]), rng.normal(size=lens[1]),
                         rng.normal(size=lens[2])), {"frame_id": ["", "map", "abc"][i % 3]}))
        elif name == "reel_state":
            v = _vec(rng, i)
            out.append(((t, v[0], v[1]), {}))
        elif name == "surfaces":
            out.append(((t, _vec(rng, i)) + (() if i % 2 else (_vec(rng, i + 1),)), {}))
        elif name == "surface_cmd":
            out.append(((t, _vec(rng, i)), {}))
        elif name == "imu":
            kw = {}
            if i % 4 == 3:
                kw = {"gyro_cov_frd": rng.normal(size=(3, 3)), "accel_cov_frd": rng.normal(size=(3, 3))}
            out.append(((t, _vec(rng, i), _vec(rng, i + 1)), kw))
        elif name == "vertical_gyro":
            v = _vec(rng, i) if i < 4 else rng.uniform(-3.5, 3.5, size=3)
            kw = {"orientation_cov": rng.normal(size=9)} if i % 4 == 3 else {}
            out.append(((t, v[0], v[1]), kw))
        elif name == "cable_angle":
            v = _vec(rng, i)
            out.append(((t, v[0], v[1]), {}))
        elif name == "diagnostic_array":
            sts = [{"name": f"n{j}", "level": ["OK", "WARN", "ERROR", "STALE", 0, 7][(i + j) % 6],
                    "message": "é" * j, "hardware_id": "hw" * (i % 3),
                    "values": {f"k{m}": rng.normal() for m in range((i + j) % 4)}}
                   for j in range(i % 4)]
            out.append(((t, sts), {}))
    return out


NAMES = ["clock", "odometry", "accel", "cable_points", "wrench", "joint_state", "reel_state",
         "surfaces", "surface_cmd", "imu", "vertical_gyro", "cable_angle", "diagnostic_array"]


@pytest.mark.parametrize("name", NAMES)
def test_types_exact(name):
    rng = np.random.default_rng(NAMES.index(name) + 100)
    build, enc = getattr(C, f"{name}_msg"), getattr(X, f"{name}_cdr")
    for i, (args, kw) in enumerate(cases(name, rng)):
        try:
            ref = build(*args, **kw)
        except (ValueError, AssertionError) as exc:        # e.g. a stamp rclpy cannot hold
            with pytest.raises(type(exc) if isinstance(exc, ValueError) else ValueError):
                enc(*args, **kw)
            continue
        fast = enc(*args, **kw)
        check(ref, fast, bytes_check=i < 4)


def test_bad_inputs_raise_alike():
    for q in ([0, 0, 0, 0], [math.nan, 0, 0, 1], [math.inf, 0, 0, 0]):
        with pytest.raises(ValueError):
            C.odometry_msg(0, [0, 0, 0], [0, 0, 0], q, [0, 0, 0])
        with pytest.raises(ValueError):
            X.odometry_cdr(0, [0, 0, 0], [0, 0, 0], q, [0, 0, 0])
    for t in (1.0, True, "1"):
        with pytest.raises(TypeError):
            C.clock_msg(t)
        with pytest.raises(TypeError):
            X.clock_cdr(t)
    with pytest.raises(ValueError):
        X.clock_cdr(2 ** 31 * 10 ** 9)
    with pytest.raises(ValueError):
        X.accel_cdr(0, [1, 2], [0, 0, 0])
    with pytest.raises(ValueError):
        C.accel_msg(0, [1, 2], [0, 0, 0])


# --------------------------------------------------------------------------- frames replicas
def test_quaternion_steps_bit_identical_to_frames():
    rng = np.random.default_rng(7)
    for i in range(6000):
        q = rng.normal(size=4) * 10.0 ** rng.uniform(-3, 3)
        if i % 7 == 0:
            q[rng.integers(0, 4)] = -0.0
        ref = F.quat_ned_frd_to_enu_flu(F.quat_normalize(q))
        got = X.quat_wire(q)
        assert np.array([got[3], got[0], got[1], got[2]]).tobytes() == ref.tobytes(), q


def test_odometry_values_bit_identical_to_frames():
    rng = np.random.default_rng(8)
    for _ in range(3000):
        q = rng.normal(size=4) * 10.0 ** rng.uniform(-2, 2)
        p, v, w = (rng.normal(size=3) * 10.0 ** rng.uniform(-3, 4) for _ in range(3))
        qn = F.quat_normalize(q)
        o = F.quat_ned_frd_to_enu_flu(qn)
        ref = np.concatenate([F.ned_to_enu(p), o[[1, 2, 3, 0]],
                              F.frd_to_flu(F.rotmat_T_apply(F.quat_to_rotmat(qn), v)), F.frd_to_flu(w)])
        assert np.array(X.odometry_values(p, v, q, w)).tobytes() == ref.tobytes()


def test_vertical_gyro_quaternion_bit_identical_to_frames():
    rng = np.random.default_rng(9)
    for phi, theta in rng.uniform(-4, 4, size=(5000, 2)):
        ref = F.quat_from_euler(float(phi), -float(theta), 0.0)
        x, y, z, w = X._quat_from_roll_pitch(float(phi), -float(theta))
        assert np.array([w, x, y, z]).tobytes() == ref.tobytes()


# --------------------------------------------------------------------------- status
class _Weird(str):
    def __str__(self):
        return "weird"


def _status_inputs():
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    loop = ClosedLoop(load_scenario(str(ROOT / "config/scenarios/case1_lateral_maneuver.yaml")), 3)
    real = []
    for _ in range(3):
        real.append(loop.tick().status)
    crafted = [
        {},
        {"a": 0.0},
        {"a": -0.0},
        {"a": 0.0, "b": -0.0, "c": math.nan, "d": -math.inf, "e": 1e-310, "f": 1.5, "g": 1.5},
        {"t": True, "i": 3, "n": None, "np": np.float64(0.1), "npz": np.float64(-0.0),
         "arr": np.array([1.0, 2.0]), "empty": ""},
        {"é": "ünï", "nul": "ab\x00cd", "\x00k": "v", "long": "x" * 3000, "x" * 1500: "y"},
        {1: "int key", 2.5: "float key", None: 0.25, _Weird("k"): 1.0, "weird": 2.0},
        {"one": "a", "two": "ab", "three": "abc", "four": "abcd"},
    ]
    return real + crafted


def test_status_exact():
    t = 1_234_567_890
    inputs = _status_inputs()
    for rep in range(2):                  # second pass: every value chunk from the caches
        for k, items in enumerate(inputs):
            for name, level, message in (("tow_autopilot", 0, ""), ("ap", "WARN", "msg é"),
                                         ("x" * 5, 2, "m")):
                ref = wire.status_message(items, t, name, level, message)[1]
                fast = X.status_cdr(t, items, name, level, message)
                check(ref, fast, bytes_check=(rep == 0 and k % 3 == 0 and level == 0))


# --------------------------------------------------------------------------- recorder
def _real_inputs():
    from tow_sim.closedloop import build_plant
    from tow_sim.core.config import load_scenario
    from tow_sim.core.sensors import Sensors
    plant, _trim = build_plant(load_scenario(str(ROOT / "config/scenarios/towed_trim.yaml")))
    out = plant.outputs()
    sens = Sensors(load_scenario(str(ROOT / "config/scenarios/case1_lateral_maneuver.yaml")).sensors,
                   100.0, 5)
    return out, sens.sample(out)


def test_recorder_messages_equal_wire(tmp_path):
    """Each Recorder group = the wire.py group, message for message (real PlantOutputs)."""
    out, meas = _real_inputs()
    t = 3_000_000_000
    status = {"t": 3.0, "mode": "scas", "x": -0.0, "y": 0.1}
    groups = [
        ("clock", (t,), [wire.clock_message(t)]),
        ("tug", (out.tug, t), wire.tug_messages(out.tug, t)),
        ("plant_state", (out, t), wire.plant_state_messages(out, t)),
        ("cable_points", (out, t), [wire.cable_points_message(out, t)]),
        ("sensors", (meas, t), wire.sensor_messages(meas, t)),
        ("surface_cmd", (out.surfaces_cmd, t), [wire.surface_cmd_message(out.surfaces_cmd, t)]),
        ("status", (status, t), [wire.status_message(status, t)]),
    ]
    path = tmp_path / "r.mcap"
    with BagWriter(str(path)) as w:
        rec = Recorder(w)
        for meth, args, _ in groups:
            getattr(rec, meth)(*args)
    got = list(read_raw(str(path)))
    want = [item for _, _, items in groups for item in items]
    assert [g[0] for g in got] == [topic for topic, _ in want]
    for (topic, tstr, log_t, pub_t, data), (wtopic, msg) in zip(got, want):
        assert tstr == T.topic(topic).type and log_t == pub_t == t
        check(msg, data, bytes_check=True)
    assert rec.counts == {topic: 1 for topic, _ in want}
    assert rec.message_count == len(want)


def _record_both(tmp_path, n_ticks=40):
    """Case 1 closed loop, recorded by headless.py's wire path and by the Recorder."""
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    loop = ClosedLoop(load_scenario(str(ROOT / "config/scenarios/case1_lateral_maneuver.yaml")), 2)
    (tmp_path / "wire").mkdir()
    (tmp_path / "rec").mkdir()
    pa, pb = tmp_path / "wire" / "run.mcap", tmp_path / "rec" / "run.mcap"   # same basename
    wa = BagWriter(str(pa), custom_data={"mode": "headless"})
    wb = BagWriter(str(pb), custom_data={"mode": "headless"})
    rec = Recorder(wb)
    counts = {}
    for _ in range(n_ticks):
        k = loop.k
        t_ns = C.tick_ns(k, loop.rate)
        out = loop.observe()
        items = [wire.clock_message(t_ns)] + wire.tug_messages(out.tug, t_ns) \
            + wire.plant_state_messages(out, t_ns)
        cable = k % 5 == 0
        if cable:
            items.append(wire.cable_points_message(out, t_ns))
        rec.truth(out, t_ns, clock=True, state=True, cable=cable)
        meas = loop.sense(out)
        items += wire.sensor_messages(meas, t_ns)
        rec.sensors(meas, t_ns)
        cmd, status = loop.control(meas)
        items.append(wire.surface_cmd_message(cmd, t_ns))
        rec.surface_cmd(cmd, t_ns)
        if status is not None:
            items.append(wire.status_message(status, t_ns))
            rec.status(status, t_ns)
        for topic, msg in items:
            wa.write(topic, msg, t_ns)
            counts[topic] = counts.get(topic, 0) + 1
        loop.advance(cmd)
    wa.close()
    wb.close()
    return pa, pb, counts, rec


def test_recorder_bag_reads_back_everywhere(tmp_path):
    pa, pb, counts, rec = _record_both(tmp_path)
    assert rec.counts == counts and list(rec.counts) == list(counts)
    ref = list(read_messages(str(pa)))
    got = list(read_messages(str(pb)))
    assert [(tp, t) for tp, t, _ in got] == [(tp, t) for tp, t, _ in ref]
    for (tp, _t, a), (_tp, _t2, b) in zip(ref, got):
        assert_same(a, b, tp)
    n = sum(counts.values())
    assert len(got) == n
    # rosbags
    with AnyReader([pb], default_typestore=TS) as reader:
        i = 0
        for conn, t, raw in reader.messages():
            assert conn.topic == ref[i][0] and t == ref[i][1]
            assert_same(ref[i][2], reader.deserialize(raw, conn.msgtype), conn.topic)
            i += 1
        assert i == n
    # mcap_ros2 (decodes with the schema stored in the bag)
    with open(pb, "rb") as fh:
        dec = list(make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    assert len(dec) == n
    for (_s, ch, m, d), (tp, t, r) in zip(dec, ref):
        assert ch.topic == tp and m.log_time == t
        if tp == T.TARGET_ODOM:
            assert _bits(d.pose.pose.orientation.z) == _bits(r.pose.pose.orientation.z)
            assert list(d.pose.covariance) == list(r.pose.covariance)
        if tp == T.AUTOPILOT_STATUS:
            assert [(kv.key, kv.value) for kv in d.status[0].values] == \
                [(kv.key, kv.value) for kv in r.status[0].values]
        if tp == T.CABLE_POINTS:
            assert [_bits(p.position.z) for p in d.poses] == [_bits(p.position.z) for p in r.poses]
    # same channels, schemas, statistics and rosbag2 metadata as BagWriter.write's bag
    def summary(p):
        with open(p, "rb") as fh:
            r = make_reader(fh)
            s = r.get_summary()
            meta = [(m.name, m.metadata) for m in r.iter_metadata()]
        chans = [(c.topic, c.message_encoding, c.metadata, s.schemas[c.schema_id].name,
                  s.schemas[c.schema_id].data) for c in s.channels.values()]
        st = s.statistics
        return chans, meta, (st.message_count, dict(st.channel_message_counts),
                             st.message_start_time, st.message_end_time)
    assert summary(pa) == summary(pb)


def test_write_raw_fast_path_equals_add_message(tmp_path):
    """The direct chunk path writes the very file mcap's Writer.add_message writes."""
    rng = np.random.default_rng(4)
    items = []
    for k in range(400):
        t = C.tick_ns(k, 100)
        items.append(((T.CLOCK, X.clock_cdr(t)),
                      (T.SENSOR_CABLE_ANGLE, X.cable_angle_cdr(t, *rng.normal(size=2))),
                      (T.CABLE_POINTS, X.cable_points_cdr(t, rng.normal(size=3),
                                                          rng.normal(size=(k % 7, 3)), [1, 0, 0, 0]))))
    paths = []
    for fast in (True, False):
        (tmp_path / str(fast)).mkdir()
        p = tmp_path / str(fast) / "run.mcap"       # the basename is in the rosbag2 metadata
        w = BagWriter(str(p), chunk_size=4096, max_chunk_interval_s=1e9)
        if not fast:
            w._raw_fast = False
        for k, group in enumerate(items):
            t = C.tick_ns(k, 100)
            if k % 2:
                w.write_raw_many(group, t)
            else:
                for topic, data in group:
                    w.write_raw(topic, data, t)
        assert bool(w._raw_fast) is fast
        w.close()
        paths.append(p)
    a, b = (p.read_bytes() for p in paths)
    assert a == b
    with open(paths[0], "rb") as fh:
        r = make_reader(fh)
        assert r.get_summary().statistics.chunk_count > 5
        msgs = list(r.iter_messages())                      # through the chunk/message indexes
    assert len(msgs) == 3 * len(items)
    assert [m.data for _s, _c, m in msgs] == [d for g in items for _t, d in g]
