"""Compiled encoding of one control tick's fixed-layout contract messages as MCAP Message records.

:mod:`tow_msgs_py.fastcdr` encodes one message per Python call (a few microseconds each, most
of it interpreter overhead).  A headless run writes about a dozen such messages per control
tick; this module writes all of them in one numba call, directly as MCAP ``Message`` records
(opcode 0x05, record length, channel id, sequence 0, log time, publish time, CDR data) into a
byte buffer that :meth:`tow_msgs_py.bag.BagWriter.write_block` appends to the open chunk.

Bit-identical to fastcdr (tests/test_fastcdr_block.py compares every slot with the fastcdr
encoder of the same message over random values): each message starts from a template made by
the fastcdr encoder itself (strings, covariances, counts, constant fields), the offsets of the
numeric fields are found by encoding with a marker value and locating it, and the arithmetic
(ENU/FLU maps, quaternion normalisation and frame change, R^T v) is fastcdr's, written out in the
same order (IEEE double, no fast-math: numba/LLVM neither reorders nor fuses it).

Slots (the order of the records within a tick, the order of the headless runner's writes):
``tow_msgs_py.topics.TICK_TOPICS`` = /clock, the tug, plant state, cable, sensor and command
groups: /clock, /tug/odom, /tow/target/odom, /tow/target/accel, /tow/cable/tension,
/tow/reel/state, /tow/target/surfaces, /tow/cable/points, /tow/sensors/imu,
/tow/sensors/vertical_gyro, /tow/sensors/tension, /tow/sensors/cable_angle,
/tow/autopilot/surface_cmd.

Inputs (all NED / FRD, SI, as the cores give them):
  ``src`` float64 array and ``imap`` int64 array: ``src[imap[I_x] + i]`` is component i of input
  I_x (vectors contiguous in ``src``); ``I_NODES`` is the first of the 3 n node positions
  (mass-major, node 0 = the vehicle c.g.), ``I_P`` the tow point.  The caller supplies the map of
  its own buffer (tow_sim's Plant.outputs flat buffer), so nothing is copied.
  ``msrc``: the sensor values in M_* order; ``cmd``: the 3 commanded deflections.

Not a core (numpy, numba, struct; no rclpy).
"""
from __future__ import annotations

import math
import struct

import numpy as np
from numba import njit

from . import fastcdr as X
from . import topics as TP

__all__ = ["SLOT_TOPICS", "TickEncoder", "imap_layout", "INPUTS", "MEAS"]

SLOT_TOPICS = TP.TICK_TOPICS           # the topic groups of one tick, in record order
NSLOT = len(SLOT_TOPICS)
_S = SLOT_TOPICS.index
(S_CLOCK, S_TUG, S_ODOM, S_ACC, S_TEN, S_REEL, S_SURF, S_PTS, S_IMU, S_VG, S_STEN, S_ANG,
 S_CMD) = (_S(TP.CLOCK), _S(TP.TUG_ODOM), _S(TP.TARGET_ODOM), _S(TP.TARGET_ACCEL),
           _S(TP.CABLE_TENSION), _S(TP.REEL_STATE), _S(TP.TARGET_SURFACES), _S(TP.CABLE_POINTS),
           _S(TP.SENSOR_IMU), _S(TP.SENSOR_VERTICAL_GYRO), _S(TP.SENSOR_TENSION),
           _S(TP.SENSOR_CABLE_ANGLE), _S(TP.SURFACE_CMD))
if NSLOT != 13:      # every slot has its kernel branch below (a new tick topic needs one)
    raise RuntimeError(f"fastcdr_block: {NSLOT} tick topics, kernel written for 13")
TRUTH_SLOTS = tuple(_S(t) for t in TP.TUG_TOPICS + TP.PLANT_STATE_TOPICS)
SENSOR_SLOTS = tuple(_S(t) for t in TP.SENSOR_TOPICS)

