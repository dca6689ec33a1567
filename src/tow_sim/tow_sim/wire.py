"""Glue from core dataclasses to contract messages (via tow_msgs_py builders).

Used by BOTH the headless runner and the rclpy nodes, so a headless bag and a SIL bag hold
the same messages for the same states.  No conversions are written here: every frame and
unit change is a tow_msgs_py builder.
"""
from __future__ import annotations

import numpy as np

from tow_msgs_py import convert as C
from tow_msgs_py import topics as TP


def tug_messages(tug, t_ns: int) -> list:
    return [(TP.TUG_ODOM, C.odometry_msg(t_ns, tug.pos_ned, tug.vel_ned, tug.quat, tug.omega_body,
                                         frame_id=TP.MAP, child_frame_id=TP.TUG_BASE))]


def plant_state_messages(out, t_ns: int) -> list:
    """Truth topics of the plant at one instant (odometry, accel, tension, reel, surfaces)."""
    return [
        (TP.TARGET_ODOM, C.odometry_msg(t_ns, out.veh_pos_ned, out.veh_vel_ned, out.veh_quat,
                                        out.veh_omega_body, frame_id=TP.MAP, child_frame_id=TP.TARGET_BASE)),
        (TP.TARGET_ACCEL, C.accel_msg(t_ns, out.veh_acc_ned, out.veh_omega_dot_body)),
        (TP.CABLE_TENSION, C.wrench_msg(t_ns, out.force_on_tug_ned)),
        (TP.REEL_STATE, C.reel_state_msg(t_ns, out.reel_length, out.reel_rate)),
        (TP.TARGET_SURFACES, C.surfaces_msg(t_ns, out.surfaces)),
    ]


def cable_points_message(out, t_ns: int):
    return (TP.CABLE_POINTS, C.cable_points_msg(t_ns, out.tug.p_pos_ned, out.node_pos_ned, out.veh_quat))


def clock_message(t_ns: int):
    return (TP.CLOCK, C.clock_msg(t_ns))


def sensor_messages(meas, t_ns: int) -> list:
    return [
        (TP.SENSOR_IMU, C.imu_msg(t_ns, np.array([meas.p, meas.q, meas.r]),
                                  np.array([meas.fx, meas.fy, meas.fz]))),
        (TP.SENSOR_VERTICAL_GYRO, C.vertical_gyro_msg(t_ns, meas.phi, meas.theta)),
        (TP.SENSOR_TENSION, C.wrench_msg(t_ns, np.asarray(meas.tension_body_N), frame_id=TP.TUG_BASE)),
        (TP.SENSOR_CABLE_ANGLE, C.cable_angle_msg(t_ns, meas.phi_t, meas.theta_t)),
    ]


def surface_cmd_message(cmd3, t_ns: int):
    return (TP.SURFACE_CMD, C.surface_cmd_msg(t_ns, np.asarray(cmd3, float)))


def status_message(status_items: dict, t_ns: int, name: str = "tow_autopilot", level: int = 0,
                   message: str = ""):
    return (TP.AUTOPILOT_STATUS, C.diagnostic_array_msg(
        t_ns, [{"name": name, "level": level, "message": message,
                "values": {str(k): str(v) for k, v in status_items.items()}}]))
