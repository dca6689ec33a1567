"""tow_msgs_py.fastcdr_decode (direct CDR decoding for the nodes' raw subscriptions) and the
tow point trajectory encoder fastcdr.tow_point_trajectory_cdr.

Reference: ``rclpy.serialization.deserialize_message`` (+ the tow_msgs_py.convert parser) of the
same bytes - both rclpy's own serialisation (Fast CDR, uninitialised padding) and the canonical
bytes of tow_msgs_py.fastcdr.  Floats are compared bit for bit.
"""
import math
import struct

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from test_fastcdr import SPECIAL, _stamp, _vec, assert_same, cases, check

from tow_msgs_py import convert as C
from tow_msgs_py import fastcdr as X
from tow_msgs_py import fastcdr_decode as D
from tow_msgs_py import frames as F
from tow_msgs_py import topics as T


# --------------------------------------------------------------------------- comparison
def same(a, b, path="d"):
    """Recursive equality; floats (also inside arrays) bit for bit."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{path}: keys {set(a) ^ set(b)}"
        for k in a:
            same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), path
        assert a.shape == b.shape and a.dtype == b.dtype, f"{path}: {a.shape}/{a.dtype} vs {b.shape}/{b.dtype}"
        assert np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes(), f"{path}: {a!r} != {b!r}"
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert struct.pack("<d", a) == struct.pack("<d", b), f"{path}: {a!r} != {b!r}"
    else:
        assert a == b and type(a) is type(b) or (isinstance(a, (bool, np.bool_)) and bool(a) == bool(b)), \
            f"{path}: {a!r} ({type(a)}) != {b!r} ({type(b)})"


def outcome(fn, *args):
    try:
        return ("ok", fn(*args))
    except Exception as exc:  # noqa: BLE001
        return ("err", exc)


def check_parse(ref_parse, fast_parse, cls, data, *extra):
    ref = outcome(lambda: ref_parse(deserialize_message(data, cls), *extra))
    got = outcome(lambda: fast_parse(data, *extra))
    if ref[0] == "err":
        assert got[0] == "err", f"convert raised {ref[1]!r}, fastcdr_decode returned {got[1]!r}"
        assert isinstance(got[1], ValueError) and isinstance(ref[1], (ValueError, IndexError)), \
            (ref[1], got[1])
        if isinstance(ref[1], C.SurfaceCmdError):
            assert isinstance(got[1], C.SurfaceCmdError) and got[1].reason == ref[1].reason
        return
    assert got[0] == "ok", f"fastcdr_decode raised {got[1]!r}"
    same(ref[1], got[1])


def both_encodings(msg, fast: bytes | None = None):
    """rclpy's bytes of ``msg`` and (when given) the fastcdr bytes."""
    out = [serialize_message(msg)]
    if fast is not None:
        out.append(fast)
    return out


# --------------------------------------------------------------------------- trajectory samples
def traj_cases(rng):
    out = []
    for i in range(20):
        t = _stamp(rng, i) if i < 8 else int(rng.integers(0, 10 ** 12))
        t = max(t, 0) if i != 4 else t
        n = [0, 1, 11, 5][i] if i < 4 else int(rng.integers(0, 14))
        ts = t
        samples = []
        for j in range(n):
            ts += int(rng.integers(0, 3_000_000)) if j else int(rng.integers(0, 3))
            samples.append((ts, _vec(rng, i + j), _vec(rng, i + j + 1) * 3, _vec(rng, i + j + 2)))
        fr = [T.MAP, "", "abcdefg", "é"][i % 4]
        out.append((t, samples, fr))
    return out


@pytest.mark.parametrize("bytes_check", [False, True])
def test_tow_point_trajectory_cdr_exact(bytes_check):
    rng = np.random.default_rng(11)
    for k, (t, samples, fr) in enumerate(traj_cases(rng)):
        if bytes_check and (k > 6 or len(samples) > 6):
            continue                          # the byte-flip check is slow on long buffers
        ref = C.tow_point_trajectory_msg(t, samples, fr)
        fast = X.tow_point_trajectory_cdr(t, samples, fr)
        check(ref, fast, bytes_check)