#: inputs read through ``imap`` (name, components)
INPUTS = (("tug_pos", 3), ("tug_vel", 3), ("tug_quat", 4), ("tug_omega", 3),
          ("veh_pos", 3), ("veh_vel", 3), ("veh_quat", 4), ("veh_omega", 3),
          ("veh_acc", 3), ("veh_omega_dot", 3), ("force_on_tug", 3), ("reel_length", 1),
          ("reel_rate", 1), ("surfaces", 3), ("p_pos", 3), ("nodes", 3))
(I_TUG_POS, I_TUG_VEL, I_TUG_Q, I_TUG_OM, I_POS, I_VEL, I_Q, I_OM, I_ACC, I_WDOT, I_FTUG, I_L,
 I_LD, I_DEFL, I_P, I_NODES) = range(len(INPUTS))
#: the sensor vector ``msrc``
MEAS = ("p", "q", "r", "fx", "fy", "fz", "phi", "theta", "tx", "ty", "tz", "phi_t", "theta_t")
(M_P, M_Q, M_R, M_FX, M_FY, M_FZ, M_PHI, M_THETA, M_TX, M_TY, M_TZ, M_PHIT, M_THT) = range(len(MEAS))

_HEAD = struct.Struct("<BQHIQQ")
_REC_HEAD = 31          # opcode u8, length u64, channel u16, sequence u32, log_time u64, publish u64
_QM = X.QM
_QB = X.QB
_QM_W, _QM_X, _QM_Y, _QM_Z = (float(v) for v in _QM)
_QB_W, _QB_X, _QB_Y, _QB_Z = (float(v) for v in _QB)
_C0F, _S0F = float(X.YAW0_COS), float(X.YAW0_SIN)


def imap_layout(**starts) -> np.ndarray:
    """The ``imap`` array from keyword starts, e.g. ``imap_layout(tug_pos=0, ...)`` (every input
    of INPUTS must be given)."""
    names = [n for n, _ in INPUTS]
    missing = [n for n in names if n not in starts]
    extra = [k for k in starts if k not in names]
    if missing or extra:
        raise KeyError(f"imap_layout: missing {missing}, unknown {extra}")
    return np.array([int(starts[n]) for n in names], dtype=np.int64)


# --------------------------------------------------------------------------- templates
def _marker_offset(base: bytes, pert: bytes, value: float) -> int:
    """Offset of the one 8-aligned double (relative to the CDR data, i.e. absolute offset
    4 mod 8) that differs between ``base`` and ``pert`` and holds ``value`` in ``pert``."""
    want = struct.pack("<d", value)
    hits = [i for i in range(4, len(pert) - 7, 8)
            if pert[i:i + 8] == want and base[i:i + 8] != want]
    if len(hits) != 1 or len(base) != len(pert):
        raise RuntimeError(f"fastcdr_block: cannot locate a field ({len(hits)} candidates)")
    return hits[0]


