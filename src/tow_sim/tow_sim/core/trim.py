"""Equilibrium (trim) of the towed system behind a tug in steady straight flight (Sec. II end).

Uniform flow, given (alpha_e, beta_e) and the vehicle roll: the vehicle attitude follows from
the relative wind; the trim deflections from M_A = 0 (with the tension moment when the cable
is attached away from the c.g.); the vehicle force A_1 then gives T_1 and the direction of the
first segment; the forces and tensions are marched up the cable to P, each segment's own
aerodynamic force (which depends on its direction) by a fixed-point iteration.  The result is
the exact discrete equilibrium of the lumped model of :mod:`tow_sim.core.dynamics` (same mass
and drag lumping), so a dynamic run started from it stays put.

Nonuniform flow (tug wake): the air velocity at each mass depends on where the masses are,
so the march is repeated with the positions of the previous pass until they converge.

Inverse problem: :func:`trim_for_cable_angles` solves for (alpha, beta) such that the cable at
the vehicle has the commanded azimuth/elevation (Phi_T, Theta_T) -- the trim point the
maneuver autopilot's tables hold.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import dynamics as dyn
from .plant import Plant, euler_to_quat, quat_to_matrix
from .cableangles import cable_angles_ned, to_tug_axes


class TrimError(RuntimeError):
    pass


@dataclass
class TrimResult:
    alpha: float
    beta: float
    roll: float
    deflections: np.ndarray          # actual (aileron, elevator, rudder) rad
    commands: np.ndarray             # commanded deflections giving them through the actuator
    euler: np.ndarray                # vehicle (phi, theta, psi)
    quat: np.ndarray
    positions: np.ndarray            # (n, 3) NED mass positions (0 = vehicle c.g.)
    velocities: np.ndarray           # (n, 3)
    tensions: np.ndarray             # (n,)
    tension_vehicle_N: float
    tension_tug_N: float
    vehicle_rel_P_tug_axes: np.ndarray
    phi_t: float
    theta_t: float
    iterations: int
    residual: float
    extra: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return {
            "alpha_deg": math.degrees(self.alpha), "beta_deg": math.degrees(self.beta),
            "roll_deg": math.degrees(self.roll),
            "deflections_rad": {"aileron": float(self.deflections[0]), "elevator": float(self.deflections[1]),
                                "rudder": float(self.deflections[2])},
            "commands_rad": {"aileron": float(self.commands[0]), "elevator": float(self.commands[1]),
                             "rudder": float(self.commands[2])},
            "alpha_rad": self.alpha, "beta_rad": self.beta,
            "tension_vehicle_N": self.tension_vehicle_N, "tension_tug_N": self.tension_tug_N,
            "vehicle_position_rel_P_tug_axes_m": [float(v) for v in self.vehicle_rel_P_tug_axes],
            "phi_t_deg": math.degrees(self.phi_t), "theta_t_deg": math.degrees(self.theta_t),
            "phi_t_rad": self.phi_t, "theta_t_rad": self.theta_t,
            "euler_deg": [math.degrees(v) for v in self.euler],
            "n_masses": int(self.positions.shape[0]), "iterations": self.iterations,
            "force_residual_N": self.residual,
        }


def attitude_from_wind(v_rel_ned: np.ndarray, alpha: float, beta: float, roll: float) -> np.ndarray:
    """Euler angles (phi, theta, psi) of a body seeing v_rel with angles (alpha, beta) at roll phi."""
    V = float(np.linalg.norm(v_rel_ned))
    vb = V * np.array([math.cos(alpha) * math.cos(beta), math.sin(beta), math.sin(alpha) * math.cos(beta)])
    c, s = math.cos(roll), math.sin(roll)
    u = np.array([vb[0], c * vb[1] - s * vb[2], s * vb[1] + c * vb[2]])  # Rx(phi) vb
    rho = math.hypot(u[0], u[2])
    kappa = math.atan2(u[2], u[0])
    ratio = max(-1.0, min(1.0, v_rel_ned[2] / rho))
    theta = kappa - math.asin(ratio)
    hx = u[0] * math.cos(theta) + u[2] * math.sin(theta)
    psi = math.atan2(v_rel_ned[1], v_rel_ned[0]) - math.atan2(u[1], hx)
    return np.array([roll, theta, (psi + math.pi) % (2 * math.pi) - math.pi])


def _balance(const: np.ndarray, aero_of_e, Tv0: np.ndarray) -> np.ndarray:
    """Solve Tv + const + aero_of_e(Tv/|Tv|) = 0 for the tension vector Tv (Newton, 3x3)."""
    Tv = Tv0.copy()

    def G(v):
        return v + const + aero_of_e(v / np.linalg.norm(v))

    for _ in range(60):
        g = G(Tv)
        scale = max(1.0, float(np.linalg.norm(Tv)))
        if np.max(np.abs(g)) < 1e-13 * scale:
            return Tv
        J = np.zeros((3, 3))
        h = 1e-7 * scale
        for k in range(3):
            v2 = Tv.copy()
            v2[k] += h
            J[:, k] = (G(v2) - g) / h
        step = np.linalg.solve(J, g)
        gmax = float(np.max(np.abs(g)))
        if gmax > 1e-9 * scale:
            # backtracking when the full Newton step does not reduce the residual (a segment whose
            # whole drag acts on its own lower end, cable.drag_lumping = paper, on long segments)
            lam = 1.0
            while lam > 1e-6 and float(np.max(np.abs(G(Tv - lam * step)))) >= gmax:
                lam *= 0.5
            step = lam * step
        Tv = Tv - step
    g = G(Tv)
    if np.max(np.abs(g)) > 1e-9 * max(1.0, float(np.linalg.norm(Tv))):
        raise TrimError(f"segment force balance did not converge (residual {np.max(np.abs(g)):.3g} N)")
    return Tv


class TrimSolver:
    def __init__(self, plant: Plant, t: float = 0.0):
        self.p = plant
        self.t = t
        ts = plant.tug.raw(t)
        if np.linalg.norm(ts[6:9]) > 1e-9 or np.linalg.norm(ts[12:15]) > 1e-12:
            raise TrimError("equilibrium needs the tug in steady straight flight at the trim time")
        if plant.attached and not plant.broken:
            _L, Ld, Ldd = plant.reel(t)
            if abs(Ld) > 1e-12 or abs(Ldd) > 1e-12:
                raise TrimError(f"equilibrium needs the reel holding the cable length at the trim time "
                                f"(t = {t:g} s: rate {Ld:.4g} m/s, acceleration {Ldd:.4g} m/s^2)")
        self.tug = ts
        self.P = ts[18:21].copy()
        self.vP = ts[21:24].copy()
        self.psi_tug = ts[11]
        self.q_tug = ts[27:31].copy()      # tug attitude: the cable angles' axes
        n = plant.n
        self.r = plant.seglen.copy()
        self.r[n - 1] = plant.r_top(t)
        self.m = plant.node_masses(t)

    # ----------------------------------------------------------------------------
    def _air(self, x) -> np.ndarray:
        out = np.zeros(3)
        dyn.air_velocity(self.p.flowp, self.tug, float(x[0]), float(x[1]), float(x[2]), out)
        return out

    def _seg_aero(self, e, mid, length) -> np.ndarray:
        out = np.zeros(3)
        if self.p.cablep[dyn.C_AERO] == 0.0:
            return out
        rv = self.vP - self._air(mid)
        dyn.segment_aero(self.p.cablep, self.p.envp, e[0], e[1], e[2], rv[0], rv[1], rv[2], length, out)
        return out

    def _lower_share(self, e, lower, length) -> np.ndarray:
        """The aero force of a segment (direction e from its lower end at ``lower``) on its lower
        end, per ``cable.drag_lumping`` (the kernel's, dynamics.deriv)."""
        lump = self.p.cablep[dyn.C_LUMP]
        if lump == dyn.LUMP_MIDPOINT:
            return 0.5 * self._seg_aero(e, lower + 0.5 * length * e, length)
        if lump == dyn.LUMP_PAPER:
            return self._seg_aero(e, lower, length)
        return self._seg_aero(e, lower, 0.5 * length)

    def _upper_share(self, e, lower, length) -> np.ndarray:
        """... and on its upper end (zero in the paper's lumping)."""
        lump = self.p.cablep[dyn.C_LUMP]
        if lump == dyn.LUMP_MIDPOINT:
            return 0.5 * self._seg_aero(e, lower + 0.5 * length * e, length)
        if lump == dyn.LUMP_PAPER:
            return np.zeros(3)
        return self._seg_aero(e, lower + length * e, 0.5 * length)

    def _vehicle(self, alpha, beta, roll, x_cg):
        """Attitude, deflections and aero force (NED) of the trimmed vehicle at position x_cg."""
        p = self.p
        w = self._air(x_cg)
        strips = p.flowp[dyn.F_MODEL] != 0.0 and p.vehp[dyn.V_NSTRIP] > 1.0
        p_wash = 0.0
        for _ in range(30 if strips else 1):
            v_rel = self.vP - w
            eul = attitude_from_wind(v_rel, alpha, beta, roll)
            q = euler_to_quat(*eul)
            R = quat_to_matrix(q)
            if not strips:
                break
            # wake across the span (docs/physics.md): the stations depend on the attitude, which
            # depends on their mean air velocity: fixed-point iteration
            a0, a1, a2, p_wash = dyn._wake_strips(p.flowp, 0.0, self.tug, False, p.vehp, float(x_cg[0]),
                                                  float(x_cg[1]), float(x_cg[2]), R[0, 1], R[1, 1], R[2, 1],
                                                  R[0, 2], R[1, 2], R[2, 2])
            w_new = np.array([a0, a1, a2])
            change = float(np.max(np.abs(w_new - w)))
            w = w_new
            if change < 1e-12:
                break
        else:
            if strips:
                raise TrimError("wake strips: the attitude and the stations' mean air did not converge in 30 "
                                f"iterations (last change {change:.3g} m/s)")
        v_rel = self.vP - w
        vb = R.T @ v_rel
        rho = np.asarray(p.cfg.vehicle.attach_point_body_m, float)
        va = np.zeros(9)
        g = np.array([0.0, 0.0, p.g])
        m0 = self.m[0]

        def forces(defl):
            dyn.vehicle_aero(p.vehp, p.envp, vb[0], vb[1], vb[2], p_wash, 0.0, 0.0, defl[0], defl[1], defl[2], va)
            A = R @ va[0:3]
            return A, va[3:6].copy()

        # deflections from M_A + rho x R^T T = 0; linear in the deflections for this model -> Newton.
        # With the cable attached away from the c.g. the tension T enters the moment, and T
        # depends on the deflections (through A) and on the direction of the first segment
        # (through its aerodynamic share on the vehicle): T solved exactly by _balance at each
        # evaluation, so that the residual and the Jacobian are of the same function.
        offset = bool(np.any(rho != 0.0))
        # segment 0's share on the vehicle: the march's own lower-end share from the attachment
        # point, so that the moment trim and the march balance the same force (before session 7
        # the air at the c.g.: 1.7e-4 m/s^2 and 4e-4 rad/s^2 were left in the wake with an offset)
        x_att = x_cg + R @ rho
        r0 = self.r[0]

        def residual(defl):
            A, M = forces(defl)
            const = A + m0 * g
            if offset:
                Tvec = _balance(const, lambda e: self._lower_share(e, x_att, r0), -const)
                return M + np.cross(rho, R.T @ Tvec), Tvec
            return M, -(const + self._lower_share(np.array([-1.0, 0.0, 0.0]), x_att, r0))

        defl = np.zeros(3)
        for _ in range(50):
            res, Tvec = residual(defl)
            if np.max(np.abs(res)) < 1e-10:
                break
            J = np.zeros((3, 3))
            hdef = 1e-7
            for k in range(3):
                d2 = defl.copy()
                d2[k] += hdef
                J[:, k] = (residual(d2)[0] - res) / hdef
            try:
                defl = defl - np.linalg.solve(J, res)
            except np.linalg.LinAlgError:
                raise TrimError("moment trim: singular control effectiveness") from None
        else:
            raise TrimError(f"moment trim did not converge in 50 iterations (residual {np.max(np.abs(res)):.3g} N m)")
        A, _M = forces(defl)
        e0 = Tvec / np.linalg.norm(Tvec)
        lim = np.array(p.cfg.actuator.limits_rad)
        if np.any(np.abs(defl) > lim):
            raise TrimError(f"trim deflections {np.degrees(defl).round(2).tolist()} deg exceed the "
                            f"actuator limits {np.degrees(lim).round(2).tolist()} deg")
        return eul, q, R, defl, A, e0, va.copy()

    def solve(self, alpha: float, beta: float, roll: float = 0.0, max_outer: int = 60) -> TrimResult:
        n = self.p.n
        r = self.r
        g = np.array([0.0, 0.0, self.p.g])
        rho_b = np.asarray(self.p.cfg.vehicle.attach_point_body_m, float)
        # initial guess of the shape for the flow evaluation: straight line trailing back/below
        pos = np.array([self.P + (-np.array([math.cos(self.psi_tug), math.sin(self.psi_tug), -0.5]) /
                                  math.sqrt(1.25)) * r[j:].sum() for j in range(n)])
        last = None
        outer = 0
        for outer in range(1, max_outer + 1):
            eul, q, R, defl, A, e0, va = self._vehicle(alpha, beta, roll, pos[0])
            E = np.zeros((n, 3))
            T = np.zeros(n)
            # vehicle node: T0 e0 = -(A + m0 g + 1/2 A_seg0(e0))
            att_guess = pos[0] + R @ rho_b
            Tv = _balance(A + self.m[0] * g,
                          lambda e: self._lower_share(e, att_guess, r[0]),
                          -(A + self.m[0] * g))
            e = Tv / np.linalg.norm(Tv)
            E[0] = e
            T[0] = np.linalg.norm(Tv)
            share_below = self._upper_share(E[0], att_guess, r[0])
            pts = [att_guess, att_guess + r[0] * E[0]]
            for j in range(1, n):
                base = pts[j]
                Tv = _balance(self.m[j] * g + share_below - T[j - 1] * E[j - 1],
                              lambda e: self._lower_share(e, base, r[j]),
                              T[j - 1] * E[j - 1] - self.m[j] * g - share_below)
                e = Tv / np.linalg.norm(Tv)
                E[j] = e
                T[j] = np.linalg.norm(Tv)
                share_below = self._upper_share(E[j], base, r[j])
                pts.append(base + r[j] * E[j])
            # place the chain so that its top end is at P
            pts = np.array(pts)
            shift = self.P - pts[-1]
            att = pts[0] + shift
            new_pos = np.vstack([att - R @ rho_b, pts[1:n] + shift])
            change = np.max(np.abs(new_pos - pos))
            pos = new_pos
            if self.p.flowp[dyn.F_MODEL] == 0.0 and outer >= 2:
                break
            if change < 1e-9:
                break
            last = change
        else:
            raise TrimError(f"nonuniform-flow equilibrium did not converge (last position change {last:.3g} m)")
        eul, q, R, defl, A, e0, va = self._vehicle(alpha, beta, roll, pos[0])
        act = self.p.cfg.actuator
        cmds = defl / (act.gain + act.scale_error)
        vel = np.tile(self.vP, (n, 1))
        # residual of the dynamic equations at this state (should be ~0)
        self.p.set_state(pos, vel, q, np.zeros(3), np.concatenate([act.gain * cmds, np.zeros(3)]),
                         self.p.seglen, self.t)
        self.p.set_command(cmds)
        dy = self.p.derivative(self.t, self.p.y)
        acc = dy[3 * n:6 * n].reshape(n, 3)
        resid = float(np.max(np.abs(acc))) if n else 0.0
        Ttug = self.p.tensions()
        # cable angles at the vehicle in tug-fixed axes (core.cableangles)
        phi_t, theta_t = cable_angles_ned(-E[0], self.q_tug)
        rel_h = to_tug_axes(pos[0] - self.P, self.q_tug)
        return TrimResult(alpha=alpha, beta=beta, roll=roll, deflections=defl, commands=cmds, euler=eul, quat=q,
                          positions=pos, velocities=vel, tensions=T, tension_vehicle_N=float(T[0]),
                          tension_tug_N=float(T[-1]), vehicle_rel_P_tug_axes=rel_h, phi_t=phi_t,
                          theta_t=theta_t, iterations=outer, residual=resid,
                          extra={"dynamic_tensions": Ttug, "max_acceleration_residual": resid})


def trim_by_angles(plant: Plant, alpha: float, beta: float, roll: float = 0.0, t: float = 0.0) -> TrimResult:
    return TrimSolver(plant, t).solve(alpha, beta, roll)


def trim_for_cable_angles(plant: Plant, phi_t: float, theta_t: float, roll: float = 0.0,
                          t: float = 0.0, guess=(0.0, 0.0), tol: float = 1e-10) -> TrimResult:
    """Solve (alpha, beta) so that the cable at the vehicle has azimuth phi_t, elevation theta_t."""
    solver = TrimSolver(plant, t)

    wake = plant.flowp[dyn.F_MODEL] != 0.0

    def angles_at(a, b):
        if wake:
            # nonuniform flow: the cable angles of the full equilibrium (positions iterated inside)
            r = solver.solve(a, b, roll)
            return np.array([r.phi_t, r.theta_t])
        # uniform flow: only the vehicle-node balance sets the cable direction at the vehicle
        eul, q, R, defl, A, e0, va = solver._vehicle(a, b, roll, plant.X[0] if plant.n else solver.P)
        gvec = np.array([0.0, 0.0, plant.g])
        Tv = _balance(A + solver.m[0] * gvec, lambda e: solver._lower_share(e, solver.P, solver.r[0]),
                      -(A + solver.m[0] * gvec))
        return np.array(cable_angles_ned(-Tv, solver.q_tug))

    target = np.array([phi_t, theta_t])

    def residual(x):
        v = angles_at(*x) - target
        return np.array([(v[0] + math.pi) % (2 * math.pi) - math.pi, v[1]])

    x = np.array(guess, float)
    for _it in range(60):
        f = residual(x)
        if np.max(np.abs(f)) < tol:
            break
        J = np.zeros((2, 2))
        h = 1e-7
        for k in range(2):
            x2 = x.copy()
            x2[k] += h
            J[:, k] = (residual(x2) - f) / h
        try:
            dx = np.linalg.solve(J, -f)
        except np.linalg.LinAlgError:
            raise TrimError("cable-angle trim: singular Jacobian") from None
        step = np.max(np.abs(dx))
        if step > 0.05:
            dx *= 0.05 / step
        # backtracking: accept the first step length that reduces the residual
        f0 = float(np.linalg.norm(f))
        lam = 1.0
        for _ls in range(12):
            try:
                f_try = float(np.linalg.norm(residual(x + lam * dx)))
            except TrimError:
                f_try = math.inf
            if f_try < f0:
                break
            lam *= 0.5
        x = x + lam * dx
        if np.any(np.abs(x) > math.radians(30.0)):
            raise TrimError(f"no trim for Phi_T={math.degrees(phi_t):.2f} deg, Theta_T={math.degrees(theta_t):.2f} deg "
                            f"within |alpha|, |beta| < 30 deg")
    else:
        raise TrimError("cable-angle trim did not converge")
    res = solver.solve(x[0], x[1], roll)      # also sets the plant's state to the equilibrium
    if wake:
        v = np.array([res.phi_t, res.theta_t]) - target
        err = max(abs((v[0] + math.pi) % (2 * math.pi) - math.pi), abs(v[1]))
        if err >= 1e-9:
            raise TrimError(f"cable-angle trim in the wake did not converge (angle error {math.degrees(err):.3g} deg)")
    return res


def trim_free_flight(plant: Plant, t: float = 0.0) -> TrimResult:
    """Steady wings-level flight of the free vehicle (no cable) at the tug's airspeed.

    Unknowns alpha, elevator and flight-path angle gamma: X + thrust = m g sin(theta),
    Z = -m g cos(theta), M = 0, theta = alpha + gamma.  Used for the Sec. III SCAS checks
    (Fig. 7) on the nonlinear plant.  The vehicle starts at the tow point's position.
    """
    from scipy.optimize import fsolve

    p = plant
    if p.attached:
        raise TrimError("free-flight trim needs cable.attached=false")
    ts = p.tug.raw(t)
    V = float(np.linalg.norm(ts[3:6]))
    m = p.cfg.vehicle.mass_kg
    g = p.g
    va = np.zeros(9)

    def eqs(x):
        a, de, gam = x
        dyn.vehicle_aero(p.vehp, p.envp, V * math.cos(a), 0.0, V * math.sin(a), 0.0, 0.0, 0.0, 0.0, de, 0.0, va)
        th = a + gam
        return [(va[0] + p.cfg.vehicle.thrust_N) / m - g * math.sin(th), va[2] / m + g * math.cos(th), va[4]]

    sol, info, ier, msg = fsolve(eqs, [0.05, 0.0, 0.0], full_output=True, xtol=1e-13)
    if ier != 1 or np.max(np.abs(eqs(sol))) > 1e-8:
        raise TrimError(f"free-flight trim failed: {msg}")
    a, de, gam = map(float, sol)
    eul = np.array([0.0, a + gam, 0.0])
    q = euler_to_quat(*eul)
    vel = np.array([[V * math.cos(gam), 0.0, -V * math.sin(gam)]])
    # start one "cable length" behind the tow point (nothing connects them)
    pos = (ts[18:21] - np.array([p.cfg.cable.length_m, 0.0, 0.0]))[None, :]
    act = p.cfg.actuator
    defl = np.array([0.0, de, 0.0])
    cmds = defl / (act.gain + act.scale_error)
    p.set_state(pos, vel, q, np.zeros(3), np.concatenate([act.gain * cmds, np.zeros(3)]), p.seglen, t)
    p.set_command(cmds)
    return TrimResult(alpha=a, beta=0.0, roll=0.0, deflections=defl, commands=cmds, euler=eul, quat=q,
                      positions=pos, velocities=vel, tensions=np.zeros(1), tension_vehicle_N=0.0,
                      tension_tug_N=0.0, vehicle_rel_P_tug_axes=np.zeros(3), phi_t=0.0, theta_t=0.0,
                      iterations=1, residual=float(np.max(np.abs(eqs(sol)))),
                      extra={"flight_path_angle_rad": gam})
