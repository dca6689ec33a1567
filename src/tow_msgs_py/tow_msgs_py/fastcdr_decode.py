"""Direct CDR decoding of the contract's message types (no rclpy message objects).

The nodes subscribe with ``raw=True`` (serialized CDR bytes) and decode here; building rclpy
message objects (``deserialize_message`` / a typed subscription) costs 10-70 us per message in
Python, these functions 2-10 us.

Two kinds of functions:

* ``decode_<type>(data)``: a light *view* of the message - nested :class:`View` objects with the
  field names of the rclpy message (``view.header.stamp.sec``, ``view.name``, ``view.position``,
  ...) and the values rclpy's deserialization gives: strings cut at the first NUL and decoded as
  UTF-8 with errors replaced (rosidl_generator_py: ``PyUnicode_DecodeUTF8(s, strlen(s),
  "replace")``), float64 sequences as ``array.array('d')``, fixed float64 arrays as numpy arrays,
  octets as 1-byte ``bytes``.  A view can be passed to the :mod:`tow_msgs_py.convert` parsers
  (they only read attributes), which is how the validating parsers are reused exactly;
* ``parse_<type>(data)``: the dict of ``convert.parse_<type>(deserialize_message(data, T))``,
  bit for bit (the frame maps are signed permutations; the quaternion products and the
  normalisation are written out in the operation order of :mod:`tow_msgs_py.frames`; the numpy
  calls whose rounding is numpy's own - the rotation matmul of ``parse_odometry``, the
  arctan2/arcsin of ``parse_vertical_gyro`` - are made through numpy on arrays of the same shape).

The byte layouts are not written here: every field walk is a decoder generated from the
installed message definition (:func:`tow_msgs_py.msgdef.reader`, rosidl introspection); this
module only turns the values into views and core quantities.
Every function is checked against ``rclpy.serialization.deserialize_message`` (+ the convert
parser) in tests/test_fastcdr_decode.py.  Encapsulation: plain CDR (XCDR1) little or big
endian (``00 01`` / ``00 00``), as Fast DDS writes for ROS 2; another encapsulation or a
truncated buffer raises :class:`CdrDecodeError` (a ValueError).  Invalid *content* raises what
the convert parser raises (SurfaceCmdError, CommandError, ValueError), except a trajectory point
without a transform/velocity/acceleration: ValueError here, IndexError in convert.
Not a core (numpy, struct, tow_msgs_py.frames/convert/topics/msgdef and through them the ROS
message packages; no rclpy).
"""
from __future__ import annotations

import math
import struct

import numpy as np

from . import convert as C
from . import frames as F
from .fastcdr import qmul as _qmul   # frames.quat_mul written out (one copy for both codecs)
from .msgdef import reader, viewer
from .topics import MAP, REEL_JOINT, SURFACE_NAMES, TOW_POINT_JOINT

__all__ = [
    "View", "CdrDecodeError",
    "decode_clock", "decode_header_stamp_ns", "decode_joint_state", "decode_diagnostic_array",
    "decode_string", "decode_tow_point_trajectory",
    "parse_clock", "parse_odometry", "parse_accel", "parse_wrench", "parse_cable_points",
    "parse_joint_state", "parse_reel_state", "parse_surfaces", "parse_surface_cmd",
    "parse_imu", "parse_vertical_gyro", "parse_cable_angle", "parse_tow_point_trajectory",
    "tow_point_samples",
    "parse_diagnostic_array", "parse_autopilot_command",
]

_NS = 1_000_000_000


class CdrDecodeError(ValueError):
    """Bytes that are not a plain-CDR message of the expected type (bad encapsulation, short)."""


class View:
    """Attribute bag standing in for an rclpy message (field names as attributes)."""

    def __init__(self, **kw):
        self.__dict__.update(kw)

    def __repr__(self) -> str:
        return "View(" + ", ".join(f"{k}={v!r}" for k, v in self.__dict__.items()) + ")"


# --------------------------------------------------------------------------- readers
def _read(type_str: str, **kw):
    """The generated reader of ``type_str`` behind the encapsulation check."""
    r = reader(type_str, **kw)
    le, be = r.le, r.be

    def read(data):
        if len(data) < 4 or data[0] != 0:
            raise CdrDecodeError("not a plain CDR buffer (encapsulation header)")
        flag = data[1]
        if flag == 1:
            return le(data)
        if flag == 0:
            return be(data)
        raise CdrDecodeError(f"unsupported CDR encapsulation {bytes(data[:2]).hex()} (plain CDR only)")
    return read


