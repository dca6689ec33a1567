"""tow_msgs_py.convert / topics / qos: round trips for every contract message, table checks."""
import ast
import json
import pathlib
import re

import numpy as np
import pytest

import tow_msgs_py
from tow_msgs_py import convert as C
from tow_msgs_py import frames as F
from tow_msgs_py import qos as Q
from tow_msgs_py import topics as T

RNG = np.random.default_rng(7)
PKG = pathlib.Path(tow_msgs_py.__file__).parent
DOC = pathlib.Path(__file__).resolve().parents[1] / "docs" / "interfaces.md"


def flat(msg, prefix=""):
    """Message -> {dotted field: python value} (sequences of messages expanded)."""
    out = {}
    if hasattr(msg, "get_fields_and_field_types"):
        for f in msg.get_fields_and_field_types():
            out.update(flat(getattr(msg, f), f"{prefix}{f}."))
    elif isinstance(msg, (list, tuple)) or (isinstance(msg, np.ndarray) and msg.dtype == object):
        out[prefix + "len"] = len(msg)
        for i, m in enumerate(msg):
            out.update(flat(m, f"{prefix}{i}."))
    elif isinstance(msg, np.ndarray) or hasattr(msg, "tolist"):
        out[prefix[:-1]] = np.asarray(msg).tolist()
    else:
        out[prefix[:-1]] = msg
    return out


def assert_msg_close(a, b, tol=1e-12):
    fa, fb = flat(a), flat(b)
    assert fa.keys() == fb.keys()
    for k in fa:
        va, vb = fa[k], fb[k]
        if isinstance(va, float) or (isinstance(va, list) and va and isinstance(va[0], float)):
            assert np.allclose(va, vb, atol=tol, rtol=tol), (k, va, vb)
        else:
            assert va == vb, (k, va, vb)


def rq():
    q = RNG.normal(size=4)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def rv(scale=10.0):
    return RNG.normal(size=3) * scale


# --------------------------------------------------------------------------- time
def test_time_helpers_exact():
    for ns in [0, 1, 999_999_999, 1_000_000_000, 123_456_789_012_345, -5]:
        assert C.ns_from_stamp(C.stamp_from_ns(ns)) == ns
        assert C.ns_from_duration(C.duration_from_ns(ns)) == ns
    assert C.time_ns(0.01) == 10_000_000 and C.time_ns(1.0 / 3) == 333_333_333
    assert C.time_ns(12345.678901234) == 12_345_678_901_234
    assert all(C.tick_ns(k, 100) == 10_000_000 * k for k in range(0, 200_000, 997))
    assert C.tick_ns(1, 3) == 333_333_333 and C.tick_ns(2, 3) == 666_666_667
    with pytest.raises(TypeError):
        C.stamp_from_ns(0.5)
    with pytest.raises(TypeError):
        C.clock_msg(1.0)
    with pytest.raises(ValueError):
        C.time_ns(float("nan"))


def test_clock_round_trip():
    m = C.clock_msg(C.tick_ns(12345, 100))
    d = C.parse_clock(m)
    assert d["t_ns"] == 123_450_000_000 and d["t"] == 123.45
    assert C.clock_msg(d["t_ns"]) == m


# --------------------------------------------------------------------------- state topics
def test_odometry_round_trip():
    for _ in range(20):
        pos, vel, q, w = rv(1000), rv(100), rq(), rv(1)
        t = int(RNG.integers(0, 10**12))
        m = C.odometry_msg(t, pos, vel, q, w, T.MAP, T.TARGET_BASE)
        d = C.parse_odometry(m)
        assert d["t_ns"] == t and d["frame_id"] == "map" and d["child_frame_id"] == T.TARGET_BASE
        assert np.array_equal(d["pos_ned"], pos)
        assert np.allclose(d["quat_ned_frd"], q, atol=1e-15)
        assert np.allclose(d["vel_ned"], vel, atol=1e-12)
        assert np.array_equal(d["omega_frd"], w)
        assert np.allclose(d["vel_frd"], F.quat_to_rotmat(q).T @ vel, atol=1e-12)
        m2 = C.odometry_msg(d["t_ns"], d["pos_ned"], d["vel_ned"], d["quat_ned_frd"],
                            d["omega_frd"], d["frame_id"], d["child_frame_id"])
        assert_msg_close(m, m2)
    # wire content: ENU position, FLU twist
    q = F.quat_from_euler(0.0, 0.0, np.pi / 2)            # heading east
    m = C.odometry_msg(0, [1, 2, 3], [0, 50, 0], q, [0.1, 0.2, 0.3], T.MAP, T.TUG_BASE)
    p = m.pose.pose.position
    assert (p.x, p.y, p.z) == (2.0, 1.0, -3.0)
    assert np.isclose(m.twist.twist.linear.x, 50.0) and abs(m.twist.twist.linear.y) < 1e-12
    a = m.twist.twist.angular
    assert (a.x, a.y, a.z) == (0.1, -0.2, -0.3)


