"""Direct CDR encoding of the contract's fixed message types (no rclpy, no message objects).

Each ``*_cdr`` function takes exactly the arguments of the builder of the same name in
:mod:`tow_msgs_py.convert` (``odometry_cdr`` <-> ``odometry_msg``, ...) and returns the bytes of
that message as ROS 2 stores them: encapsulation header ``00 01 00 00`` (plain CDR = XCDR1,
little endian), then the fields with each primitive aligned to its size relative to the byte after
the header; strings as uint32 length (incl. the NUL) + UTF-8 + NUL; sequences as uint32 count +
elements.  The byte layouts are not written here: each comes from the installed message
definition (:class:`tow_msgs_py.msgdef.Template`, rosidl introspection) with the message's
strings and sequence lengths filled in; this module computes only the values.  Padding bytes are zero and nothing follows the last field (Fast CDR, i.e.
``rclpy.serialization.serialize_message``, leaves uninitialised padding and, after empty trailing
sequences, stray words; the *meaningful* bytes are identical - tests/test_fastcdr.py).

Values are bit-identical to the builders': the frame maps are signed permutations (exact); the
quaternion steps replicate :mod:`tow_msgs_py.frames` operation by operation in IEEE double
(``quat_normalize``: ``sqrt(((w*w + x*x) + y*y) + z*z)``, numpy's order for a 4-element
``add.reduce``; ``quat_mul`` written out with the same constants and evaluation order;
``quat_to_rotmat``'s entries, ``rotmat_T_apply``'s written-out sums); the
``np.cos`` / ``np.sin`` of ``quat_from_euler`` are made through numpy exactly as frames.py makes
them.  Strings: ``str()``-ed like the builders, UTF-8, cut at the first NUL (as rclpy does).

Not a core (imports numpy, struct, tow_msgs_py.frames/topics/msgdef and through msgdef the ROS
message packages, whose definitions give the layouts: ~25 ms of CPU at import; no rclpy).
"""
from __future__ import annotations

import math
import struct
from itertools import chain
from numbers import Integral

import numpy as np

from . import frames as F
from .msgdef import Template
from .topics import MAP, REEL_JOINT, SURFACE_NAMES, TARGET_BASE, TARGET_IMU, TOW_POINT_JOINT

__all__ = [
    "ENCAPSULATION", "stamp_parts",
    "clock_cdr", "odometry_cdr", "accel_cdr", "cable_points_cdr", "wrench_cdr",
    "joint_state_cdr", "reel_state_cdr", "surfaces_cdr", "surface_cmd_cdr",
    "imu_cdr", "vertical_gyro_cdr", "cable_angle_cdr",
    "diagnostic_array_cdr", "status_cdr",
    "quat_wire", "odometry_values", "qmul", "QM", "QB", "YAW0_COS", "YAW0_SIN",
]

#: CDR little endian (XCDR1 / plain CDR), options 0.
ENCAPSULATION = b"\x00\x01\x00\x00"
_NS = 1_000_000_000
_F8 = np.dtype(np.float64)
_I32_MIN, _I32_MAX = -(1 << 31), (1 << 31) - 1


# --------------------------------------------------------------------------- helpers
def stamp_parts(t_ns) -> tuple[int, int]:
    """Integer ns -> (sec, nanosec) like ``convert.stamp_from_ns`` (floor division; floats and
    bools rejected; sec must fit int32 as builtin_interfaces/Time requires)."""
    if t_ns.__class__ is not int:
        if isinstance(t_ns, bool) or not isinstance(t_ns, Integral):
            raise TypeError(f"stamps are integer nanoseconds (got {t_ns!r}); use time_ns(t_s)")
        t_ns = int(t_ns)
    sec, nsec = divmod(t_ns, _NS)
    if not _I32_MIN <= sec <= _I32_MAX:
        raise ValueError(f"stamp {t_ns} ns: seconds out of int32 range")
    return sec, nsec


def _f3(v) -> list:
    """``convert._v3(v)`` as a list of Python floats (same values)."""
    if v.__class__ is np.ndarray and v.dtype is _F8 and v.shape == (3,):
        return v.tolist()
    if v.__class__ is list and len(v) == 3 and v[0].__class__ is float \
            and v[1].__class__ is float and v[2].__class__ is float:
        return v
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,):
        raise ValueError(f"expected a 3-vector, got shape {np.shape(v)}")
    return a.tolist()


