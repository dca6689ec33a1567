"""Build contract messages from core quantities (NED / FRD numpy arrays) and parse them back.

Rules:
  * every builder takes the stamp as integer nanoseconds ``t_ns`` (use :func:`time_ns` for a
    float time in seconds, :func:`tick_ns` for tick k of a control rate).  Floats are rejected so
    a stamp is never rounded twice: the lockstep protocol compares stamps for equality;
  * world-frame quantities are given/returned in NED, body-frame ones in FRD, quaternions as
    scalar-first (w, x, y, z) FRD->NED; the messages carry ENU / FLU (REP-103);
  * parsers return plain dicts of numpy arrays and ``t_ns`` (int) / ``t`` (float seconds);
  * surface deflections are joint angles and go on the wire unchanged (core sign convention).
"""
from __future__ import annotations

import json
import math
from fractions import Fraction
from numbers import Integral

import numpy as np
from builtin_interfaces.msg import Duration as DurationMsg
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import (AccelStamped, Pose, PoseArray, Quaternion, Transform, Twist,
                               Vector3, Vector3Stamped, WrenchStamped)
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from . import frames as F
from .topics import (MAP, REEL_JOINT, SURFACE_NAMES, TARGET_BASE, TARGET_IMU, TOW_POINT_JOINT)

__all__ = [
    "time_ns", "tick_ns", "stamp_from_ns", "ns_from_stamp", "duration_from_ns", "ns_from_duration",
    "to_wire_vec", "from_wire_vec",
    "clock_msg", "parse_clock",
    "odometry_msg", "parse_odometry",
    "accel_msg", "parse_accel",
    "cable_points_msg", "parse_cable_points",
    "wrench_msg", "parse_wrench",
    "joint_state_msg", "parse_joint_state",
    "reel_state_msg", "parse_reel_state",
    "surfaces_msg", "parse_surfaces",
    "surface_cmd_msg", "parse_surface_cmd", "SurfaceCmdError",
    "imu_msg", "parse_imu", "vertical_gyro_msg", "parse_vertical_gyro",
    "cable_angle_msg", "parse_cable_angle",
    "tow_point_trajectory_msg", "parse_tow_point_trajectory",
    "autopilot_command_msg", "parse_autopilot_command", "AUTOPILOT_MODES", "CommandError",
    "diagnostic_array_msg", "parse_diagnostic_array",
]

_NS = 1_000_000_000


# --------------------------------------------------------------------------- time
def time_ns(t_s: float) -> int:
    """Simulation time in seconds -> integer nanoseconds, ``round(t_s * 1e9)``."""
    if isinstance(t_s, bool):
        raise TypeError("time must be a number")
    t = float(t_s)
    if not math.isfinite(t):
        raise ValueError(f"non-finite time {t_s!r}")
    return int(round(t * 1e9))


def tick_ns(k: int, rate_hz: float) -> int:
    """Stamp of control tick k at ``rate_hz``: the integer nearest to k * 1e9 / rate_hz.

    Computed with exact rational arithmetic, so tick_ns(k, 100) == 10_000_000 * k for any k and
    all nodes agree on every tick's stamp."""
    if not isinstance(k, Integral) or isinstance(k, bool):
        raise TypeError("tick index must be an integer")
    per = _TICK_CACHE.get(rate_hz)
    if per is None:
        q = _NS / Fraction(rate_hz)
        per = int(q) if q.denominator == 1 else 0
        _TICK_CACHE[rate_hz] = per
    if per:                       # the period is a whole number of ns: exact integer product
        return int(k) * per
    q = Fraction(int(k)) * _NS / Fraction(rate_hz)
    return int(round(q))


_TICK_CACHE: dict = {}


def _check_ns(t_ns) -> int:
    if isinstance(t_ns, bool) or not isinstance(t_ns, Integral):
        raise TypeError(f"stamps are integer nanoseconds (got {t_ns!r}); use time_ns(t_s)")
    return int(t_ns)


def stamp_from_ns(t_ns: int) -> Time:
    """Integer nanoseconds -> builtin_interfaces/Time (exact; negative times use floor)."""
    sec, nsec = divmod(_check_ns(t_ns), _NS)
    return Time(sec=sec, nanosec=nsec)


