"""The wire contract of tow_msgs_py.convert beyond the round trips of test_msgs_convert: tick
stamps at rates whose period is not a whole number of ns, the operator command's validation
(every rejection names the key and the value; docs/interfaces.md), the optional fields
(covariances, efforts, torque, rates), the frame ids and the error texts."""
from __future__ import annotations

import json
import math
from fractions import Fraction

import numpy as np
import pytest

from tow_msgs_py import convert as C
from tow_msgs_py.topics import MAP, SURFACE_NAMES, TARGET_BASE, TARGET_IMU


@pytest.mark.parametrize("rate", [3.0, 7.0, 30.0, 100.0, 2000.0, 0.5, 64.0])
def test_tick_stamps_are_the_nearest_integer_ns(rate):
    C._TICK_CACHE.pop(rate, None)       # the period is cached per rate: compute it here
    for k in (0, 1, 2, 5, 99, 12345):
        assert C.tick_ns(k, rate) == round(Fraction(k) * 10 ** 9 / Fraction(rate)), (k, rate)
        assert C.tick_ns(k, rate) == C.tick_ns(k, rate)          # the cached period gives the same
    assert C.tick_ns(2, 3.0) == 666_666_667 and C.tick_ns(1, 3.0) == 333_333_333


def test_time_and_tick_arguments_are_checked():
    for bad in (True, 1.0, 2.5, "3"):
        with pytest.raises(TypeError, match="^tick index must be an integer$"):
            C.tick_ns(bad, 100.0)
    with pytest.raises(TypeError, match="^time must be a number$"):
        C.time_ns(False)
    with pytest.raises(ValueError, match="^non-finite time nan$"):
        C.time_ns(math.nan)
    assert C.time_ns(1.25) == 1_250_000_000
    with pytest.raises(TypeError, match=r"^stamps are integer nanoseconds \(got 1.5\); use time_ns\(t_s\)$"):
        C.stamp_from_ns(1.5)


def cmd(**d):
    return C.parse_autopilot_command(json.dumps(d))


@pytest.mark.parametrize("d,msg", [
    ({"mode": "stationkeep", "theta_t_rad": 0.5}, "phi_t_rad: required for mode 'stationkeep'"),
    ({"mode": "maneuver", "phi_t_rad": 0.1}, "theta_t_rad: required for mode 'maneuver'"),
    ({"mode": "maneuver", "phi_t_rad": 0.1, "theta_t_rad": 0.5}, "maneuver_time_s: required for mode 'maneuver'"),
    ({"mode": "maneuver", "phi_t_rad": 0.1, "theta_t_rad": 0.5, "maneuver_time_s": 0},
     "maneuver_time_s: must be > 0.0 (got 0)"),
    ({"mode": "scas", "delay_s": -0.1}, "delay_s: must be >= 0.0 (got -0.1)"),
    ({"mode": "stationkeep", "phi_t_rad": True, "theta_t_rad": 0.5}, "phi_t_rad: must be a finite number (got True)"),
    ({"mode": "stationkeep", "phi_t_rad": "0.1", "theta_t_rad": 0.5}, "phi_t_rad: must be a finite number (got '0.1')"),
    ({"mode": "glide"}, "mode: must be one of ['off', 'scas', 'maneuver', 'stationkeep'] (got 'glide')"),
    ({"mode": "scas", "gain": 2}, "unknown keys ['gain'] (allowed: ['delay_s', 'maneuver_time_s', 'mode', "
                                  "'phi_t_rad', 'scas', 'theta_t_rad'])"),
    ({"mode": "scas", "scas": ["roll"]}, "scas: must be an object with boolean roll/pitch/yaw (got ['roll'])"),
    ({"mode": "scas", "scas": {"roll": False, "flap": True}},
     "scas: must be an object with boolean roll/pitch/yaw (got {'roll': False, 'flap': True})"),
    ({"mode": "scas", "scas": {"roll": 0}}, "scas: must be an object with boolean roll/pitch/yaw (got {'roll': 0})"),
])
def test_operator_command_rejections_name_key_and_value(d, msg):
    with pytest.raises(C.CommandError) as ei:
        cmd(**d)
    assert str(ei.value) == msg


def test_operator_command_defaults_and_accepted_values():
    c = cmd(mode="scas")
    assert c == {"mode": "scas", "phi_t_rad": None, "theta_t_rad": None, "maneuver_time_s": None, "delay_s": 0.0,
                 "scas": {"roll": True, "pitch": True, "yaw": True}}
    c = cmd(mode="maneuver", phi_t_rad=0.1, theta_t_rad=0.5, maneuver_time_s=0.5, delay_s=0.0, scas={"yaw": False})
    assert (c["maneuver_time_s"], c["delay_s"]) == (0.5, 0.0)
    assert c["scas"] == {"roll": True, "pitch": True, "yaw": False}
    assert cmd(mode="stationkeep", phi_t_rad=0, theta_t_rad=0.5, delay_s=0.5)["delay_s"] == 0.5
    for text, start in (("{mode: scas", "not valid JSON: "), ("[1, 2]", "command must be a JSON object")):
        with pytest.raises(C.CommandError) as ei:
            C.parse_autopilot_command(text)
        assert str(ei.value).startswith(start)
    assert str(pytest.raises(C.CommandError, C.parse_autopilot_command, "[1]").value) == "command must be a JSON object"
    # the message: sorted JSON, numbers as floats, scas as given
    m = C.autopilot_command_msg("maneuver", phi_t_rad=1, theta_t_rad=0.5, maneuver_time_s=4, scas={"roll": False})
    assert m.data == ('{"maneuver_time_s": 4.0, "mode": "maneuver", "phi_t_rad": 1.0, "scas": {"roll": false}, '
                      '"theta_t_rad": 0.5}')


