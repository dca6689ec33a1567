"""The autopilot: SCAS (per axis on/off) + maneuver (MA) + stationkeeping (SKA).  No rclpy.

``Autopilot(cfg, trim_table=None).step(t, meas, cmd) -> SurfaceCommand`` once per control
period; it consumes only :class:`Measurements` and :class:`AutopilotCommand`.

Modes
  off          delta_c = delta_c2 (held trim deflections, open loop), SCAS states reset
  scas         delta_c = delta_c1(phi_c, N_z,c, N_y,c; raw feedback) + delta_c2 (held)
  maneuver     delta_c = delta_c1(washed-out feedback, acceleration errors phased out)
               + delta_c2(t) of Eq. (21); at t_1 + t_M it switches itself to stationkeep
  stationkeep  delta_c = delta_c1(washed-out feedback, acceleration errors phased in)
               + delta_trim(target) + g * SKA corrections
Every mode change, axis enable/disable and phase-in completion is appended to
``transitions`` (also in ``status()``).
"""
from __future__ import annotations

import dataclasses
import math
from typing import Optional

import numpy as np

from .config import AutopilotConfig
from .maneuver import CosineBlend, phase_in
from .scas import AxisScas, RollScas
from .stationkeeping import Stationkeeper
from .trimtable import TrimTable
from tow_runtime.types import AutopilotCommand, AutopilotStatus, Measurements, SurfaceCommand

AXES = ("roll", "pitch", "yaw")