def ns_from_stamp(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds (exact)."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def duration_from_ns(d_ns: int) -> DurationMsg:
    sec, nsec = divmod(_check_ns(d_ns), _NS)
    return DurationMsg(sec=sec, nanosec=nsec)


def ns_from_duration(d) -> int:
    return int(d.sec) * _NS + int(d.nanosec)


def _header(msg, t_ns: int, frame_id: str):
    msg.header.stamp = stamp_from_ns(t_ns)
    msg.header.frame_id = frame_id
    return msg


def _hdr(msg) -> dict:
    t = ns_from_stamp(msg.header.stamp)
    return {"t_ns": t, "t": t / 1e9, "frame_id": msg.header.frame_id}


# --------------------------------------------------------------------------- primitives
def _v3(arr) -> np.ndarray:
    a = np.asarray(arr, dtype=float).reshape(-1)
    if a.shape != (3,):
        raise ValueError(f"expected a 3-vector, got shape {np.shape(arr)}")
    return a


def _vector3(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _arr(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=float)


def _quat_msg(q_enu_flu) -> Quaternion:
    q = np.asarray(q_enu_flu, dtype=float)
    return Quaternion(w=float(q[0]), x=float(q[1]), y=float(q[2]), z=float(q[3]))


def _quat_arr(m) -> np.ndarray:
    return np.array([m.w, m.x, m.y, m.z], dtype=float)


def _is_world(frame_id: str) -> bool:
    return frame_id == MAP


def to_wire_vec(v, frame_id: str) -> np.ndarray:
    """Core vector -> wire vector for ``frame_id``: NED->ENU for 'map', FRD->FLU otherwise."""
    return F.ned_to_enu(_v3(v)) if _is_world(frame_id) else F.frd_to_flu(_v3(v))


def from_wire_vec(v, frame_id: str) -> np.ndarray:
    """Inverse of :func:`to_wire_vec`."""
    return F.enu_to_ned(_v3(v)) if _is_world(frame_id) else F.flu_to_frd(_v3(v))


# --------------------------------------------------------------------------- /clock
def clock_msg(t_ns: int) -> Clock:
    return Clock(clock=stamp_from_ns(t_ns))


def parse_clock(msg: Clock) -> dict:
    t = ns_from_stamp(msg.clock)
    return {"t_ns": t, "t": t / 1e9}


# --------------------------------------------------------------------------- odometry
def odometry_msg(t_ns: int, pos_ned, vel_ned, quat_ned_frd, omega_frd,
                 frame_id: str = MAP, child_frame_id: str = TARGET_BASE,
                 pose_cov=None, twist_cov=None) -> Odometry:
    """nav_msgs/Odometry: pose of ``child_frame_id`` in ``frame_id`` (ENU), twist in the child
    frame (FLU body axes) as nav_msgs specifies: linear = body-axis velocity, angular = body
    rates.  ``pose_cov``/``twist_cov``: optional 36-element row-major covariances, already in
    wire axes (copied verbatim)."""
    m = _header(Odometry(), t_ns, frame_id)
    m.child_frame_id = child_frame_id
    q = F.quat_normalize(np.asarray(quat_ned_frd, dtype=float))
    p = F.ned_to_enu(_v3(pos_ned))
    m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z = map(float, p)
    m.pose.pose.orientation = _quat_msg(F.quat_ned_frd_to_enu_flu(q))
    v_frd = F.rotmat_T_apply(F.quat_to_rotmat(q), _v3(vel_ned))
    m.twist.twist.linear = _vector3(F.frd_to_flu(v_frd))
    m.twist.twist.angular = _vector3(F.frd_to_flu(_v3(omega_frd)))
    if pose_cov is not None:
        m.pose.covariance = np.asarray(pose_cov, dtype=float).reshape(36)
    if twist_cov is not None:
        m.twist.covariance = np.asarray(twist_cov, dtype=float).reshape(36)
    return m


def parse_odometry(msg: Odometry) -> dict:
    """-> t_ns, t, frame_id, child_frame_id, pos_ned, quat_ned_frd, vel_frd (body axes),
    vel_ned (rotated with the message's orientation), omega_frd."""
    d = _hdr(msg)
    d["child_frame_id"] = msg.child_frame_id
    pp = msg.pose.pose.position
    d["pos_ned"] = F.enu_to_ned([pp.x, pp.y, pp.z])
    q = F.quat_enu_flu_to_ned_frd(_quat_arr(msg.pose.pose.orientation))
    d["quat_ned_frd"] = q
    d["vel_frd"] = F.flu_to_frd(_arr(msg.twist.twist.linear))
    d["vel_ned"] = F.quat_to_rotmat(q) @ d["vel_frd"]
    d["omega_frd"] = F.flu_to_frd(_arr(msg.twist.twist.angular))
    return d


# --------------------------------------------------------------------------- accel
def accel_msg(t_ns: int, acc_ned, omega_dot_frd, frame_id: str = MAP) -> AccelStamped:
    """geometry_msgs/AccelStamped of the vehicle: ``accel.linear`` = true inertial acceleration
    of the c.g. in map (ENU; NOT specific force); ``accel.angular`` = angular acceleration in
    body axes tow_target/base_link (FLU).  header.frame_id = map."""
    m = _header(AccelStamped(), t_ns, frame_id)
    m.accel.linear = _vector3(F.ned_to_enu(_v3(acc_ned)))
    m.accel.angular = _vector3(F.frd_to_flu(_v3(omega_dot_frd)))
    return m


def parse_accel(msg: AccelStamped) -> dict:
    d = _hdr(msg)
    d["acc_ned"] = F.enu_to_ned(_arr(msg.accel.linear))
    d["omega_dot_frd"] = F.flu_to_frd(_arr(msg.accel.angular))
    return d


# --------------------------------------------------------------------------- cable points
def cable_points_msg(t_ns: int, p_pos_ned, node_pos_ned, veh_quat_ned_frd,
                     frame_id: str = MAP) -> PoseArray:
    """PoseArray in map: poses[0] = tow point P, then the masses from the one next to P down to
    the vehicle c.g., which is last.  ``node_pos_ned`` is in the core's order (index 0 = the
    vehicle, n-1 = the mass next to P, as in PlantOutputs); the wire order is reversed.
    Orientations are identity except the vehicle's (its attitude)."""
    m = _header(PoseArray(), t_ns, frame_id)
    nodes = np.asarray(node_pos_ned, dtype=float).reshape(-1, 3)
    pts = np.vstack([_v3(p_pos_ned)[None, :], nodes[::-1]])
    enu = F.ned_to_enu(pts)
    poses = []
    for row in enu:
        p = Pose()
        p.position.x, p.position.y, p.position.z = map(float, row)
        poses.append(p)
    if len(nodes):
        q = F.quat_ned_frd_to_enu_flu(F.quat_normalize(np.asarray(veh_quat_ned_frd, float)))
        poses[-1].orientation = _quat_msg(q)
    m.poses = poses
    return m


def parse_cable_points(msg: PoseArray) -> dict:
    """-> p_pos_ned (3,), node_pos_ned (n, 3) in core order (index 0 = vehicle), veh_quat_ned_frd."""
    d = _hdr(msg)
    if not msg.poses:
        raise ValueError("cable PoseArray holds no poses (P must be first)")
    enu = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses], dtype=float)
    ned = F.enu_to_ned(enu)
    d["p_pos_ned"] = ned[0]
    d["node_pos_ned"] = ned[1:][::-1].copy()
    d["veh_quat_ned_frd"] = (F.quat_enu_flu_to_ned_frd(_quat_arr(msg.poses[-1].orientation))
                             if len(msg.poses) > 1 else None)
    return d