def test_tow_point_trajectory_cdr_real_tug():
    """The tug node's samples of Case 1 (stage times of an RK4 period)."""
    from tow_sim.core.atmosphere import G0
    from tow_sim.core.config import load_scenario
    from tow_sim.core.tug import Tug
    from tow_sim.nodes.common import tug_samples
    from tow_msgs_py.convert import tick_ns
    cfg = load_scenario(str(T.__file__).replace("src/tow_msgs_py/tow_msgs_py/topics.py",
                                                "config/scenarios/case1_lateral_maneuver.yaml"))
    tug = Tug(cfg.tug, G0)
    for k in (0, 1, 57, 999):
        s = tug_samples(tug, cfg, k)
        t = tick_ns(k, cfg.sim.control_rate_hz)
        check(C.tow_point_trajectory_msg(t, s), X.tow_point_trajectory_cdr(t, s), False)
        same(C.parse_tow_point_trajectory(C.tow_point_trajectory_msg(t, s)),
             D.parse_tow_point_trajectory(X.tow_point_trajectory_cdr(t, s)))


def test_tow_point_trajectory_cdr_bad_inputs_raise_alike():
    v = np.zeros(3)
    bad = [(1.5, [(2, v, v, v)]), (10, [(5, v, v, v)]), (10, [(12, v, v, v), (11, v, v, v)]),
           (10, [(12.0, v, v, v)]), (10, [(12, np.zeros(2), v, v)]), (True, [])]
    for t, s in bad:
        with pytest.raises(Exception) as ref:
            C.tow_point_trajectory_msg(t, s)
        with pytest.raises(Exception) as got:
            X.tow_point_trajectory_cdr(t, s)
        assert type(got.value) is type(ref.value), (t, s, ref.value, got.value)


# --------------------------------------------------------------------------- parsers
PARSERS = {
    "clock": ("rosgraph_msgs/msg/Clock", C.parse_clock, D.parse_clock),
    "odometry": ("nav_msgs/msg/Odometry", C.parse_odometry, D.parse_odometry),
    "accel": ("geometry_msgs/msg/AccelStamped", C.parse_accel, D.parse_accel),
    "cable_points": ("geometry_msgs/msg/PoseArray", C.parse_cable_points, D.parse_cable_points),
    "wrench": ("geometry_msgs/msg/WrenchStamped", C.parse_wrench, D.parse_wrench),
    "joint_state": ("sensor_msgs/msg/JointState", C.parse_joint_state, D.parse_joint_state),
    "reel_state": ("sensor_msgs/msg/JointState", C.parse_reel_state, D.parse_reel_state),
    "surfaces": ("sensor_msgs/msg/JointState", C.parse_surfaces, D.parse_surfaces),
    "surface_cmd": ("sensor_msgs/msg/JointState", C.parse_surface_cmd, D.parse_surface_cmd),
    "imu": ("sensor_msgs/msg/Imu", C.parse_imu, D.parse_imu),
    "vertical_gyro": ("sensor_msgs/msg/Imu", C.parse_vertical_gyro, D.parse_vertical_gyro),
    "cable_angle": ("geometry_msgs/msg/Vector3Stamped", C.parse_cable_angle, D.parse_cable_angle),
    "diagnostic_array": ("diagnostic_msgs/msg/DiagnosticArray", C.parse_diagnostic_array,
                         D.parse_diagnostic_array),
}