def test_optional_fields_covariances_efforts_torque_and_rates():
    cov = np.arange(36, dtype=float) / 7.0
    m = C.odometry_msg(5, [1.0, 2.0, 3.0], [10.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0],
                       pose_cov=cov.reshape(6, 6), twist_cov=2 * cov.reshape(6, 6))
    np.testing.assert_array_equal(m.pose.covariance, cov)
    np.testing.assert_array_equal(m.twist.covariance, 2 * cov)
    with pytest.raises(ValueError):
        C.odometry_msg(5, [1.0, 2.0, 3.0], [10.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], pose_cov=np.zeros(37))
    js = C.joint_state_msg(7, ["a", "b", "c", "d"], [[1, 2], [3, 4]], [[0.5, 0.25], [0.0, -1.0]],
                           [[9.0], [8.0], [7.0], [6.0]])
    assert js.header.frame_id == "" and list(js.position) == [1.0, 2.0, 3.0, 4.0]
    d = C.parse_joint_state(js)
    np.testing.assert_array_equal(d["effort"], [9.0, 8.0, 7.0, 6.0])
    np.testing.assert_array_equal(d["velocity"], [0.5, 0.25, 0.0, -1.0])
    assert d["position"].dtype == float and d["effort"].dtype == float
    # torque: NED in 'map' -> ENU on the wire; body FRD -> FLU otherwise; absent -> zero
    w = C.wrench_msg(3, [1.0, 2.0, 3.0], torque=[4.0, 5.0, 6.0], frame_id=MAP)
    assert (w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z) == (5.0, 4.0, -6.0)
    np.testing.assert_array_equal(C.parse_wrench(w)["torque"], [4.0, 5.0, 6.0])
    wb = C.wrench_msg(3, [1.0, 2.0, 3.0], torque=[4.0, 5.0, 6.0], frame_id="tug/base_link")
    assert (wb.wrench.torque.x, wb.wrench.torque.y, wb.wrench.torque.z) == (4.0, -5.0, -6.0)
    np.testing.assert_array_equal(C.parse_wrench(wb)["torque"], [4.0, 5.0, 6.0])
    w0 = C.wrench_msg(3, [1.0, 2.0, 3.0])
    assert (w0.wrench.torque.x, w0.wrench.torque.y, w0.wrench.torque.z) == (0.0, 0.0, 0.0)
    s = C.surfaces_msg(4, [0.1, 0.2, 0.3])
    assert list(s.velocity) == [] and C.parse_surfaces(s)["rate"] is None
    s = C.surfaces_msg(4, [0.1, 0.2, 0.3], rate=[1.0, 2.0, 3.0])
    np.testing.assert_array_equal(C.parse_surfaces(s)["rate"], [1.0, 2.0, 3.0])
    assert C.parse_surfaces(s)["t"] == 4e-9 and C.parse_surfaces(s)["t_ns"] == 4


def test_sensor_messages_frames_and_unknown_covariances():
    imu = C.imu_msg(10, [0.1, 0.2, 0.3], [0.0, 0.0, -9.8])
    assert list(imu.orientation_covariance) == [-1.0] + [0.0] * 8 and imu.header.frame_id == TARGET_IMU
    has = C.parse_imu(imu)["has_orientation"]
    assert has is not None and not has
    vg = C.vertical_gyro_msg(10, 0.1, 0.2, orientation_cov=np.diag([1.0, 2.0, 3.0]))
    assert vg.header.frame_id == TARGET_BASE
    assert list(vg.angular_velocity_covariance) == [-1.0] + [0.0] * 8
    assert list(vg.linear_acceleration_covariance) == [-1.0] + [0.0] * 8
    d = C.parse_vertical_gyro(vg)
    np.testing.assert_array_equal(d["orientation_cov"], np.diag([1.0, 2.0, 3.0]))
    assert d["phi"] == pytest.approx(0.1) and d["theta"] == pytest.approx(0.2)
    ca = C.cable_angle_msg(10, 0.3, 0.4)
    assert (ca.vector.x, ca.vector.y, ca.vector.z) == (0.3, 0.4, 0.0) and ca.header.frame_id == TARGET_BASE
    tr = C.tow_point_trajectory_msg(100, [(100, [1.0, 2.0, 3.0], [0.0] * 3, [0.0] * 3),
                                          (150, [1.0, 2.0, 4.0], [0.0] * 3, [0.0] * 3)])
    assert tr.header.frame_id == MAP
    assert [s[0] for s in C.parse_tow_point_trajectory(tr)["samples"]] == [100, 150]
    for samples in ([(99, [0.0] * 3, [0.0] * 3, [0.0] * 3)],
                    [(120, [0.0] * 3, [0.0] * 3, [0.0] * 3), (110, [0.0] * 3, [0.0] * 3, [0.0] * 3)]):
        with pytest.raises(ValueError, match="^trajectory sample times must be >= the stamp and non-decreasing$"):
            C.tow_point_trajectory_msg(100, samples)
    tr.joint_names = ["tug"]
    with pytest.raises(ValueError, match=r"^expected joint_names \['tow_point'\], got \['tug'\]$"):
        C.parse_tow_point_trajectory(tr)