# --------------------------------------------------------------------------- wrench
def wrench_msg(t_ns: int, force, torque=None, frame_id: str = MAP) -> WrenchStamped:
    """WrenchStamped.  ``force``/``torque`` are core vectors: NED when ``frame_id`` is 'map',
    body FRD otherwise (e.g. 'tug/base_link' for the tension sensor)."""
    m = _header(WrenchStamped(), t_ns, frame_id)
    m.wrench.force = _vector3(to_wire_vec(force, frame_id))
    m.wrench.torque = _vector3(to_wire_vec(np.zeros(3) if torque is None else torque, frame_id))
    return m


def parse_wrench(msg: WrenchStamped) -> dict:
    """-> force, torque in core axes (NED for 'map', FRD for body frames)."""
    d = _hdr(msg)
    d["force"] = from_wire_vec(_arr(msg.wrench.force), d["frame_id"])
    d["torque"] = from_wire_vec(_arr(msg.wrench.torque), d["frame_id"])
    return d


# --------------------------------------------------------------------------- joint states
def joint_state_msg(t_ns: int, names, position=(), velocity=(), effort=(),
                    frame_id: str = "") -> JointState:
    m = _header(JointState(), t_ns, frame_id)
    m.name = [str(n) for n in names]
    m.position = [float(x) for x in np.asarray(position, dtype=float).reshape(-1)]
    m.velocity = [float(x) for x in np.asarray(velocity, dtype=float).reshape(-1)]
    m.effort = [float(x) for x in np.asarray(effort, dtype=float).reshape(-1)]
    return m