def _templates(n_nodes: int):
    """[(template bytes, d0, d1)] for the NSLOT slots (cable points for ``n_nodes`` masses)."""
    z3 = np.zeros(3)
    e1 = np.array([1.5, 0.0, 0.0])
    e2 = np.array([0.0, 1.5, 0.0])
    q1 = np.array([1.0, 0.0, 0.0, 0.0])
    out = [None] * NSLOT
    out[S_CLOCK] = (X.clock_cdr(0), 0, 0)
    for s, child in ((S_TUG, TP.TUG_BASE), (S_ODOM, TP.TARGET_BASE)):
        b = X.odometry_cdr(0, z3, z3, q1, z3, TP.MAP, child)
        d0 = _marker_offset(b, X.odometry_cdr(0, e2, z3, q1, z3, TP.MAP, child), 1.5)
        d1 = _marker_offset(b, X.odometry_cdr(0, z3, z3, q1, e1, TP.MAP, child), 1.5) - 24
        out[s] = (b, d0, d1)
    b = X.accel_cdr(0, z3, z3)
    out[S_ACC] = (b, _marker_offset(b, X.accel_cdr(0, e2, z3), 1.5), 0)
    b = X.wrench_cdr(0, z3)
    out[S_TEN] = (b, _marker_offset(b, X.wrench_cdr(0, e2), 1.5), 0)
    b = X.reel_state_cdr(0, 0.0, 0.0)
    out[S_REEL] = (b, _marker_offset(b, X.reel_state_cdr(0, 1.5, 0.0), 1.5),
                   _marker_offset(b, X.reel_state_cdr(0, 0.0, 1.5), 1.5))
    b = X.surfaces_cdr(0, z3)
    out[S_SURF] = (b, _marker_offset(b, X.surfaces_cdr(0, e1), 1.5), 0)
    nodes = np.zeros((n_nodes, 3))
    b = X.cable_points_cdr(0, z3, nodes, q1)
    out[S_PTS] = (b, _marker_offset(b, X.cable_points_cdr(0, e2, nodes, q1), 1.5), 0)
    b = X.imu_cdr(0, z3, z3)
    out[S_IMU] = (b, _marker_offset(b, X.imu_cdr(0, e1, z3), 1.5),
                  _marker_offset(b, X.imu_cdr(0, z3, e1), 1.5))
    b = X.vertical_gyro_cdr(0, 0.0, 0.0)
    # orientation first: same layout as the IMU message of the same frame (located through the
    # angular velocity field of an IMU message with that frame id)
    ref = X.imu_cdr(0, z3, z3, TP.TARGET_BASE)
    d_gyro = _marker_offset(ref, X.imu_cdr(0, e1, z3, TP.TARGET_BASE), 1.5)
    out[S_VG] = (b, d_gyro - 32 - 72, 0)
    b = X.wrench_cdr(0, z3, None, TP.TUG_BASE)
    out[S_STEN] = (b, _marker_offset(b, X.wrench_cdr(0, e1, None, TP.TUG_BASE), 1.5), 0)
    b = X.cable_angle_cdr(0, 0.0, 0.0)
    out[S_ANG] = (b, _marker_offset(b, X.cable_angle_cdr(0, 1.5, 0.0), 1.5), 0)
    b = X.surface_cmd_cdr(0, z3)
    out[S_CMD] = (b, _marker_offset(b, X.surface_cmd_cdr(0, e1), 1.5), 0)
    return out


# --------------------------------------------------------------------------- kernel
@njit(cache=True, inline="always")
def _wf(buf, p, v, tmp, tb):
    tmp[0] = v
    for i in range(8):
        buf[p + i] = tb[i]


@njit(cache=True, inline="always")
def _wu(buf, p, v, nbytes):
    for i in range(nbytes):
        buf[p + i] = (v >> (8 * i)) & 0xFF


@njit(cache=True)
def _unit(w, x, y, z):
    """fastcdr._normalize: q / sqrt(((w w + x x) + y y) + z z)."""
    n = math.sqrt(((w * w + x * x) + y * y) + z * z)
    return w / n, x / n, y / n, z / n


@njit(cache=True)
def _enu_flu(w, x, y, z):
    """fastcdr._enu_flu_of_unit (quat_mul(quat_mul(_Q_M, q), _Q_B)) -> wire (x, y, z, w)."""
    aw, ax, ay, az = _QM_W, _QM_X, _QM_Y, _QM_Z
    mw = aw * w - ax * x - ay * y - az * z
    mx = aw * x + ax * w + ay * z - az * y
    my = aw * y - ax * z + ay * w + az * x
    mz = aw * z + ax * y - ay * x + az * w
    bw, bx, by, bz = _QB_W, _QB_X, _QB_Y, _QB_Z
    ow = mw * bw - mx * bx - my * by - mz * bz
    ox = mw * bx + mx * bw + my * bz - mz * by
    oy = mw * by - mx * bz + my * bw + mz * bx
    oz = mw * bz + mx * by - my * bx + mz * bw
    return ox, oy, oz, ow