_R_CLOCK = _read("rosgraph_msgs/msg/Clock")
_R_STAMP = _read("builtin_interfaces/msg/Time")       # the leading stamp of every stamped type
_R_STRING = _read("std_msgs/msg/String")
_R_JS = _read("sensor_msgs/msg/JointState")
_R_DIAG = _read("diagnostic_msgs/msg/DiagnosticArray")
_R_TRAJ = _read("trajectory_msgs/msg/MultiDOFJointTrajectory")
_R_ODOM = _read("nav_msgs/msg/Odometry", skip=("pose.covariance", "twist.covariance"))
_R_ACCEL = _read("geometry_msgs/msg/AccelStamped")
_R_WRENCH = _read("geometry_msgs/msg/WrenchStamped")
_R_VEC3 = _read("geometry_msgs/msg/Vector3Stamped")
_R_POSES = _read("geometry_msgs/msg/PoseArray", raw=("poses",))
_R_IMU = _read("sensor_msgs/msg/Imu", skip=("orientation",))
_R_IMU_LEAN = _read("sensor_msgs/msg/Imu", skip=("orientation", "angular_velocity_covariance",
                                                 "linear_acceleration_covariance"))
_R_VG = _read("sensor_msgs/msg/Imu", skip=("angular_velocity", "linear_acceleration"))


def _guard(fn):
    """struct/index errors on short or corrupt buffers -> CdrDecodeError (a ValueError)."""
    def wrapped(data, *a, **kw):
        try:
            return fn(data, *a, **kw)
        except (struct.error, IndexError, OverflowError) as exc:
            raise CdrDecodeError(f"{fn.__name__}: truncated or corrupt CDR ({exc})") from None
    wrapped.__name__ = fn.__name__
    wrapped.__qualname__ = fn.__qualname__
    wrapped.__doc__ = fn.__doc__
    return wrapped


def _stamp_view(t_ns: int) -> View:
    sec, nsec = divmod(t_ns, _NS)
    return View(sec=sec, nanosec=nsec)


def _hdr_dict(t_ns: int, frame_id: str) -> dict:
    return {"t_ns": t_ns, "t": t_ns / 1e9, "frame_id": frame_id}


# --------------------------------------------------------------------------- quaternion steps
# frames.quat_conj(_Q_M) / quat_conj(_Q_B): computed by frames itself (exact constants)
_CM = F.quat_conj(F.Q_M).tolist()
_CB = F.quat_conj(F.Q_B).tolist()


def _enu_flu_to_ned_frd(w, x, y, z):
    """frames.quat_enu_flu_to_ned_frd([w, x, y, z]) -> (w, x, y, z)."""
    m = _qmul(_CM[0], _CM[1], _CM[2], _CM[3], w, x, y, z)
    return _qmul(m[0], m[1], m[2], m[3], _CB[0], _CB[1], _CB[2], _CB[3])


def _rotmat(w, x, y, z) -> np.ndarray:
    """frames.quat_to_rotmat of one quaternion (normalised first, same checks and formulas)."""
    n = math.sqrt(((w * w + x * x) + y * y) + z * z)
    if n == 0 or not math.isfinite(n):
        raise ValueError("quaternion with zero or non-finite norm")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


# --------------------------------------------------------------------------- views
_V_JS = viewer("sensor_msgs/msg/JointState", View)
_V_DIAG = viewer("diagnostic_msgs/msg/DiagnosticArray", View)
_V_TRAJ = viewer("trajectory_msgs/msg/MultiDOFJointTrajectory", View)


@_guard
def decode_header_stamp_ns(data) -> int:
    """header.stamp (or Clock.clock) of any stamped contract message, in ns."""
    sec, nsec = _R_STAMP(data)
    return sec * _NS + nsec


@_guard
def decode_clock(data) -> View:
    """rosgraph_msgs/Clock."""
    sec, nsec = _R_CLOCK(data)
    return View(clock=View(sec=sec, nanosec=nsec))


@_guard
def decode_string(data) -> View:
    """std_msgs/String."""
    (s,) = _R_STRING(data)
    return View(data=s)


@_guard
def decode_joint_state(data) -> View:
    """sensor_msgs/JointState."""
    return _V_JS(_R_JS(data))


@_guard
def decode_diagnostic_array(data) -> View:
    """diagnostic_msgs/DiagnosticArray (level as 1-byte bytes, like rclpy)."""
    return _V_DIAG(_R_DIAG(data))


@_guard
def decode_tow_point_trajectory(data) -> View:
    """trajectory_msgs/MultiDOFJointTrajectory (every field; see parse_tow_point_trajectory)."""
    return _V_TRAJ(_R_TRAJ(data))


# --------------------------------------------------------------------------- parsers
@_guard
def parse_clock(data) -> dict:
    """= convert.parse_clock."""
    sec, nsec = _R_CLOCK(data)
    t = sec * _NS + nsec
    return {"t_ns": t, "t": t / 1e9}