@pytest.mark.parametrize("name", sorted(PARSERS))
def test_parsers_equal_convert_on_rclpy_bytes(name):
    """Builder inputs of test_fastcdr (special floats, stamps, frames, lengths): the parser of
    rclpy's and of fastcdr's bytes = convert's parser of the deserialised message."""
    type_str, ref_parse, fast_parse = PARSERS[name]
    cls = T.msg_class(type_str)
    rng = np.random.default_rng(5)
    builder = getattr(C, f"{name}_msg")
    encoder = getattr(X, f"{name}_cdr")
    n = 0
    for args, kw in cases(name, rng):
        try:
            msg = builder(*args, **kw)
        except (ValueError, TypeError):
            continue
        for data in both_encodings(msg, encoder(*args, **kw)):
            check_parse(ref_parse, fast_parse, cls, data)
            n += 1
    assert n >= 20


def test_parsers_of_every_joint_state_case():
    """Reel state, surfaces and surface command parsers on every JointState case (most are
    invalid for them: the same exception, SurfaceCmdError with the same reason)."""
    cls = T.msg_class("sensor_msgs/msg/JointState")
    rng = np.random.default_rng(8)
    msgs = [C.joint_state_msg(*a, **kw) for a, kw in cases("joint_state", rng)]
    names = [["aileron", "elevator", "rudder"], ["rudder", "aileron", "elevator"],
             ["aileron", "aileron", "rudder"], ["aileron", "elevator"], ["reel"]]
    for nm in names:
        for lens in [(len(nm), 0, 0), (len(nm), len(nm), 0), (len(nm), 1, 0), (2, 0, 0),
                     (len(nm), len(nm), len(nm)), (len(nm), 0, 2)]:
            pos = rng.normal(size=lens[0])
            if lens == (2, 0, 0):
                pos = np.array([math.nan, 1.0])
            msgs.append(C.joint_state_msg(7, nm, pos, rng.normal(size=lens[1]),
                                          rng.normal(size=lens[2])))
    m = C.surface_cmd_msg(30, [0.1, math.inf, 0.0])
    msgs.append(m)
    for msg in msgs:
        data = serialize_message(msg)
        for ref, fast in ((C.parse_reel_state, D.parse_reel_state),
                          (C.parse_surfaces, D.parse_surfaces),
                          (C.parse_surface_cmd, D.parse_surface_cmd)):
            check_parse(ref, fast, cls, data)
        check_parse(C.parse_surface_cmd, D.parse_surface_cmd, cls, data, 7)
        check_parse(C.parse_surface_cmd, D.parse_surface_cmd, cls, data, 8)


def test_tow_point_trajectory_parser():
    cls = T.msg_class("trajectory_msgs/msg/MultiDOFJointTrajectory")
    rng = np.random.default_rng(3)
    for t, samples, fr in traj_cases(rng):
        msg = C.tow_point_trajectory_msg(t, samples, fr)
        for data in both_encodings(msg, X.tow_point_trajectory_cdr(t, samples, fr)):
            check_parse(C.parse_tow_point_trajectory, D.parse_tow_point_trajectory, cls, data)
            assert_same(deserialize_message(data, cls), D.decode_tow_point_trajectory(data))
    # other joint names, several transforms/twists per point, rotations, an empty point
    from geometry_msgs.msg import Transform, Twist, Vector3
    from trajectory_msgs.msg import MultiDOFJointTrajectoryPoint
    msg = C.tow_point_trajectory_msg(5, [(5, np.ones(3), np.ones(3), np.ones(3))])
    pt = msg.points[0]
    pt.transforms = [Transform(), Transform()]
    pt.transforms[1].rotation.x = 0.5
    pt.velocities = [Twist(linear=Vector3(x=1.0, y=-2.0, z=3.0), angular=Vector3(z=0.25)),
                     Twist()]
    msg.points = [pt, MultiDOFJointTrajectoryPoint(transforms=[Transform()], velocities=[Twist()],
                                                   accelerations=[Twist(), Twist(), Twist()])]
    data = serialize_message(msg)
    check_parse(C.parse_tow_point_trajectory, D.parse_tow_point_trajectory, cls, data)
    assert_same(deserialize_message(data, cls), D.decode_tow_point_trajectory(data))
    for jn in (["tow_point", "x"], [], ["tow"]):
        msg.joint_names = jn
        check_parse(C.parse_tow_point_trajectory, D.parse_tow_point_trajectory, cls,
                    serialize_message(msg))
    msg.joint_names = ["tow_point"]
    msg.points = [MultiDOFJointTrajectoryPoint()]
    check_parse(C.parse_tow_point_trajectory, D.parse_tow_point_trajectory, cls,
                serialize_message(msg))


