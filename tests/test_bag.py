"""tow_msgs_py.bag: rosbag2-style MCAP, read back with rosbags and mcap_ros2, crash recovery."""
import array
import shutil
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from visualization_msgs.msg import Marker, MarkerArray

from tow_msgs_py import bag as B
from tow_msgs_py import convert as C
from tow_msgs_py import frames as F
from tow_msgs_py import qos as Q
from tow_msgs_py import topics as T
from pathlib import Path

from rclpy.serialization import deserialize_message, serialize_message


def contract_messages(k: int) -> dict:
    """One message of every contract topic for tick k (100 Hz)."""
    t = C.tick_ns(k, 100)
    rng = np.random.default_rng(k)
    q = F.quat_from_euler(0.1, 0.05 * k % 0.3, -0.2)
    nodes = rng.normal(size=(5, 3)) * 30
    marker = Marker()
    marker.header.stamp = C.stamp_from_ns(t)
    marker.header.frame_id = "map"
    marker.ns, marker.id, marker.type = "cable", k, Marker.LINE_STRIP
    marker.points = [C.cable_points_msg(t, nodes[0], nodes, q).poses[i].position for i in range(3)]
    marker.scale.x = 0.1
    marker.color.r, marker.color.a = 1.0, 1.0
    return {
        T.CLOCK: C.clock_msg(t),
        T.TUG_ODOM: C.odometry_msg(t, rng.normal(size=3), [60.0, 0, 0], [1, 0, 0, 0],
                                   [0, 0, 0.01], T.MAP, T.TUG_BASE),
        T.TUG_TRAJECTORY: C.tow_point_trajectory_msg(
            t, [(t + d, rng.normal(size=3), rng.normal(size=3), rng.normal(size=3))
                for d in (0, 5_000_000, 10_000_000)]),
        T.TARGET_ODOM: C.odometry_msg(t, rng.normal(size=3) * 100, rng.normal(size=3), q,
                                      rng.normal(size=3)),
        T.TARGET_ACCEL: C.accel_msg(t, rng.normal(size=3), rng.normal(size=3)),
        T.CABLE_POINTS: C.cable_points_msg(t, rng.normal(size=3), nodes, q),
        T.CABLE_TENSION: C.wrench_msg(t, rng.normal(size=3) * 1000),
        T.REEL_STATE: C.reel_state_msg(t, 1000.0 + k, 0.5),
        T.TARGET_SURFACES: C.surfaces_msg(t, rng.normal(size=3) * 0.1, rng.normal(size=3)),
        T.SCENE: MarkerArray(markers=[marker]),
        T.SENSOR_IMU: C.imu_msg(t, rng.normal(size=3), rng.normal(size=3)),
        T.SENSOR_VERTICAL_GYRO: C.vertical_gyro_msg(t, 0.1, 0.2),
        T.SENSOR_TENSION: C.wrench_msg(t, rng.normal(size=3), None, T.TUG_BASE),
        T.SENSOR_CABLE_ANGLE: C.cable_angle_msg(t, 0.01 * k, 1.2),
        T.SURFACE_CMD: C.surface_cmd_msg(t, rng.normal(size=3) * 0.1),
        T.AUTOPILOT_STATUS: C.diagnostic_array_msg(t, [{"name": "ap", "level": "OK",
                                                        "message": "scas", "values": {"k": k}}]),
        T.AUTOPILOT_COMMAND: C.autopilot_command_msg("stationkeep", phi_t_rad=0.0,
                                                     theta_t_rad=1.1),
        T.DIAGNOSTICS: C.diagnostic_array_msg(t, [{"name": "plant", "level": "WARN",
                                                   "message": "late"}]),
        T.FAULTS: C.diagnostic_array_msg(t, [{"name": "vg_bias", "level": "WARN", "message": "active",
                                              "hardware_id": "sensors.vertical_gyro",
                                              "values": {"kind": "bias", "value": 0.01}}]),
    }


