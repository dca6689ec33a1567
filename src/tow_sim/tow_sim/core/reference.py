"""Slow, independent reference formulation of the same model (tests only).

Cartesian coordinates with the segment tensions as Lagrange multipliers, assembled as dense
matrices and solved with a dense LU factorisation:

    [ M   -B ] [ z ]   [ F         ]
    [ C    0 ] [ T ] = [ gamma     ]

with z = (accelerations of the n masses, vehicle angular acceleration), M = blockdiag(m_j I,
I_vehicle), B the map from tensions to generalized forces (T_s e_s on the lower end of segment
s, -T_s e_s on the upper end, rho x R^T T_0 e_0 on the vehicle rotation), C = B^T's kinematic
counterpart (e_s . (a_upper - a_lower)), and gamma the velocity-product terms.  Everything is
written again here from the equations (the constraint mechanics share no code with the fast
O(n) kernel); only the force models (Eq. (10) cable drag, Table 1 aerodynamics, air velocity,
tug kinematics, reel) are shared.  O(n^3) per evaluation.

A broken cable (``cablep[C_BROKEN]``, Plant.break_cable): segment n-1 does not exist (no length,
mass, drag or constraint: the top mass is free); its tension is 0 (inactive in the solve).
"""
from __future__ import annotations

import numpy as np

from . import dynamics as dyn
from .plant import quat_to_matrix
from .reel import reel_eval
from .tug import tug_kinematics


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def reference_derivative(plant, t: float, y: np.ndarray, cmd=None) -> np.ndarray:
    """dy/dt with every segment a constraint (the bilateral cable; a broken one: all but n-1)."""
    sysm = reference_system(plant, t, y, cmd)
    active = np.ones(sysm["n"], bool)
    active[sysm["ns"]:] = False
    return reference_solve(sysm, active)[0]


def reference_system(plant, t: float, y: np.ndarray, cmd=None) -> dict:
    """The dense system's parts at (t, y): M, B, C, gamma and the generalized forces."""
    p = plant
    n = (y.shape[0] - 13) // 6
    cmd = p.cmd if cmd is None else np.asarray(cmd, float)
    tug = np.zeros(31)
    tug_kinematics(p.tug.pieces, p.tug.scal, float(t), p.tug.glx, p.tug.glw, tug)
    P, vP, aP = tug[18:21], tug[21:24], tug[24:27]
    L, Ld, Ldd = reel_eval(p.reel.params, float(t))
    r = np.array(p.seglen[:n], float)
    r[n - 1] = L - r[: n - 1].sum()
    rdot = np.zeros(n)
    rddot = np.zeros(n)
    rdot[n - 1], rddot[n - 1] = Ld, Ldd
    ns = n
    if p.cablep[dyn.C_BROKEN] != 0.0:       # no segment n-1: the top mass is the free end
        ns = n - 1
        r[n - 1] = rdot[n - 1] = rddot[n - 1] = 0.0
    X = y[: 3 * n].reshape(n, 3)
    V = y[3 * n: 6 * n].reshape(n, 3)
    q = y[6 * n: 6 * n + 4] / np.linalg.norm(y[6 * n: 6 * n + 4])
    w = y[6 * n + 4: 6 * n + 7]
    act = y[6 * n + 7: 6 * n + 13]
    R = quat_to_matrix(q)
    rho = p.vehp[dyn.V_RHOX: dyn.V_RHOZ + 1]
    I = np.diag(p.vehp[dyn.V_IX: dyn.V_IZ + 1])
    mu = p.cablep[dyn.C_MU]
    g = np.array([0.0, 0.0, p.envp[dyn.E_G]])
    m = np.array([0.5 * mu * r[j] + (0.5 * mu * r[j - 1] if j > 0 else p.vehp[dyn.V_M]) for j in range(n)])
    att = X[0] + R @ rho
    vatt = V[0] + R @ np.cross(w, rho)
    lower = [att] + [X[s] for s in range(1, n)]
    lower_v = [vatt] + [V[s] for s in range(1, n)]
    upper = [X[s + 1] for s in range(n - 1)] + [P]
    upper_v = [V[s + 1] for s in range(n - 1)] + [vP]
    # external forces
    F = np.zeros((n, 3))
    F += m[:, None] * g
    air = np.zeros(3)
    A = np.zeros(3)
    for s in range(ns):
        e = (upper[s] - lower[s]) / np.linalg.norm(upper[s] - lower[s])
        if p.cablep[dyn.C_AERO] != 0.0:
            lump = p.cablep[dyn.C_LUMP]
            if lump == dyn.LUMP_MIDPOINT:      # mean velocity at the midpoint, half to each end
                mid = 0.5 * (upper[s] + lower[s])
                dyn.air_velocity(p.flowp, tug, mid[0], mid[1], mid[2], air)
                rv = 0.5 * (upper_v[s] + lower_v[s]) - air
                dyn.segment_aero(p.cablep, p.envp, e[0], e[1], e[2], rv[0], rv[1], rv[2], r[s], A)
                shares = ((lower, lower_v, 0.5 * A), (upper, upper_v, 0.5 * A))
            else:
                # paper: the whole segment at its lower end; node: half a segment at each end
                ends = ((lower, lower_v, 1.0),) if lump == dyn.LUMP_PAPER else ((lower, lower_v, 0.5), (upper, upper_v, 0.5))
                shares = []
                for pts, vel, frac in ends:
                    dyn.air_velocity(p.flowp, tug, pts[s][0], pts[s][1], pts[s][2], air)
                    rv = vel[s] - air
                    dyn.segment_aero(p.cablep, p.envp, e[0], e[1], e[2], rv[0], rv[1], rv[2], frac * r[s], A)
                    shares.append((pts, vel, A.copy()))
            for pts, _vel, force in shares:
                if pts is lower:
                    F[s] += force
                elif s + 1 < n:
                    F[s + 1] += force
    dyn.air_velocity(p.flowp, tug, X[0, 0], X[0, 1], X[0, 2], air)
    vb = R.T @ (V[0] - air)
    da = np.clip(act[0] + p.actp[dyn.A_EPS] * cmd[0], -p.actp[dyn.A_MAXA], p.actp[dyn.A_MAXA])
    de = np.clip(act[1] + p.actp[dyn.A_EPS] * cmd[1], -p.actp[dyn.A_MAX], p.actp[dyn.A_MAX])
    dr = np.clip(act[2] + p.actp[dyn.A_EPS] * cmd[2], -p.actp[dyn.A_MAX], p.actp[dyn.A_MAX])
    va = np.zeros(9)
    dyn.vehicle_aero(p.vehp, p.envp, vb[0], vb[1], vb[2], w[0], w[1], w[2], da, de, dr, va)
    F[0] += R @ va[0:3]
    Mb = va[3:6] + p.extm - np.cross(w, I @ w)
    # dense system, unknowns z = (a_0..a_{n-1}, wdot), T (n)
    nz = 3 * n + 3
    Mm = np.zeros((nz, nz))
    for j in range(n):
        Mm[3 * j: 3 * j + 3, 3 * j: 3 * j + 3] = m[j] * np.eye(3)
    Mm[3 * n:, 3 * n:] = I
    B = np.zeros((nz, n))
    C = np.zeros((n, nz))
    gam = np.zeros(n)
    for s in range(ns):
        d = upper[s] - lower[s]
        dn = np.linalg.norm(d)
        e = d / dn
        # generalized force of tension T_s
        if s == 0:
            B[0:3, 0] += e
            B[3 * n:, 0] += np.cross(rho, R.T @ e)
        else:
            B[3 * s: 3 * s + 3, s] += e
        if s + 1 < n:
            B[3 * (s + 1): 3 * (s + 1) + 3, s] -= e
        # kinematics: e . (a_u - a_l) = (r rddot + rdot^2 - |d_dot|^2)/|d|
        dd = upper_v[s] - lower_v[s]
        rhs = (r[s] * rddot[s] + rdot[s] ** 2 - dd @ dd) / dn
        if s + 1 < n:
            C[s, 3 * (s + 1): 3 * (s + 1) + 3] += e
        else:
            rhs -= e @ aP
        if s == 0:
            # a_att = a_0 + R (wdot x rho) + R (w x (w x rho)) = a_0 - R [rho]x wdot + cent
            C[s, 0:3] -= e
            C[s, 3 * n:] -= -(e @ R @ _skew(rho))
            rhs += e @ (R @ np.cross(w, np.cross(w, rho)))
        else:
            C[s, 3 * s: 3 * s + 3] -= e
        gam[s] = rhs
    return {"n": n, "ns": ns, "y": y, "cmd": cmd, "M": Mm, "B": B, "C": C, "gamma": gam, "F": np.concatenate([F.ravel(), Mb]),
            "q": q, "w": w, "act": act, "actp": p.actp}