def test_accel_round_trip():
    acc, wd = rv(), rv()
    m = C.accel_msg(5, acc, wd)
    assert m.header.frame_id == "map"
    assert (m.accel.linear.x, m.accel.linear.y, m.accel.linear.z) == (acc[1], acc[0], -acc[2])
    assert (m.accel.angular.x, m.accel.angular.y, m.accel.angular.z) == (wd[0], -wd[1], -wd[2])
    d = C.parse_accel(m)
    assert np.array_equal(d["acc_ned"], acc) and np.array_equal(d["omega_dot_frd"], wd)
    assert C.accel_msg(d["t_ns"], d["acc_ned"], d["omega_dot_frd"]) == m


def test_cable_points_order_and_round_trip():
    n = 6
    nodes = RNG.normal(size=(n, 3)) * 100      # core order: index 0 = vehicle
    p = rv(10)
    q = rq()
    m = C.cable_points_msg(7, p, nodes, q)
    assert len(m.poses) == n + 1 and m.header.frame_id == "map"
    first = m.poses[0].position
    assert (first.x, first.y, first.z) == tuple(F.ned_to_enu(p))
    last = m.poses[-1].position
    assert (last.x, last.y, last.z) == tuple(F.ned_to_enu(nodes[0]))     # vehicle last
    nxt = m.poses[1].position
    assert (nxt.x, nxt.y, nxt.z) == tuple(F.ned_to_enu(nodes[-1]))       # mass next to P
    for pose in m.poses[:-1]:
        o = pose.orientation
        assert (o.w, o.x, o.y, o.z) == (1.0, 0.0, 0.0, 0.0)
    d = C.parse_cable_points(m)
    assert np.array_equal(d["p_pos_ned"], p) and np.array_equal(d["node_pos_ned"], nodes)
    assert np.allclose(d["veh_quat_ned_frd"], q, atol=1e-15)
    assert_msg_close(C.cable_points_msg(d["t_ns"], d["p_pos_ned"], d["node_pos_ned"],
                                        d["veh_quat_ned_frd"]), m)


def test_wrench_world_and_body():
    f = rv(1000)
    m = C.wrench_msg(3, f, None, T.MAP)
    assert (m.wrench.force.x, m.wrench.force.y, m.wrench.force.z) == (f[1], f[0], -f[2])
    d = C.parse_wrench(m)
    assert np.array_equal(d["force"], f) and np.array_equal(d["torque"], np.zeros(3))
    assert C.wrench_msg(d["t_ns"], d["force"], d["torque"], d["frame_id"]) == m
    mb = C.wrench_msg(3, f, rv(), T.TUG_BASE)
    assert (mb.wrench.force.x, mb.wrench.force.y, mb.wrench.force.z) == (f[0], -f[1], -f[2])
    db = C.parse_wrench(mb)
    assert np.array_equal(db["force"], f)
    assert C.wrench_msg(db["t_ns"], db["force"], db["torque"], db["frame_id"]) == mb


def test_reel_and_surfaces_round_trip():
    m = C.reel_state_msg(11, 1500.25, -2.5)
    assert list(m.name) == ["reel"] and list(m.position) == [1500.25]
    d = C.parse_reel_state(m)
    assert d == {"t_ns": 11, "t": 11e-9, "length_m": 1500.25, "rate_mps": -2.5}
    assert C.reel_state_msg(d["t_ns"], d["length_m"], d["rate_mps"]) == m
    defl, rate = RNG.normal(size=3) * 0.2, RNG.normal(size=3)
    s = C.surfaces_msg(12, defl, rate)
    assert list(s.name) == ["aileron", "elevator", "rudder"]
    assert list(s.position) == list(defl)          # joint angles go on the wire unchanged
    ds = C.parse_surfaces(s)
    assert np.array_equal(ds["defl"], defl) and np.array_equal(ds["rate"], rate)
    assert C.surfaces_msg(ds["t_ns"], ds["defl"], ds["rate"]) == s
    with pytest.raises(ValueError):
        C.parse_reel_state(C.joint_state_msg(0, ["winch"], [1.0], [0.0]))