def same_values(ref, other, path="msg"):
    """Compare an rclpy message with a decoded one from another library, field by field."""
    if hasattr(ref, "get_fields_and_field_types"):
        for f in ref.get_fields_and_field_types():
            same_values(getattr(ref, f), getattr(other, f), f"{path}.{f}")
        return
    if isinstance(ref, (list, tuple)) and ref and hasattr(ref[0], "get_fields_and_field_types"):
        assert len(ref) == len(other), path
        for i, (a, b) in enumerate(zip(ref, other)):
            same_values(a, b, f"{path}[{i}]")
        return
    if isinstance(ref, bytes) and len(ref) == 1:
        ref = ref[0]
    if isinstance(other, bytes) and len(other) == 1:
        other = other[0]
    if isinstance(ref, (bytes, array.array)):
        ref = list(ref)
    if isinstance(other, (bytes, array.array)):
        other = list(other)
    if isinstance(ref, (np.ndarray, list, tuple)) or isinstance(other, (np.ndarray, list, tuple)):
        assert np.array_equal(np.asarray(ref, dtype=object if not len(ref) else None),
                              np.asarray(other)), path
        return
    assert ref == other, (path, ref, other)


def write_full_bag(path, ticks=20, **kw):
    sent = []
    with B.BagWriter(str(path), **kw) as w:
        for k in range(ticks):
            for topic, msg in contract_messages(k).items():
                t = C.tick_ns(k, 100)
                if topic in (T.TARGET_ODOM, T.REEL_STATE) and k % 2:   # the bytes path too
                    w.write(topic, serialize_message(msg), t)
                else:
                    w.write(topic, msg, t)
                sent.append((topic, t, msg))
    return sent


@pytest.fixture(scope="module")
def full_bag(tmp_path_factory):
    p = tmp_path_factory.mktemp("bag") / "run.mcap"
    return p, write_full_bag(p, chunk_size=16 * 1024)


def test_read_messages_round_trip(full_bag):
    path, sent = full_bag
    got = list(B.read_messages(str(path)))
    assert len(got) == len(sent)
    for (t1, ts1, m1), (t2, ts2, m2) in zip(sent, got):
        assert (t1, ts1) == (t2, ts2) and m1 == m2
    only = list(B.read_messages(str(path), topics=[T.CLOCK]))
    assert len(only) == 20 and all(t == T.CLOCK for t, _, _ in only)


def test_rosbag2_layout(full_bag):
    path, sent = full_bag
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        header = reader.get_header()
        summary = reader.get_summary()
        metas = list(reader.iter_metadata())
    assert header.profile == "ros2"
    assert summary.statistics.message_count == len(sent)
    assert len(summary.chunk_indexes) > 1
    assert all(ci.compression == "" for ci in summary.chunk_indexes)
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == {t.type for t in T.TOPICS}
    assert all(s.encoding == "ros2msg" for s in schemas.values())
    odo = schemas["nav_msgs/msg/Odometry"].data.decode()
    assert odo == B.message_definition("nav_msgs/msg/Odometry")
    assert ("\n" + "=" * 80 + "\nMSG: std_msgs/Header\n") in odo
    assert "\nMSG: builtin_interfaces/Time\n" in odo and odo.count("MSG: geometry_msgs/Vector3\n") == 1
    chans = {c.topic: c for c in summary.channels.values()}
    assert set(chans) == set(T.CONTRACT_TOPICS)
    for name, c in chans.items():
        assert c.message_encoding == "cdr"
        assert c.metadata["offered_qos_profiles"] == \
            Q.offered_qos_profiles_yaml(T.topic(name).qos)
        assert c.metadata["topic_type_hash"].startswith("RIHS01_")
    assert yaml.safe_load(chans[T.AUTOPILOT_COMMAND].metadata["offered_qos_profiles"])[0][
        "durability"] == "transient_local"
    # rosbag2 metadata: empty record at open, final one at close
    assert [m.name for m in metas] == ["rosbag2", "rosbag2"]
    first = yaml.safe_load(metas[0].metadata["serialized_metadata"])
    final = yaml.safe_load(metas[-1].metadata["serialized_metadata"])
    assert first["message_count"] == 0 and first["topics_with_message_count"] == []
    assert final["version"] == 9 and final["storage_identifier"] == "mcap"
    assert final["message_count"] == len(sent) and final["ros_distro"] == "jazzy"
    assert final["starting_time"]["nanoseconds_since_epoch"] == 0
    assert final["duration"]["nanoseconds"] == C.tick_ns(19, 100)
    assert final["relative_file_paths"] == ["run.mcap"]
    counts = {d["topic_metadata"]["name"]: d["message_count"]
              for d in final["topics_with_message_count"]}
    assert counts == {t: 20 for t in T.CONTRACT_TOPICS}
    tm = final["topics_with_message_count"][0]["topic_metadata"]
    assert tm["serialization_format"] == "cdr" and tm["offered_qos_profiles"][0]["depth"] == 0


