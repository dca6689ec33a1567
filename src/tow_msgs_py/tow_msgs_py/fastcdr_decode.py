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

Every function is checked against ``rclpy.serialization.deserialize_message`` (+ the convert
parser) in tests/test_fastcdr_decode.py.  Encapsulation: plain CDR (XCDR1) little or big
endian (``00 01`` / ``00 00``), as Fast DDS writes for ROS 2; another encapsulation or a
truncated buffer raises :class:`CdrDecodeError` (a ValueError).  Invalid *content* raises what
the convert parser raises (SurfaceCmdError, CommandError, ValueError), except a trajectory point
without a transform/velocity/acceleration: ValueError here, IndexError in convert.
Not a core (numpy, struct and tow_msgs_py.frames/convert/topics; no rclpy).
"""
from __future__ import annotations

import math
import struct
from array import array

import numpy as np

from . import frames as F
from .fastcdr import qmul as _qmul   # frames.quat_mul written out (one copy for both codecs)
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


# --------------------------------------------------------------------------- reader
_LE = {name: struct.Struct("<" + name) for name in ("I", "iI", "3d", "4d", "6d", "7d", "9d", "d")}
_BE = {name: struct.Struct(">" + name) for name in _LE}


def _structs(data):
    if len(data) < 4 or data[0] != 0:
        raise CdrDecodeError("not a plain CDR buffer (encapsulation header)")
    if data[1] == 1:
        return _LE
    if data[1] == 0:
        return _BE
    raise CdrDecodeError(f"unsupported CDR encapsulation {bytes(data[:2]).hex()} (plain CDR only)")


def _al(pos: int, n: int) -> int:
    """``pos`` (absolute, header at 0..3) aligned to ``n`` relative to byte 4."""
    return pos + (-(pos - 4) % n)


def _count(S, data, pos: int):
    """A uint32 (string length or sequence count) at the next 4-aligned position -> (n, pos after)."""
    pos = _al(pos, 4)
    (n,) = S["I"].unpack_from(data, pos)
    return n, pos + 4


def _string(S, data, pos: int):
    """(str as rclpy gives it, position after it); ``pos`` is 4-aligned already or not."""
    n, pos = _count(S, data, pos)
    end = pos + n
    if end > len(data):
        raise CdrDecodeError("string runs past the end of the buffer")
    raw = bytes(data[pos:end])
    i = raw.find(b"\0")
    if i >= 0:
        raw = raw[:i]
    return raw.decode("utf-8", "replace"), end


def _strings(S, data, pos: int):
    n, pos = _count(S, data, pos)
    out = []
    for _ in range(n):
        s, pos = _string(S, data, pos)
        out.append(s)
    return out, pos


def _doubles(S, data, pos: int):
    """sequence<double> -> (array('d'), pos)."""
    n, pos = _count(S, data, pos)
    if n == 0:
        return array("d"), pos
    pos = _al(pos, 8)
    end = pos + 8 * n
    if end > len(data):
        raise CdrDecodeError("sequence runs past the end of the buffer")
    a = array("d", bytes(data[pos:end]))
    if S is _BE:
        a.byteswap()
    return a, end


def _header(S, data):
    """(t_ns, frame_id, position after the header)."""
    sec, nsec = S["iI"].unpack_from(data, 4)
    frame_id, pos = _string(S, data, 12)
    return sec * _NS + nsec, frame_id, pos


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
@_guard
def decode_header_stamp_ns(data) -> int:
    """header.stamp (or Clock.clock) of any stamped contract message, in ns."""
    S = _structs(data)
    sec, nsec = S["iI"].unpack_from(data, 4)
    return sec * _NS + nsec


@_guard
def decode_clock(data) -> View:
    """rosgraph_msgs/Clock."""
    S = _structs(data)
    sec, nsec = S["iI"].unpack_from(data, 4)
    return View(clock=View(sec=sec, nanosec=nsec))


@_guard
def decode_string(data) -> View:
    """std_msgs/String."""
    S = _structs(data)
    s, _ = _string(S, data, 4)
    return View(data=s)


@_guard
def decode_joint_state(data) -> View:
    """sensor_msgs/JointState."""
    S = _structs(data)
    t, frame_id, pos = _header(S, data)
    names, pos = _strings(S, data, pos)
    position, pos = _doubles(S, data, pos)
    velocity, pos = _doubles(S, data, pos)
    effort, pos = _doubles(S, data, pos)
    return View(header=View(stamp=_stamp_view(t), frame_id=frame_id), name=names,
                position=position, velocity=velocity, effort=effort)


@_guard
def decode_diagnostic_array(data) -> View:
    """diagnostic_msgs/DiagnosticArray (level as 1-byte bytes, like rclpy)."""
    S = _structs(data)
    t, frame_id, pos = _header(S, data)
    n, pos = _count(S, data, pos)
    status = []
    for _ in range(n):
        level = bytes(data[pos:pos + 1])
        if len(level) != 1:
            raise CdrDecodeError("status level past the end of the buffer")
        pos += 1
        name, pos = _string(S, data, pos)
        message, pos = _string(S, data, pos)
        hw, pos = _string(S, data, pos)
        m, pos = _count(S, data, pos)
        values = []
        for _ in range(m):
            k, pos = _string(S, data, pos)
            v, pos = _string(S, data, pos)
            values.append(View(key=k, value=v))
        status.append(View(level=level, name=name, message=message, hardware_id=hw,
                           values=values))
    return View(header=View(stamp=_stamp_view(t), frame_id=frame_id), status=status)


@_guard
def decode_tow_point_trajectory(data) -> View:
    """trajectory_msgs/MultiDOFJointTrajectory (every field; see parse_tow_point_trajectory)."""
    S = _structs(data)
    t, frame_id, pos = _header(S, data)
    joint_names, pos = _strings(S, data, pos)
    n, pos = _count(S, data, pos)
    d7, d6, u32 = S["7d"], S["6d"], S["I"]
    points = []
    for _ in range(n):
        seqs = []
        for kind in ("tf", "tw", "tw"):
            pos = _al(pos, 4)
            (m,) = u32.unpack_from(data, pos)
            pos += 4
            items = []
            for _ in range(m):
                pos = _al(pos, 8)
                if kind == "tf":
                    tx, ty, tz, rx, ry, rz, rw = d7.unpack_from(data, pos)
                    pos += 56
                    items.append(View(translation=View(x=tx, y=ty, z=tz),
                                      rotation=View(x=rx, y=ry, z=rz, w=rw)))
                else:
                    lx, ly, lz, ax, ay, az = d6.unpack_from(data, pos)
                    pos += 48
                    items.append(View(linear=View(x=lx, y=ly, z=lz),
                                      angular=View(x=ax, y=ay, z=az)))
            seqs.append(items)
        pos = _al(pos, 4)
        sec, nsec = S["iI"].unpack_from(data, pos)
        pos += 8
        points.append(View(transforms=seqs[0], velocities=seqs[1], accelerations=seqs[2],
                           time_from_start=View(sec=sec, nanosec=nsec)))
    return View(header=View(stamp=_stamp_view(t), frame_id=frame_id), joint_names=joint_names,
                points=points)


# --------------------------------------------------------------------------- parsers
@_guard
def parse_clock(data) -> dict:
    """= convert.parse_clock."""
    S = _structs(data)
    sec, nsec = S["iI"].unpack_from(data, 4)
    t = sec * _NS + nsec
    return {"t_ns": t, "t": t / 1e9}


@_guard
def parse_odometry(data) -> dict:
    """= convert.parse_odometry (nav_msgs/Odometry)."""
    S = _structs(data)
    t, frame_id, pos = _header(S, data)
    child, pos = _string(S, data, pos)
    pos = _al(pos, 8)
    px, py, pz, ox, oy, oz, ow = S["7d"].unpack_from(data, pos)
    pos += 56 + 288
    lx, ly, lz, ax, ay, az = S["6d"].unpack_from(data, pos)
    if pos + 48 + 288 > len(data):
        raise CdrDecodeError("odometry: buffer too short")
    d = _hdr_dict(t, frame_id)
    d["child_frame_id"] = child
    d["pos_ned"] = np.array([py, px, -pz])
    q = _enu_flu_to_ned_frd(ow, ox, oy, oz)
    d["quat_ned_frd"] = np.array(q)
    vf = np.array([lx, -ly, -lz])
    d["vel_frd"] = vf
    d["vel_ned"] = _rotmat(*q) @ vf              # the same numpy matmul as convert
    d["omega_frd"] = np.array([ax, -ay, -az])
    return d


def _hdr_6d(data):
    S = _structs(data)
    t, frame_id, pos = _header(S, data)
    return t, frame_id, S["6d"].unpack_from(data, _al(pos, 8))


@_guard
def parse_accel(data) -> dict:
    """= convert.parse_accel (geometry_msgs/AccelStamped)."""
    t, frame_id, (lx, ly, lz, ax, ay, az) = _hdr_6d(data)
    d = _hdr_dict(t, frame_id)
    d["acc_ned"] = np.array([ly, lx, -lz])
    d["omega_dot_frd"] = np.array([ax, -ay, -az])
    return d


@_guard
def parse_wrench(data) -> dict:
    """= convert.parse_wrench (geometry_msgs/WrenchStamped; NED for 'map', else FRD)."""
    t, frame_id, (fx, fy, fz, tx, ty, tz) = _hdr_6d(data)
    d = _hdr_dict(t, frame_id)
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
    S = _structs(data)
    t, frame_id, pos = _header(S, data)
    x, y, _z = S["3d"].unpack_from(data, _al(pos, 8))
    d = _hdr_dict(t, frame_id)
    d["phi_t"], d["theta_t"] = x, y
    return d


@_guard
def parse_cable_points(data) -> dict:
    """= convert.parse_cable_points (geometry_msgs/PoseArray)."""
    S = _structs(data)
    t, frame_id, pos = _header(S, data)
    m, pos = _count(S, data, pos)
    if m == 0:
        raise ValueError("cable PoseArray holds no poses (P must be first)")
    pos = _al(pos, 8)
    if pos + 56 * m > len(data):
        raise CdrDecodeError("cable points: buffer too short")
    a = np.frombuffer(data, dtype="<f8" if S is _LE else ">f8", count=7 * m,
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
    from .convert import parse_joint_state as p
    return p(decode_joint_state(data))


def parse_reel_state(data) -> dict:
    """= convert.parse_reel_state (ValueError on a bad reel state, as there)."""
    v = decode_joint_state(data)
    if v.name == _REEL_NAMES and len(v.position) == 1 and len(v.velocity) == 1:
        t = v.header.stamp.sec * _NS + v.header.stamp.nanosec
        return {"t_ns": t, "t": t / 1e9, "length_m": v.position[0], "rate_mps": v.velocity[0]}
    from .convert import parse_reel_state as p
    return p(v)


def parse_surfaces(data) -> dict:
    """= convert.parse_surfaces."""
    v = decode_joint_state(data)
    if v.name == _SURF_NAMES and len(v.position) == 3 and len(v.velocity) in (0, 3):
        t = v.header.stamp.sec * _NS + v.header.stamp.nanosec
        return {"t_ns": t, "t": t / 1e9, "defl": np.array(v.position),
                "rate": np.array(v.velocity) if len(v.velocity) == 3 else None}
    from .convert import parse_surfaces as p
    return p(v)


def parse_surface_cmd(data, expected_t_ns: int | None = None) -> dict:
    """= convert.parse_surface_cmd (the same validation: convert.SurfaceCmdError with its
    ``reason``); a buffer that is not a JointState raises CdrDecodeError."""
    v = decode_joint_state(data)
    pos = v.position
    if v.name == _SURF_NAMES and len(pos) == 3 and len(v.velocity) in (0, 3) \
            and len(v.effort) in (0, 3) and expected_t_ns is None \
            and _isfinite(pos[0]) and _isfinite(pos[1]) and _isfinite(pos[2]):
        t = v.header.stamp.sec * _NS + v.header.stamp.nanosec
        return {"t_ns": t, "t": t / 1e9, "defl_cmd": np.array(pos)}
    from .convert import parse_surface_cmd as p       # every other case, its checks
    return p(v, expected_t_ns)


_REEL_NAMES = [REEL_JOINT]
_SURF_NAMES = list(SURFACE_NAMES)
_isfinite = math.isfinite


@_guard
def parse_imu(data, covariances: bool = True) -> dict:
    """= convert.parse_imu (sensor_msgs/Imu of /tow/sensors/imu); ``covariances=False``
    leaves out gyro_cov_frd / accel_cov_frd (the rest is the same)."""
    S = _structs(data)
    t, frame_id, pos = _header(S, data)
    pos = _al(pos, 8)
    d9 = S["9d"]
    oc0 = S["d"].unpack_from(data, pos + 32)[0]
    pos += 32 + 72
    wx, wy, wz = S["3d"].unpack_from(data, pos)
    gcov = d9.unpack_from(data, pos + 24)
    pos += 24 + 72
    fx, fy, fz = S["3d"].unpack_from(data, pos)
    acov = d9.unpack_from(data, pos + 24)
    d = _hdr_dict(t, frame_id)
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
    arctan2/arcsin)."""
    S = _structs(data)
    t, frame_id, pos = _header(S, data)
    pos = _al(pos, 8)
    qx, qy, qz, qw = S["4d"].unpack_from(data, pos)
    cov = S["9d"].unpack_from(data, pos + 32)
    d = _hdr_dict(t, frame_id)
    roll, pitch, _yaw = F.euler_from_quat(np.array([qw, qx, qy, qz]))
    d["phi"], d["theta"] = float(roll), float(-pitch)
    d["orientation_cov"] = np.array(cov).reshape(3, 3)
    return d