def test_views_equal_rclpy_messages():
    """decode_* views hold rclpy's field values (assert_same of test_fastcdr)."""
    rng = np.random.default_rng(9)
    for args, kw in cases("joint_state", rng):
        data = serialize_message(C.joint_state_msg(*args, **kw))
        assert_same(deserialize_message(data, T.msg_class("sensor_msgs/msg/JointState")),
                    D.decode_joint_state(data))
    for args, kw in cases("diagnostic_array", rng):
        for data in both_encodings(C.diagnostic_array_msg(*args, **kw),
                                   X.diagnostic_array_cdr(*args, **kw)):
            assert_same(deserialize_message(data, T.msg_class("diagnostic_msgs/msg/DiagnosticArray")),
                        D.decode_diagnostic_array(data))
    for args, kw in cases("clock", rng):
        data = X.clock_cdr(*args)
        assert_same(deserialize_message(data, T.msg_class("rosgraph_msgs/msg/Clock")), D.decode_clock(data))
        assert D.decode_header_stamp_ns(data) == C.parse_clock(
            deserialize_message(data, T.msg_class("rosgraph_msgs/msg/Clock")))["t_ns"]
    from std_msgs.msg import String
    for s in ["", "x", "é€😀", "a\0b", '{"mode": "off"}']:
        data = serialize_message(String(data=s))
        assert_same(deserialize_message(data, String), D.decode_string(data))


def test_autopilot_command_parser():
    from std_msgs.msg import String
    for text in ['{"mode": "off"}', '{"mode": "maneuver", "phi_t_rad": 0.1, "theta_t_rad": 0.2, '
                 '"maneuver_time_s": 3}', '{"mode": "x"}', "not json", '{"mode": "scas", '
                 '"scas": {"roll": false}}']:
        data = serialize_message(String(data=text))
        ref = outcome(C.parse_autopilot_command, deserialize_message(data, String))
        got = outcome(D.parse_autopilot_command, data)
        assert ref[0] == got[0]
        if ref[0] == "ok":
            same(ref[1], got[1])
        else:
            assert type(ref[1]) is type(got[1])


def test_strings_as_rclpy_decodes_them():
    """Invalid UTF-8 (replaced) and bytes after a NUL (cut) in a frame id, patched into the bytes."""
    cls = T.msg_class("geometry_msgs/msg/Vector3Stamped")
    base = X.cable_angle_cdr(12, 0.5, -0.25, frame_id="abcdefg")
    i = base.index(b"abcdefg")
    for patch in (b"\xff\xfeabcde", b"ab\0cdef", b"\xc3(\xe2\x82z\x80\x80", b"\0\0\0\0\0\0\0"):
        data = base[:i] + patch + base[i + 7:]
        check_parse(C.parse_cable_angle, D.parse_cable_angle, cls, data)