@njit(cache=True)
def _quat_wire(src, iq):
    """fastcdr.quat_wire -> (x, y, z, w)."""
    w, x, y, z = _unit(src[iq], src[iq + 1], src[iq + 2], src[iq + 3])
    return _enu_flu(w, x, y, z)


@njit(cache=True)
def _odom(buf, d, src, ip, iv, iq, iw, tmp, tb):
    """fastcdr.odometry_values, written at d (pose) and d1 = d + 56 + 288 (twist)."""
    w, x, y, z = _unit(src[iq], src[iq + 1], src[iq + 2], src[iq + 3])
    ox, oy, oz, ow = _enu_flu(w, x, y, z)
    w, x, y, z = _unit(w, x, y, z)          # quat_to_rotmat normalises again
    r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    v0 = src[iv]
    v1 = src[iv + 1]
    v2 = src[iv + 2]
    f0 = (r00 * v0 + r10 * v1) + r20 * v2
    f1 = (r01 * v0 + r11 * v1) + r21 * v2
    f2 = (r02 * v0 + r12 * v1) + r22 * v2
    _wf(buf, d, src[ip + 1], tmp, tb)
    _wf(buf, d + 8, src[ip], tmp, tb)
    _wf(buf, d + 16, -src[ip + 2], tmp, tb)
    _wf(buf, d + 24, ox, tmp, tb)
    _wf(buf, d + 32, oy, tmp, tb)
    _wf(buf, d + 40, oz, tmp, tb)
    _wf(buf, d + 48, ow, tmp, tb)
    d1 = d + 56 + 288
    _wf(buf, d1, f0, tmp, tb)
    _wf(buf, d1 + 8, -f1, tmp, tb)
    _wf(buf, d1 + 16, -f2, tmp, tb)
    _wf(buf, d1 + 24, src[iw], tmp, tb)
    _wf(buf, d1 + 32, -src[iw + 1], tmp, tb)
    _wf(buf, d1 + 40, -src[iw + 2], tmp, tb)