def test_rosbags_reads_values(full_bag):
    path, sent = full_bag
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([Path(path)], default_typestore=store) as reader:
        assert {c.topic for c in reader.connections} == set(T.CONTRACT_TOPICS)
        for c in reader.connections:
            assert c.msgtype == T.topic(c.topic).type
            assert c.ext.offered_qos_profiles[0].reliability.name.lower() == "reliable"
        got = [(c.topic, ts, reader.deserialize(raw, c.msgtype))
               for c, ts, raw in reader.messages()]
    assert len(got) == len(sent)
    key = lambda x: (x[1], x[0])  # noqa: E731  (rosbags orders by time)
    for (t1, ts1, m1), (t2, ts2, m2) in zip(sorted(sent, key=key), sorted(got, key=key)):
        assert (t1, ts1) == (t2, ts2)
        same_values(m1, m2, t1)


def test_mcap_ros2_decoder_reads_values(full_bag):
    path, sent = full_bag
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        got = [(ch.topic, m.log_time, dec) for _, ch, m, dec in reader.iter_decoded_messages()]
    assert len(got) == len(sent)
    for (t1, ts1, m1), (t2, ts2, m2) in zip(sent, got):
        assert (t1, ts1) == (t2, ts2)
        same_values(m1, m2, t1)


def test_explicit_topic_and_errors(tmp_path):
    from std_msgs.msg import String
    p = tmp_path / "x.mcap"
    with B.BagWriter(str(p)) as w:
        w.add_topic("/extra", "std_msgs/msg/String", qos="status")
        w.write("/extra", String(data="hi"), 5)
        w.write("/inferred", String(data="yo"), 6)          # type inferred from the message
        with pytest.raises(KeyError):
            w.write("/unknown_raw", b"\x00\x01\x00\x00", 7)
        with pytest.raises(ValueError):
            w.add_topic("/extra", "std_msgs/msg/Bool")
        with pytest.raises(TypeError):
            w.write(T.CLOCK, String(data="not a clock"), 9)
    assert [(t, m.data) for t, _, m in B.read_messages(str(p))] == [("/extra", "hi"),
                                                                     ("/inferred", "yo")]
    with pytest.raises(ValueError):
        w.write("/extra", String(), 8)                      # closed


def test_truncated_files_read_and_recover(full_bag, tmp_path):
    path, sent = full_bag
    data = Path(path).read_bytes()
    store = get_typestore(Stores.ROS2_JAZZY)
    prev = -1
    for frac in (0.05, 0.31, 0.5, 0.77, 0.97):
        cut = tmp_path / f"cut{frac}.mcap"
        cut.write_bytes(data[: int(len(data) * frac)])
        msgs = list(B.read_messages(str(cut)))
        assert prev <= len(msgs) <= len(sent)
        prev = len(msgs)
        for (t1, ts1, m1), (t2, ts2, m2) in zip(sent, msgs):
            assert (t1, ts1) == (t2, ts2) and m1 == m2
        out = tmp_path / f"rec{frac}.mcap"
        info = B.recover(str(cut), str(out))
        assert info["messages"] == len(msgs) and not info["complete"]
        if msgs:
            with AnyReader([out], default_typestore=store) as r:
                assert sum(1 for _ in r.messages()) == len(msgs)
    assert prev > 0
    # a complete file recovers to the same messages
    info = B.recover(str(path), str(tmp_path / "same.mcap"))
    assert info["complete"] and info["messages"] == len(sent)