def test_diagnostics_defaults_and_unknown_levels():
    m = C.diagnostic_array_msg(1, [{"name": "a"}, {"name": "b", "level": 7, "message": "m", "hardware_id": "h",
                                                     "values": {"k": 1}}])
    assert m.header.frame_id == ""
    a, b = m.status
    assert (a.level, a.message, a.hardware_id, list(a.values)) == (b"\x00", "", "", [])
    assert (b.level, b.message, b.hardware_id) == (b"\x07", "m", "h") and b.values[0].value == "1"
    d = C.parse_diagnostic_array(m)
    assert d["status"][0]["level"] == "OK" and d["status"][1]["level"] == b"\x07"


def test_joint_state_and_cable_point_errors():
    bad_reel = C.joint_state_msg(1, ["reel"], [10.0], [0.5, 0.6])
    with pytest.raises(ValueError, match=r"^reel state must have name \['reel'\] and one position and velocity "
                                         r"\(got \['reel'\], 1, 2\)$"):
        C.parse_reel_state(bad_reel)
    two = C.joint_state_msg(1, list(SURFACE_NAMES), [0.1, 0.2])
    with pytest.raises(ValueError, match=r"^surfaces must name \['aileron', 'elevator', 'rudder'\] "
                                         r"\(got \['aileron', 'elevator', 'rudder'\]\)$"):
        C.parse_surfaces(two)
    e = C.SurfaceCmdError("bad_length", "3 names")
    assert str(e) == "bad_length: 3 names" and e.reason == "bad_length"
    msg = C.joint_state_msg(1, ["aileron", "elevator"], [0.1, 0.2])
    with pytest.raises(C.SurfaceCmdError) as ei:
        C.parse_surface_cmd(msg)
    assert str(ei.value) == "bad_names: names ['aileron', 'elevator'], expected ['aileron', 'elevator', 'rudder']"
    for position, reason in (([0.1, 0.2], "bad_length: 3 names, 2 positions, 0 velocities, 0 efforts"),
                             ([0.1, math.nan, 0.3], "non_finite: positions [0.1, nan, 0.3]")):
        with pytest.raises(C.SurfaceCmdError) as ei:
            C.parse_surface_cmd(C.joint_state_msg(1, list(SURFACE_NAMES), position))
        assert str(ei.value) == reason
    with pytest.raises(C.SurfaceCmdError) as ei:
        C.parse_surface_cmd(C.surface_cmd_msg(5, [0.1, 0.2, 0.3]), expected_t_ns=6)
    assert str(ei.value) == "bad_stamp: stamp 5 ns, current tick 6 ns"
    ok = C.parse_surface_cmd(C.surface_cmd_msg(2_500_000_000, [0.1, 0.2, 0.3]))
    assert ok["t"] == 2.5 and ok["t_ns"] == 2_500_000_000
    empty = C.cable_points_msg(1, [0.0, 0.0, 0.0], np.zeros((0, 3)), None)
    empty.poses = []
    with pytest.raises(ValueError, match=r"^cable PoseArray holds no poses \(P must be first\)$"):
        C.parse_cable_points(empty)
    only_p = C.cable_points_msg(1, [1.0, 2.0, 3.0], np.zeros((0, 3)), None)
    d = C.parse_cable_points(only_p)
    assert d["veh_quat_ned_frd"] is None and d["node_pos_ned"].shape == (0, 3)
    one = C.parse_cable_points(C.cable_points_msg(1, [1.0, 2.0, 3.0], [[1.0, 2.0, 13.0]], [1.0, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(one["veh_quat_ned_frd"], [1.0, 0.0, 0.0, 0.0], atol=1e-15)
    # a column or row 3-vector is a 3-vector
    np.testing.assert_array_equal(C.parse_surface_cmd(C.surface_cmd_msg(1, [[0.1], [0.2], [0.3]]))["defl_cmd"], [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match=r"^expected a 3-vector, got shape \(2,\)$"):
        C.surface_cmd_msg(1, [0.1, 0.2])