@njit(cache=True)
def encode_tick(buf, pos, tmpl, lay, flags, t_ns, sec, nsec, src, imap, n_nodes, msrc, cmd,
                rec_off):
    """Append the records of the flagged slots at ``buf[pos:]``; returns the new end, or -1
    (nothing written) if ``buf`` is too small.  ``lay[s]`` = (template offset in ``tmpl``,
    template length, channel id, d0, d1); ``rec_off[s]`` receives each record's start (-1 if
    the slot is not written)."""
    need = 0
    for s in range(lay.shape[0]):
        if flags[s]:
            need += _REC_HEAD + lay[s, 1]
    if pos + need > buf.shape[0]:
        return -1
    tmp = np.empty(1, np.float64)
    tb = tmp.view(np.uint8)
    for s in range(lay.shape[0]):
        if not flags[s]:
            rec_off[s] = -1
            continue
        L = lay[s, 1]
        rec_off[s] = pos
        buf[pos] = 5
        _wu(buf, pos + 1, 22 + L, 8)
        _wu(buf, pos + 9, lay[s, 2], 2)
        _wu(buf, pos + 11, 0, 4)
        _wu(buf, pos + 15, t_ns, 8)
        _wu(buf, pos + 23, t_ns, 8)
        b = pos + _REC_HEAD
        o = lay[s, 0]
        buf[b:b + L] = tmpl[o:o + L]
        _wu(buf, b + 4, sec, 4)
        _wu(buf, b + 8, nsec, 4)
        d0 = b + lay[s, 3]
        d1 = b + lay[s, 4]
        if s == S_TUG:
            _odom(buf, d0, src, imap[0], imap[1], imap[2], imap[3], tmp, tb)
        elif s == S_ODOM:
            _odom(buf, d0, src, imap[4], imap[5], imap[6], imap[7], tmp, tb)
        elif s == S_ACC:
            ia = imap[8]
            iw = imap[9]
            _wf(buf, d0, src[ia + 1], tmp, tb)
            _wf(buf, d0 + 8, src[ia], tmp, tb)
            _wf(buf, d0 + 16, -src[ia + 2], tmp, tb)
            _wf(buf, d0 + 24, src[iw], tmp, tb)
            _wf(buf, d0 + 32, -src[iw + 1], tmp, tb)
            _wf(buf, d0 + 40, -src[iw + 2], tmp, tb)
        elif s == S_TEN:     # map: NED -> ENU
            f = imap[10]
            _wf(buf, d0, src[f + 1], tmp, tb)
            _wf(buf, d0 + 8, src[f], tmp, tb)
            _wf(buf, d0 + 16, -src[f + 2], tmp, tb)
        elif s == S_REEL:
            _wf(buf, d0, src[imap[11]], tmp, tb)
            _wf(buf, d1, src[imap[12]], tmp, tb)
        elif s == S_SURF:
            f = imap[13]
            for i in range(3):
                _wf(buf, d0 + 8 * i, src[f + i], tmp, tb)
        elif s == S_PTS:     # P first, then the masses from the top one down to the vehicle
            ip = imap[14]
            _wf(buf, d0, src[ip + 1], tmp, tb)
            _wf(buf, d0 + 8, src[ip], tmp, tb)
            _wf(buf, d0 + 16, -src[ip + 2], tmp, tb)
            inn = imap[15]
            for k in range(n_nodes):
                j = n_nodes - 1 - k
                pp = d0 + 56 * (k + 1)
                _wf(buf, pp, src[inn + 3 * j + 1], tmp, tb)
                _wf(buf, pp + 8, src[inn + 3 * j], tmp, tb)
                _wf(buf, pp + 16, -src[inn + 3 * j + 2], tmp, tb)
            if n_nodes > 0:
                ox, oy, oz, ow = _quat_wire(src, imap[6])
                pp = d0 + 56 * n_nodes + 24
                _wf(buf, pp, ox, tmp, tb)
                _wf(buf, pp + 8, oy, tmp, tb)
                _wf(buf, pp + 16, oz, tmp, tb)
                _wf(buf, pp + 24, ow, tmp, tb)
        elif s == S_IMU:     # FRD -> FLU
            _wf(buf, d0, msrc[0], tmp, tb)
            _wf(buf, d0 + 8, -msrc[1], tmp, tb)
            _wf(buf, d0 + 16, -msrc[2], tmp, tb)
            _wf(buf, d1, msrc[3], tmp, tb)
            _wf(buf, d1 + 8, -msrc[4], tmp, tb)
            _wf(buf, d1 + 16, -msrc[5], tmp, tb)
        elif s == S_VG:      # fastcdr._quat_from_roll_pitch(phi, -theta)
            h = msrc[6] * 0.5
            cr = math.cos(h)
            sr = math.sin(h)
            h = (-msrc[7]) * 0.5
            cp = math.cos(h)
            sp = math.sin(h)
            cy = _C0F
            sy = _S0F
            _wf(buf, d0, sr * cp * cy - cr * sp * sy, tmp, tb)
            _wf(buf, d0 + 8, cr * sp * cy + sr * cp * sy, tmp, tb)
            _wf(buf, d0 + 16, cr * cp * sy - sr * sp * cy, tmp, tb)
            _wf(buf, d0 + 24, cr * cp * cy + sr * sp * sy, tmp, tb)
        elif s == S_STEN:    # tug body FRD -> FLU
            _wf(buf, d0, msrc[8], tmp, tb)
            _wf(buf, d0 + 8, -msrc[9], tmp, tb)
            _wf(buf, d0 + 16, -msrc[10], tmp, tb)
        elif s == S_ANG:
            _wf(buf, d0, msrc[11], tmp, tb)
            _wf(buf, d0 + 8, msrc[12], tmp, tb)
        elif s == S_CMD:
            for i in range(3):
                _wf(buf, d0 + 8 * i, cmd[i], tmp, tb)
        pos = b + L
    return pos