@_guard
def parse_odometry(data) -> dict:
    """= convert.parse_odometry (nav_msgs/Odometry)."""
    sec, nsec, frame_id, child, px, py, pz, ox, oy, oz, ow, lx, ly, lz, ax, ay, az = _R_ODOM(data)
    d = _hdr_dict(sec * _NS + nsec, frame_id)
    d["child_frame_id"] = child
    d["pos_ned"] = np.array([py, px, -pz])
    q = _enu_flu_to_ned_frd(ow, ox, oy, oz)
    d["quat_ned_frd"] = np.array(q)
    vf = np.array([lx, -ly, -lz])
    d["vel_frd"] = vf
    d["vel_ned"] = _rotmat(*q) @ vf              # the same numpy matmul as convert
    d["omega_frd"] = np.array([ax, -ay, -az])
    return d


@_guard
def parse_accel(data) -> dict:
    """= convert.parse_accel (geometry_msgs/AccelStamped)."""
    sec, nsec, frame_id, lx, ly, lz, ax, ay, az = _R_ACCEL(data)
    d = _hdr_dict(sec * _NS + nsec, frame_id)
    d["acc_ned"] = np.array([ly, lx, -lz])
    d["omega_dot_frd"] = np.array([ax, -ay, -az])
    return d


@_guard
def parse_wrench(data) -> dict:
    """= convert.parse_wrench (geometry_msgs/WrenchStamped; NED for 'map', else FRD)."""
    sec, nsec, frame_id, fx, fy, fz, tx, ty, tz = _R_WRENCH(data)
    d = _hdr_dict(sec * _NS + nsec, frame_id)
    if frame_id == MAP:
        d["force"] = np.array([fy, fx, -fz])
        d["torque"] = np.array([ty, tx, -tz])
    else:
        d["force"] = np.array([fx, -fy, -fz])
        d["torque"] = np.array([tx, -ty, -tz])
    return d


@_guard
def parse_cable_angle(data) -> dict:
    """= convert.parse_cable_angle (geometry_msgs/Vector3Stamped)."""
    sec, nsec, frame_id, x, y, _z = _R_VEC3(data)
    d = _hdr_dict(sec * _NS + nsec, frame_id)
    d["phi_t"], d["theta_t"] = x, y
    return d


@_guard
def parse_cable_points(data) -> dict:
    """= convert.parse_cable_points (geometry_msgs/PoseArray)."""
    sec, nsec, frame_id, (m, pos, _size) = _R_POSES(data)
    t = sec * _NS + nsec
    if m == 0:
        raise ValueError("cable PoseArray holds no poses (P must be first)")
    a = np.frombuffer(data, dtype="<f8" if data[1] == 1 else ">f8", count=7 * m,
                      offset=pos).reshape(m, 7)
    ned = a[:, [1, 0, 2]].astype(np.float64)      # enu_to_ned: (e, n, u) -> (n, e, -u)
    ned[:, 2] = -ned[:, 2]
    d = _hdr_dict(t, frame_id)
    d["p_pos_ned"] = ned[0]
    d["node_pos_ned"] = ned[1:][::-1].copy()
    if m > 1:
        qx, qy, qz, qw = (float(v) for v in a[m - 1, 3:7])
        d["veh_quat_ned_frd"] = np.array(_enu_flu_to_ned_frd(qw, qx, qy, qz))
    else:
        d["veh_quat_ned_frd"] = None
    return d


def parse_joint_state(data) -> dict:
    """= convert.parse_joint_state (sensor_msgs/JointState)."""
    return C.parse_joint_state(decode_joint_state(data))


@_guard
def _js(data):
    return _R_JS(data)


def parse_reel_state(data) -> dict:
    """= convert.parse_reel_state (ValueError on a bad reel state, as there)."""
    v = _js(data)
    sec, nsec, _frame, names, pos, vel, _eff = v
    if names == _REEL_NAMES and len(pos) == 1 and len(vel) == 1:
        t = sec * _NS + nsec
        return {"t_ns": t, "t": t / 1e9, "length_m": pos[0], "rate_mps": vel[0]}
    return C.parse_reel_state(_V_JS(v))


def parse_surfaces(data) -> dict:
    """= convert.parse_surfaces."""
    v = _js(data)
    sec, nsec, _frame, names, pos, vel, _eff = v
    if names == _SURF_NAMES and len(pos) == 3 and len(vel) in (0, 3):
        t = sec * _NS + nsec
        return {"t_ns": t, "t": t / 1e9, "defl": np.array(pos),
                "rate": np.array(vel) if len(vel) == 3 else None}
    return C.parse_surfaces(_V_JS(v))