def parse_joint_state(msg: JointState) -> dict:
    d = _hdr(msg)
    d["name"] = list(msg.name)
    d["position"] = np.array(msg.position, dtype=float)
    d["velocity"] = np.array(msg.velocity, dtype=float)
    d["effort"] = np.array(msg.effort, dtype=float)
    return d


def reel_state_msg(t_ns: int, length_m: float, rate_mps: float) -> JointState:
    """/tow/reel/state: name 'reel', position = deployed length (m), velocity = dr/dt (m/s,
    positive paying out)."""
    return joint_state_msg(t_ns, [REEL_JOINT], [length_m], [rate_mps])


def parse_reel_state(msg: JointState) -> dict:
    d = parse_joint_state(msg)
    if d["name"] != [REEL_JOINT] or len(d["position"]) != 1 or len(d["velocity"]) != 1:
        raise ValueError(f"reel state must have name ['reel'] and one position and velocity "
                         f"(got {d['name']}, {len(d['position'])}, {len(d['velocity'])})")
    return {"t_ns": d["t_ns"], "t": d["t"], "length_m": float(d["position"][0]),
            "rate_mps": float(d["velocity"][0])}


def _ordered(d: dict, key: str) -> np.ndarray:
    idx = [d["name"].index(n) for n in SURFACE_NAMES]
    return d[key][idx]


def surfaces_msg(t_ns: int, defl, rate=None) -> JointState:
    """/tow/target/surfaces: actual (aileron, elevator, rudder) deflections (rad) and rates
    (rad/s), core sign convention (see module doc)."""
    return joint_state_msg(t_ns, SURFACE_NAMES, _v3(defl),
                           _v3(rate) if rate is not None else ())


def parse_surfaces(msg: JointState) -> dict:
    d = parse_joint_state(msg)
    if sorted(d["name"]) != sorted(SURFACE_NAMES) or len(d["position"]) != 3:
        raise ValueError(f"surfaces must name {list(SURFACE_NAMES)} (got {d['name']})")
    out = {"t_ns": d["t_ns"], "t": d["t"], "defl": _ordered(d, "position")}
    out["rate"] = _ordered(d, "velocity") if len(d["velocity"]) == 3 else None
    return out


class SurfaceCmdError(ValueError):
    """A malformed surface command.  ``reason`` is one of 'bad_names', 'bad_length',
    'non_finite', 'bad_stamp' (the keys the plant counts in summary.json)."""

    def __init__(self, reason: str, detail: str):
        self.reason = reason
        super().__init__(f"{reason}: {detail}")


def surface_cmd_msg(t_ns: int, defl_cmd) -> JointState:
    """/tow/autopilot/surface_cmd: names (aileron, elevator, rudder), position = commanded
    deflection (rad), core sign convention; velocity and effort empty."""
    return joint_state_msg(t_ns, SURFACE_NAMES, _v3(defl_cmd))


