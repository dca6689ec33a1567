"""Composition of the cores, in the order of the node network (no rclpy, no I/O).

One control period k, t_k = k / control_rate:
  1. plant truth at t_k              (plant node publishes /clock and the truth topics)
  2. sensors sample the truth        (sensors node)
  3. the autopilot computes the command from the measurements and operator commands only
                                      (autopilot node)
  4. the plant integrates t_k -> t_k+1 holding that command (plant node, after the handshake)
The headless runner and the plant/sensors/autopilot nodes call exactly these methods, so a
headless run is the reference for a lockstep SIL run.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from .core.plant import Plant
from .core.trim import trim_by_angles, trim_for_cable_angles, trim_free_flight


def build_plant(cfg) -> tuple[Plant, object]:
    """The plant at its initial condition: the configured equilibrium, then perturbations."""
    plant = Plant(cfg)
    tr = cfg.trim
    if tr.by == "free_flight":
        res = trim_free_flight(plant)
    elif tr.by == "passive":
        res = _passive(plant)
    elif tr.by == "angles":
        res = trim_by_angles(plant, math.radians(tr.alpha_deg), math.radians(tr.beta_deg), math.radians(tr.roll_deg))
    else:
        res = trim_for_cable_angles(plant, math.radians(tr.phi_t_deg), math.radians(tr.theta_t_deg),
                                    math.radians(tr.roll_deg))
    return plant, res


def _passive(plant):
    """Equilibrium of a model without controls (Sec. V), as a TrimResult."""
    from .core.cableangles import to_tug_axes
    from .core.trim import TrimResult
    from .stability import passive_equilibrium

    eq = passive_equilibrium(plant)
    out = plant.outputs()
    P = out.tug.p_pos_ned
    rel = out.veh_pos_ned - P
    return TrimResult(alpha=eq.alpha, beta=0.0, roll=0.0, deflections=np.zeros(3), commands=np.zeros(3),
                      euler=out.veh_euler, quat=out.veh_quat, positions=out.node_pos_ned, velocities=out.node_vel_ned,
                      tensions=out.tensions, tension_vehicle_N=float(out.tensions[0]),
                      tension_tug_N=float(out.tensions[-1]),
                      vehicle_rel_P_tug_axes=to_tug_axes(rel, out.tug.quat),
                      phi_t=out.cable_phi_t, theta_t=out.cable_theta_t, iterations=1, residual=eq.residual)


@dataclass
class TickRecord:
    k: int
    t: float
    out: object
    meas: object
    cmd: np.ndarray
    status: dict | None


#: /tow/autopilot/status rate of the contract (headless.py records it at this rate)
STATUS_RATE_HZ = 10.0
#: /tow/faults: at this rate, and at every tick where a fault starts or ends
FAULTS_RATE_HZ = 1.0


class ClosedLoop:
    """Plant + sensors + autopilot (or fixed/trim controls), stepped one control period at a time.

    ``control(meas)`` builds the autopilot status only on the ticks where the 10 Hz status topic
    is due (``k % status_every == 0``, the division headless.py uses); set ``status_every = 1``
    or pass ``with_status=True`` to get it on every tick (``tick()`` always does)."""

    def __init__(self, cfg, seed: int | None = None):
        self.cfg = cfg
        self.seed = cfg.seed if seed is None else int(seed)
        self.plant, self.trim = build_plant(cfg)
        if cfg.disturbance.turbulence is not None:
            # the frozen Dryden field (seeded by the run's seed) after the flow parameters: the
            # kernel adds it to the local air velocity of every segment and of the vehicle
            from .core.turbulence import flow_tail
            self.plant.flowp = np.concatenate([self.plant.flowp, flow_tail(cfg, self.seed)])
        self.rate = cfg.sim.control_rate_hz
        self.nsub = int(round(1.0 / (cfg.sim.plant_dt_s * self.rate)))
        self.k = 0
        self.n_ticks = int(round(cfg.sim.duration_s * self.rate))
        self.sensors = None
        self.autopilot = None
        self.warnings: list[str] = []     # e.g. a trim table made for another cable (summary.json)
        if cfg.sensors is not None:
            from .core.sensors import Sensors
            self.sensors = Sensors(cfg.sensors, self.rate, self.seed, faults=cfg.faults)
        mode = cfg.controls.mode
        if mode == "autopilot":
            if cfg.autopilot is None:
                raise ValueError("controls.mode=autopilot needs an autopilot section")
            if self.sensors is None:
                raise ValueError("controls.mode=autopilot needs a sensors section")
            from tow_autopilot.core.autopilot import Autopilot
            self.autopilot = Autopilot(cfg.autopilot, trim_table=load_trim_table(cfg),
                                       initial_trim_rad=self.trim.commands.copy())
            self.warnings += trim_table_mismatch(cfg)
            self.fixed_cmd = None
        elif mode == "trim":
            self.fixed_cmd = self.trim.commands.copy()
        else:
            self.fixed_cmd = np.asarray(cfg.controls.fixed_rad, float)
        self._perturbed = False
        self.status_every = max(1, int(round(self.rate / STATUS_RATE_HZ)))
        # fault schedule (tow_sim.core.faults): the actuator and reel faults act here on the
        # plant core, the sensor faults in the Sensors core; ``faults`` is the schedule of the
        # whole list (/tow/faults, summary.json)
        self.faults = None
        self.plant_faults = None
        if cfg.faults:
            from .core.faults import FaultSchedule, PlantFaults
            self.faults = FaultSchedule(cfg.faults, self.rate)
            self.faults.status_sets()       # built at setup, not in the tick loop
            pf = PlantFaults(cfg.faults, self.rate, self.plant)
            self.plant_faults = pf if pf else None
        #: the faulted surface command (PlantFaults.command), None without command faults
        self._fault_cmd = self.plant_faults.command if (self.plant_faults is not None
                                                         and self.plant_faults.has_cmd) else None
        self.faults_every = max(1, int(round(self.rate / FAULTS_RATE_HZ)))
        #: /tow/faults is due at tick k when faults_due[k] (every faults_every ticks and every
        #: change): one index into 2 kB per tick (a set of the due ticks spans 64 kB of hash
        #: table, a cache miss per tick); None without faults
        self.faults_due = None
        if self.faults is not None:
            due = bytearray(self.n_ticks + 1)
            due[::self.faults_every] = b"\x01" * len(range(0, self.n_ticks + 1, self.faults_every))
            for k in self.faults.change_ticks:
                if k <= self.n_ticks:
                    due[k] = 1
            self.faults_due = bytes(due)

    @property
    def t(self) -> float:
        return self.k / self.rate

    def done(self) -> bool:
        return self.k >= self.n_ticks

    def apply_schedule(self) -> None:
        """Scenario events that act on the plant at tick k (perturbation, disturbance)."""
        cfg = self.cfg
        t = self.t
        if not self._perturbed and t >= cfg.perturbation.at_s - 1e-12 and any(cfg.perturbation.body_rates_radps):
            self.plant.omega[:] += np.asarray(cfg.perturbation.body_rates_radps)
            self._perturbed = True
        d = cfg.disturbance
        self.plant.extm[0] = d.roll_moment_Nm if t >= d.start_s - 1e-12 else 0.0
        pf = self.plant_faults
        if pf is not None and self.k in pf.sched.change_ticks:     # PlantFaults.apply acts there only
            pf.apply(self.k, self.plant)

    def fault_statuses(self):
        """The /tow/faults statuses due at this tick (``FaultSchedule.statuses``), or None:
        every ``faults_every`` ticks (FAULTS_RATE_HZ) and at every tick where a fault starts or
        ends."""
        due = self.faults_due
        if due is None:
            return None
        k = self.k
        if k >= len(due) or not due[k]:
            return None
        return self.faults.statuses(k)

    def observe(self):
        self.apply_schedule()
        return self.plant.outputs()

    def sense(self, out):
        return self.sensors.sample(out) if self.sensors is not None else None

    def control(self, meas, operator_cmd=None, with_status: bool | None = None):
        """(surface command, autopilot status dict or None).  The status is built when
        ``with_status`` is True, or, with None, on the ticks where it is due (status_every)."""
        ap = self.autopilot
        if ap is None:
            return self.fixed_cmd.copy(), None
        k = self.k
        sc = ap.step(k / self.rate, meas, operator_cmd)
        cmd = np.array([sc.aileron, sc.elevator, sc.rudder], float)
        if with_status is None:
            with_status = k % self.status_every == 0
        return cmd, (ap.status().as_flat_dict() if with_status else None)

    def advance(self, cmd) -> None:
        if self.faults is not None:
            self.faults.last_tick = self.k          # the summary's times (FaultSchedule.note)
            fc = self._fault_cmd
            if fc is not None:
                cmd = fc(self.k, cmd)
        self.plant.step(self.nsub, cmd)
        self.k += 1
        if abs(self.plant.t - self.t) > 1e-9:
            raise RuntimeError(f"plant time {self.plant.t} out of step with tick time {self.t}")

    def tick(self) -> TickRecord:
        out = self.observe()
        meas = self.sense(out)
        cmd, status = self.control(meas, with_status=True)
        rec = TickRecord(self.k, self.t, out, meas, cmd, status)
        self.advance(cmd)
        return rec


def trim_table_mismatch(cfg) -> list[str]:
    """Warnings when the autopilot's trim table was made for another cable than the run's: its
    T* and deflections hold only for the segment length and drag lumping it was computed with
    (docs/autopilot.md, 'Station-keeping and the segment count').  Tables without the lumping in
    their meta predate cable.drag_lumping and were made with midpoint."""
    import json
    ap = cfg.autopilot
    path = getattr(ap, "trim_table", None) if ap is not None else None
    if not path:
        return []
    with open(path) as fh:
        meta = json.load(fh).get("meta", {})
    out = []
    if meta.get("cable_length_m") and meta.get("n_segments"):
        seg = meta["cable_length_m"] / meta["n_segments"]
        if abs(seg - cfg.cable.segment_length_m) > 1e-6 * seg:
            out.append(f"trim table {os.path.basename(path)} was made for {seg:g} m segments, the run's cable has "
                       f"{cfg.cable.segment_length_m:g} m: make one with tow-sil trim-table ... --set cable.n_segments=...")
    lump = meta.get("drag_lumping", "midpoint")
    if lump != cfg.cable.drag_lumping:
        out.append(f"trim table {os.path.basename(path)} was made with cable.drag_lumping={lump}, the run uses "
                   f"{cfg.cable.drag_lumping}")
    return out


def load_trim_table(cfg):
    ap = cfg.autopilot
    path = getattr(ap, "trim_table", None) if ap is not None else None
    if not path:
        return None
    from tow_autopilot.core.trimtable import TrimTable
    return TrimTable.load(path)