class Autopilot:
    def __init__(self, cfg: AutopilotConfig, trim_table: Optional[TrimTable] = None,
                 initial_trim_rad=None):
        """``initial_trim_rad``: (aileron, elevator, rudder) of the starting trim point, used as
        delta_c2 before the first command when given (e.g. the runner's trim solution);
        otherwise the trim table at the first measured cable angles, else zeros."""
        self.cfg = cfg
        self.dt = 1.0 / cfg.rate_hz
        if trim_table is None and cfg.trim_table:
            trim_table = TrimTable.load(cfg.trim_table)
        self.table = trim_table
        m = cfg.discretization
        self.roll = RollScas(cfg.roll, self.dt, m)
        self.pitch = AxisScas(cfg.pitch, self.dt, cfg.washout_tau_s, m)
        self.yaw = AxisScas(cfg.yaw, self.dt, cfg.washout_tau_s, m)
        self.limits = np.array([cfg.limits.aileron_max_rad, cfg.limits.elevator_max_rad, cfg.limits.rudder_max_rad])
        self._lim = tuple(self.limits.tolist())
        self._nlim = tuple((-self.limits).tolist())
        self.ska = Stationkeeper(cfg.stationkeeping, self.dt)
        self.mission = [item.to_command() for item in cfg.mission]
        self._mission_t = [item.t_s for item in cfg.mission]
        self._next_item = 0
        self.mode = cfg.initial_mode
        self.cmd = AutopilotCommand(mode=cfg.initial_mode)
        self.enabled = {"roll": True, "pitch": True, "yaw": True}
        self.delta_c2 = np.zeros(3)            # currently applied trim part
        self.delta_trim = np.zeros(3)          # trim deflections of the current target
        self.tension_target: Optional[float] = None
        self.blend: Optional[CosineBlend] = None
        self.phase_t0: Optional[float] = None
        self.g = 1.0
        self._trim_initialised = False
        self._sat = (0, 0, 0)
        self.transitions: list[dict] = []
        self.t = 0.0
        self.last = SurfaceCommand()
        self.delta_c1 = np.zeros(3)
        self._notes: dict = {}
        self._last_ok: Optional[Measurements] = None     # the last sample with every value valid
        self._held: Optional[dict] = None                # per value: the last valid one (after an invalid sample)
        self._invalid: dict = {}                         # sensor topic -> periods with a value held
        if initial_trim_rad is not None:
            self.delta_c2 = np.asarray(initial_trim_rad, dtype=float).copy()
            self.delta_trim = self.delta_c2.copy()
            self._trim_initialised = True
            self._notes["trim_source"] = "initial_trim_rad"

    # ------------------------------------------------------------------ 3-vectors
    # delta_c1, delta_c2 and delta_trim are kept as tuples of 3 Python floats (the per-tick
    # arithmetic is element by element, as numpy did it); the attributes give numpy arrays.
    @property
    def delta_c1(self) -> np.ndarray:
        return np.array(self._c1)

    @delta_c1.setter
    def delta_c1(self, v) -> None:
        self._c1 = tuple(np.asarray(v, dtype=float).tolist())

    @property
    def delta_c2(self) -> np.ndarray:
        return np.array(self._c2)

    @delta_c2.setter
    def delta_c2(self, v) -> None:
        self._c2 = tuple(np.asarray(v, dtype=float).tolist())

    @property
    def delta_trim(self) -> np.ndarray:
        return np.array(self._trim)

    @delta_trim.setter
    def delta_trim(self, v) -> None:
        self._trim = tuple(np.asarray(v, dtype=float).tolist())

    # ------------------------------------------------------------------ helpers
    def _log(self, t: float, what: str, frm, to, reason: str = "") -> None:
        self.transitions.append({"t": float(t), "what": what, "from": str(frm), "to": str(to), "reason": reason})

    def _lookup(self, phi_t: float, theta_t: float):
        if self.table is None:
            return None
        return self.table.trim(self.cfg.trim_speed_mps, phi_t, theta_t)

    def _deflections_at(self, phi_t: float, theta_t: float) -> Optional[np.ndarray]:
        tr = self._lookup(phi_t, theta_t)
        return None if tr is None else np.array([tr["aileron_rad"], tr["elevator_rad"], tr["rudder_rad"]])

    def _init_trim(self, meas: Measurements) -> None:
        if self._trim_initialised:
            return
        self._trim_initialised = True
        d = self._deflections_at(meas.phi_t, meas.theta_t)
        if d is not None:
            self.delta_c2 = d.copy()
            self.delta_trim = d.copy()
            self._notes["trim_source"] = "table@measured"
        else:
            self._notes["trim_source"] = "zero" if self.table is None else "zero(no trim at measured point)"

    def _set_washout(self, on: bool, meas: Measurements) -> None:
        self.pitch.set_washout(on, meas.q, meas.fz)
        self.yaw.set_washout(on, meas.r, meas.fy)

    # ------------------------------------------------------------------ commands
    def command(self, t: float, cmd: AutopilotCommand, meas: Measurements, reason: str = "command") -> None:
        cmd.validate()
        for ax in AXES:
            on = bool(getattr(cmd, f"scas_{ax}"))
            if on != self.enabled[ax]:
                self._log(t, f"scas_{ax}", "on" if self.enabled[ax] else "off", "on" if on else "off", reason)
                self.enabled[ax] = on
                getattr(self, ax).reset()
        old = self.mode
        self.cmd = cmd
        if old == "scas" and cmd.mode in ("maneuver", "stationkeep"):
            # the trim part delta_c2 now carries the steady deflection: the acceleration
            # integrators (which held N_z, N_y in SCAS mode) start again from zero
            for ax in ("pitch", "yaw"):
                getattr(self, ax).reset()
            self._log(t, "scas_integrators", "held", "reset", "entering " + cmd.mode)
        if cmd.mode in ("maneuver", "stationkeep"):
            self.ska.reset()
        if cmd.mode == "maneuver":
            d1 = self.delta_c2.copy()
            d2 = self._deflections_at(cmd.phi_t_rad, cmd.theta_t_rad)
            tr = self._lookup(cmd.phi_t_rad, cmd.theta_t_rad)
            if d2 is None:
                d2 = d1.copy()
                self._notes["ma_warning"] = "no trim at target: delta_2 = delta_1"
            else:
                self._notes.pop("ma_warning", None)
            self.tension_target = None if tr is None else tr.get("tension_tug_N")
            self.delta_trim = d2.copy()
            self.blend = CosineBlend(d1, d2, t + cmd.delay_s, cmd.maneuver_time_s)
            self.phase_t0 = None
            self._set_washout(True, meas)
        elif cmd.mode == "stationkeep":
            d = self._deflections_at(cmd.phi_t_rad, cmd.theta_t_rad)
            tr = self._lookup(cmd.phi_t_rad, cmd.theta_t_rad)
            self.delta_trim = self.delta_c2.copy() if d is None else d
            self.tension_target = None if tr is None else tr.get("tension_tug_N")
            self.blend = None
            self.phase_t0 = t
            self._set_washout(True, meas)
        elif cmd.mode == "scas":
            self.blend = None
            self.phase_t0 = None
            self._set_washout(False, meas)
        elif cmd.mode == "off":
            self.blend = None
            for ax in AXES:
                getattr(self, ax).reset()
        if cmd.mode != old:
            self._log(t, "mode", old, cmd.mode, reason)
        self.mode = cmd.mode

    # ------------------------------------------------------------------ input screening
    _FIELDS = {"imu": ("p", "q", "r", "fx", "fy", "fz"), "vertical_gyro": ("phi", "theta"),
               "tension": ("tension_N",), "cable_angle": ("phi_t", "theta_t")}

    def _screen(self, meas: Measurements) -> Measurements:
        """A sample with every value finite and no sensor missing is used as it is.  Otherwise
        (a dropout: ``meas.missing``, or NaN/inf values) each invalid value is replaced by the
        last valid value of the same quantity (0 before any), and the period is counted per
        sensor topic (status ``held_samples_<topic>``)."""
        # one sum: finite iff every term is (an overflow to inf only sends a valid sample down
        # the slow path); tension_N = |tension_body_N| is non-finite when a component is
        s = (meas.p + meas.q + meas.r + meas.fx + meas.fy + meas.fz + meas.phi + meas.theta
             + meas.tension_N + meas.phi_t + meas.theta_t)
        if s - s == 0.0 and not meas.missing:
            self._last_ok = meas
            self._held = None
            return meas
        held = self._held
        if held is None:
            last = self._last_ok
            held = {}
            for names in self._FIELDS.values():
                for nm in names:
                    held[nm] = 0.0 if last is None else getattr(last, nm)
            held["tension_body_N"] = (np.zeros(3) if last is None else np.asarray(last.tension_body_N, float)).copy()
        kw = {}
        for topic, names in self._FIELDS.items():
            bad = False
            for nm in names:
                v = getattr(meas, nm)
                if math.isfinite(v):
                    held[nm] = v
                else:
                    bad = True
                kw[nm] = held[nm]
            if topic == "tension":
                tbv = np.asarray(meas.tension_body_N, float)
                if np.all(np.isfinite(tbv)):
                    held["tension_body_N"] = tbv.copy()
                else:
                    bad = True
                kw["tension_body_N"] = held["tension_body_N"].copy()
            if bad:
                self._invalid[topic] = self._invalid.get(topic, 0) + 1
        self._held = held
        return Measurements(t=meas.t, **kw)

    # ------------------------------------------------------------------ step
    def step(self, t: float, meas: Measurements, cmd: Optional[AutopilotCommand] = None) -> SurfaceCommand:
        if not isinstance(meas, Measurements):
            raise TypeError(f"Autopilot.step needs Measurements, got {type(meas).__name__}")
        meas = self._screen(meas)
        self.t = float(t)
        if not self._trim_initialised:
            self._init_trim(meas)
        mission = self.mission
        while self._next_item < len(mission) and self._mission_t[self._next_item] <= t + 1e-9:
            self.command(t, dataclasses.replace(mission[self._next_item]), meas, reason=f"mission[{self._next_item}]")
            self._next_item += 1
        if cmd is not None and cmd != self.cmd:
            self.command(t, cmd, meas, reason="external")

        # trim part delta_c2 and the outer-loop phase factor g
        if self.mode == "maneuver":
            self._c2 = self.blend.value3(t)
            self.g = 0.0
            if self.blend.done(t):
                self._log(t, "mode", "maneuver", "stationkeep", "maneuver complete (t_1 + t_M)")
                self.mode = "stationkeep"
                self.phase_t0 = t
        mode = self.mode
        if mode == "stationkeep":
            g_new = phase_in(t, self.phase_t0, self.cfg.phase_in_s)
            if g_new >= 1.0 and self.g < 1.0:
                self._log(t, "phase_in", f"{self.g:.3f}", "1.000", "gains phased in")
            self.g = g = g_new
            d_e, d_r = self.ska.corrections2(meas.phi_t, meas.tension_N, self.cmd.phi_t_rad, self.tension_target, g)
            tr = self._trim
            # delta_trim + g * (0, d_e, d_r)
            self._c2 = (tr[0] + g * 0.0, tr[1] + g * d_e, tr[2] + g * d_r)
        elif mode == "scas":
            self.g = 1.0

        # SCAS part delta_c1
        d1a = d1e = d1r = 0.0
        if mode != "off":
            en = self.enabled
            c = self.cmd
            if en["roll"]:
                d1a = self.roll.step(c.phi_cmd_rad, meas.phi)
            if en["pitch"]:
                d1e = self.pitch.step(meas.q, meas.fz, c.nz_cmd_mps2, self.g, int(self._sat[1]))
            if en["yaw"]:
                d1r = self.yaw.step(meas.r, meas.fy, c.ny_cmd_mps2, self.g, int(self._sat[2]))
        self._c1 = (float(d1a), float(d1e), float(d1r))
        c2 = self._c2
        ta, te, tr_ = d1a + c2[0], d1e + c2[1], d1r + c2[2]
        hi, lo = self._lim, self._nlim
        # np.clip(total, -limits, limits) and the saturation signs, element by element
        ca = hi[0] if ta > hi[0] else (lo[0] if ta < lo[0] else ta)
        ce = hi[1] if te > hi[1] else (lo[1] if te < lo[1] else te)
        cr = hi[2] if tr_ > hi[2] else (lo[2] if tr_ < lo[2] else tr_)
        self._sat = (1 if ta > hi[0] else (-1 if ta < lo[0] else 0),
                     1 if te > hi[1] else (-1 if te < lo[1] else 0),
                     1 if tr_ > hi[2] else (-1 if tr_ < lo[2] else 0))
        self.last = SurfaceCommand(float(ca), float(ce), float(cr))
        return self.last

    # ------------------------------------------------------------------ status
    def status(self) -> AutopilotStatus:
        v: dict = {}
        for i, ax in enumerate(AXES):
            v[f"scas_{ax}"] = "on" if self.enabled[ax] else "off"
            v[f"delta_c1_{ax}_rad"] = float(self._c1[i])
            v[f"delta_c2_{ax}_rad"] = float(self._c2[i])
            v[f"delta_trim_{ax}_rad"] = float(self._trim[i])
            v[f"saturated_{ax}"] = float(self._sat[i])
        v["roll_error_rad"] = float(self.roll.e)
        for ax in ("pitch", "yaw"):
            c = getattr(self, ax)
            v[f"{ax}_accel_error_mps2"] = float(c.acc_err)
            v[f"{ax}_integrator"] = float(c.u)
            v[f"{ax}_integrator_frozen"] = float(c.integ.frozen)
            v[f"{ax}_washout"] = "on" if c.washout else "off"
        v["phase_in_factor"] = float(self.g)
        if self.blend is not None:
            v["ma_t1_s"] = self.blend.t_1
            v["ma_tM_s"] = self.blend.t_M
            v["ma_progress"] = self.blend.progress(self.t)
            for i, ax in enumerate(AXES):
                v[f"ma_delta1_{ax}_rad"] = float(self.blend.d1[i])
                v[f"ma_delta2_{ax}_rad"] = float(self.blend.d2[i])
        if self.cmd.phi_t_rad is not None:
            v["target_phi_t_rad"] = float(self.cmd.phi_t_rad)
            v["target_theta_t_rad"] = float(self.cmd.theta_t_rad)
        v["ska_e_phi_t_rad"] = float(self.ska.e_phi)
        v["ska_e_tension_N"] = float(self.ska.e_T)
        v["ska_e_tension_used_N"] = float(self.ska.e_T_used)
        v["phi_cmd_rad"] = float(self.cmd.phi_cmd_rad)
        v["nz_cmd_mps2"] = float(self.cmd.nz_cmd_mps2)
        v["ny_cmd_mps2"] = float(self.cmd.ny_cmd_mps2)
        v["ska_integral_rad"] = float(self.ska.i_phi)
        v["ska_tension_integral_rad"] = float(self.ska.i_T)
        v["ska_rate_phi_t_radps"] = float(self.ska.d_phi)
        v["ska_tension_target_N"] = float("nan") if self.tension_target is None else float(self.tension_target)
        v["n_transitions"] = float(len(self.transitions))
        for k, x in self._notes.items():
            v[k] = str(x)
        for topic, nheld in self._invalid.items():      # only after a sensor fault
            v[f"held_samples_{topic}"] = float(nheld)
        return AutopilotStatus(t=self.t, mode=self.mode, values=v, transitions=list(self.transitions))