def parse_surface_cmd(msg: JointState, expected_t_ns: int | None = None) -> dict:
    """Validate and parse a surface command -> {t_ns, t, defl_cmd (aileron, elevator, rudder)}.

    Accepted: the three names, each exactly once, in any order; ``position`` of the same length;
    ``velocity``/``effort`` empty or of the same length (ignored); all positions finite; and,
    when ``expected_t_ns`` is given, a stamp equal to it.  Otherwise raises
    :class:`SurfaceCmdError`.  Range limits are NOT checked here (the plant clamps to its
    actuator limits)."""
    names = list(msg.name)
    t = ns_from_stamp(msg.header.stamp)
    if len(names) != len(set(names)) or sorted(names) != sorted(SURFACE_NAMES):
        raise SurfaceCmdError("bad_names", f"names {names}, expected {list(SURFACE_NAMES)}")
    if len(msg.position) != len(names) or len(msg.velocity) not in (0, len(names)) \
            or len(msg.effort) not in (0, len(names)):
        raise SurfaceCmdError("bad_length", f"{len(names)} names, {len(msg.position)} positions,"
                                            f" {len(msg.velocity)} velocities,"
                                            f" {len(msg.effort)} efforts")
    pos = np.array(msg.position, dtype=float)
    if not np.all(np.isfinite(pos)):
        raise SurfaceCmdError("non_finite", f"positions {pos.tolist()}")
    if expected_t_ns is not None and t != int(expected_t_ns):
        raise SurfaceCmdError("bad_stamp", f"stamp {t} ns, current tick {int(expected_t_ns)} ns")
    idx = [names.index(n) for n in SURFACE_NAMES]
    return {"t_ns": t, "t": t / 1e9, "defl_cmd": pos[idx]}


# --------------------------------------------------------------------------- sensors
def _cov9(c) -> list:
    return [float(x) for x in np.asarray(c, dtype=float).reshape(9)]


def _unknown_cov() -> list:
    return [-1.0] + [0.0] * 8


def imu_msg(t_ns: int, gyro_frd, specific_force_frd, frame_id: str = TARGET_IMU,
            gyro_cov_frd=None, accel_cov_frd=None) -> Imu:
    """/tow/sensors/imu: angular_velocity = rate-gyro reading, linear_acceleration = accelerometer
    specific force (a - g, body axes), both FLU; no orientation (orientation_covariance[0] = -1).
    Optional 3x3 covariances in FRD are mapped to FLU; default all zero ("unknown")."""
    m = _header(Imu(), t_ns, frame_id)
    m.orientation_covariance = _unknown_cov()
    m.angular_velocity = _vector3(F.frd_to_flu(_v3(gyro_frd)))
    m.linear_acceleration = _vector3(F.frd_to_flu(_v3(specific_force_frd)))
    if gyro_cov_frd is not None:
        m.angular_velocity_covariance = _cov9(F.frd_to_flu_cov(gyro_cov_frd))
    if accel_cov_frd is not None:
        m.linear_acceleration_covariance = _cov9(F.frd_to_flu_cov(accel_cov_frd))
    return m


def parse_imu(msg: Imu) -> dict:
    d = _hdr(msg)
    d["gyro_frd"] = F.flu_to_frd(_arr(msg.angular_velocity))
    d["specific_force_frd"] = F.flu_to_frd(_arr(msg.linear_acceleration))
    d["gyro_cov_frd"] = F.flu_to_frd_cov(np.array(msg.angular_velocity_covariance).reshape(3, 3))
    d["accel_cov_frd"] = F.flu_to_frd_cov(
        np.array(msg.linear_acceleration_covariance).reshape(3, 3))
    d["has_orientation"] = msg.orientation_covariance[0] != -1.0
    return d


def vertical_gyro_msg(t_ns: int, phi: float, theta: float, frame_id: str = TARGET_BASE,
                      orientation_cov=None) -> Imu:
    """/tow/sensors/vertical_gyro: orientation only.  The quaternion is the REP-103 attitude
    (FLU -> ENU-level frame) with roll = phi, pitch = -theta, yaw = 0, i.e. the core attitude
    (phi, theta) with the heading replaced by east; no rates or accelerations
    (angular_velocity_covariance[0] = linear_acceleration_covariance[0] = -1).
    ``orientation_cov``: optional 3x3 (roll, pitch, yaw) covariance in wire axes."""
    m = _header(Imu(), t_ns, frame_id)
    m.orientation = _quat_msg(F.quat_from_euler(float(phi), -float(theta), 0.0))
    m.angular_velocity_covariance = _unknown_cov()
    m.linear_acceleration_covariance = _unknown_cov()
    if orientation_cov is not None:
        m.orientation_covariance = _cov9(orientation_cov)
    return m