def test_surface_cmd_round_trip_and_validation():
    cmd = np.array([0.01, -0.02, 0.03])
    m = C.surface_cmd_msg(C.tick_ns(5, 100), cmd)
    d = C.parse_surface_cmd(m, expected_t_ns=50_000_000)
    assert np.array_equal(d["defl_cmd"], cmd)
    assert C.surface_cmd_msg(d["t_ns"], d["defl_cmd"]) == m
    # any order of names is accepted and reordered
    perm = C.joint_state_msg(0, ["rudder", "aileron", "elevator"], [3.0, 1.0, 2.0])
    assert C.parse_surface_cmd(perm)["defl_cmd"].tolist() == [1.0, 2.0, 3.0]
    bad = {
        "bad_names": C.joint_state_msg(0, ["aileron", "elevator", "flap"], [0, 0, 0]),
        "bad_length": C.joint_state_msg(0, list(T.SURFACE_NAMES), [0.0, 0.0]),
        "non_finite": C.joint_state_msg(0, list(T.SURFACE_NAMES), [0.0, float("nan"), 0.0]),
        "bad_stamp": C.surface_cmd_msg(1, [0, 0, 0]),
    }
    bad_dup = C.joint_state_msg(0, ["aileron", "aileron", "rudder"], [0, 0, 0])
    for reason, msg in bad.items():
        with pytest.raises(C.SurfaceCmdError) as ei:
            C.parse_surface_cmd(msg, expected_t_ns=0)
        assert ei.value.reason == reason
    with pytest.raises(C.SurfaceCmdError):
        C.parse_surface_cmd(bad_dup)
    inf = C.joint_state_msg(0, list(T.SURFACE_NAMES), [0.0, float("inf"), 0.0])
    with pytest.raises(C.SurfaceCmdError):
        C.parse_surface_cmd(inf)


def test_imu_round_trip():
    g, sf = rv(1), rv(10)
    cov = np.diag([1e-4, 2e-4, 3e-4])
    cov[0, 1] = cov[1, 0] = 1e-5
    m = C.imu_msg(9, g, sf, gyro_cov_frd=cov, accel_cov_frd=cov * 2)
    assert m.header.frame_id == T.TARGET_IMU and m.orientation_covariance[0] == -1.0
    assert (m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z) == \
        (g[0], -g[1], -g[2])
    assert (m.linear_acceleration.z) == -sf[2]
    d = C.parse_imu(m)
    assert np.array_equal(d["gyro_frd"], g) and np.array_equal(d["specific_force_frd"], sf)
    assert np.array_equal(d["gyro_cov_frd"], cov) and not d["has_orientation"]
    assert C.imu_msg(d["t_ns"], d["gyro_frd"], d["specific_force_frd"], d["frame_id"],
                     d["gyro_cov_frd"], d["accel_cov_frd"]) == m
    # level flight, at rest: the accelerometer reads -g along body z (FRD), i.e. +g up in FLU
    lvl = C.imu_msg(0, [0, 0, 0], [0, 0, -9.80665])
    assert lvl.linear_acceleration.z == 9.80665


def test_vertical_gyro_round_trip():
    for _ in range(20):
        phi, theta = RNG.uniform(-1, 1), RNG.uniform(-1.2, 1.2)
        m = C.vertical_gyro_msg(4, phi, theta)
        assert m.angular_velocity_covariance[0] == -1 and m.linear_acceleration_covariance[0] == -1
        d = C.parse_vertical_gyro(m)
        assert np.isclose(d["phi"], phi, atol=1e-13) and np.isclose(d["theta"], theta, atol=1e-13)
        assert_msg_close(C.vertical_gyro_msg(d["t_ns"], d["phi"], d["theta"], d["frame_id"]), m)
        # same as the full attitude conversion with the heading replaced by east (ENU yaw 0)
        q_full = F.quat_ned_frd_to_enu_flu(F.quat_from_euler(phi, theta, np.pi / 2))
        qm = np.array([m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z])
        assert np.allclose(np.abs(qm @ q_full), 1.0, atol=1e-12)
    nose_up = C.vertical_gyro_msg(0, 0.0, 0.1)
    r, p, y = F.euler_from_quat([nose_up.orientation.w, nose_up.orientation.x,
                                 nose_up.orientation.y, nose_up.orientation.z])
    assert np.isclose(p, -0.1) and y == 0.0


