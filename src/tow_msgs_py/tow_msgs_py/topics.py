"""The topic table: every topic of the tow-sil contract, its type, rate, publisher, frame, QoS.

``docs/interfaces.md`` is the prose version of this table; ``tests/test_msgs_convert.py``
checks the two agree.  Nothing here imports the cores.

Publisher roles (the node that owns the topic; executable names: see README):
  ``plant``            tow_sim plant node (towed vehicle + cable + reel, publishes /clock)
  ``tug``              tow_sim tug node (prescribed tug motion)
  ``sensors``          tow_sim sensors node (sensor models on the plant's truth)
  ``flight_computer``  the autopilot under test (tow_autopilot or an outside team's)
  ``operator``         whoever commands the autopilot (launcher/scenario script, a person)
  ``any``              every node may publish (/diagnostics)
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import lru_cache

__all__ = [
    "MAP", "TUG_BASE", "TARGET_BASE", "TARGET_IMU", "SURFACE_NAMES", "REEL_JOINT",
    "TOW_POINT_JOINT", "DEFAULT_CONTROL_RATE_HZ", "REJECT_REASONS", "Topic", "TOPICS", "CONTRACT_TOPICS",
    "topic", "msg_class", "split_type",
    "CLOCK", "TUG_ODOM", "TUG_TRAJECTORY", "TARGET_ODOM", "TARGET_ACCEL", "CABLE_POINTS",
    "CABLE_TENSION", "REEL_STATE", "TARGET_SURFACES", "SCENE", "SENSOR_IMU",
    "SENSOR_VERTICAL_GYRO", "SENSOR_TENSION", "SENSOR_CABLE_ANGLE", "SURFACE_CMD",
    "AUTOPILOT_STATUS", "AUTOPILOT_COMMAND", "DIAGNOSTICS", "FAULTS",
    "ROLE_PLANT", "ROLE_TUG", "ROLE_SENSORS", "ROLE_FLIGHT_COMPUTER", "ROLE_OPERATOR", "ROLE_ANY",
]

# ------------------------------------------------------------------ frame ids and joint names
MAP = "map"                                  # world, ENU on the wire (NED in the cores)
TUG_BASE = "tug/base_link"                   # tug c.g., FLU on the wire (FRD in the cores)
TARGET_BASE = "tow_target/base_link"         # towed vehicle c.g., FLU (FRD in the cores)
TARGET_IMU = "tow_target/imu"                # IMU case, axes parallel to tow_target/base_link
SURFACE_NAMES = ("aileron", "elevator", "rudder")
REEL_JOINT = "reel"
TOW_POINT_JOINT = "tow_point"

DEFAULT_CONTROL_RATE_HZ = 100.0

#: reasons a surface command is rejected (docs/interfaces.md 6.2); the plant counts each
REJECT_REASONS = ("bad_names", "bad_length", "non_finite", "bad_stamp")

ROLE_PLANT = "plant"
ROLE_TUG = "tug"
ROLE_SENSORS = "sensors"
ROLE_FLIGHT_COMPUTER = "flight_computer"
ROLE_OPERATOR = "operator"
ROLE_ANY = "any"


@dataclass(frozen=True)
class Topic:
    """One row of the contract.

    ``rate_hz``: default publication rate; ``None`` = on event (e.g. a new operator command).
    ``per_tick``: published once per control period, stamped with the tick time t_k (its rate
    is then the control rate, ``DEFAULT_CONTROL_RATE_HZ`` by default).
    ``lockstep``: part of the lockstep handshake (a consumer waits for the sample of tick k).
    ``frame_id`` / ``child_frame_id``: header frame ids ('' = no header frame / none).
    ``when``: '' = published in every run; 'faults' = only in runs with a fault schedule.
    """

    name: str
    type: str
    publisher: str
    qos: str
    frame_id: str
    rate_hz: float | None
    per_tick: bool
    lockstep: bool
    child_frame_id: str = ""
    doc: str = ""
    when: str = ""

    @property
    def msg_class(self) -> type:
        return msg_class(self.type)


_T = DEFAULT_CONTROL_RATE_HZ

TOPICS: tuple[Topic, ...] = (
    Topic("/clock", "rosgraph_msgs/msg/Clock", ROLE_PLANT, "clock", "", _T, True, True,
          doc="simulation time t_k of the current control period"),
    Topic("/tug/odom", "nav_msgs/msg/Odometry", ROLE_TUG, "lockstep", MAP, _T, True, True,
          TUG_BASE, "tug c.g. pose in map, twist in tug/base_link (FLU)"),
    Topic("/tug/tow_point_trajectory", "trajectory_msgs/msg/MultiDOFJointTrajectory", ROLE_TUG,
          "lockstep", MAP, _T, True, True,
          doc="tow point P samples (position/velocity/acceleration in map) at the plant's "
              "integration stage times of [t_k, t_k+1]; joint 'tow_point'"),
    Topic("/tow/target/odom", "nav_msgs/msg/Odometry", ROLE_PLANT, "lockstep", MAP, _T, True,
          True, TARGET_BASE, "true towed-vehicle state; twist in tow_target/base_link (FLU)"),
    Topic("/tow/target/accel", "geometry_msgs/msg/AccelStamped", ROLE_PLANT, "lockstep", MAP,
          _T, True, True,
          doc="linear: true inertial acceleration of the vehicle c.g. in map (ENU); "
              "angular: angular acceleration in tow_target/base_link (FLU)"),
    Topic("/tow/cable/points", "geometry_msgs/msg/PoseArray", ROLE_PLANT, "lockstep", MAP, _T,
          True, True,
          doc="P first, then every mass from the one next to P down to the vehicle (last); "
              "orientations identity except the vehicle's"),
    Topic("/tow/cable/tension", "geometry_msgs/msg/WrenchStamped", ROLE_PLANT, "lockstep", MAP,
          _T, True, True, doc="true cable force on the tug at P, in map (torque 0)"),
    Topic("/tow/reel/state", "sensor_msgs/msg/JointState", ROLE_PLANT, "lockstep", "", _T, True,
          True, doc="name 'reel': position = deployed length (m), velocity = reel rate (m/s, "
                    "+ paying out)"),
    Topic("/tow/target/surfaces", "sensor_msgs/msg/JointState", ROLE_PLANT, "lockstep", "", _T,
          True, True, doc="aileron, elevator, rudder: actual deflection (rad), velocity = rate"),
    Topic("/tow/scene", "visualization_msgs/msg/MarkerArray", ROLE_PLANT, "status", MAP, 10.0,
          False, False, doc="visualisation only (see README)"),
    Topic("/tow/sensors/imu", "sensor_msgs/msg/Imu", ROLE_SENSORS, "lockstep", TARGET_IMU, _T,
          True, True, doc="rate gyro (angular_velocity) and accelerometer specific force "
                          "(linear_acceleration), FLU; orientation_covariance[0] = -1"),
    Topic("/tow/sensors/vertical_gyro", "sensor_msgs/msg/Imu", ROLE_SENSORS, "lockstep",
          TARGET_BASE, _T, True, True,
          doc="orientation only: measured roll and pitch, yaw 0 (REP-103 rpy); "
              "angular_velocity_covariance[0] = linear_acceleration_covariance[0] = -1"),
    Topic("/tow/sensors/tension", "geometry_msgs/msg/WrenchStamped", ROLE_SENSORS, "lockstep",
          TUG_BASE, _T, True, True, doc="measured cable force at the tow point, tug/base_link FLU"),
    Topic("/tow/sensors/cable_angle", "geometry_msgs/msg/Vector3Stamped", ROLE_SENSORS,
          "lockstep", TARGET_BASE, _T, True, True,
          doc="x = Phi_T, y = Theta_T (rad), z = 0"),
    Topic("/tow/autopilot/surface_cmd", "sensor_msgs/msg/JointState", ROLE_FLIGHT_COMPUTER,
          "lockstep", "", _T, True, True,
          doc="aileron, elevator, rudder: position = commanded deflection (rad)"),
    Topic("/tow/autopilot/status", "diagnostic_msgs/msg/DiagnosticArray", ROLE_FLIGHT_COMPUTER,
          "status", "", 10.0, False, False, doc="autopilot mode and health"),
    Topic("/tow/autopilot/command", "std_msgs/msg/String", ROLE_OPERATOR, "latched", "", None,
          False, False, doc="JSON object: mode and target (see docs/interfaces.md)"),
    Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", ROLE_ANY, "status", "", 1.0,
          False, False, doc="health, failsafe events, rejected commands"),
    Topic("/tow/faults", "diagnostic_msgs/msg/DiagnosticArray", ROLE_PLANT, "status", "", 1.0,
          False, False, doc="the scenario's fault schedule (only when it has faults): one status per "
                            "fault, name = fault id, WARN while active, OK before/after; 1 Hz and at "
                            "every start/end", when="faults"),
)

CONTRACT_TOPICS: tuple[str, ...] = tuple(t.name for t in TOPICS)
_BY_NAME = {t.name: t for t in TOPICS}

CLOCK = "/clock"
TUG_ODOM = "/tug/odom"
TUG_TRAJECTORY = "/tug/tow_point_trajectory"
TARGET_ODOM = "/tow/target/odom"
TARGET_ACCEL = "/tow/target/accel"
CABLE_POINTS = "/tow/cable/points"
CABLE_TENSION = "/tow/cable/tension"
REEL_STATE = "/tow/reel/state"
TARGET_SURFACES = "/tow/target/surfaces"
SCENE = "/tow/scene"
SENSOR_IMU = "/tow/sensors/imu"
SENSOR_VERTICAL_GYRO = "/tow/sensors/vertical_gyro"
SENSOR_TENSION = "/tow/sensors/tension"
SENSOR_CABLE_ANGLE = "/tow/sensors/cable_angle"
SURFACE_CMD = "/tow/autopilot/surface_cmd"
AUTOPILOT_STATUS = "/tow/autopilot/status"
AUTOPILOT_COMMAND = "/tow/autopilot/command"
DIAGNOSTICS = "/diagnostics"
FAULTS = "/tow/faults"

# ------------------------------------------------------------------ topic groups
# Declared once here; everything else is derived from them: the wire groups (tow_sim.wire: the
# rclpy builders and the CDR encoders of one write), the recorder's methods and compiled tick
# slots (tow_sim.recording, tow_msgs_py.fastcdr_block), the nodes' publishers and the launcher's
# topology and match expectations (published_by / subscribed_by).

#: the tug's per-tick state (tow_sim.wire.TUG)
TUG_TOPICS = (TUG_ODOM,)
#: the plant's truth of one instant, in the order of one write (tow_sim.wire.PLANT_STATE)
PLANT_STATE_TOPICS = (TARGET_ODOM, TARGET_ACCEL, CABLE_TENSION, REEL_STATE, TARGET_SURFACES)
#: the cable shape (tow_sim.wire.CABLE; its own record rate)
CABLE_TOPICS = (CABLE_POINTS,)
#: the four sensor topics the flight computer waits for each tick (tow_sim.wire.SENSORS)
SENSOR_TOPICS = (SENSOR_IMU, SENSOR_VERTICAL_GYRO, SENSOR_TENSION, SENSOR_CABLE_ANGLE)
#: the flight computer's per-tick answer
COMMAND_TOPICS = (SURFACE_CMD,)
#: the plant's truth topics, published every tick stamped t_k when a sensors node runs
TRUTH_TOPICS = PLANT_STATE_TOPICS + CABLE_TOPICS
#: the truth topics the sensors node reads (and waits for, tick by tick)
SENSED_TRUTH_TOPICS = (TARGET_ODOM, TARGET_ACCEL, CABLE_TENSION, CABLE_POINTS)
#: one control tick as the headless bag records it (fastcdr_block's slots, in record order)
TICK_TOPICS = (CLOCK,) + TUG_TOPICS + PLANT_STATE_TOPICS + CABLE_TOPICS + SENSOR_TOPICS \
    + COMMAND_TOPICS

#: the bench's node roles (launcher names) -> the contract's publisher role
NODE_ROLES = {"plant": ROLE_PLANT, "tug": ROLE_TUG, "sensors": ROLE_SENSORS,
              "autopilot": ROLE_FLIGHT_COMPUTER, "recorder": "recorder"}

#: what each bench node subscribes to (launcher role; see subscribed_by for the variants)
_SUBSCRIBES = {
    "plant": (SURFACE_CMD, TUG_TRAJECTORY, DIAGNOSTICS),   # /diagnostics: the recorder's progress
    "tug": (CLOCK,),
    "sensors": SENSED_TRUTH_TOPICS,
    "autopilot": SENSOR_TOPICS + (AUTOPILOT_COMMAND,),
}

__all__ += ["SENSOR_TOPICS", "TRUTH_TOPICS", "SENSED_TRUTH_TOPICS", "TUG_TOPICS",
            "PLANT_STATE_TOPICS", "CABLE_TOPICS", "COMMAND_TOPICS", "TICK_TOPICS", "NODE_ROLES",
            "published_by", "subscribed_by"]


def published_by(node: str, faults: bool = False) -> tuple[str, ...]:
    """The topics the bench node ``node`` ('plant', 'tug', 'sensors', 'autopilot', 'recorder')
    publishes: its contract rows in table order (``faults``: the run has a fault schedule, so
    rows with ``when='faults'`` too), then /diagnostics."""
    role = NODE_ROLES[node]
    own = tuple(t.name for t in TOPICS if t.publisher == role and (not t.when or faults))
    return own + (DIAGNOSTICS,)


def subscribed_by(node: str, sensors: bool = True) -> tuple[str, ...]:
    """The topics the bench node ``node`` subscribes to (explicit subscriptions; rclpy's own
    /clock reader of use_sim_time is not one).  ``sensors``: the run has a sensors node
    (without one the autopilot is triggered by /clock).  The recorder: every contract topic."""
    if node == "recorder":
        return CONTRACT_TOPICS
    if node == "autopilot" and not sensors:
        return (CLOCK, AUTOPILOT_COMMAND)
    return _SUBSCRIBES[node]


def topic(name: str) -> Topic:
    """The contract row of ``name`` (KeyError naming the known topics otherwise)."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f"{name!r} is not a contract topic") from None


def split_type(type_str: str) -> tuple[str, str, str]:
    """'pkg/msg/Name' -> ('pkg', 'msg', 'Name'); also accepts 'pkg/Name'."""
    parts = type_str.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3 and parts[1] in ("msg", "srv", "action"):
        return parts[0], parts[1], parts[2]
    raise ValueError(f"not a ROS interface type name: {type_str!r}")


@lru_cache(maxsize=None)
def msg_class(type_str: str) -> type:
    """The rclpy message class of 'pkg/msg/Name' (imported on first use)."""
    pkg, sub, name = split_type(type_str)
    mod = importlib.import_module(f"{pkg}.{sub}")
    try:
        return getattr(mod, name)
    except AttributeError:
        raise ValueError(f"no message {type_str!r}") from None