def test_truncated_and_foreign_buffers_raise_value_error():
    rng = np.random.default_rng(2)
    bufs = [X.odometry_cdr(1, rng.normal(size=3), rng.normal(size=3), rng.normal(size=4),
                           rng.normal(size=3)),
            X.cable_points_cdr(1, rng.normal(size=3), rng.normal(size=(4, 3)), rng.normal(size=4)),
            X.imu_cdr(1, rng.normal(size=3), rng.normal(size=3)),
            X.tow_point_trajectory_cdr(1, [(1, np.ones(3), np.ones(3), np.ones(3))] * 3),
            X.surface_cmd_cdr(1, [0.1, 0.2, 0.3]), X.diagnostic_array_cdr(1, [{"name": "a"}])]
    fns = [D.parse_odometry, D.parse_cable_points, D.parse_imu, D.parse_tow_point_trajectory,
           D.parse_surface_cmd, D.parse_diagnostic_array]
    for data, fn in zip(bufs, fns):
        fn(data)
        for cut in range(0, len(data) - 1, max(1, len(data) // 40)):
            with pytest.raises(ValueError):
                fn(data[:cut])
        with pytest.raises(ValueError):
            fn(b"\x00\x07\x00\x00" + data[4:])         # XCDR2: not plain CDR


def test_big_endian_buffers():
    """Plain CDR big endian (never written by Fast DDS on x86, accepted all the same): the
    little-endian buffer with every primitive byte-swapped decodes to the same values."""
    data_le = X.wrench_cdr(5_000_000_001, [1.0, -2.0, 3.5], [0.25, 0.0, -0.0], T.TUG_BASE)
    S = struct.Struct
    sec, nsec, n = S("<iII").unpack_from(data_le, 4)
    be = b"\x00\x00\x00\x00" + S(">iII").pack(sec, nsec, n) + data_le[16:16 + n]
    pad = -(len(be) - 4) % 8
    be += bytes(pad) + S(">6d").pack(*S("<6d").unpack_from(data_le, len(data_le) - 48))
    same(D.parse_wrench(data_le), D.parse_wrench(be))


def test_quaternion_normalisation_order_matches_frames():
    rng = np.random.default_rng(4)
    qs = list(rng.normal(size=(4000, 4)) * 10.0 ** rng.uniform(-150, 150, size=(4000, 1)))
    qs += [np.array(q) for q in ([1e-200, 1e-200, 3e-201, 0.0], [1e200, 1e200, -1e199, 5e199])]
    for q in qs:
        w, x, y, z = q.tolist()
        try:
            ref = F.quat_to_rotmat(F.quat_enu_flu_to_ned_frd(q))
        except ValueError:
            with pytest.raises(ValueError):
                D._rotmat(*D._enu_flu_to_ned_frd(w, x, y, z))
            continue
        got = D._rotmat(*D._enu_flu_to_ned_frd(w, x, y, z))
        assert ref.tobytes() == got.tobytes()
        assert F.quat_enu_flu_to_ned_frd(q).tobytes() == np.array(D._enu_flu_to_ned_frd(w, x, y, z)).tobytes()


def test_special_values_in_every_parsed_field():
    """NaN/inf/-0.0/subnormals through every float field of the truth and sensor parsers."""
    for i in range(0, len(SPECIAL) - 2):
        v = np.array(SPECIAL[i:i + 3])
        msgs = [
            (C.accel_msg(1, v, v[::-1]), C.parse_accel, D.parse_accel),
            (C.wrench_msg(1, v, v[::-1], T.MAP), C.parse_wrench, D.parse_wrench),
            (C.wrench_msg(1, v, None, T.TUG_BASE), C.parse_wrench, D.parse_wrench),
            (C.imu_msg(1, v, v[::-1], gyro_cov_frd=np.outer(v, v[::-1])), C.parse_imu, D.parse_imu),
            (C.cable_angle_msg(1, v[0], v[1]), C.parse_cable_angle, D.parse_cable_angle),
            (C.cable_points_msg(1, v, np.vstack([v, v[::-1]]), [1.0, 0.0, 0.0, 0.0]),
             C.parse_cable_points, D.parse_cable_points),
        ]
        for msg, ref, fast in msgs:
            check_parse(ref, fast, type(msg), serialize_message(msg))


def test_lean_variants():
    """parse_imu(covariances=False) and tow_point_samples: the same values as the full parsers."""
    rng = np.random.default_rng(21)
    for args, kw in cases("imu", rng):
        data = X.imu_cdr(*args, **kw)
        full = D.parse_imu(data)
        lean = D.parse_imu(data, covariances=False)
        same({k: v for k, v in full.items() if not k.endswith("_cov_frd")}, lean)
    for t, samples, fr in traj_cases(rng):
        data = X.tow_point_trajectory_cdr(t, samples, fr)
        t2, fr2, got = D.tow_point_samples(data)
        ref = C.parse_tow_point_trajectory(deserialize_message(data, T.msg_class(
            "trajectory_msgs/msg/MultiDOFJointTrajectory")))
        assert (t2, fr2) == (ref["t_ns"], ref["frame_id"])
        same([(ts, np.array(p), np.array(v), np.array(a)) for ts, p, v, a in got], ref["samples"])


# --------------------------------------------------------------------------- marker array
def _marker_array_msg(markers):
    """The rclpy MarkerArray of marker_array_cdr's dicts (the reference)."""
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker, MarkerArray
    out = []
    for d in markers:
        m = Marker()
        m.header.stamp = C.stamp_from_ns(d.get("t_ns", 0))
        m.header.frame_id = d.get("frame_id", "")
        m.ns, m.id, m.type, m.action = d.get("ns", ""), d.get("id", 0), d.get("type", 0), d.get("action", 0)
        px, py, pz, qx, qy, qz, qw = d.get("pose", (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0))
        m.pose.position.x, m.pose.position.y, m.pose.position.z = px, py, pz
        m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = qx, qy, qz, qw
        m.scale.x, m.scale.y, m.scale.z = d.get("scale", (0.0, 0.0, 0.0))
        m.color.r, m.color.g, m.color.b, m.color.a = d.get("color", (0.0, 0.0, 0.0, 0.0))
        m.points = [Point(x=a, y=b, z=c) for a, b, c in d.get("points", ())]
        m.text = d.get("text", "")
        out.append(m)
    return MarkerArray(markers=out)


@pytest.mark.parametrize("bytes_check", [False, True])
def test_marker_array_cdr_exact(bytes_check):
    rng = np.random.default_rng(17)
    for i in range(12):
        n = [0, 1, 3, 2][i] if i < 4 else int(rng.integers(0, 4))
        markers = []
        for j in range(n):
            npts = [0, 1, 7][(i + j) % 3]
            v = np.array(SPECIAL[(i + j) % 8:(i + j) % 8 + 3])
            markers.append({
                "t_ns": _stamp(rng, (i + j) % 10), "frame_id": ["map", "", "é"][j % 3],
                "ns": ["tug", "cable", "x" * j][j % 3], "id": int(rng.integers(-5, 5)),
                "type": int(rng.integers(0, 12)), "action": int(rng.integers(0, 4)),
                "pose": tuple(rng.normal(size=7)) if j % 2 else (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
                "scale": tuple(v), "color": tuple(rng.uniform(0, 1, size=4)) if i % 2 else (1e-46, 3.4e38, -0.0, 0.1),
                "points": [tuple(rng.normal(size=3) * 100) for _ in range(npts)],
                "text": "hello"[: (i + j) % 6]})
        if bytes_check and sum(len(m["points"]) for m in markers) > 8:
            continue
        check(_marker_array_msg(markers), X.marker_array_cdr(markers), bytes_check)


def test_scene_cdr_equals_the_rclpy_scene_message():
    """The plant's /tow/scene: scene_cdr = rclpy serialisation of scene_message (Case 1 outputs)."""
    import dataclasses
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    from tow_sim.nodes.plant_node import scene_cdr, scene_message
    cfg = load_scenario(str(T.__file__).replace("src/tow_msgs_py/tow_msgs_py/topics.py",
                                                "config/scenarios/case1_lateral_maneuver.yaml"))
    pcfg = dataclasses.replace(cfg, sensors=None, autopilot=None,
                               controls=dataclasses.replace(cfg.controls, mode="fixed"))
    loop = ClosedLoop(pcfg, cfg.seed)
    for k in range(3):
        out = loop.observe()
        t = C.tick_ns(k, 100.0)
        check(scene_message(out, t, cfg.vehicle.length_m), scene_cdr(out, t, cfg.vehicle.length_m),
              k == 0)
        loop.advance(loop.trim.commands.copy())