def reference_solve(sysm: dict, active) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve with the segments ``active`` (bool, n) as constraints and T = 0 on the others.
    Returns (dy/dt, T (n), C z - gamma (n): the constraint acceleration residual, > 0 = the
    segment would lengthen)."""
    n, y, cmd = sysm["n"], sysm["y"], sysm["cmd"]
    Mm, B, C, gam, Fg = sysm["M"], sysm["B"], sysm["C"], sysm["gamma"], sysm["F"]
    q, w, act = sysm["q"], sysm["w"], sysm["act"]
    nz = 3 * n + 3
    a = np.flatnonzero(np.asarray(active, bool))
    k = a.size
    K = np.zeros((nz + k, nz + k))
    K[:nz, :nz] = Mm
    K[:nz, nz:] = -B[:, a]
    K[nz:, :nz] = C[a]
    rhs_all = np.concatenate([Fg, gam[a]])
    sol = np.linalg.solve(K, rhs_all)
    z = sol[:nz]
    T = np.zeros(n)
    T[a] = sol[nz:]
    V = y[3 * n: 6 * n].reshape(n, 3)
    dy = np.zeros_like(y)
    dy[: 3 * n] = V.ravel()
    dy[3 * n: 6 * n] = z[: 3 * n]
    q0, q1, q2, q3 = q
    Omega = np.array([[0, -w[0], -w[1], -w[2]], [w[0], 0, w[2], -w[1]], [w[1], -w[2], 0, w[0]], [w[2], w[1], -w[0], 0]])
    dy[6 * n: 6 * n + 4] = 0.5 * Omega @ q
    dy[6 * n + 4: 6 * n + 7] = z[3 * n:]
    actp = sysm["actp"]
    wa, za, K_, rl = actp[dyn.A_W], actp[dyn.A_Z], actp[dyn.A_K], actp[dyn.A_RATE]
    lim = np.array([actp[dyn.A_MAXA], actp[dyn.A_MAX], actp[dyn.A_MAX]])   # aileron, elevator, rudder
    c = np.clip(cmd, -lim, lim)
    dy[6 * n + 7: 6 * n + 10] = np.clip(act[3:6], -rl, rl)
    dy[6 * n + 10: 6 * n + 13] = wa * wa * (K_ * c - act[0:3]) - 2 * za * wa * act[3:6]
    return dy, T, C @ z - gam