def _f4(v) -> list:
    if v.__class__ is np.ndarray and v.dtype is _F8 and v.shape == (4,):
        return v.tolist()
    a = np.asarray(v, dtype=float)
    if a.shape != (4,):
        raise ValueError(f"expected a quaternion of shape (4,), got shape {a.shape}")
    return a.tolist()


def _enc(s) -> bytes:
    """A string field as rclpy stores it: str(), UTF-8, cut at the first NUL."""
    b = str(s).encode("utf-8")
    i = b.find(b"\0")
    return b if i < 0 else b[:i]


class _Buf:
    """Build-time / general-path CDR writer; offsets count from the byte after the header."""

    __slots__ = ("b",)

    def __init__(self, start: int = 0):
        self.b = bytearray(start)

    def pad(self, n: int) -> None:
        self.b.extend(bytes(-len(self.b) % n))

    def u8(self, v: int) -> None:
        self.b.append(v)

    def u32(self, v: int) -> None:
        self.pad(4)
        self.b += struct.pack("<I", v)

    def string(self, s) -> None:
        data = _enc(s)
        self.u32(len(data) + 1)
        self.b += data
        self.b.append(0)

    def f64(self, vals) -> None:
        self.pad(8)
        self.b += struct.pack(f"<{len(vals)}d", *vals)

    def f64seq(self, vals) -> None:
        self.u32(len(vals))
        if len(vals):
            self.f64(vals)


_ZCOV9 = bytes(72)
_ZCOV36 = bytes(288)
_UNKNOWN_COV9 = struct.pack("<9d", -1.0, *([0.0] * 8))


def _cov_bytes(c, n: int) -> bytes:
    a = np.asarray(c, dtype=float).reshape(n)
    return a.astype("<f8", copy=False).tobytes()


# --------------------------------------------------------------------------- quaternions
QM = F.Q_M.tolist()           # (0, sqrt(1/2), sqrt(1/2), 0), the value frames.py uses
QB = F.Q_B.tolist()           # (0, 1, 0, 0)


def _normalize(w, x, y, z):
    """frames.quat_normalize of a 4-vector: np.linalg.norm(axis=-1) = sqrt of the sequential
    sum of squares (numpy's add.reduce of 4 elements), then q / n."""
    n = math.sqrt(((w * w + x * x) + y * y) + z * z)
    if n == 0 or not math.isfinite(n):
        raise ValueError("quaternion with zero or non-finite norm")
    return w / n, x / n, y / n, z / n


def qmul(aw, ax, ay, az, bw, bx, by, bz):
    """frames.quat_mul, same expressions (IEEE double, left to right, no FMA)."""
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def _enu_flu_of_unit(w, x, y, z):
    """frames.quat_ned_frd_to_enu_flu(q) for an already normalised q -> (w, x, y, z)."""
    m = qmul(QM[0], QM[1], QM[2], QM[3], w, x, y, z)
    return qmul(m[0], m[1], m[2], m[3], QB[0], QB[1], QB[2], QB[3])


def quat_wire(quat_ned_frd) -> tuple:
    """``quat_ned_frd_to_enu_flu(quat_normalize(q))`` as the wire's (x, y, z, w)."""
    w, x, y, z = _enu_flu_of_unit(*_normalize(*_f4(quat_ned_frd)))
    return x, y, z, w


_S9 = struct.Struct("<9d")
_MW, _MX, _MY, _MZ = QM
_BW, _BX, _BY, _BZ = QB


