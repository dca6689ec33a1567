"""Sensor models: PlantOutputs (true state) -> Measurements (what the autopilot sees).  No rclpy.

Called once per control period: ``Sensors(cfg, control_rate_hz, seed).sample(out)``.

Every channel is processed in this order:
  true value -> [dynamics: accelerometer first-order lag, Eq. (19), discretised exactly with a
  zero-order hold of the input over the period ending at the sample] -> scale error and bias
  -> white noise (drawn at the sensor's own sample instants) -> sample-and-hold at the sensor
  rate (if below the control rate) -> latency (an integer number of control periods,
  round(latency_s * control_rate_hz)).
Outputs are SI (rad, rad/s, m/s^2, N).  Where the paper's volt gains live:
  * K_RG (1 V/deg) and K_ACC (1/9.8 V s^2/m) are scale factors of the autopilot's loop-gain
    bookkeeping (tow_autopilot.core.config.AxisScasConfig); the sensor reports the physical
    quantity, and a gain error is this module's ``scale_error``.
  * Vertical gyro: the offset n enters the gyro electronics *after* the gain adjustment
    K'_VG = 10 K_VG (Eq. (17): phi_ss = -n/K'_VG), so the angle reported in SI is
    phi + n K_VG/K'_VG: the configured ``offset_rad`` (n, 1 deg max in the paper, expressed at
    the unadjusted gain K_VG) shows up divided by ``gain_factor`` (10).
  * The actuator gain K_ACT lives in the plant's actuator model and the autopilot's
    bookkeeping, not here.
Random numbers: one numpy Generator per sensor, spawned from ``seed`` in a fixed order.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Optional

import numpy as np

from tow_runtime.config import spec

Vec3 = tuple[float, ...]


@dataclass(frozen=True)
class RateGyroConfig:
    rate_hz: Optional[float] = spec(None, gt=0.0, doc="sample rate (Hz); none = every control period")
    latency_s: float = spec(0.0, ge=0.0, doc="transport delay (s), rounded to control periods")
    K_RG_V_per_dps: float = spec(1.0, gt=0.0, doc="Sec. III: rate gyro gain K_RG = 1 V/deg/s nominal (bookkeeping only)")
    scale_error: float = spec(0.0, ge=-0.5, le=0.5, doc="relative gain error (0 = ideal)")
    bias_radps: Vec3 = spec((0.0, 0.0, 0.0), length=3, doc="bias per axis (p, q, r) (rad/s)")
    noise_std_radps: float = spec(0.0, ge=0.0, doc="white noise std per sample (rad/s)")


@dataclass(frozen=True)
class AccelerometerConfig:
    rate_hz: Optional[float] = spec(None, gt=0.0, doc="sample rate (Hz); none = every control period")
    latency_s: float = spec(0.0, ge=0.0, doc="transport delay (s)")
    lag_radps: float = spec(188.4, gt=0.0, doc="Eq. (19): first-order lag break 188.4 rad/s (~30 Hz)")
    K_ACC_V_s2_per_m: float = spec(1.0 / 9.8, gt=0.0, doc="Eq. (19): K_ACC = 1/9.8 V s^2/m nominal (bookkeeping only)")
    scale_error: float = spec(0.0, ge=-0.5, le=0.5, doc="relative gain error")
    bias_mps2: Vec3 = spec((0.0, 0.0, 0.0), length=3, doc="bias per axis (m/s^2)")
    noise_std_mps2: float = spec(0.0, ge=0.0, doc="white noise std per sample (m/s^2)")


@dataclass(frozen=True)
class VerticalGyroConfig:
    rate_hz: Optional[float] = spec(None, gt=0.0, doc="sample rate (Hz); none = every control period")
    latency_s: float = spec(0.0, ge=0.0, doc="transport delay (s)")
    K_VG_V_per_deg: float = spec(1.0, gt=0.0, doc="gyro gain K_VG (V/deg)", assumption="not in the paper; 1 V/deg")
    gain_factor: float = spec(10.0, gt=0.0, doc="Table 2: K'_VG = 10 K_VG, the adjusted gain ahead of the offset")
    offset_rad: float = spec(0.0, ge=-0.1, le=0.1, doc="offset n at the unadjusted gain K_VG (rad); the paper's maximum is 1 deg; reported as n/gain_factor")
    scale_error: float = spec(0.0, ge=-0.5, le=0.5, doc="relative gain error")
    bias_rad: tuple[float, float] = spec((0.0, 0.0), length=2, doc="bias after the gain adjustment (phi, theta) (rad)")
    noise_std_rad: float = spec(0.0, ge=0.0, doc="white noise std per sample (rad)")


@dataclass(frozen=True)
class TensionSensorConfig:
    rate_hz: Optional[float] = spec(None, gt=0.0, doc="sample rate (Hz)")
    latency_s: float = spec(0.0, ge=0.0, doc="transport delay (s)")
    scale_error: float = spec(0.0, ge=-0.5, le=0.5, doc="relative gain error of the load cell")
    bias_N: float = spec(0.0, doc="bias along the force direction (N)")
    noise_std_N: float = spec(0.0, ge=0.0, doc="white noise std per component (N)")


@dataclass(frozen=True)
class CableAngleSensorConfig:
    rate_hz: Optional[float] = spec(None, gt=0.0, doc="sample rate (Hz)")
    latency_s: float = spec(0.0, ge=0.0, doc="transport delay (s)")
    scale_error: float = spec(0.0, ge=-0.5, le=0.5, doc="relative gain error")
    bias_rad: tuple[float, float] = spec((0.0, 0.0), length=2, doc="bias (Phi_T, Theta_T) (rad)")
    noise_std_rad: float = spec(0.0, ge=0.0, doc="white noise std per sample (rad)")


@dataclass(frozen=True)
class SensorsConfig:
    """Scenario ``sensors:`` section.  Error terms default to 0 (ideal sensor)."""

    rate_gyro: RateGyroConfig = spec(default_factory=RateGyroConfig)
    accelerometer: AccelerometerConfig = spec(default_factory=AccelerometerConfig)
    vertical_gyro: VerticalGyroConfig = spec(default_factory=VerticalGyroConfig)
    tension: TensionSensorConfig = spec(default_factory=TensionSensorConfig)
    cable_angle: CableAngleSensorConfig = spec(default_factory=CableAngleSensorConfig)


SENSOR_ORDER = ("rate_gyro", "accelerometer", "vertical_gyro", "tension", "cable_angle")


def _unit_quat(q) -> list:
    """``np.asarray(q, float) / np.linalg.norm(q)`` as 4 Python floats (norm = sqrt(q.q), the
    same BLAS dot numpy's norm uses)."""
    a = np.asarray(q, dtype=float)
    n = math.sqrt(a.dot(a))
    return (a / n).tolist()


def _dcm(w: float, x: float, y: float, z: float) -> np.ndarray:
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def quat_to_dcm(q: np.ndarray) -> np.ndarray:
    """Scalar-first quaternion -> R with v_ned = R @ v_body."""
    w, x, y, z = _unit_quat(q)
    return _dcm(w, x, y, z)


def _floats(v) -> list:
    if v.__class__ is np.ndarray and v.dtype == np.float64:
        return v.tolist()
    return np.asarray(v, dtype=float).tolist()


class _Channel:
    """Sample-and-hold at the sensor rate + integer latency, on top of a value function.

    Samples are tuples of Python floats (immutable: the latency buffer holds them uncopied)."""

    def __init__(self, rate_hz: Optional[float], latency_s: float, control_rate_hz: float):
        if rate_hz is None or rate_hz >= control_rate_hz:
            self.every = 1
        else:
            self.every = max(1, int(round(control_rate_hz / rate_hz)))
        self.latency_steps = int(round(latency_s * control_rate_hz))
        self.k = 0
        self.held = None
        self.buf: deque = deque(maxlen=self.latency_steps + 1)

    def push(self, make_sample, *args) -> tuple:
        if self.held is None or self.k % self.every == 0:
            self.held = tuple(make_sample(*args))
        self.k += 1
        if self.latency_steps == 0:
            return self.held
        self.buf.append(self.held)
        return self.buf[0]          # oldest: latency_steps periods ago (the first one until filled)


_Measurements = None


class Sensors:
    def __init__(self, cfg: SensorsConfig, control_rate_hz: float, seed: int = 0, faults=()):
        """``faults``: the scenario's fault list (``tow_sim.core.faults.FaultConfig``); the
        ``sensors.*`` entries act on this model's outputs (``faults.SensorFaults``)."""
        self.cfg = cfg
        self.rate = float(control_rate_hz)
        self.dt = 1.0 / self.rate
        children = np.random.SeedSequence(seed).spawn(len(SENSOR_ORDER))
        self.rng = {name: np.random.default_rng(ss) for name, ss in zip(SENSOR_ORDER, children)}
        self.ch = {name: _Channel(getattr(cfg, name).rate_hz, getattr(cfg, name).latency_s, self.rate)
                   for name in SENSOR_ORDER}
        a = cfg.accelerometer.lag_radps
        self.acc_phi = math.exp(-a * self.dt)     # exact ZOH discretisation of a/(s+a)
        self._acc: Optional[tuple] = None
        # per-channel constants (the configs are frozen): (1 + scale_error), biases as floats
        g = cfg.rate_gyro
        self._g = (1 + g.scale_error, tuple(_floats(g.bias_radps)), g.noise_std_radps, self.rng["rate_gyro"])
        g = cfg.accelerometer
        self._a = (1 + g.scale_error, tuple(_floats(g.bias_mps2)), g.noise_std_mps2, self.rng["accelerometer"])
        g = cfg.vertical_gyro
        off = (np.array([g.offset_rad, 0.0]) / g.gain_factor).tolist()
        self._v = (1 + g.scale_error, tuple(off), tuple(_floats(g.bias_rad)), g.noise_std_rad,
                   self.rng["vertical_gyro"])
        g = cfg.tension
        self._t = (1 + g.scale_error, g.bias_N, g.noise_std_N, self.rng["tension"])
        g = cfg.cable_angle
        self._c = (1 + g.scale_error, tuple(_floats(g.bias_rad)), g.noise_std_rad, self.rng["cable_angle"])
        self._chs = tuple(self.ch[name] for name in SENSOR_ORDER)
        self.k = 0
        self._fx = None
        if faults:
            from .faults import SensorFaults
            fx = SensorFaults(faults, self.rate, seed)
            self._fx = fx if fx else None

    @property
    def acc_state(self) -> Optional[np.ndarray]:
        return None if self._acc is None else np.array(self._acc)

    @acc_state.setter
    def acc_state(self, value) -> None:
        self._acc = None if value is None else tuple(_floats(value))

    def reset_lag(self, value: np.ndarray) -> None:
        self.acc_state = np.asarray(value, float).copy()

    def _accel_lag(self, f: np.ndarray) -> np.ndarray:
        return np.array(self._accel_lag3(_floats(f)))

    def _accel_lag3(self, f: list) -> tuple:
        s = self._acc
        if s is None:                       # start in steady state with the first input
            self._acc = s = tuple(f)
            return s
        p = self.acc_phi
        q = 1.0 - p
        self._acc = s = (p * s[0] + q * f[0], p * s[1] + q * f[1], p * s[2] + q * f[2])
        return s

    # value functions of the channels: (1 + scale) * x + bias + noise, element by element
    @staticmethod
    def _gyro(par, out):
        k, b, std, rng = par
        w = _floats(out.veh_omega_body)
        n = rng.normal(0.0, std, 3).tolist() if std > 0 else (0.0, 0.0, 0.0)
        return (k * w[0] + b[0] + n[0], k * w[1] + b[1] + n[1], k * w[2] + b[2] + n[2])

    @staticmethod
    def _accel(par, acc):
        k, b, std, rng = par
        n = rng.normal(0.0, std, 3).tolist() if std > 0 else (0.0, 0.0, 0.0)
        return (k * acc[0] + b[0] + n[0], k * acc[1] + b[1] + n[1], k * acc[2] + b[2] + n[2])

    @staticmethod
    def _vgyro(par, out):
        k, off, b, std, rng = par
        n = rng.normal(0.0, std, 2).tolist() if std > 0 else (0.0, 0.0)
        e = out.veh_euler
        att = e[:2].tolist() if e.__class__ is np.ndarray and e.dtype == np.float64 else _floats(e)[:2]
        return (k * att[0] + off[0] + b[0] + n[0], k * att[1] + off[1] + b[1] + n[1])

    @staticmethod
    def _tension(par, out):
        """Load cell at P: the cable force on the tug in tug body axes, R(q_tug)^T F, with
        (1 + scale) F + bias along F + noise; also its magnitude.  Sums written out in a fixed
        order (sequential, no BLAS): the same bits on every build."""
        k, bN, std, rng = par
        w, x, y, z = _floats(out.tug.quat)
        qn = math.sqrt(((w * w + x * x) + y * y) + z * z)
        w, x, y, z = w / qn, x / qn, y / qn, z / qn
        r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
        r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
        r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
        f0, f1, f2 = _floats(out.force_on_tug_ned)
        F0 = (r00 * f0 + r10 * f1) + r20 * f2
        F1 = (r01 * f0 + r11 * f1) + r21 * f2
        F2 = (r02 * f0 + r12 * f1) + r22 * f2
        mag = math.sqrt((F0 * F0 + F1 * F1) + F2 * F2)
        u0, u1, u2 = (F0 / mag, F1 / mag, F2 / mag) if mag > 0 else (0.0, 0.0, 0.0)
        n = rng.normal(0.0, std, 3).tolist() if std > 0 else (0.0, 0.0, 0.0)
        m0 = k * F0 + bN * u0 + n[0]
        m1 = k * F1 + bN * u1 + n[1]
        m2 = k * F2 + bN * u2 + n[2]
        return (m0, m1, m2, math.sqrt((m0 * m0 + m1 * m1) + m2 * m2))

    @staticmethod
    def _cable(par, out):
        k, b, std, rng = par
        n = rng.normal(0.0, std, 2).tolist() if std > 0 else (0.0, 0.0)
        return (k * float(out.cable_phi_t) + b[0] + n[0], k * float(out.cable_theta_t) + b[1] + n[1])

    def sample(self, out) -> "Measurements":  # noqa: F821 - tow_runtime.types, imported lazily
        global _Measurements
        if _Measurements is None:
            from tow_runtime.types import Measurements as _M
            _Measurements = _M
        # dynamics run every control period, whatever the sensor's sample rate
        acc = self._accel_lag3(_floats(out.specific_force_body))
        cg, ca, cv, ct, cc = self._chs
        w = cg.push(self._gyro, self._g, out)
        f = ca.push(self._accel, self._a, acc)
        v = cv.push(self._vgyro, self._v, out)
        T = ct.push(self._tension, self._t, out)
        an = cc.push(self._cable, self._c, out)
        k = self.k
        self.k = k + 1
        fx = self._fx
        if fx is not None:
            # the sensor faults active at tick k (faults.SensorFaults: one compiled function of
            # the active set, rebuilt where it changes, that returns the Measurements); a
            # dropped-out sensor's values are NaN and its topic key is in Measurements.missing
            if k in fx.rebuild_ticks:
                fx.build(k)
            return fx.meas(k, float(out.t), w, f, v, T, an, fx.state, fx.hist)   # faults.CHANNELS order
        return _Measurements(t=float(out.t), p=w[0], q=w[1], r=w[2],
                             fx=f[0], fy=f[1], fz=f[2],
                             phi=v[0], theta=v[1],
                             tension_body_N=np.array(T[:3]), tension_N=T[3],
                             phi_t=an[0], theta_t=an[1], missing=())


def _dropped(missing, w, f, v, T, an):
    """The channel values with those of the dropped-out sensor topics NaN."""
    nan = math.nan
    if "imu" in missing:
        w, f = (nan, nan, nan), (nan, nan, nan)
    if "vertical_gyro" in missing:
        v = (nan, nan)
    if "tension" in missing:
        T = (nan, nan, nan, nan)
    if "cable_angle" in missing:
        an = (nan, nan)
    return w, f, v, T, an
