"""The plant: tug + reel + cable + towed vehicle + actuators, stepped with fixed RK4/Euler.

``Plant`` owns the state vector of :mod:`tow_sim.core.dynamics` and the bookkeeping of the
variable number of masses during deployment and retrieval:

* deployment: when the top segment (next to P) grows beyond ``split_fraction`` x the nominal
  segment length l, a new mass is inserted on it at distance l from the mass below; its
  velocity is interpolated linearly between that mass and P; masses are re-lumped (the mass
  in the air stays mu L(t)); then positions/velocities are projected onto the constraints.
* retrieval: when the top segment becomes shorter than ``merge_fraction`` x l (and n > 1),
  the mass next to P is removed; the segment below it becomes the top segment with the sum
  of the two lengths (L(t) stays continuous); the removed mass's cable is re-lumped to its
  neighbour and to P, then the state is projected.
The change of the carried masses' momentum at an event is reported (``events``): for a split
or a merge it is about mu l |v_P| / 2, the cable that passes between the chain and the tug's
share of the top segment (mu r_top / 2, carried at v_P); with that share counted, a split
conserves the momentum exactly before the projection (tests/test_plant_events_options.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import dynamics as dyn
from .atmosphere import G0, isa
from .reel import ReelProfile
from .tug import Tug
from .types import PlantOutputs, TugState


def vehicle_params(v) -> np.ndarray:
    p = np.zeros(dyn.NVEH)
    p[dyn.V_M] = v.mass_kg
    p[dyn.V_IX], p[dyn.V_IY], p[dyn.V_IZ] = v.inertia_kg_m2
    p[dyn.V_S] = v.ref_area_m2
    p[dyn.V_C] = v.ref_length_m
    p[dyn.V_CLA] = v.CL_alpha
    p[dyn.V_CMA] = v.Cm_alpha
    p[dyn.V_CMQ] = v.Cm_q
    p[dyn.V_CLDE] = v.CL_de
    p[dyn.V_CMDE] = v.Cm_de
    p[dyn.V_CLP] = v.Cl_p
    p[dyn.V_CLDA] = v.Cl_da
    p[dyn.V_CYB] = v.CY_beta
    p[dyn.V_CNB] = v.Cn_beta
    p[dyn.V_CNR] = v.Cn_r
    p[dyn.V_CYDR] = v.CY_dr
    p[dyn.V_CNDR] = v.Cn_dr
    p[dyn.V_CLB] = v.Cl_beta
    p[dyn.V_CD0] = v.CD0
    p[dyn.V_K] = v.induced_drag_k
    p[dyn.V_CNMAX] = v.CN_max
    p[dyn.V_NL] = 1.0 if v.aero_model == "nonlinear" else 0.0
    p[dyn.V_RHOX:dyn.V_RHOZ + 1] = v.attach_point_body_m
    p[dyn.V_THRUST] = v.thrust_N
    p[dyn.V_SPAN] = v.wing_span_m or 0.0
    p[dyn.V_NSTRIP] = v.wake_strip_points
    return p


def cable_params(c) -> np.ndarray:
    p = np.zeros(dyn.NCAB)
    p[dyn.C_D] = c.diameter_m
    p[dyn.C_MU] = c.mass_per_length_kg_per_m
    p[dyn.C_MODEL] = 0.0 if c.drag_model == "paper_mach" else 1.0
    p[dyn.C_CC] = c.crossflow_cd or 0.0
    p[dyn.C_PICF] = c.tangential_picf or 0.0
    p[dyn.C_AERO] = 1.0 if c.aerodynamics else 0.0
    p[dyn.C_ATTACHED] = 1.0 if c.attached else 0.0
    p[dyn.C_TENSION] = 1.0 if c.tension_model == "unilateral" else 0.0
    p[dyn.C_LUMP] = {"midpoint": dyn.LUMP_MIDPOINT, "paper": dyn.LUMP_PAPER, "node": dyn.LUMP_NODE}[c.drag_lumping]
    return p


def flow_params(f, tug_cfg, rho: float, g: float) -> np.ndarray:
    p = np.zeros(dyn.NFLOW)
    p[dyn.F_WX:dyn.F_WZ + 1] = f.wind_ned_mps
    if f.model == "wake":
        bprime = f.wake_span_factor * tug_cfg.wingspan_m
        p[dyn.F_MODEL] = 1.0
        p[dyn.F_GAMMA] = tug_cfg.mass_kg * g / (rho * tug_cfg.speed_mps * bprime)
        p[dyn.F_RC] = f.wake_core_radius_m
        p[dyn.F_HALF] = 0.5 * bprime
    return p


def actuator_params(a) -> np.ndarray:
    return np.array([2.0 * math.pi * a.natural_frequency_hz, a.damping_ratio, a.gain, a.scale_error,
                     a.max_deflection_rad, a.max_rate_rad_s, a.limits_rad[0]])


def quat_to_euler(q) -> np.ndarray:
    q0, q1, q2, q3 = q
    phi = math.atan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    th = math.asin(max(-1.0, min(1.0, 2.0 * (q0 * q2 - q3 * q1))))
    psi = math.atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))
    return np.array([phi, th, psi])


def euler_to_quat(phi, th, psi) -> np.ndarray:
    c1, s1 = math.cos(0.5 * psi), math.sin(0.5 * psi)
    c2, s2 = math.cos(0.5 * th), math.sin(0.5 * th)
    c3, s3 = math.cos(0.5 * phi), math.sin(0.5 * phi)
    return np.array([c1 * c2 * c3 + s1 * s2 * s3, c1 * c2 * s3 - s1 * s2 * c3,
                     c1 * s2 * c3 + s1 * c2 * s3, s1 * c2 * c3 - c1 * s2 * s3])


def quat_to_matrix(q) -> np.ndarray:
    R = np.empty((3, 3))
    dyn.quat_to_R(float(q[0]), float(q[1]), float(q[2]), float(q[3]), R)
    return R


_O = dyn.O_AUX
#: PlantOutputs array fields of fixed place in the flat buffer: name -> (start, length)
_FLAT_FIXED = {
    "veh_acc_ned": (_O + dyn.X_ACC0, 3), "veh_quat": (dyn.O_Q, 4), "veh_euler": (dyn.O_EUL, 3),
    "veh_omega_body": (dyn.O_OM, 3), "veh_omega_dot_body": (_O + dyn.X_WDOT, 3),
    "specific_force_body": (dyn.O_SF, 3), "air_vel_ned": (_O + dyn.X_AIR, 3),
    "aero_force_body": (_O + dyn.X_FAERO, 3), "aero_moment_body": (_O + dyn.X_MAERO, 3),
    "attach_pos_ned": (_O + dyn.X_ATT, 3), "force_on_tug_ned": (_O + dyn.X_FTUG, 3),
    "force_on_vehicle_ned": (_O + dyn.X_FVEH, 3), "surfaces": (_O + dyn.X_DEFL, 3),
    "surfaces_cmd": (dyn.O_CMD, 3),
}


class FlatPlantOutputs(PlantOutputs):
    """:class:`PlantOutputs` over the flat buffer of ``dynamics.outputs``.

    The scalar fields are set at construction; each array field (and ``tug``, ``extra``) is a
    view of ``flat`` made on its first access and then kept, so a consumer pays only for the
    fields it reads.  Same fields, same values as a PlantOutputs built eagerly (tests)."""

    def __init__(self, t: float, n: int, ob: np.ndarray, mu: float, L0: float):
        a = ob[dyn.O_AUX:dyn.O_AUX + 3].tolist()
        L, Ld, phi_t, theta_t = ob[dyn.O_L], ob[dyn.O_LD], ob[dyn.O_PHIT], ob[dyn.O_THT]
        L = float(L)
        d = self.__dict__
        d["t"] = t
        d["alpha"], d["beta"], d["airspeed"] = a[dyn.X_ALPHA], a[dyn.X_BETA], a[dyn.X_VA]
        d["reel_length"], d["reel_rate"] = L, float(Ld)
        d["cable_phi_t"], d["cable_theta_t"] = float(phi_t), float(theta_t)
        d["n_masses"] = n
        d["mass_in_air_kg"], d["mass_reeled_kg"] = mu * L, mu * (L0 - L)
        d["flat"] = ob

    def __getattr__(self, name):
        ob = self.__dict__.get("flat")
        if ob is None:
            raise AttributeError(name)
        fx = _FLAT_FIXED.get(name)
        n = self.__dict__["n_masses"]
        if fx is not None:
            v = ob[fx[0]:fx[0] + fx[1]]
        elif name == "tug":
            v = TugState(t=float(self.__dict__["t"]), pos_ned=ob[0:3], vel_ned=ob[3:6],
                         acc_ned=ob[6:9], quat=ob[27:31], euler=ob[9:12], omega_body=ob[12:15],
                         p_pos_ned=ob[18:21], p_vel_ned=ob[21:24], p_acc_ned=ob[24:27])
        elif name == "veh_pos_ned":
            v = ob[dyn.O_FIXED:dyn.O_FIXED + 3]
        elif name == "veh_vel_ned":
            v = ob[dyn.O_FIXED + 3 * n:dyn.O_FIXED + 3 * n + 3]
        elif name == "node_pos_ned":
            v = ob[dyn.O_FIXED:dyn.O_FIXED + 3 * n].reshape(n, 3)
        elif name == "node_vel_ned":
            v = ob[dyn.O_FIXED + 3 * n:dyn.O_FIXED + 6 * n].reshape(n, 3)
        elif name == "tensions":
            v = ob[dyn.O_FIXED + 6 * n:dyn.O_FIXED + 7 * n]
        elif name == "extra":
            v = {"segment_lengths": ob[dyn.O_FIXED + 7 * n:dyn.O_FIXED + 8 * n]}
        else:
            raise AttributeError(name)
        self.__dict__[name] = v
        return v


@dataclass
class PlantEvent:
    t: float
    kind: str            # "split" | "merge" | "break"
    n_after: int
    momentum_change_Ns: float


class Plant:
    """Fixed-step plant.  ``step(cmd, nsteps)`` advances nsteps plant steps with the command held."""

    def __init__(self, cfg, g: float = G0):
        self.cfg = cfg
        # ASSUMPTION (docs/physics.md "Air"): one ISA air for every mass, at the tug's altitude
        rho, _p, _T, a = isa(cfg.air_altitude_m, cfg.atmosphere.temperature_offset_K)
        self.rho, self.sound_speed, self.g = rho, a, g
        self.envp = np.array([rho, a, g])
        self.tug = Tug(cfg.tug, g)
        self.reel = ReelProfile.from_config(cfg.reel, cfg.cable.length_m)
        self.vehp = vehicle_params(cfg.vehicle)
        self.cablep = cable_params(cfg.cable)
        self.flowp = flow_params(cfg.flow, cfg.tug, rho, g)
        self.actp = actuator_params(cfg.actuator)
        self.extm = np.zeros(3)
        self.h = cfg.sim.plant_dt_s
        self.method = 0 if cfg.sim.integrator == "rk4" else 1
        self.project_on = bool(cfg.sim.project_constraints) and bool(cfg.cable.attached)
        self.attached = bool(cfg.cable.attached)
        self.l_nom = cfg.cable.segment_length_m
        self.mu = cfg.cable.mass_per_length_kg_per_m if cfg.cable.attached else 0.0
        if not cfg.cable.attached:
            self.cablep[dyn.C_MU] = 0.0      # free flight: no cable mass ...
            self.cablep[dyn.C_AERO] = 0.0    # ... and no cable drag
        self.L0 = cfg.cable.length_m
        self.n = cfg.cable.n_segments
        # initial inner segments: length/n each (the top one is whatever the reel length leaves)
        self.seglen = np.full(self.n, cfg.cable.length_m / cfg.cable.n_segments)
        self.t = 0.0
        self.step_index = 0
        self.y = np.zeros(6 * self.n + 13)
        self.y[6 * self.n] = 1.0
        self.cmd = np.zeros(3)
        self.events: list[PlantEvent] = []
        self.max_projection_residual = 0.0
        self.unilateral = cfg.cable.tension_model == "unilateral" and bool(cfg.cable.attached)
        if not self.unilateral:
            self.cablep[dyn.C_TENSION] = 0.0
        # unilateral cable (dynamics.integrate): [0] deriv LCPs not converged, [1] most LCP passes
        # in one evaluation, [2] projection LCPs not converged, [3] most segments without tension
        # at a step start, [4] steps ending with a snap, [5] largest snap impulse (N s)
        self.lcp_stats = np.zeros(6)
        self._wk_cols = dyn.WK_COLS_UNILATERAL if self.unilateral else dyn.WK_COLS
        #: the cable parted at P (break_cable): mass n-1 is the free end, n-1 constrained segments
        self.broken = False

    # ------------------------------------------------------------------ state access
    @property
    def X(self) -> np.ndarray:
        return self.y[:3 * self.n].reshape(self.n, 3)

    @property
    def V(self) -> np.ndarray:
        return self.y[3 * self.n:6 * self.n].reshape(self.n, 3)

    @property
    def quat(self) -> np.ndarray:
        return self.y[6 * self.n:6 * self.n + 4]

    @property
    def omega(self) -> np.ndarray:
        return self.y[6 * self.n + 4:6 * self.n + 7]

    @property
    def act(self) -> np.ndarray:
        return self.y[6 * self.n + 7:6 * self.n + 13]

    def set_state(self, X, V, quat, omega, act=None, seglen=None, t: float = 0.0):
        X = np.asarray(X, float)
        n = X.shape[0]
        if seglen is None and n != self.n:
            raise ValueError("set_state with a different number of masses needs seglen")
        self.n = n
        self.seglen = self.seglen.copy() if seglen is None else np.array(seglen, float)
        y = np.zeros(6 * n + 13)
        y[:3 * n] = X.ravel()
        y[3 * n:6 * n] = np.asarray(V, float).ravel()
        q = np.asarray(quat, float)
        y[6 * n:6 * n + 4] = q / np.linalg.norm(q)
        y[6 * n + 4:6 * n + 7] = omega
        if act is not None:
            y[6 * n + 7:6 * n + 13] = act
        self.y = y
        self.t = float(t)
        self._check_finite("set_state")

    def r_top(self, t: float | None = None) -> float:
        if self.broken:
            return 0.0           # no segment above the free end
        L = self.reel(self.t if t is None else t)[0]
        return L - float(self.seglen[: self.n - 1].sum())

    def node_masses(self, t: float | None = None) -> np.ndarray:
        rs = self.seglen.copy()
        rs[self.n - 1] = self.r_top(t)
        m = 0.5 * self.mu * rs
        m[1:] += 0.5 * self.mu * rs[:-1]
        m[0] += self.cfg.vehicle.mass_kg
        return m

    # ------------------------------------------------------------------ dynamics
    _NO_AUX = np.zeros(0)

    def evaluate(self, t: float, y: np.ndarray, cmd=None, aux: np.ndarray | None = None):
        """One kernel evaluation: (dy/dt, segment tensions) at (t, y); fills ``aux`` if given."""
        n = (y.shape[0] - 13) // 6
        dy = np.zeros_like(y)
        T = np.zeros(n)
        c = self.cmd if cmd is None else np.asarray(cmd, float)
        dyn.deriv(float(t), y, n, self.seglen, self.tug.pieces, self.tug.scal, self.tug.glx, self.tug.glw,
                  self.reel.params, self.flowp, self.vehp, self.cablep, self.envp, self.actp, self.extm, c,
                  dy, self._NO_AUX if aux is None else aux, T, np.zeros((n, self._wk_cols)))
        return dy, T

    def derivative(self, t: float, y: np.ndarray, cmd=None, aux: np.ndarray | None = None) -> np.ndarray:
        return self.evaluate(t, y, cmd, aux)[0]

    def tensions(self, t=None, y=None) -> np.ndarray:
        return self.evaluate(self.t if t is None else t, self.y if y is None else y)[1]

    def set_command(self, cmd) -> None:
        if cmd.__class__ is np.ndarray and cmd.dtype == np.float64 and cmd.shape == (3,):
            a, b, d = cmd.tolist()
            if math.isfinite(a) and math.isfinite(b) and math.isfinite(d):
                self.cmd = cmd.copy()
                return
        elif cmd.__class__ is tuple and len(cmd) == 3:     # 3 floats (faults.PlantFaults.command)
            a, b, d = cmd
            if a.__class__ is float and b.__class__ is float and d.__class__ is float \
                    and math.isfinite(a) and math.isfinite(b) and math.isfinite(d):
                self.cmd = np.array(cmd)
                return
        c = np.asarray(cmd, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ValueError(f"surface command must be 3 finite numbers, got {cmd!r}")
        self.cmd = c.copy()

    def step(self, nsteps: int = 1, cmd=None) -> None:
        """Advance ``nsteps`` fixed plant steps holding the surface command."""
        if cmd is not None:
            self.set_command(cmd)
        remaining = int(nsteps)
        while remaining > 0:
            r_lo = self.cfg.cable.merge_fraction * self.l_nom if self.n > 1 else -1e300
            r_hi = self.cfg.cable.split_fraction * self.l_nom
            if not self.attached or self.broken:
                r_lo, r_hi = -1e300, 1e300
            # the step index is kept as an integer so that t_k = k h exactly
            t0 = self.step_index * self.h
            taken, resid = dyn.integrate(t0, self.y, self.n, self.seglen, remaining, self.h, self.method,
                                         self.project_on, r_lo, r_hi, self.tug.pieces, self.tug.scal,
                                         self.tug.glx, self.tug.glw, self.reel.params, self.flowp, self.vehp,
                                         self.cablep, self.envp, self.actp, self.extm, self.cmd, self.lcp_stats)
            self.step_index += taken
            self.t = self.step_index * self.h
            remaining -= taken
            self.max_projection_residual = max(self.max_projection_residual, resid)
            self._check_finite("integration")
            self._handle_events()

    def _check_finite(self, where: str) -> None:
        if not dyn.all_finite(self.y):
            raise FloatingPointError(f"plant state became non-finite during {where} at t={self.t:.6f} s")

    def _project(self) -> float:
        if not self.project_on:
            return 0.0
        if self.unilateral:
            # held: the segments in tension at this state (deriv's complementarity solution)
            held = (self.tensions() > 0.0).astype(float)
            return dyn.project_unilateral(self.t, self.y, self.n, self.seglen, self.tug.pieces, self.tug.scal,
                                          self.tug.glx, self.tug.glw, self.reel.params, self.vehp, self.cablep, 6,
                                          held, self.lcp_stats)
        return dyn.project(self.t, self.y, self.n, self.seglen, self.tug.pieces, self.tug.scal, self.tug.glx,
                           self.tug.glw, self.reel.params, self.vehp, self.cablep, 6)

    def _momentum(self) -> np.ndarray:
        return (self.node_masses()[:, None] * self.V).sum(axis=0)

    def _handle_events(self) -> None:
        if not self.attached or self.broken:
            return
        for _ in range(10000):
            rt = dyn.top_segment(self.reel.params, self.seglen, self.n, self.t)[0]
            if rt > self.cfg.cable.split_fraction * self.l_nom:
                self._split()
            elif self.n > 1 and rt < self.cfg.cable.merge_fraction * self.l_nom:
                self._merge()
            else:
                return

    def _split(self) -> None:
        p0 = self._momentum()
        n = self.n
        ts = self.tug.raw(self.t)
        P, vP = ts[18:21], ts[21:24]
        X, V = self.X.copy(), self.V.copy()
        xb = X[n - 1] if n > 1 else self.attach_point()
        vb = V[n - 1]
        rt = np.linalg.norm(P - xb)
        f = self.l_nom / rt
        if self.unilateral:
            r_top = self.r_top()
            if rt < r_top * (1.0 - dyn.SLACK_TOL):
                # slack top segment (a straight chord shorter than its cable): the new mass goes on
                # the chord at the arc-length fraction l / r_top, both parts equally slack
                f = self.l_nom / r_top
        xn = xb + f * (P - xb)
        vn = vb + f * (vP - vb)
        X2 = np.vstack([X, xn])
        V2 = np.vstack([V, vn])
        seg = np.append(self.seglen[: n - 1], [self.l_nom, 0.0])
        self.set_state(X2, V2, self.quat.copy(), self.omega.copy(), self.act.copy(), seg, self.t)
        self._project()
        self.events.append(PlantEvent(self.t, "split", self.n, float(np.linalg.norm(self._momentum() - p0))))

    def _merge(self) -> None:
        p0 = self._momentum()
        n = self.n
        X, V = self.X[: n - 1].copy(), self.V[: n - 1].copy()
        seg = np.append(self.seglen[: n - 2], [0.0])
        self.set_state(X, V, self.quat.copy(), self.omega.copy(), self.act.copy(), seg, self.t)
        self._project()
        self.events.append(PlantEvent(self.t, "merge", self.n, float(np.linalg.norm(self._momentum() - p0))))

    def break_cable(self) -> None:
        """The cable parts at the tow point P (fault ``cable: break``, docs/faults.md).

        ASSUMPTION (the paper has no break; docs/physics.md 'Assumptions'): the chain becomes free at its top, exactly: the top segment (mass n-1 to P, length
        r_top) keeps its cable and its length, and its upper end, the half of its mass the tug
        carried (mu r_top / 2), becomes a new free end mass at P.  Its velocity is the cable's
        material velocity at P, v_P - (dL/dt) e_top (e_top from mass n-1 to P): with the reel
        stopped it is v_P; with the reel running it is the velocity at which the new segment
        keeps its length.  After the break: n+1 masses, n constrained segments of fixed length
        (seglen[0..n-1]; the reel plays no part), the free end n with no segment above it
        (``dyn.C_BROKEN``), no force on the tug.  The total cable mass stays mu L(t_break);
        the momentum change (``events``: kind 'break') is mu r_top |dL/dt| / 2 (0 with the reel
        stopped) plus the projection's."""
        if self.broken or not self.attached:
            return
        p0 = self._momentum()
        n = self.n
        ts = self.tug.raw(self.t)
        P, vP = ts[18:21].copy(), ts[21:24].copy()
        r_top = self.r_top()
        Ld = float(self.reel(self.t)[1])
        p0 = p0 + 0.5 * self.mu * r_top * vP          # the tug's share of the top segment
        X, V = self.X.copy(), self.V.copy()
        xb = X[n - 1] if n > 1 else self.attach_point()
        d = P - xb
        e = d / np.linalg.norm(d)
        v_end = vP - Ld * e
        seg = np.append(self.seglen[: n - 1], [r_top, 0.0])
        self.set_state(np.vstack([X, P]), np.vstack([V, v_end]), self.quat.copy(), self.omega.copy(),
                       self.act.copy(), seg, self.t)
        self.broken = True
        self.cablep[dyn.C_BROKEN] = 1.0
        self._project()
        self.events.append(PlantEvent(self.t, "break", self.n, float(np.linalg.norm(self._momentum() - p0))))

    def attach_point(self) -> np.ndarray:
        R = quat_to_matrix(self.quat)
        return self.X[0] + R @ np.asarray(self.cfg.vehicle.attach_point_body_m)

    # ------------------------------------------------------------------ outputs
    def outputs(self) -> PlantOutputs:
        """The plant's outputs at the current state: one kernel call (``dynamics.outputs``) fills
        a flat buffer (``PlantOutputs.flat``, layout ``dynamics.O_*``); the array fields are
        views of it, made on first access (:class:`FlatPlantOutputs`)."""
        n = self.n
        t = self.t
        tg = self.tug
        ob = np.zeros(dyn.O_FIXED + 8 * n)
        dyn.outputs(t, self.y, n, self.seglen, tg.pieces, tg.scal, tg.glx, tg.glw, self.reel.params,
                    self.flowp, self.vehp, self.cablep, self.envp, self.actp, self.extm, self.cmd, ob)
        return FlatPlantOutputs(t, n, ob, self.mu, self.L0)

    def segment_length_errors(self) -> np.ndarray:
        n = self.n
        if self.broken:             # segments 0..n-2; the free end has none above it
            pts = np.vstack([self.attach_point()[None, :], self.X[1:]])
            lens = np.linalg.norm(np.diff(pts, axis=0), axis=1)
            want = self.seglen[: n - 1]
            return (lens - want) / want
        ts = self.tug.raw(self.t)
        pts = np.vstack([self.attach_point()[None, :], self.X[1:], ts[18:21][None, :]])
        lens = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        want = np.append(self.seglen[: n - 1], self.r_top())
        return (lens - want) / want