def parse_vertical_gyro(msg: Imu) -> dict:
    """-> phi, theta (rad, core convention: right wing down and nose up positive)."""
    d = _hdr(msg)
    roll, pitch, _yaw = F.euler_from_quat(_quat_arr(msg.orientation))
    d["phi"], d["theta"] = float(roll), float(-pitch)
    d["orientation_cov"] = np.array(msg.orientation_covariance).reshape(3, 3)
    return d


def cable_angle_msg(t_ns: int, phi_t: float, theta_t: float,
                    frame_id: str = TARGET_BASE) -> Vector3Stamped:
    """/tow/sensors/cable_angle: vector.x = Phi_T, vector.y = Theta_T (rad), z = 0.
    Angles as defined in docs/interfaces.md (core convention, no frame conversion)."""
    m = _header(Vector3Stamped(), t_ns, frame_id)
    m.vector = Vector3(x=float(phi_t), y=float(theta_t), z=0.0)
    return m


def parse_cable_angle(msg: Vector3Stamped) -> dict:
    d = _hdr(msg)
    d["phi_t"], d["theta_t"] = float(msg.vector.x), float(msg.vector.y)
    return d


# --------------------------------------------------------------------------- tug trajectory
def tow_point_trajectory_msg(t_ns: int, samples, frame_id: str = MAP
                             ) -> MultiDOFJointTrajectory:
    """/tug/tow_point_trajectory stamped t_k: one joint 'tow_point'; one point per sample
    ``(ts_ns, pos_ned, vel_ned, acc_ned)`` with ``time_from_start = ts_ns - t_ns`` (>= 0),
    transforms[0].translation = P position (ENU, rotation identity), velocities[0].linear,
    accelerations[0].linear in ENU (angular parts 0)."""
    t0 = _check_ns(t_ns)
    m = _header(MultiDOFJointTrajectory(), t0, frame_id)
    m.joint_names = [TOW_POINT_JOINT]
    pts = []
    last = None
    for ts, pos, vel, acc in samples:
        ts = _check_ns(ts)
        if ts < t0 or (last is not None and ts < last):
            raise ValueError("trajectory sample times must be >= the stamp and non-decreasing")
        last = ts
        pt = MultiDOFJointTrajectoryPoint()
        tr = Transform()
        tr.translation = _vector3(F.ned_to_enu(_v3(pos)))
        pt.transforms = [tr]
        pt.velocities = [Twist(linear=_vector3(F.ned_to_enu(_v3(vel))))]
        pt.accelerations = [Twist(linear=_vector3(F.ned_to_enu(_v3(acc))))]
        pt.time_from_start = duration_from_ns(ts - t0)
        pts.append(pt)
    m.points = pts
    return m


def parse_tow_point_trajectory(msg: MultiDOFJointTrajectory) -> dict:
    """-> t_ns, t, samples = [(ts_ns, pos_ned, vel_ned, acc_ned), ...]."""
    d = _hdr(msg)
    if list(msg.joint_names) != [TOW_POINT_JOINT]:
        raise ValueError(f"expected joint_names ['tow_point'], got {list(msg.joint_names)}")
    out = []
    for pt in msg.points:
        ts = d["t_ns"] + ns_from_duration(pt.time_from_start)
        out.append((ts, F.enu_to_ned(_arr(pt.transforms[0].translation)),
                    F.enu_to_ned(_arr(pt.velocities[0].linear)),
                    F.enu_to_ned(_arr(pt.accelerations[0].linear))))
    d["samples"] = out
    return d


# --------------------------------------------------------------------------- autopilot command
AUTOPILOT_MODES = ("off", "scas", "maneuver", "stationkeep")
_SCAS_AXES = ("roll", "pitch", "yaw")


class CommandError(ValueError):
    """An invalid /tow/autopilot/command JSON object."""


def _num(d: dict, key: str, required: bool, default=None, gt=None, ge=None) -> float | None:
    if key not in d:
        if required:
            raise CommandError(f"{key}: required for mode {d.get('mode')!r}")
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise CommandError(f"{key}: must be a finite number (got {v!r})")
    if gt is not None and not v > gt:
        raise CommandError(f"{key}: must be > {gt} (got {v!r})")
    if ge is not None and not v >= ge:
        raise CommandError(f"{key}: must be >= {ge} (got {v!r})")
    return float(v)