def odometry_values(pos_ned, vel_ned, quat_ned_frd, omega_frd) -> tuple:
    """The 13 wire doubles of ``odometry_msg``: position (ENU), orientation (x, y, z, w),
    twist linear (FLU), twist angular (FLU).  The steps of odometry_msg, inlined:
    q = quat_normalize(quat); orientation = quat_ned_frd_to_enu_flu(q) (= quat_mul(quat_mul(
    _Q_M, q), _Q_B)); v_frd = rotmat_T_apply(quat_to_rotmat(q), vel) (quat_to_rotmat normalises q again)."""
    w, x, y, z = _f4(quat_ned_frd)
    n = math.sqrt(((w * w + x * x) + y * y) + z * z)
    if n == 0 or not math.isfinite(n):
        raise ValueError("quaternion with zero or non-finite norm")
    w, x, y, z = w / n, x / n, y / n, z / n
    mw = _MW * w - _MX * x - _MY * y - _MZ * z
    mx = _MW * x + _MX * w + _MY * z - _MZ * y
    my = _MW * y - _MX * z + _MY * w + _MZ * x
    mz = _MW * z + _MX * y - _MY * x + _MZ * w
    ow = mw * _BW - mx * _BX - my * _BY - mz * _BZ
    ox = mw * _BX + mx * _BW + my * _BZ - mz * _BY
    oy = mw * _BY - mx * _BZ + my * _BW + mz * _BX
    oz = mw * _BZ + mx * _BY - my * _BX + mz * _BW
    n = math.sqrt(((w * w + x * x) + y * y) + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    v0, v1, v2 = _f3(vel_ned)
    vf = ((r00 * v0 + r10 * v1) + r20 * v2,          # frames.rotmat_T_apply
          (r01 * v0 + r11 * v1) + r21 * v2,
          (r02 * v0 + r12 * v1) + r22 * v2)
    p = _f3(pos_ned)
    om = _f3(omega_frd)
    return (p[1], p[0], -p[2], ox, oy, oz, ow,
            vf[0], -vf[1], -vf[2], om[0], -om[1], -om[2])


# --------------------------------------------------------------------------- /clock
_CLOCK = Template("rosgraph_msgs/msg/Clock", vary=("clock",)).pack
_STAMP = struct.Struct("<4siI")     # encapsulation + a leading stamp (the general paths' start)


def clock_cdr(t_ns: int) -> bytes:
    """rosgraph_msgs/Clock."""
    sec, nsec = stamp_parts(t_ns)
    return _CLOCK(sec, nsec)


# --------------------------------------------------------------------------- odometry
_ODOM_CACHE: dict = {}


def _odom_layout(frame_id: str, child_frame_id: str):
    key = (frame_id, child_frame_id)
    pack = _ODOM_CACHE.get(key)
    if pack is None:
        pack = _ODOM_CACHE[key] = Template(
            "nav_msgs/msg/Odometry", {"header.frame_id": frame_id, "child_frame_id": child_frame_id},
            vary=("header.stamp", "pose.pose", "twist.twist"),
            raw=("pose.covariance", "twist.covariance")).pack
    return pack


def odometry_cdr(t_ns: int, pos_ned, vel_ned, quat_ned_frd, omega_frd,
                 frame_id: str = MAP, child_frame_id: str = TARGET_BASE,
                 pose_cov=None, twist_cov=None) -> bytes:
    """nav_msgs/Odometry, as ``convert.odometry_msg``."""
    sec, nsec = stamp_parts(t_ns)
    pack = _odom_layout(frame_id, child_frame_id)
    v = odometry_values(pos_ned, vel_ned, quat_ned_frd, omega_frd)
    pc = _ZCOV36 if pose_cov is None else _cov_bytes(pose_cov, 36)
    tc = _ZCOV36 if twist_cov is None else _cov_bytes(twist_cov, 36)
    return pack(sec, nsec, v[0], v[1], v[2], v[3], v[4], v[5], v[6], pc,
                v[7], v[8], v[9], v[10], v[11], v[12], tc)


# --------------------------------------------------------------------------- header + doubles
_HD_CACHE: dict = {}


def _hd(type_str: str, field: str, frame_id: str):
    """pack(sec, nsec, *doubles) of a stamped message: header, then the doubles of ``field``."""
    key = (type_str, frame_id)
    pack = _HD_CACHE.get(key)
    if pack is None:
        pack = _HD_CACHE[key] = Template(type_str, {"header.frame_id": frame_id},
                                         vary=("header.stamp", field)).pack
    return pack


def _wire_vec(v, frame_id: str) -> tuple:
    a = _f3(v)
    if frame_id == MAP:
        return a[1], a[0], -a[2]
    return a[0], -a[1], -a[2]


def accel_cdr(t_ns: int, acc_ned, omega_dot_frd, frame_id: str = MAP) -> bytes:
    """geometry_msgs/AccelStamped, as ``convert.accel_msg``."""
    sec, nsec = stamp_parts(t_ns)
    pack = _hd("geometry_msgs/msg/AccelStamped", "accel", frame_id)
    a = _f3(acc_ned)
    w = _f3(omega_dot_frd)
    return pack(sec, nsec, a[1], a[0], -a[2], w[0], -w[1], -w[2])


def wrench_cdr(t_ns: int, force, torque=None, frame_id: str = MAP) -> bytes:
    """geometry_msgs/WrenchStamped, as ``convert.wrench_msg`` (NED for 'map', else FRD)."""
    sec, nsec = stamp_parts(t_ns)
    pack = _hd("geometry_msgs/msg/WrenchStamped", "wrench", frame_id)
    f = _wire_vec(force, frame_id)
    t = _wire_vec(np.zeros(3) if torque is None else torque, frame_id)
    return pack(sec, nsec, f[0], f[1], f[2], t[0], t[1], t[2])


def cable_angle_cdr(t_ns: int, phi_t: float, theta_t: float,
                    frame_id: str = TARGET_BASE) -> bytes:
    """geometry_msgs/Vector3Stamped, as ``convert.cable_angle_msg``."""
    sec, nsec = stamp_parts(t_ns)
    pack = _hd("geometry_msgs/msg/Vector3Stamped", "vector", frame_id)
    return pack(sec, nsec, float(phi_t), float(theta_t), 0.0)


# --------------------------------------------------------------------------- cable points
_PA_CACHE: dict = {}


def cable_points_cdr(t_ns: int, p_pos_ned, node_pos_ned, veh_quat_ned_frd,
                     frame_id: str = MAP) -> bytes:
    """geometry_msgs/PoseArray, as ``convert.cable_points_msg`` (P first, vehicle last)."""
    sec, nsec = stamp_parts(t_ns)
    nodes = np.asarray(node_pos_ned, dtype=float).reshape(-1, 3)
    p = _f3(p_pos_ned)
    m = len(nodes) + 1
    key = (frame_id, m)
    pack = _PA_CACHE.get(key)
    if pack is None:
        if len(_PA_CACHE) > 256:
            _PA_CACHE.clear()
        pack = _PA_CACHE[key] = Template(
            "geometry_msgs/msg/PoseArray", {"header.frame_id": frame_id, "poses": m},
            vary=("header.stamp",), raw=("poses",)).pack
    a = np.empty((m, 7))
    a[0, 0] = p[1]
    a[0, 1] = p[0]
    a[0, 2] = -p[2]
    if m > 1:
        rev = nodes[::-1]
        a[1:, 0] = rev[:, 1]
        a[1:, 1] = rev[:, 0]
        np.negative(rev[:, 2], out=a[1:, 2])
    a[:, 3:6] = 0.0
    a[:, 6] = 1.0
    if m > 1:
        a[-1, 3:7] = quat_wire(veh_quat_ned_frd)
    return pack(sec, nsec, a.astype("<f8", copy=False).tobytes())


# --------------------------------------------------------------------------- joint states
_JS_CACHE: dict = {}


def _js_layout(frame_id: str, names: tuple, n: tuple):
    """pack(sec, nsec, *position, *velocity, *effort) of a JointState with these names and
    sequence lengths."""
    key = (frame_id, names, n)
    pack = _JS_CACHE.get(key)
    if pack is None:
        if len(_JS_CACHE) > 1024:
            _JS_CACHE.clear()
        pack = _JS_CACHE[key] = Template(
            "sensor_msgs/msg/JointState", {"header.frame_id": frame_id, "name": list(names),
                                           "position": n[0], "velocity": n[1], "effort": n[2]},
            vary=("header.stamp", "position", "velocity", "effort")).pack
    return pack


def _floats(x) -> list:
    return np.asarray(x, dtype=float).reshape(-1).tolist()


def joint_state_cdr(t_ns: int, names, position=(), velocity=(), effort=(),
                    frame_id: str = "") -> bytes:
    """sensor_msgs/JointState, as ``convert.joint_state_msg``."""
    sec, nsec = stamp_parts(t_ns)
    names = tuple(str(s) for s in names)
    p, v, e = _floats(position), _floats(velocity), _floats(effort)
    return _js_layout(frame_id, names, (len(p), len(v), len(e)))(sec, nsec, *p, *v, *e)


_REEL = _js_layout("", (REEL_JOINT,), (1, 1, 0))
_SURF3 = _js_layout("", tuple(SURFACE_NAMES), (3, 0, 0))
_SURF33 = _js_layout("", tuple(SURFACE_NAMES), (3, 3, 0))


def reel_state_cdr(t_ns: int, length_m: float, rate_mps: float) -> bytes:
    """/tow/reel/state, as ``convert.reel_state_msg``."""
    sec, nsec = stamp_parts(t_ns)
    p, = _floats([length_m])
    v, = _floats([rate_mps])
    return _REEL(sec, nsec, p, v)


def surfaces_cdr(t_ns: int, defl, rate=None) -> bytes:
    """/tow/target/surfaces, as ``convert.surfaces_msg``."""
    sec, nsec = stamp_parts(t_ns)
    d = _f3(defl)
    if rate is None:
        return _SURF3(sec, nsec, d[0], d[1], d[2])
    r = _f3(rate)
    return _SURF33(sec, nsec, d[0], d[1], d[2], r[0], r[1], r[2])


def surface_cmd_cdr(t_ns: int, defl_cmd) -> bytes:
    """/tow/autopilot/surface_cmd, as ``convert.surface_cmd_msg``."""
    sec, nsec = stamp_parts(t_ns)
    d = _f3(defl_cmd)
    return _SURF3(sec, nsec, d[0], d[1], d[2])


# --------------------------------------------------------------------------- sensors
_IDQ = (0.0, 0.0, 0.0, 1.0)        # geometry_msgs/Quaternion default (x, y, z, w)


def _imu_layout(frame_id: str):
    """pack(sec, nsec, orientation xyzw, its covariance bytes, angular velocity, covariance,
    linear acceleration, covariance) of sensor_msgs/Imu."""
    key = ("sensor_msgs/msg/Imu", frame_id)
    pack = _HD_CACHE.get(key)
    if pack is None:
        pack = _HD_CACHE[key] = Template(
            "sensor_msgs/msg/Imu", {"header.frame_id": frame_id},
            vary=("header.stamp", "orientation", "angular_velocity", "linear_acceleration"),
            raw=("orientation_covariance", "angular_velocity_covariance",
                 "linear_acceleration_covariance")).pack
    return pack


def _cov9_flu(c) -> bytes:
    return _cov_bytes(F.frd_to_flu_cov(c), 9)


def imu_cdr(t_ns: int, gyro_frd, specific_force_frd, frame_id: str = TARGET_IMU,
            gyro_cov_frd=None, accel_cov_frd=None) -> bytes:
    """sensor_msgs/Imu of /tow/sensors/imu, as ``convert.imu_msg``."""
    sec, nsec = stamp_parts(t_ns)
    pack = _imu_layout(frame_id)
    g = _f3(gyro_frd)
    f = _f3(specific_force_frd)
    gc = _ZCOV9 if gyro_cov_frd is None else _cov9_flu(gyro_cov_frd)
    ac = _ZCOV9 if accel_cov_frd is None else _cov9_flu(accel_cov_frd)
    return pack(sec, nsec, 0.0, 0.0, 0.0, 1.0, _UNKNOWN_COV9,
                g[0], -g[1], -g[2], gc, f[0], -f[1], -f[2], ac)


YAW0_COS = float(np.cos(np.multiply(0.0, 0.5)))      # quat_from_euler's cos/sin of psi = 0
YAW0_SIN = float(np.sin(np.multiply(0.0, 0.5)))


def _quat_from_roll_pitch(phi: float, theta: float) -> tuple:
    """frames.quat_from_euler(phi, theta, 0.0) -> (x, y, z, w); np.cos/np.sin called on the
    same float64 scalars (np.multiply(angle, 0.5)) as there."""
    h = np.multiply(phi, 0.5)
    cr, sr = float(np.cos(h)), float(np.sin(h))
    h = np.multiply(theta, 0.5)
    cp, sp = float(np.cos(h)), float(np.sin(h))
    cy, sy = YAW0_COS, YAW0_SIN
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def vertical_gyro_cdr(t_ns: int, phi: float, theta: float, frame_id: str = TARGET_BASE,
                      orientation_cov=None) -> bytes:
    """sensor_msgs/Imu of /tow/sensors/vertical_gyro, as ``convert.vertical_gyro_msg``."""
    sec, nsec = stamp_parts(t_ns)
    pack = _imu_layout(frame_id)
    x, y, z, w = _quat_from_roll_pitch(float(phi), -float(theta))
    oc = _ZCOV9 if orientation_cov is None else _cov_bytes(orientation_cov, 9)
    return pack(sec, nsec, x, y, z, w, oc,
                0.0, 0.0, 0.0, _UNKNOWN_COV9, 0.0, 0.0, 0.0, _UNKNOWN_COV9)


# --------------------------------------------------------------------------- diagnostics
_LEVELS = {"OK": 0, "WARN": 1, "ERROR": 2, "STALE": 3}


def _level(lvl) -> int:
    if isinstance(lvl, str):
        return _LEVELS[lvl]
    return bytes([int(lvl)])[0]


def diagnostic_array_cdr(t_ns: int, statuses) -> bytes:
    """diagnostic_msgs/DiagnosticArray, as ``convert.diagnostic_array_msg`` (general path)."""
    sec, nsec = stamp_parts(t_ns)
    statuses = list(statuses)
    w = _Buf(8)
    w.string("")
    w.u32(len(statuses))
    for s in statuses:
        lvl = _level(s.get("level", "OK"))
        name, message = str(s["name"]), str(s.get("message", ""))
        hw = str(s.get("hardware_id", ""))
        vals = [(str(k), str(v)) for k, v in (s.get("values") or {}).items()]
        w.u8(lvl)
        w.string(name)
        w.string(message)
        w.string(hw)
        w.u32(len(vals))
        for k, v in vals:
            w.string(k)
            w.string(v)
    return _STAMP.pack(ENCAPSULATION, sec, nsec) + bytes(w.b[8:])


# Fast path of one status whose values are str()-ed (wire.status_message).  Every key/value
# string starts 4-aligned there, so each is a position-independent chunk (uint32 length, UTF-8,
# NUL, zeros to the next multiple of 4), kept as latin-1 text and encoded once per message.
# Chunks are cached: keys by the (exact str) key; values by the str, or for an exact float by
# the float itself (never 0.0, which would also match -0.0; NaN never matches).
_CACHE_MAX = 1 << 16
# Floats: a status's constants repeat every message (the hits), its states are new values each
# time and only fill the cache (Case 1: ~87 new values per simulated second, about half the
# values).  4096 entries (~0.5 MB) keep every constant; 65536 (~8 MB) grew a campaign worker's
# memory over its first ~1000 short runs (docs/campaigns.md, "Memory").
_FLT_CACHE_MAX = 1 << 12
_KEYC: dict = {}
_STRC: dict = {}
_FLTC: dict = {}
_ST_CACHE: dict = {}


def _chunk_txt(b: bytes) -> str:
    n = len(b)
    return (struct.pack("<I", n + 1) + b + bytes(4 - (n & 3))).decode("latin-1")


def _key_chunk(k: str) -> str:
    c = _KEYC.get(k)
    if c is None:
        c = _chunk_txt(_enc(k))
        if len(_KEYC) >= _CACHE_MAX:
            _KEYC.clear()
        _KEYC[k] = c
    return c


def _str_chunk(s: str) -> str:
    c = _chunk_txt(_enc(s))
    if len(_STRC) >= _CACHE_MAX:
        _STRC.clear()
    _STRC[s] = c
    return c


def _float_chunk(v: float) -> str:
    c = _chunk_txt(_enc(v))
    if v != 0.0:
        if len(_FLTC) >= _FLT_CACHE_MAX:
            _FLTC.clear()
        _FLTC[v] = c
    return c


def _other_chunk(v) -> str:
    s = str(v)
    return _STRC.get(s) or _str_chunk(s)


_ZPOS, _ZNEG = _chunk_txt(b"0.0"), _chunk_txt(b"-0.0")
_copysign = math.copysign


def _value_chunks(values) -> list:
    fg, sg = _FLTC.get, _STRC.get
    return [((fg(v) or _float_chunk(v)) if v else (_ZNEG if _copysign(1.0, v) < 0.0 else _ZPOS))
            if v.__class__ is float else
            (sg(v) or _str_chunk(v)) if v.__class__ is str else _other_chunk(v)
            for v in values]


def _status_layout(name: str, lvl: int, message: str, hardware_id: str):
    key = (name, lvl, message, hardware_id)
    lay = _ST_CACHE.get(key)
    if lay is None:
        w = _Buf(8)
        w.string("")
        w.u32(1)
        w.u8(lvl)
        w.string(name)
        w.string(message)
        w.string(hardware_id)
        w.pad(4)
        blk = bytes(w.b[8:])
        lay = (struct.Struct(f"<4siI{len(blk)}sI"), blk)
        _ST_CACHE[key] = lay
    return lay


def status_cdr(t_ns: int, status_items: dict, name: str = "tow_autopilot", level=0,
               message: str = "", hardware_id: str = "") -> bytes:
    """One-status DiagnosticArray as ``wire.status_message`` builds it: the status ``name``,
    ``level``, ``message``; values = ``{str(k): str(v)}`` of ``status_items`` in order."""
    sec, nsec = stamp_parts(t_ns)
    st, blk = _status_layout(str(name), _level(level), str(message), str(hardware_id))
    keys = tuple(status_items)
    if not keys:
        return st.pack(ENCAPSULATION, sec, nsec, blk, 0)
    if set(map(type, keys)) == {str}:             # str(k) is k; no two keys collide
        vals = status_items.values()
        try:
            ks = list(map(_KEYC.__getitem__, keys))
        except KeyError:
            ks = list(map(_key_chunk, keys))
    else:                                          # the builder's {str(k): str(v)} (dedups)
        d = {str(k): str(v) for k, v in status_items.items()}
        vals = d.values()
        ks = list(map(_key_chunk, d))
    vc = _value_chunks(vals)
    body = "".join(chain.from_iterable(zip(ks, vc))).encode("latin-1")
    last = vc[-1]
    nb = (ord(last[0]) | ord(last[1]) << 8 | ord(last[2]) << 16 | ord(last[3]) << 24) - 1
    # the last string ends the message: keep its NUL, drop the padding after it
    return st.pack(ENCAPSULATION, sec, nsec, blk, len(ks)) + body[:len(body) - (3 - (nb & 3))]



# --------------------------------------------------------------------------- tow point trajectory
_TPT_CACHE: dict = {}
_TPT_POINT: dict = {}


def _tpt_point(start: int):
    """Template of one MultiDOFJointTrajectoryPoint (one transform, velocity, acceleration)
    starting at ``start`` (mod 8) of the CDR data: pack(7 transform doubles, 6 + 6 twist
    doubles, time_from_start sec, nanosec)."""
    t = _TPT_POINT.get(start)
    if t is None:
        t = _TPT_POINT[start] = Template(
            "trajectory_msgs/msg/MultiDOFJointTrajectoryPoint",
            {"transforms": 1, "velocities": 1, "accelerations": 1},
            vary=("transforms", "velocities", "accelerations", "time_from_start"),
            header=False, start=start)
    return t


def _tpt_layout(frame_id: str, n: int):
    """(header pack(sec, nsec, points bytes), [pack of point i]) for n points."""
    key = (frame_id, n)
    lay = _TPT_CACHE.get(key)
    if lay is None:
        if len(_TPT_CACHE) > 256:
            _TPT_CACHE.clear()
        head = Template("trajectory_msgs/msg/MultiDOFJointTrajectory",
                        {"header.frame_id": frame_id, "joint_names": [TOW_POINT_JOINT], "points": n},
                        vary=("header.stamp",), raw=("points",))
        points = []
        if n:
            off = head.offset("points") - 4            # relative to the CDR data
            for _ in range(n):
                t = _tpt_point(off % 8)
                points.append(t.pack)
                off += t.size
        lay = _TPT_CACHE[key] = (head.pack, points)
    return lay


def tow_point_trajectory_cdr(t_ns: int, samples, frame_id: str = MAP) -> bytes:
    """trajectory_msgs/MultiDOFJointTrajectory of /tug/tow_point_trajectory, as
    ``convert.tow_point_trajectory_msg`` (same arguments, checks and values)."""
    sec, nsec = stamp_parts(t_ns)
    t0 = int(t_ns)
    if samples.__class__ is not list:
        samples = list(samples)
    head, points = _tpt_layout(frame_id, len(samples))
    parts = []
    last = None
    for pack, (ts, pos, vel, acc) in zip(points, samples):
        if ts.__class__ is not int:
            if isinstance(ts, bool) or not isinstance(ts, Integral):
                raise TypeError(f"stamps are integer nanoseconds (got {ts!r}); use time_ns(t_s)")
            ts = int(ts)
        if ts < t0 or (last is not None and ts < last):
            raise ValueError("trajectory sample times must be >= the stamp and non-decreasing")
        last = ts
        p, v, a = _f3(pos), _f3(vel), _f3(acc)
        dsec, dnsec = divmod(ts - t0, _NS)
        if dsec > _I32_MAX:
            raise ValueError(f"time_from_start {ts - t0} ns: seconds out of int32 range")
        parts.append(pack(p[1], p[0], -p[2], 0.0, 0.0, 0.0, 1.0,
                          v[1], v[0], -v[2], 0.0, 0.0, 0.0,
                          a[1], a[0], -a[2], 0.0, 0.0, 0.0, dsec, dnsec))
    if not parts:
        return head(sec, nsec)
    return head(sec, nsec, b"".join(parts))


__all__ += ["tow_point_trajectory_cdr"]


# --------------------------------------------------------------------------- marker array
_MK_DEFAULT_POSE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


def _mk_i32(w: _Buf, v: int) -> None:
    w.pad(4)
    w.b += struct.pack("<i", int(v))


def marker_array_cdr(markers) -> bytes:
    """visualization_msgs/MarkerArray (Jazzy Marker) of ``markers``: dicts with ``t_ns`` (stamp),
    ``frame_id``, ``ns``, ``id``, ``type``, ``action``, ``pose`` (px, py, pz, qx, qy, qz, qw;
    default identity), ``scale`` (x, y, z), ``color`` (r, g, b, a; float32 on the wire),
    ``points`` [(x, y, z), ...] and optional ``text``; every other field at its default
    (lifetime 0, not frame-locked, no colors / texture / uv coordinates / mesh) - the values an
    rclpy Marker built with those fields serialises."""
    w = _Buf(0)
    w.u32(len(markers))
    for m in markers:
        sec, nsec = stamp_parts(m.get("t_ns", 0))
        _mk_i32(w, sec)
        w.u32(nsec)
        w.string(m.get("frame_id", ""))
        w.string(m.get("ns", ""))
        _mk_i32(w, m.get("id", 0))
        _mk_i32(w, m.get("type", 0))
        _mk_i32(w, m.get("action", 0))
        w.f64([float(x) for x in m.get("pose", _MK_DEFAULT_POSE)])
        w.f64([float(x) for x in m.get("scale", (0.0, 0.0, 0.0))])
        w.pad(4)
        w.b += struct.pack("<4f", *(float(x) for x in m.get("color", (0.0, 0.0, 0.0, 0.0))))
        _mk_i32(w, 0)                     # lifetime.sec
        w.u32(0)                          # lifetime.nanosec
        w.u8(0)                           # frame_locked
        pts = [float(c) for p in m.get("points", ()) for c in p]
        w.u32(len(pts) // 3)
        if pts:
            w.f64(pts)
        w.u32(0)                          # colors
        w.string("")                      # texture_resource
        _mk_i32(w, 0)                     # texture.header.stamp
        w.u32(0)
        w.string("")                      # texture.header.frame_id
        w.string("")                      # texture.format
        w.u32(0)                          # texture.data
        w.u32(0)                          # uv_coordinates
        w.string(m.get("text", ""))
        w.string("")                      # mesh_resource
        w.string("")                      # mesh_file.filename
        w.u32(0)                          # mesh_file.data
        w.u8(0)                           # mesh_use_embedded_materials
    return ENCAPSULATION + bytes(w.b)


__all__ += ["marker_array_cdr"]