CHILD = textwrap.dedent("""
    import sys, time
    from tow_msgs_py import bag as B, convert as C
    path, n = sys.argv[1], int(sys.argv[2])
    w = B.BagWriter(path, chunk_size=8192, max_chunk_interval_s=1e9)
    for k in range(n):
        w.write("/clock", C.clock_msg(C.tick_ns(k, 100)), C.tick_ns(k, 100))
        w.write("/tow/reel/state", C.reel_state_msg(C.tick_ns(k, 100), 100.0 + k, 1.0),
                C.tick_ns(k, 100))
    print("written", flush=True)
    time.sleep(60)   # killed here: the open chunk is never finished
""")


def test_sigkill_mid_run(tmp_path):
    p = tmp_path / "killed.mcap"
    n = 2000
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(p), str(n)],
                            stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.strip() == "written"
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL
    msgs = list(B.read_messages(str(p)))
    # every message read is intact and in order; only the open chunk (<= 8 KiB) is lost
    assert 0 < len(msgs) <= 2 * n
    expected = []
    for k in range(n):
        expected.append(C.clock_msg(C.tick_ns(k, 100)))
        expected.append(C.reel_state_msg(C.tick_ns(k, 100), 100.0 + k, 1.0))
    rec_bytes = [31 + len(serialize_message(m)) for m in expected]   # MCAP message records
    lost = sum(rec_bytes[len(msgs):])
    assert lost <= 8192 + max(rec_bytes), lost
    for i, (topic, t, m) in enumerate(msgs):
        k = i // 2
        assert t == C.tick_ns(k, 100)
        if topic == "/tow/reel/state":
            assert m.position[0] == 100.0 + k
    out = tmp_path / "recovered.mcap"
    info = B.recover(str(p), str(out))
    assert info["messages"] == len(msgs) and not info["complete"]
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([out], default_typestore=store) as r:
        got = [(c.topic, ts) for c, ts, _ in r.messages()]
    assert sorted(got) == sorted((tp, t) for tp, t, _ in msgs)
    assert list(B.read_messages(str(out))) == msgs        # every message, in order, intact


def test_canonical_cdr_trims_only_padding():
    from sensor_msgs.msg import JointState
    m = C.reel_state_msg(0, 1000.0, 0.5)                 # empty trailing float64[] effort
    raw = serialize_message(m)
    can = B.canonical_cdr(raw, JointState)
    assert len(can) == len(raw) - 4 and deserialize_message(can, JointState) == m
    store = get_typestore(Stores.ROS2_JAZZY)
    assert store.deserialize_cdr(can, "sensor_msgs/msg/JointState").position[0] == 1000.0
    full = C.joint_state_msg(0, ["reel"], [1.0], [2.0], [3.0])
    assert B.canonical_cdr(serialize_message(full), JointState) == serialize_message(full)


def test_time_based_chunk_flush(tmp_path):
    p = tmp_path / "slow.mcap"
    w = B.BagWriter(str(p), chunk_size=1 << 20, max_chunk_interval_s=0.05)
    w.write("/clock", C.clock_msg(0), 0)
    import time
    time.sleep(0.08)
    w.write("/clock", C.clock_msg(1), 1)      # the interval elapsed: both are flushed now
    assert len(list(B.read_messages(str(p)))) == 2
    w.close()
    assert len(list(B.read_messages(str(p)))) == 2


def test_fast_message_index_bytes_equal_mcap():
    """The one-pack MessageIndex.write gives mcap's bytes."""
    import random

    from mcap.data_stream import RecordBuilder
    from mcap.records import MessageIndex

    from tow_msgs_py.bag import _FastMessageIndex
    rnd = random.Random(5)
    for k in (0, 1, 7, 300):
        recs = [(rnd.randrange(2**63), rnd.randrange(2**40)) for _ in range(k)]
        cid = rnd.randrange(2**16)
        a, b = RecordBuilder(), RecordBuilder()
        MessageIndex(channel_id=cid, records=recs).write(a)
        _FastMessageIndex(channel_id=cid, records=recs).write(b)
        assert a.end() == b.end()