def test_cable_angle_round_trip():
    m = C.cable_angle_msg(8, 0.3, 1.2)
    assert (m.vector.x, m.vector.y, m.vector.z) == (0.3, 1.2, 0.0)
    assert m.header.frame_id == T.TARGET_BASE
    d = C.parse_cable_angle(m)
    assert C.cable_angle_msg(d["t_ns"], d["phi_t"], d["theta_t"], d["frame_id"]) == m


def test_tow_point_trajectory_round_trip():
    t0 = C.tick_ns(10, 100)
    samples = [(t0 + dt, rv(100), rv(100), rv()) for dt in (0, 5_000_000, 5_000_000, 10_000_000)]
    m = C.tow_point_trajectory_msg(t0, samples)
    assert list(m.joint_names) == ["tow_point"] and len(m.points) == 4
    assert C.ns_from_duration(m.points[-1].time_from_start) == 10_000_000
    d = C.parse_tow_point_trajectory(m)
    for (ta, pa, va, aa), (tb, pb, vb, ab) in zip(samples, d["samples"]):
        assert ta == tb and np.array_equal(pa, pb) and np.array_equal(va, vb)
        assert np.array_equal(aa, ab)
    assert C.tow_point_trajectory_msg(d["t_ns"], d["samples"]) == m
    with pytest.raises(ValueError):
        C.tow_point_trajectory_msg(t0, [(t0 - 1, rv(), rv(), rv())])


def test_autopilot_command_round_trip_and_validation():
    m = C.autopilot_command_msg("maneuver", phi_t_rad=0.2, theta_t_rad=1.1, maneuver_time_s=10,
                                delay_s=2, scas={"roll": True, "pitch": False})
    d = C.parse_autopilot_command(m)
    assert d == {"mode": "maneuver", "phi_t_rad": 0.2, "theta_t_rad": 1.1,
                 "maneuver_time_s": 10.0, "delay_s": 2.0,
                 "scas": {"roll": True, "pitch": False, "yaw": True}}
    m2 = C.autopilot_command_msg(**d)
    assert C.parse_autopilot_command(m2) == d
    assert json.loads(m2.data)["mode"] == "maneuver"
    assert C.parse_autopilot_command('{"mode": "off"}')["scas"] == \
        {"roll": True, "pitch": True, "yaw": True}
    for bad in ['{"mode": "fly"}', '{"mode": "stationkeep", "phi_t_rad": 0.1}',
                '{"mode": "maneuver", "phi_t_rad": 0, "theta_t_rad": 1}',
                '{"mode": "maneuver", "phi_t_rad": 0, "theta_t_rad": 1, "maneuver_time_s": 0}',
                '{"mode": "off", "extra": 1}', '{"mode": "scas", "scas": {"roll": 1}}',
                '{"mode": "stationkeep", "phi_t_rad": NaN, "theta_t_rad": 1}', "[1]", "{"]:
        with pytest.raises(C.CommandError):
            C.parse_autopilot_command(bad)


def test_diagnostics_round_trip():
    st = [{"name": "plant: lockstep", "level": "WARN", "message": "command late",
           "hardware_id": "plant", "values": {"late_commands": "3"}}]
    m = C.diagnostic_array_msg(13, st)
    d = C.parse_diagnostic_array(m)
    assert d["status"] == st and d["t_ns"] == 13
    assert C.diagnostic_array_msg(d["t_ns"], d["status"]) == m


# --------------------------------------------------------------------------- table / package
def test_topic_table_types_load_and_frames():
    assert len(T.TOPICS) == 19 and len(set(T.CONTRACT_TOPICS)) == 19
    for t in T.TOPICS:
        cls = t.msg_class
        pkg, _, name = T.split_type(t.type)
        assert cls.__name__ == name and cls.__module__.startswith(pkg)
        assert t.qos in Q.PROFILES
        assert t.rate_hz is None or t.rate_hz > 0
    assert T.topic("/tow/target/odom").child_frame_id == "tow_target/base_link"
    assert T.topic("/tug/odom").child_frame_id == "tug/base_link"
    assert T.topic("/tow/sensors/tension").frame_id == "tug/base_link"
    assert T.topic("/tow/autopilot/command").qos == "latched"
    with pytest.raises(KeyError):
        T.topic("/nope")