class TickEncoder:
    """Templates + layout for the compiled encoder; ``encode(...)`` appends one tick's records.

    ``channel_of(topic) -> channel id`` is called the first time a slot is written (so a run
    without sensors registers no sensor channels).  The cable-points template is rebuilt when
    the number of masses changes."""

    def __init__(self, channel_of, n_nodes: int, capacity: int = 1 << 20):
        self._channel_of = channel_of
        self.buf = np.empty(int(capacity), np.uint8)
        self.pos = 0
        self.lay = np.zeros((NSLOT, 5), np.int64)
        self.lay[:, 2] = -1
        self.rec_off = np.empty(NSLOT, np.int64)
        self.n_nodes = -1
        self._seen: set = set()
        self._set_nodes(int(n_nodes))

    def _set_nodes(self, n: int) -> None:
        tm = _templates(n)
        self.tmpl = np.frombuffer(b"".join(t[0] for t in tm), np.uint8).copy()
        off = 0
        for s, (b, d0, d1) in enumerate(tm):
            self.lay[s, 0] = off
            self.lay[s, 1] = len(b)
            self.lay[s, 3] = d0
            self.lay[s, 4] = d1
            off += len(b)
        self.n_nodes = n
        max_tick = _REC_HEAD * NSLOT + len(self.tmpl)
        if self.buf.shape[0] < 2 * max_tick:
            nb = np.empty(4 * max_tick, np.uint8)
            nb[:self.pos] = self.buf[:self.pos]
            self.buf = nb

    def channel(self, s: int) -> int:
        c = int(self.lay[s, 2])
        if c < 0:
            c = int(self._channel_of(SLOT_TOPICS[s]))
            self.lay[s, 2] = c
        return c

    def room(self, extra: int = 0) -> bool:
        """True if one more tick of every slot (and ``extra`` bytes) fits."""
        return self.pos + _REC_HEAD * NSLOT + len(self.tmpl) + extra <= self.buf.shape[0]

    def encode(self, flags: np.ndarray, t_ns: int, src, imap, n_nodes: int, msrc, cmd) -> np.ndarray:
        """Append the flagged slots' records at ``self.pos``; returns ``rec_off`` (record starts,
        -1 where not written; valid until the next call).  Raises BufferError if the buffer is
        full (check ``room()`` and ``take()`` first)."""
        if n_nodes != self.n_nodes:
            self._set_nodes(int(n_nodes))
        key = flags.tobytes()
        if key not in self._seen:
            for s in np.flatnonzero(flags[:NSLOT]).tolist():
                self.channel(s)
            self._seen.add(key)
        sec, nsec = X.stamp_parts(t_ns)
        if sec < 0:
            raise ValueError("fastcdr_block: negative stamps are not supported")
        p = encode_tick(self.buf, self.pos, self.tmpl, self.lay, flags, t_ns, sec, nsec, src, imap,
                        n_nodes, msrc, cmd, self.rec_off)
        if p < 0:
            raise BufferError("fastcdr_block: buffer full")
        self.pos = p
        return self.rec_off

    def append_raw(self, channel_id: int, t_ns: int, data) -> int:
        """Append one Message record with the given CDR ``data``; returns its offset."""
        n = len(data)
        if self.pos + _REC_HEAD + n > self.buf.shape[0]:
            raise BufferError("fastcdr_block: buffer full")
        p = self.pos
        self.buf[p:p + _REC_HEAD] = np.frombuffer(
            _HEAD.pack(0x05, 22 + n, channel_id, 0, t_ns, t_ns), np.uint8)
        self.buf[p + _REC_HEAD:p + _REC_HEAD + n] = np.frombuffer(data, np.uint8)
        self.pos = p + _REC_HEAD + n
        return p

    def take(self) -> memoryview:
        """The records written since the last take (a view: use it before the next encode)."""
        mv = memoryview(self.buf)[:self.pos]
        self.pos = 0
        return mv
