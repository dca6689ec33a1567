"""The signal catalogue: named, unit-carrying signals computed from a bag's standard topics.

Every signal is computed from the decoded topics of :class:`tow_sim.analysis.run.Run` (what
``tow-sil report`` reads), never from a simulator's internal state, so a bag recorded with an
external flight computer, a replayed bag and a headless bag are judged alike.  Two kinds:

* ``series``: samples (t in s of simulation time = the header stamps, y in the unit the name
  carries), on the recorded samples of its topic (no resampling);
* ``counter``: one integer of the run (no time window).  Source: the run's ``summary.json``
  next to the bag (the plant's own final counts); without it, the largest count in the plant's
  ``tow_plant`` statuses on ``/diagnostics`` (its periodic status carries every count; events
  after the last periodic status are then missed: the source line says which was used).

``CATALOGUE`` (name -> :class:`SignalSpec`) is the one list: the scenario schema validates
signal names against it, ``docs/verdict.md`` prints it (a test checks they agree), and
:class:`Signals` computes them.  Angles in degrees, rates in deg/s, as the names say.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["SignalSpec", "CATALOGUE", "topics_for", "Signal", "Counter", "SignalMissing", "Signals",
           "signals_from_run", "signal_names", "G0"]

G0 = 9.80665     # standard gravity (m/s^2) for the *_g signals


class SignalMissing(ValueError):
    """The bag lacks what a signal needs (str: one line saying which topic)."""


@dataclass(frozen=True)
class SignalSpec:
    name: str
    unit: str
    kind: str               # "series" | "counter"
    source: str             # topics it is computed from
    doc: str
    fn: Callable

    @property
    def topics(self) -> tuple:
        """The bag topics it reads (what a loader must decode)."""
        return tuple(x.strip() for x in self.source.replace(",", "+").split("+")
                     if x.strip().startswith("/"))


@dataclass
class Signal:
    """Samples of one series signal (t strictly increasing, s; y in ``unit``)."""
    name: str
    t: np.ndarray
    y: np.ndarray
    unit: str
    source: str


@dataclass
class Counter:
    name: str
    value: int
    unit: str
    source: str


CATALOGUE: dict[str, SignalSpec] = {}


def _sig(name, unit, kind, source, doc):
    def deco(fn):
        CATALOGUE[name] = SignalSpec(name, unit, kind, source, doc, fn)
        return fn
    return deco


def signal_names(kind: str | None = None) -> tuple[str, ...]:
    return tuple(n for n, s in CATALOGUE.items() if kind is None or s.kind == kind)


def topics_for(names) -> set:
    """The bag topics the signals ``names`` are computed from."""
    out = set()
    for n in names:
        out.update(CATALOGUE[n].topics)
    return out


def _need(series, topic):
    if series is None or not len(series):
        raise SignalMissing(f"needs {topic}, which the bag does not hold")
    return series


def _deg(x):
    return np.degrees(np.asarray(x, dtype=float))


def _phi_unwrapped(phi):
    """Phi_T unwrapped over the record (a swing through +-180 deg stays continuous; the first
    sample keeps its value in [-180, 180])."""
    return np.unwrap(np.asarray(phi, dtype=float))


# ------------------------------------------------------------------ cable angles
@_sig("phi_t_deg", "deg", "series", "/tow/cable/points + /tug/odom",
      "Phi_T (interfaces.md 3), truth: the last cable segment (next mass -> vehicle c.g.) in the tug-"
      "fixed axes (attitude of the /tug/odom sample with the same stamp); unwrapped")
def _phi_t(run):
    ca = run.cable_angles_from_points()
    if ca is None:
        raise SignalMissing("needs /tow/cable/points, which the bag does not hold")
    return ca.t, _deg(_phi_unwrapped(ca.phi_t))


@_sig("theta_t_deg", "deg", "series", "/tow/cable/points + /tug/odom",
      "Theta_T (interfaces.md 3), truth, as phi_t_deg")
def _theta_t(run):
    ca = run.cable_angles_from_points()
    if ca is None:
        raise SignalMissing("needs /tow/cable/points, which the bag does not hold")
    return ca.t, _deg(ca.theta_t)


@_sig("phi_t_sensed_deg", "deg", "series", "/tow/sensors/cable_angle",
      "Phi_T as the cable-angle sensor reports it (vector.x); unwrapped")
def _phi_t_s(run):
    s = _need(run.cable_angle, "/tow/sensors/cable_angle")
    return s.t, _deg(_phi_unwrapped(s.phi_t))


@_sig("phi_t_sensed_wrapped_deg", "deg", "series", "/tow/sensors/cable_angle",
      "Phi_T as the cable-angle sensor reports it, wrapped to [-180, 180) (a station regained "
      "after the cable has gone round, e.g. a slack cable's last segment flipping, reads near 0)")
def _phi_t_s_wrapped(run):
    s = _need(run.cable_angle, "/tow/sensors/cable_angle")
    return s.t, (_deg(s.phi_t) + 180.0) % 360.0 - 180.0


@_sig("theta_t_sensed_deg", "deg", "series", "/tow/sensors/cable_angle",
      "Theta_T as the cable-angle sensor reports it (vector.y)")
def _theta_t_s(run):
    s = _need(run.cable_angle, "/tow/sensors/cable_angle")
    return s.t, _deg(s.theta_t)


# ------------------------------------------------------------------ tension, reel, geometry
@_sig("tension_tug_N", "N", "series", "/tow/cable/tension",
      "magnitude of the true cable force on the tug at P")
def _tension(run):
    s = _need(run.tension, "/tow/cable/tension")
    return s.t, np.asarray(s.mag, dtype=float)


@_sig("tension_sensed_N", "N", "series", "/tow/sensors/tension",
      "magnitude of the measured cable force at the tow point")
def _tension_s(run):
    s = _need(run.sensor_tension, "/tow/sensors/tension")
    return s.t, np.asarray(s.mag, dtype=float)


@_sig("reel_length_m", "m", "series", "/tow/reel/state", "deployed cable length (position of joint reel)")
def _reel_len(run):
    s = _need(run.reel, "/tow/reel/state")
    return s.t, np.asarray(s.length, dtype=float)


@_sig("reel_rate_mps", "m/s", "series", "/tow/reel/state", "reel rate, + paying out (velocity of joint reel)")
def _reel_rate(run):
    s = _need(run.reel, "/tow/reel/state")
    return s.t, np.asarray(s.rate, dtype=float)


@_sig("vehicle_below_tug_m", "m", "series", "/tow/target/odom + /tug/odom",
      "height of the tug c.g. above the vehicle c.g. (+ = vehicle below the tug), the tug's height "
      "interpolated to the vehicle's stamps")
def _below_tug(run):
    tg = _need(run.target, "/tow/target/odom")
    tu = _need(run.tug, "/tug/odom")
    z_tug = np.interp(tg.t, tu.t, tu.pos[:, 2])
    return tg.t, tg.pos[:, 2] - z_tug


@_sig("vehicle_below_p_m", "m", "series", "/tow/cable/points",
      "height of the tow point P above the vehicle c.g. (+ = vehicle below P)")
def _below_p(run):
    if run.cable_t is None or not len(run.cable_t):
        raise SignalMissing("needs /tow/cable/points, which the bag does not hold")
    return run.cable_t, np.array([p[-1, 2] - p[0, 2] for p in run.cable_points])


@_sig("vehicle_distance_p_m", "m", "series", "/tow/cable/points",
      "straight-line distance from the tow point P to the vehicle c.g.")
def _dist_p(run):
    if run.cable_t is None or not len(run.cable_t):
        raise SignalMissing("needs /tow/cable/points, which the bag does not hold")
    return run.cable_t, np.array([float(np.linalg.norm(p[-1] - p[0])) for p in run.cable_points])


# ------------------------------------------------------------------ attitude, rates, load factor
@_sig("roll_deg", "deg", "series", "/tow/target/odom", "vehicle roll phi (3-2-1 Euler, core frames), truth")
def _roll(run):
    s = _need(run.target, "/tow/target/odom")
    return s.t, _deg(s.euler[:, 0])


@_sig("pitch_deg", "deg", "series", "/tow/target/odom", "vehicle pitch theta (3-2-1 Euler, + nose up), truth")
def _pitch(run):
    s = _need(run.target, "/tow/target/odom")
    return s.t, _deg(s.euler[:, 1])


@_sig("roll_sensed_deg", "deg", "series", "/tow/sensors/vertical_gyro", "roll as the vertical gyro reports it")
def _roll_s(run):
    s = _need(run.vgyro, "/tow/sensors/vertical_gyro")
    return s.t, _deg(s.phi)


@_sig("pitch_sensed_deg", "deg", "series", "/tow/sensors/vertical_gyro", "pitch as the vertical gyro reports it")
def _pitch_s(run):
    s = _need(run.vgyro, "/tow/sensors/vertical_gyro")
    return s.t, _deg(s.theta)


def _rate(axis):
    def fn(run):
        s = _need(run.target, "/tow/target/odom")
        return s.t, _deg(s.omega[:, axis])
    return fn


for _i, _ax in enumerate("pqr"):
    _sig(f"{_ax}_deg_s", "deg/s", "series", "/tow/target/odom",
         f"body rate {_ax} (FRD: {('roll', 'pitch', 'yaw')[_i]} rate), truth")(_rate(_i))


@_sig("n_z_g", "g", "series", "/tow/target/accel + /tow/target/odom",
      "normal load factor -f_z / g0 (f = specific force in body FRD from the true inertial "
      "acceleration and attitude; +1 in level flight)")
def _nz(run):
    a = _need(run.accel, "/tow/target/accel")
    _need(run.target, "/tow/target/odom")
    return a.t, -np.asarray(a.specific_force[:, 2], dtype=float) / G0


@_sig("n_z_sensed_g", "g", "series", "/tow/sensors/imu", "normal load factor from the accelerometer, -f_z / g0")
def _nz_s(run):
    s = _need(run.imu, "/tow/sensors/imu")
    return s.t, -np.asarray(s.f[:, 2], dtype=float) / G0


@_sig("f_z_sensed_mps2", "m/s^2", "series", "/tow/sensors/imu",
      "accelerometer body-z specific force (FRD, + down; about -9.81 in level flight): the quantity "
      "of the autopilot's nz_cmd_mps2")
def _fz_s(run):
    s = _need(run.imu, "/tow/sensors/imu")
    return s.t, np.asarray(s.f[:, 2], dtype=float)


# ------------------------------------------------------------------ surfaces
def _surf(series_attr, topic, j):
    def fn(run):
        s = _need(getattr(run, series_attr), topic)
        return s.t, _deg(s.defl[:, j])
    return fn


for _j, _name in enumerate(("aileron", "elevator", "rudder")):
    _sig(f"{_name}_deg", "deg", "series", "/tow/target/surfaces",
         f"actual {_name} deflection (after the actuator model)")(_surf("surfaces", "/tow/target/surfaces", _j))
    _sig(f"{_name}_cmd_deg", "deg", "series", "/tow/autopilot/surface_cmd",
         f"commanded {_name} deflection (the flight computer's command)")(
        _surf("surface_cmd", "/tow/autopilot/surface_cmd", _j))


# ------------------------------------------------------------------ counters
#: counter -> (summary.json key, tow_plant /diagnostics status value keys summed)
COUNTER_KEYS = {
    "failsafe_ticks": ("failsafe_ticks", ("missing",)),
    "rejected_commands": ("rejected_commands", None),          # None: the REJECT_REASONS
    "lockstep_timeouts": ("lockstep_timeouts", ("timeouts",)),
    "missed_deadlines": ("missed_deadlines", ("missing",)),
    "clamped_commands": ("clamped_commands", ("out_of_range",)),
    "late_commands": ("late_commands", ("late",)),
}
_COUNTER_DOCS = {
    "failsafe_ticks": "control periods integrated with the failsafe command (no valid command in time)",
    "rejected_commands": "surface commands rejected (bad_names, bad_length, non_finite, bad_stamp; interfaces.md 6.2)",
    "lockstep_timeouts": "lockstep periods whose command did not arrive within network.lockstep_timeout_s",
    "missed_deadlines": "periods without the command stamped for them (lockstep: timeouts; real time: missed deadlines)",
    "clamped_commands": "commands beyond the actuator limit, clamped (out_of_range)",
    "late_commands": "real time: commands that arrived after their tick (used if newest)",
}


def _counter(name):
    skey, dkeys = COUNTER_KEYS[name]

    def fn(run):
        s = run.summary or {}
        if skey in s:
            v = s[skey]
            if isinstance(v, dict):
                v = sum(int(x) for x in v.values())
            return int(v), "summary.json"
        if s.get("mode") == "headless":
            return 0, "summary.json (headless: no network, nothing can time out or be rejected)"
        diags = getattr(run, "plant_diagnostics", None) or []
        if not diags:
            raise SignalMissing(f"needs summary.json next to the bag ({skey}) or tow_plant statuses "
                                "on /diagnostics; neither is there")
        from tow_msgs_py.topics import REJECT_REASONS
        keys = dkeys or REJECT_REASONS
        best, t_best = 0, None
        for t, _level, _msg, vals in diags:
            if not all(k in vals for k in keys):
                continue
            try:
                v = sum(int(float(vals[k])) for k in keys)
            except (TypeError, ValueError):
                continue
            if t_best is None or v >= best:
                best, t_best = max(best, v), t
        if t_best is None:
            raise SignalMissing(f"no tow_plant status on /diagnostics carries {', '.join(keys)}")
        return best, f"/diagnostics (tow_plant, largest count up to t = {t_best:.2f} s)"
    return fn


for _c in COUNTER_KEYS:
    _sig(_c, "", "counter", "summary.json, else /diagnostics (tow_plant)", _COUNTER_DOCS[_c])(_counter(_c))


# ------------------------------------------------------------------ access
class Signals:
    """Lazily computed signals of one run.

    ``Signals.from_run(run)`` computes from a decoded bag (:func:`tow_sim.analysis.run.load_run`);
    ``Signals.from_arrays({name: (t, y)} | {name: int})`` takes signals computed elsewhere (a
    campaign, a test).  ``get(name)`` returns a :class:`Signal` or :class:`Counter` or raises
    :class:`SignalMissing` (unknown name, or the bag lacks a topic)."""

    def __init__(self, run=None, arrays: dict | None = None, label: str = ""):
        self.run = run
        self._arrays = dict(arrays or {})
        self._cache: dict = {}
        self.label = label or (getattr(run, "label", "") if run is not None else "")

    @classmethod
    def from_run(cls, run) -> "Signals":
        return cls(run=run)

    @classmethod
    def from_arrays(cls, arrays: dict, label: str = "") -> "Signals":
        return cls(arrays=arrays, label=label)

    def get(self, name: str):
        if name in self._cache:
            return self._cache[name]
        spec = CATALOGUE.get(name)
        if spec is None:
            raise SignalMissing(f"unknown signal {name!r} (catalogue: {', '.join(CATALOGUE)})")
        if name in self._arrays:
            v = self._arrays[name]
            if spec.kind == "counter":
                out = Counter(name, int(v), spec.unit, "given")
            else:
                t, y = v
                out = Signal(name, np.asarray(t, float), np.asarray(y, float), spec.unit, "given")
        elif self.run is None:
            raise SignalMissing(f"signal {name!r} not given")
        elif spec.kind == "counter":
            v, src = spec.fn(self.run)
            out = Counter(name, int(v), spec.unit, src)
        else:
            t, y = spec.fn(self.run)
            t = np.asarray(t, dtype=float)
            y = np.asarray(y, dtype=float)
            if not t.size:
                raise SignalMissing(f"{spec.source} holds no samples")
            out = Signal(name, t, y, spec.unit, spec.source)
        self._cache[name] = out
        return out


def signals_from_run(run) -> Signals:
    return Signals.from_run(run)