@_guard
def tow_point_samples(data) -> tuple:
    """(t_ns, frame_id, [(ts_ns, (n, e, d) position, velocity, acceleration), ...]) of a
    /tug/tow_point_trajectory: the samples of parse_tow_point_trajectory as tuples of floats
    (NED), without numpy; the same checks."""
    S = _structs(data)
    t, frame_id, pos = _header(S, data)
    names, pos = _strings(S, data, pos)
    if names != [TOW_POINT_JOINT]:
        raise ValueError(f"expected joint_names ['tow_point'], got {names}")
    u32, d3, ii = S["I"], S["3d"], S["iI"]
    pos = _al(pos, 4)
    (n,) = u32.unpack_from(data, pos)
    pos += 4
    out = []
    for _ in range(n):
        firsts = []
        for size in (56, 48, 48):
            pos = _al(pos, 4)
            (m,) = u32.unpack_from(data, pos)
            pos += 4
            if m == 0:
                raise ValueError("tow point trajectory point without a transform, velocity "
                                 "or acceleration")
            pos = _al(pos, 8)
            x, y, z = d3.unpack_from(data, pos)
            firsts.append((y, x, -z))                # enu_to_ned
            pos += size * m
        pos = _al(pos, 4)
        sec, nsec = ii.unpack_from(data, pos)
        pos += 8
        out.append((t + sec * _NS + nsec, firsts[0], firsts[1], firsts[2]))
    if pos > len(data):
        raise CdrDecodeError("trajectory: buffer too short")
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
    from .convert import parse_diagnostic_array as p
    return p(decode_diagnostic_array(data))


def parse_autopilot_command(data) -> dict:
    """= convert.parse_autopilot_command of a std_msgs/String's bytes (CommandError as there)."""
    from .convert import parse_autopilot_command as p
    return p(decode_string(data))
