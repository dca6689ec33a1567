"""Glue from core dataclasses to contract messages: the wire groups, each written once.

A group is the messages of one write (the topics of a ``tow_msgs_py.topics`` group, in its
order): for each topic the codec of its type and the builder arguments taken from the core
object.  Every group gives the same messages two ways:

* ``GROUP.messages(obj, t_ns)``: rclpy messages from the :mod:`tow_msgs_py.convert` builders
  (the reference; tests, playback, the rclpy-built bags);
* ``GROUP.cdr(obj, t_ns)``: their CDR bytes from the :mod:`tow_msgs_py.fastcdr` encoder of the
  same name and arguments (``odometry_msg`` <-> ``odometry_cdr``; bit-identical,
  tests/test_fastcdr.py), which the headless recorder (tow_sim.recording) and the nodes publish.

Used by BOTH the headless runner and the rclpy nodes, so a headless bag and a SIL bag hold the
same messages for the same states.  No conversions are written here: every frame and unit change
is a tow_msgs_py builder.  Adding a topic to a group: its row in tow_msgs_py.topics (and the
group tuple there), its row here.
"""
from __future__ import annotations

import numpy as np

from tow_msgs_py import convert as C
from tow_msgs_py import fastcdr as X
from tow_msgs_py import topics as TP

__all__ = ["Group", "CLOCK", "TUG", "PLANT_STATE", "CABLE", "SENSORS", "SURFACE_CMD",
           "tug_messages", "plant_state_messages", "cable_points_message", "clock_message",
           "sensor_messages", "surface_cmd_message", "status_message"]


class Group:
    """The messages of one write.  ``rows``: (topic, codec, args) with ``args(obj, t_ns)`` the
    positional arguments of ``convert.<codec>_msg`` and ``fastcdr.<codec>_cdr``."""

    __slots__ = ("name", "topics", "_cdr", "_msg")

    def __init__(self, name: str, topics: tuple, rows: tuple):
        self.name = name
        self.topics = tuple(r[0] for r in rows)
        if self.topics != tuple(topics):
            raise RuntimeError(f"wire group {name}: rows {self.topics} != topics group {topics}")
        self._cdr = tuple((t, getattr(X, f"{codec}_cdr"), args) for t, codec, args in rows)
        self._msg = tuple((t, getattr(C, f"{codec}_msg"), args) for t, codec, args in rows)

    def cdr(self, obj, t_ns: int) -> list:
        """[(topic, CDR bytes)] of ``obj`` at ``t_ns``."""
        return [(t, enc(*args(obj, t_ns))) for t, enc, args in self._cdr]

    def cdr_into(self, items: list, obj, t_ns: int) -> None:
        """``items.extend(self.cdr(obj, t_ns))``, message by message (what was encoded before an
        encoder raised stays in ``items``)."""
        for t, enc, args in self._cdr:
            items.append((t, enc(*args(obj, t_ns))))

    def messages(self, obj, t_ns: int) -> list:
        """[(topic, rclpy message)] of ``obj`` at ``t_ns`` (the convert builders)."""
        return [(t, build(*args(obj, t_ns))) for t, build, args in self._msg]


CLOCK = Group("clock", (TP.CLOCK,), ((TP.CLOCK, "clock", lambda _x, t: (t,)),))
TUG = Group("tug", TP.TUG_TOPICS, (
    (TP.TUG_ODOM, "odometry", lambda g, t: (t, g.pos_ned, g.vel_ned, g.quat, g.omega_body,
                                            TP.MAP, TP.TUG_BASE)),
))
PLANT_STATE = Group("plant_state", TP.PLANT_STATE_TOPICS, (
    (TP.TARGET_ODOM, "odometry", lambda o, t: (t, o.veh_pos_ned, o.veh_vel_ned, o.veh_quat,
                                               o.veh_omega_body, TP.MAP, TP.TARGET_BASE)),
    (TP.TARGET_ACCEL, "accel", lambda o, t: (t, o.veh_acc_ned, o.veh_omega_dot_body)),
    (TP.CABLE_TENSION, "wrench", lambda o, t: (t, o.force_on_tug_ned)),
    (TP.REEL_STATE, "reel_state", lambda o, t: (t, o.reel_length, o.reel_rate)),
    (TP.TARGET_SURFACES, "surfaces", lambda o, t: (t, o.surfaces)),
))
CABLE = Group("cable", TP.CABLE_TOPICS, (
    (TP.CABLE_POINTS, "cable_points", lambda o, t: (t, o.tug.p_pos_ned, o.node_pos_ned,
                                                    o.veh_quat)),
))
SENSORS = Group("sensors", TP.SENSOR_TOPICS, (
    (TP.SENSOR_IMU, "imu", lambda m, t: (t, (m.p, m.q, m.r), (m.fx, m.fy, m.fz))),
    (TP.SENSOR_VERTICAL_GYRO, "vertical_gyro", lambda m, t: (t, m.phi, m.theta)),
    (TP.SENSOR_TENSION, "wrench", lambda m, t: (t, m.tension_body_N, None, TP.TUG_BASE)),
    (TP.SENSOR_CABLE_ANGLE, "cable_angle", lambda m, t: (t, m.phi_t, m.theta_t)),
))
SURFACE_CMD = Group("surface_cmd", TP.COMMAND_TOPICS, (
    (TP.SURFACE_CMD, "surface_cmd", lambda c, t: (t, c)),
))


# -- the functions of the rclpy path (names kept for their callers)
def tug_messages(tug, t_ns: int) -> list:
    return TUG.messages(tug, t_ns)


def plant_state_messages(out, t_ns: int) -> list:
    """Truth topics of the plant at one instant (odometry, accel, tension, reel, surfaces)."""
    return PLANT_STATE.messages(out, t_ns)


def cable_points_message(out, t_ns: int):
    return CABLE.messages(out, t_ns)[0]


def clock_message(t_ns: int):
    return CLOCK.messages(None, t_ns)[0]


def sensor_messages(meas, t_ns: int) -> list:
    return SENSORS.messages(meas, t_ns)


def surface_cmd_message(cmd3, t_ns: int):
    return SURFACE_CMD.messages(np.asarray(cmd3, float), t_ns)[0]


def status_message(status_items: dict, t_ns: int, name: str = "tow_autopilot", level: int = 0,
                   message: str = ""):
    """/tow/autopilot/status: one status, values ``{str(k): str(v)}`` (fastcdr.status_cdr has
    the same arguments)."""
    return (TP.AUTOPILOT_STATUS, C.diagnostic_array_msg(
        t_ns, [{"name": name, "level": level, "message": message,
                "values": {str(k): str(v) for k, v in status_items.items()}}]))