def _validate_command(d) -> dict:
    if not isinstance(d, dict):
        raise CommandError("command must be a JSON object")
    allowed = {"mode", "phi_t_rad", "theta_t_rad", "maneuver_time_s", "delay_s", "scas"}
    unknown = set(d) - allowed
    if unknown:
        raise CommandError(f"unknown keys {sorted(unknown)} (allowed: {sorted(allowed)})")
    mode = d.get("mode")
    if mode not in AUTOPILOT_MODES:
        raise CommandError(f"mode: must be one of {list(AUTOPILOT_MODES)} (got {mode!r})")
    need_target = mode in ("maneuver", "stationkeep")
    out = {"mode": mode,
           "phi_t_rad": _num(d, "phi_t_rad", need_target),
           "theta_t_rad": _num(d, "theta_t_rad", need_target),
           "maneuver_time_s": _num(d, "maneuver_time_s", mode == "maneuver", gt=0.0),
           "delay_s": _num(d, "delay_s", False, default=0.0, ge=0.0)}
    scas = d.get("scas")
    if scas is None:
        out["scas"] = {a: True for a in _SCAS_AXES}
    else:
        if not isinstance(scas, dict) or set(scas) - set(_SCAS_AXES) \
                or not all(isinstance(v, bool) for v in scas.values()):
            raise CommandError(f"scas: must be an object with boolean roll/pitch/yaw (got {scas!r})")
        out["scas"] = {a: bool(scas.get(a, True)) for a in _SCAS_AXES}
    return out


def autopilot_command_msg(mode: str, phi_t_rad: float | None = None,
                          theta_t_rad: float | None = None, maneuver_time_s: float | None = None,
                          delay_s: float | None = None, scas: dict | None = None) -> String:
    """std_msgs/String holding the command JSON (validated; None fields are omitted)."""
    d = {"mode": mode}
    for k, v in (("phi_t_rad", phi_t_rad), ("theta_t_rad", theta_t_rad),
                 ("maneuver_time_s", maneuver_time_s), ("delay_s", delay_s), ("scas", scas)):
        if v is not None:
            d[k] = v if k == "scas" else float(v)
    _validate_command(d)
    return String(data=json.dumps(d, sort_keys=True))


def parse_autopilot_command(msg_or_text) -> dict:
    """Parse and validate -> {mode, phi_t_rad, theta_t_rad, maneuver_time_s, delay_s,
    scas{roll,pitch,yaw}} with defaults filled in (delay 0, scas all true, absent targets None).
    Raises :class:`CommandError`."""
    text = msg_or_text.data if hasattr(msg_or_text, "data") else msg_or_text
    try:
        d = json.loads(text)
    except (TypeError, ValueError) as exc:
        raise CommandError(f"not valid JSON: {exc}") from None
    return _validate_command(d)


# --------------------------------------------------------------------------- diagnostics
_LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN,
           "ERROR": DiagnosticStatus.ERROR, "STALE": DiagnosticStatus.STALE}


def diagnostic_array_msg(t_ns: int, statuses) -> DiagnosticArray:
    """``statuses``: iterable of dicts {name, level ('OK'|'WARN'|'ERROR'|'STALE' or int),
    message, hardware_id (optional), values (optional mapping, values str()-ed)}."""
    m = _header(DiagnosticArray(), t_ns, "")
    out = []
    for s in statuses:
        lvl = s.get("level", "OK")
        lvl = _LEVELS[lvl] if isinstance(lvl, str) else bytes([int(lvl)])
        st = DiagnosticStatus(level=lvl, name=str(s["name"]), message=str(s.get("message", "")),
                              hardware_id=str(s.get("hardware_id", "")))
        st.values = [KeyValue(key=str(k), value=str(v)) for k, v in (s.get("values") or {}).items()]
        out.append(st)
    m.status = out
    return m


def parse_diagnostic_array(msg: DiagnosticArray) -> dict:
    d = _hdr(msg)
    inv = {v: k for k, v in _LEVELS.items()}
    d["status"] = [{"name": s.name, "level": inv.get(s.level, s.level), "message": s.message,
                    "hardware_id": s.hardware_id, "values": {kv.key: kv.value for kv in s.values}}
                   for s in msg.status]
    return d