def test_doc_lists_every_topic_with_its_type():
    text = DOC.read_text()
    for t in T.TOPICS:
        row = [ln for ln in text.splitlines() if ln.startswith("|") and f"`{t.name}`" in ln]
        assert row, f"{t.name} missing from the topic table of docs/interfaces.md"
        assert t.type in row[0], (t.name, t.type)
        assert f"`{t.qos}`" in row[0], (t.name, t.qos)


def test_base_package_does_not_import_cores():
    for py in PKG.glob("*.py"):
        tree = ast.parse(py.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for n in names:
                assert not re.match(r"(tow_sim|tow_autopilot)\b", n), (py.name, n)


def test_qos_profiles():
    assert Q.LOCKSTEP.depth == 100
    p = Q.profile("lockstep")
    p.depth = 5
    assert Q.LOCKSTEP.depth == 100          # profile() returns a copy
    y = Q.offered_qos_profiles_yaml("latched", as_discovered=False)
    assert y.startswith("- history: keep_last\n  depth: 1\n  reliability: reliable\n"
                        "  durability: transient_local\n  deadline:\n    sec: 0\n    nsec: 0")
    assert not y.endswith("\n")
    y2 = Q.offered_qos_profiles_yaml(["lockstep", Q.STATUS])
    assert y2.count("- history: unknown") == 2
    with pytest.raises(KeyError):
        Q.profile("bogus")


def test_offered_qos_yaml_matches_discovered_endpoint():
    """as_discovered=True reproduces what rosbag2 would record: the QoS that discovery reports
    for our publishers (Fast DDS)."""
    import time

    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import String

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("qos_probe", context=ctx)
        for name in Q.PROFILES:
            node.create_publisher(String, f"/qos_probe_{name}", Q.profile(name))
        for name in Q.PROFILES:
            deadline = time.time() + 5
            infos = []
            while not infos and time.time() < deadline:
                infos = node.get_publishers_info_by_topic(f"/qos_probe_{name}")
                time.sleep(0.01)
            assert len(infos) == 1
            seen = Q.offered_qos_profiles_yaml(infos[0].qos_profile, as_discovered=False)
            assert seen == Q.offered_qos_profiles_yaml(name), name
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)


def test_qos_table_of_the_interface_document_is_the_code():
    """docs/interfaces.md §6.3 pinned: each row's reliability, history, depth and durability are
    the profile's, and its "used by" column names exactly the topics that use the profile."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy
    text = DOC.read_text()
    sec = text[text.index("### 6.3 QoS"):]
    sec = sec[:sec.index("\n### ", 5)]
    rows = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in sec.splitlines()
            if ln.startswith("| `")]
    assert {r[0].strip("`") for r in rows} == set(Q.PROFILES)
    rel = {"RELIABLE": ReliabilityPolicy.RELIABLE, "BEST_EFFORT": ReliabilityPolicy.BEST_EFFORT}
    his = {"KEEP_LAST": HistoryPolicy.KEEP_LAST, "KEEP_ALL": HistoryPolicy.KEEP_ALL}
    dur = {"VOLATILE": DurabilityPolicy.VOLATILE, "TRANSIENT_LOCAL": DurabilityPolicy.TRANSIENT_LOCAL}
    for name, r, h, depth, d, used in rows:
        p = Q.PROFILES[name.strip("`")]
        assert (p.reliability, p.history, p.depth, p.durability) == (rel[r], his[h], int(depth), dur[d]), name
        users = {t.name for t in T.TOPICS if t.qos == name.strip("`")}
        listed = set(re.findall(r"`(/[^`]+)`", used))
        if "every per-tick topic" in used:
            assert users and listed <= users, (name, users, listed)
        else:
            assert listed == users, (name, users, listed)
    # the latched profile is the operator command's alone; the fc_minimal copy (written from the
    # document) asks for the same
    assert {t.name for t in T.TOPICS if t.qos == "latched"} == {"/tow/autopilot/command"}