def parse_surface_cmd(data, expected_t_ns: int | None = None) -> dict:
    """= convert.parse_surface_cmd (the same validation: convert.SurfaceCmdError with its
    ``reason``); a buffer that is not a JointState raises CdrDecodeError."""
    v = _js(data)
    sec, nsec, _frame, names, pos, vel, eff = v
    if names == _SURF_NAMES and len(pos) == 3 and len(vel) in (0, 3) \
            and len(eff) in (0, 3) and expected_t_ns is None \
            and _isfinite(pos[0]) and _isfinite(pos[1]) and _isfinite(pos[2]):
        t = sec * _NS + nsec
        return {"t_ns": t, "t": t / 1e9, "defl_cmd": np.array(pos)}
    return C.parse_surface_cmd(_V_JS(v), expected_t_ns)


_REEL_NAMES = [REEL_JOINT]
_SURF_NAMES = list(SURFACE_NAMES)
_isfinite = math.isfinite


@_guard
def parse_imu(data, covariances: bool = True) -> dict:
    """= convert.parse_imu (sensor_msgs/Imu of /tow/sensors/imu); ``covariances=False``
    leaves out gyro_cov_frd / accel_cov_frd (the rest is the same)."""
    if covariances:
        sec, nsec, frame_id, ocov, wx, wy, wz, gcov, fx, fy, fz, acov = _R_IMU(data)
    else:
        sec, nsec, frame_id, ocov, wx, wy, wz, fx, fy, fz = _R_IMU_LEAN(data)
    oc0 = ocov[0]
    d = _hdr_dict(sec * _NS + nsec, frame_id)
    d["gyro_frd"] = np.array([wx, -wy, -wz])
    d["specific_force_frd"] = np.array([fx, -fy, -fz])
    if covariances:
        d["gyro_cov_frd"] = _flu_to_frd_cov(gcov)
        d["accel_cov_frd"] = _flu_to_frd_cov(acov)
    d["has_orientation"] = np.float64(oc0) != -1.0
    return d


def _flu_to_frd_cov(c9) -> np.ndarray:
    """frames.flu_to_frd_cov of a row-major 3x3: P C P^T with P = diag(1, -1, -1), as the
    frames function computes it (entries with one body-y/z index negated once, with two
    negated twice - i.e. unchanged, including a NaN's sign)."""
    a = np.array(c9).reshape(3, 3)
    a[0, 1:] = -a[0, 1:]
    a[1:, 0] = -a[1:, 0]
    return a


@_guard
def parse_vertical_gyro(data) -> dict:
    """= convert.parse_vertical_gyro (roll/pitch through frames.euler_from_quat, numpy's
    arctan2/arcsin; its scalar form, bit for bit)."""
    sec, nsec, frame_id, qx, qy, qz, qw, cov, _c1, _c2 = _R_VG(data)
    d = _hdr_dict(sec * _NS + nsec, frame_id)
    roll, pitch, _yaw = F.euler_from_quat_scalar(qw, qx, qy, qz)
    d["phi"], d["theta"] = float(roll), float(-pitch)
    d["orientation_cov"] = np.array(cov).reshape(3, 3)
    return d


@_guard
def tow_point_samples(data) -> tuple:
    """(t_ns, frame_id, [(ts_ns, (n, e, d) position, velocity, acceleration), ...]) of a
    /tug/tow_point_trajectory: the samples of parse_tow_point_trajectory as tuples of floats
    (NED), without numpy; the same checks."""
    sec, nsec, frame_id, names, points = _R_TRAJ(data)
    t = sec * _NS + nsec
    if names != [TOW_POINT_JOINT]:
        raise ValueError(f"expected joint_names ['tow_point'], got {names}")
    out = []
    for tfs, vels, accs, dsec, dnsec in points:
        if not (tfs and vels and accs):
            raise ValueError("tow point trajectory point without a transform, velocity "
                             "or acceleration")
        p, v, a = tfs[0], vels[0], accs[0]
        out.append((t + dsec * _NS + dnsec, (p[1], p[0], -p[2]), (v[1], v[0], -v[2]),
                    (a[1], a[0], -a[2])))                # enu_to_ned
    return t, frame_id, out


def parse_tow_point_trajectory(data) -> dict:
    """= convert.parse_tow_point_trajectory (ValueError for joint names other than
    ['tow_point'] or a point without a transform/velocity/acceleration)."""
    t, frame_id, samples = tow_point_samples(data)
    d = _hdr_dict(t, frame_id)
    d["samples"] = [(ts, np.array(p), np.array(v), np.array(a)) for ts, p, v, a in samples]
    return d


def parse_diagnostic_array(data) -> dict:
    """= convert.parse_diagnostic_array."""
    return C.parse_diagnostic_array(decode_diagnostic_array(data))


def parse_autopilot_command(data) -> dict:
    """= convert.parse_autopilot_command of a std_msgs/String's bytes (CommandError as there)."""
    return C.parse_autopilot_command(decode_string(data))
