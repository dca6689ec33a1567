"""Linearization of the free (uncabled) vehicle from the plant's own aerodynamic model.

Sec. III synthesises the SCAS on "standard linearized dynamics" of the free vehicle at
100 m/s, sea level.  Here the nonlinear rigid-body equations of the plant's vehicle (the same
``vehicle_aero`` the simulation uses) are linearized numerically (central differences) about
straight flight at the trim alpha (default 0) with gravity left out (the cable carries the
weight of the towed vehicle; the paper's Eqs. (13), (18) are gravity-free short-period and
roll models).  State x = (u, v, w, p, q, r, phi, theta, psi), inputs (da, de, dr).

Outputs, as python-control transfer functions (rad, rad/s, m/s^2 per rad):
  q/de, alpha/de, nz/de (normal specific force, body z), r/dr, beta/dr, ny/dr, p/da, phi/da
``free_vehicle_tfs`` returns {name: (num, den)} after minimal realisation.
"""
from __future__ import annotations

import math

import numpy as np

from . import dynamics as dyn
from .atmosphere import isa
from .plant import vehicle_params

NAMES = {
    "q_de": (4, 1), "alpha_de": ("alpha", 1), "nz_de": ("nz", 1),
    "r_dr": (5, 2), "beta_dr": ("beta", 2), "ny_dr": ("ny", 2),
    "p_da": (3, 0), "phi_da": (6, 0),
}


def _rigid_body(x, u, vehp, envp):
    ub, vb, wb, p, q, r, phi, th, psi = x
    va = np.zeros(9)
    dyn.vehicle_aero(vehp, envp, ub, vb, wb, p, q, r, u[0], u[1], u[2], va)
    m = vehp[dyn.V_M]
    Ix, Iy, Iz = vehp[dyn.V_IX], vehp[dyn.V_IY], vehp[dyn.V_IZ]
    X, Y, Z, L, M, N = va[:6]
    du = X / m - (q * wb - r * vb)
    dv = Y / m - (r * ub - p * wb)
    dw = Z / m - (p * vb - q * ub)
    dp = (L - (Iz - Iy) * q * r) / Ix
    dq = (M - (Ix - Iz) * r * p) / Iy
    dr = (N - (Iy - Ix) * p * q) / Iz
    sphi, cphi = math.sin(phi), math.cos(phi)
    tth, cth = math.tan(th), math.cos(th)
    dphi = p + tth * (sphi * q + cphi * r)
    dth = cphi * q - sphi * r
    dpsi = (sphi * q + cphi * r) / cth
    return np.array([du, dv, dw, dp, dq, dr, dphi, dth, dpsi]), np.array([Y / m, Z / m])


def linear_model(vehicle_cfg, speed_mps: float = 100.0, altitude_m: float = 0.0, alpha0: float = 0.0):
    """(A, B, C, D, output names) of the free vehicle linearized about straight flight."""
    rho, _p, _T, a = isa(altitude_m)
    vehp = vehicle_params(vehicle_cfg)
    vehp[dyn.V_NL] = 0.0
    envp = np.array([rho, a, 9.80665])
    x0 = np.array([speed_mps * math.cos(alpha0), 0.0, speed_mps * math.sin(alpha0), 0, 0, 0, 0, alpha0, 0.0])
    # trim deflections at alpha0 (Cm = 0) so that the linearization is about an equilibrium rotation
    de0 = -vehicle_cfg.Cm_alpha * alpha0 / vehicle_cfg.Cm_de
    u0 = np.array([0.0, de0, 0.0])
    nx, nu = 9, 3
    A = np.zeros((nx, nx))
    B = np.zeros((nx, nu))
    # outputs: the 9 states + alpha, beta, ny, nz
    ny_out = 13
    Cm = np.zeros((ny_out, nx))
    Dm = np.zeros((ny_out, nu))

    def outputs(x, u):
        f, acc = _rigid_body(x, u, vehp, envp)
        V = math.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2)
        return np.concatenate([x, [math.atan2(x[2], x[0]), math.asin(x[1] / V), acc[0], acc[1]]])

    for k in range(nx):
        h = 1e-6 * max(1.0, abs(x0[k]))
        xp, xm = x0.copy(), x0.copy()
        xp[k] += h
        xm[k] -= h
        A[:, k] = (_rigid_body(xp, u0, vehp, envp)[0] - _rigid_body(xm, u0, vehp, envp)[0]) / (2 * h)
        Cm[:, k] = (outputs(xp, u0) - outputs(xm, u0)) / (2 * h)
    for k in range(nu):
        h = 1e-7
        up, um = u0.copy(), u0.copy()
        up[k] += h
        um[k] -= h
        B[:, k] = (_rigid_body(x0, up, vehp, envp)[0] - _rigid_body(x0, um, vehp, envp)[0]) / (2 * h)
        Dm[:, k] = (outputs(x0, up) - outputs(x0, um)) / (2 * h)
    names = ["u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "alpha", "beta", "ny", "nz"]
    return A, B, Cm, Dm, names


def free_vehicle_tfs(cfg, speed_mps: float | None = None) -> dict:
    """{name: (num, den)} for q/de, alpha/de, nz/de, r/dr, beta/dr, ny/dr, p/da, phi/da.

    ``cfg`` is a ScenarioConfig (uses vehicle, the air at the tug's altitude and the tug speed) or a VehicleConfig.
    """
    import control

    if hasattr(cfg, "vehicle"):
        veh, alt = cfg.vehicle, cfg.air_altitude_m
        V = speed_mps or cfg.tug.speed_mps
    else:
        veh, alt, V = cfg, 0.0, speed_mps or 100.0
    A, B, C, D, names = linear_model(veh, V, alt)
    out_index = {nm: i for i, nm in enumerate(names)}
    # decoupled subsystems of straight flight: short period (w, q), yaw/sideslip (v, r), roll (p, phi)
    groups = {0: [3, 6], 1: [2, 4], 2: [1, 5]}
    res = {}
    for key, (out, inp) in NAMES.items():
        oi = out if isinstance(out, int) else out_index[out]
        idx = groups[inp]
        sub = control.ss(A[np.ix_(idx, idx)], B[idx, :][:, [inp]], C[[oi], :][:, idx], D[[oi], [inp]])
        tf = control.minreal(control.ss2tf(sub), tol=1e-7, verbose=False)
        num = np.atleast_1d(np.squeeze(tf.num[0][0])).astype(float)
        den = np.atleast_1d(np.squeeze(tf.den[0][0])).astype(float)
        num = num / den[0]
        den = den / den[0]
        num[np.abs(num) < 1e-9 * max(1.0, np.abs(num).max())] = 0.0
        num = np.trim_zeros(num, "f") if np.any(num) else np.array([0.0])
        res[key] = (num, den)
    return res


def describe(num, den) -> dict:
    """Poles, zeros and the high-frequency gain of num/den (monic den)."""
    num = np.atleast_1d(num)
    den = np.atleast_1d(den)
    return {"gain": float(num[0] / den[0]), "zeros": [complex(z) for z in np.roots(num)] if len(num) > 1 else [],
            "poles": [complex(p) for p in np.roots(den)], "num": [float(v) for v in num],
            "den": [float(v) for v in den]}
