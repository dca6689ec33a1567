"""Towing aircraft with motion prescribed a priori (Sec. II).

The tug flies at constant true airspeed V.  Its path is defined by the heading rate
psi_dot(t) and the flight-path angle gamma(t), each piecewise constant with smooth cosine
transitions  x(t) = a + (b - a) (1 - cos(pi s)) / 2,  s = (t - t_s) / T  between flight
conditions (straight and level, level coordinated turn, climb/descent, any sequence).

Everything is analytic in t (no finite differences):
  * heading psi(t) is the closed-form integral of psi_dot;
  * velocity and acceleration follow from (V, psi, gamma) and their derivatives;
  * position is closed form in constant pieces (line or circular arc) and a 24-point
    Gauss-Legendre quadrature of the analytic velocity inside transitions (exact to round-off
    for these smooth integrands);
  * attitude: psi, theta = gamma + alpha_tug (assumption: constant tug angle of attack),
    phi = atan(V psi_dot cos(gamma) / g) (coordinated turn), with analytic first and second
    derivatives, hence body rates omega and angular acceleration omega_dot;
  * the tow point P at body offset rho: r_P = r_A + R rho, v_P = v_A + R (omega x rho),
    a_P = a_A + R (omega_dot x rho + omega x (omega x rho)).
Earth axes: NED with X along the initial heading (psi(0) = 0), origin below the tug at t=0.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .atmosphere import G0
from .types import TugState

# piece table columns
_T0, _T1, _KIND, _PSD_A, _PSD_B, _GAM_A, _GAM_B, _PSI0, _X0, _Y0, _Z0 = range(11)
NCOL = 11
# scalar parameters: V, g, alpha_tug, rho_x, rho_y, rho_z
_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)


@njit(cache=True, fastmath=False)
def _blend(a, b, t, t0, T):
    """Cosine blend value and its first three derivatives."""
    s = (t - t0) / T
    w = math.pi / T
    d = b - a
    c = math.cos(math.pi * s)
    sn = math.sin(math.pi * s)
    return a + d * 0.5 * (1.0 - c), d * 0.5 * w * sn, d * 0.5 * w * w * c, -d * 0.5 * w * w * w * sn


@njit(cache=True)
def _find_piece(pieces, t):
    k = 0
    for i in range(pieces.shape[0]):
        if t >= pieces[i, _T0]:
            k = i
    return k


@njit(cache=True)
def _psi_gamma(pieces, k, t):
    """psi, psi_dot, psi_ddot, psi_dddot, gamma, gamma_dot, gamma_ddot in piece k."""
    row = pieces[k]
    t0 = row[_T0]
    tau = t - t0
    if row[_KIND] == 0.0:  # constant
        psd = row[_PSD_A]
        return row[_PSI0] + psd * tau, psd, 0.0, 0.0, row[_GAM_A], 0.0, 0.0
    T = row[_T1] - t0
    a = row[_PSD_A]
    b = row[_PSD_B]
    psd, psdd, psddd, _x = _blend(a, b, t, t0, T)
    psi = row[_PSI0] + a * tau + (b - a) * (0.5 * tau - T / (2.0 * math.pi) * math.sin(math.pi * tau / T))
    g, gd, gdd, _y = _blend(row[_GAM_A], row[_GAM_B], t, t0, T)
    return psi, psd, psdd, psddd, g, gd, gdd


@njit(cache=True)
def _vel(V, psi, gam):
    cg = math.cos(gam)
    return V * cg * math.cos(psi), V * cg * math.sin(psi), -V * math.sin(gam)


@njit(cache=True)
def _position(pieces, scal, k, t, glx, glw):
    row = pieces[k]
    V = scal[0]
    t0 = row[_T0]
    tau = t - t0
    x0 = row[_X0]
    y0 = row[_Y0]
    z0 = row[_Z0]
    if tau <= 0.0:
        return x0, y0, z0
    if row[_KIND] == 0.0:
        psd = row[_PSD_A]
        gam = row[_GAM_A]
        psi0 = row[_PSI0]
        vh = V * math.cos(gam)
        if abs(psd) < 1e-12:
            return (x0 + vh * math.cos(psi0) * tau, y0 + vh * math.sin(psi0) * tau,
                    z0 - V * math.sin(gam) * tau)
        psi = psi0 + psd * tau
        return (x0 + vh / psd * (math.sin(psi) - math.sin(psi0)),
                y0 - vh / psd * (math.cos(psi) - math.cos(psi0)),
                z0 - V * math.sin(gam) * tau)
    # transition: Gauss-Legendre quadrature of the analytic velocity on [t0, t]
    sx = 0.0
    sy = 0.0
    sz = 0.0
    half = 0.5 * tau
    for i in range(glx.shape[0]):
        ti = t0 + half * (glx[i] + 1.0)
        psi, _a, _b, _c, gam, _d, _e = _psi_gamma(pieces, k, ti)
        vx, vy, vz = _vel(V, psi, gam)
        sx += glw[i] * vx
        sy += glw[i] * vy
        sz += glw[i] * vz
    return x0 + half * sx, y0 + half * sy, z0 + half * sz


@njit(cache=True)
def tug_kinematics(pieces, scal, t, glx, glw, out):
    """Fill ``out`` (length 31) with the tug and tow-point state at time t.

    out[0:3] r_A, [3:6] v_A, [6:9] a_A, [9:12] euler (phi, theta, psi), [12:15] omega body,
    [15:18] omega_dot body, [18:21] r_P, [21:24] v_P, [24:27] a_P, [27:31] quaternion (w,x,y,z).
    """
    V = scal[0]
    g = scal[1]
    alpha_t = scal[2]
    k = _find_piece(pieces, t)
    psi, psd, psdd, psddd, gam, gd, gdd = _psi_gamma(pieces, k, t)
    x, y, z = _position(pieces, scal, k, t, glx, glw)
    cg = math.cos(gam)
    sg = math.sin(gam)
    cp = math.cos(psi)
    sp = math.sin(psi)
    vx, vy, vz = V * cg * cp, V * cg * sp, -V * sg
    ax = V * (-sg * gd * cp - cg * sp * psd)
    ay = V * (-sg * gd * sp + cg * cp * psd)
    az = -V * cg * gd
    # bank of the coordinated turn and its derivatives
    u = V * psd * cg / g
    ud = V / g * (psdd * cg - psd * sg * gd)
    udd = V / g * (psddd * cg - 2.0 * psdd * sg * gd - psd * cg * gd * gd - psd * sg * gdd)
    den = 1.0 + u * u
    phi = math.atan(u)
    phid = ud / den
    phidd = udd / den - 2.0 * u * ud * ud / (den * den)
    th = gam + alpha_t
    thd = gd
    thdd = gdd
    sphi = math.sin(phi)
    cphi = math.cos(phi)
    sth = math.sin(th)
    cth = math.cos(th)
    p = phid - psd * sth
    q = thd * cphi + psd * cth * sphi
    r = -thd * sphi + psd * cth * cphi
    pd = phidd - psdd * sth - psd * thd * cth
    qd = (thdd * cphi - thd * phid * sphi + psdd * cth * sphi - psd * thd * sth * sphi
          + psd * cth * cphi * phid)
    rd = (-thdd * sphi - thd * phid * cphi + psdd * cth * cphi - psd * thd * sth * cphi
          - psd * cth * sphi * phid)
    # rotation body->NED, 3-2-1
    R00 = cth * cp
    R01 = sphi * sth * cp - cphi * sp
    R02 = cphi * sth * cp + sphi * sp
    R10 = cth * sp
    R11 = sphi * sth * sp + cphi * cp
    R12 = cphi * sth * sp - sphi * cp
    R20 = -sth
    R21 = sphi * cth
    R22 = cphi * cth
    rx = scal[3]
    ry = scal[4]
    rz = scal[5]
    # omega x rho, omega_dot x rho, omega x (omega x rho)
    wx1 = q * rz - r * ry
    wy1 = r * rx - p * rz
    wz1 = p * ry - q * rx
    ax1 = qd * rz - rd * ry + (q * wz1 - r * wy1)
    ay1 = rd * rx - pd * rz + (r * wx1 - p * wz1)
    az1 = pd * ry - qd * rx + (p * wy1 - q * wx1)
    out[0] = x
    out[1] = y
    out[2] = z
    out[3] = vx
    out[4] = vy
    out[5] = vz
    out[6] = ax
    out[7] = ay
    out[8] = az
    out[9] = phi
    out[10] = th
    out[11] = psi
    out[12] = p
    out[13] = q
    out[14] = r
    out[15] = pd
    out[16] = qd
    out[17] = rd
    out[18] = x + R00 * rx + R01 * ry + R02 * rz
    out[19] = y + R10 * rx + R11 * ry + R12 * rz
    out[20] = z + R20 * rx + R21 * ry + R22 * rz
    out[21] = vx + R00 * wx1 + R01 * wy1 + R02 * wz1
    out[22] = vy + R10 * wx1 + R11 * wy1 + R12 * wz1
    out[23] = vz + R20 * wx1 + R21 * wy1 + R22 * wz1
    out[24] = ax + R00 * ax1 + R01 * ay1 + R02 * az1
    out[25] = ay + R10 * ax1 + R11 * ay1 + R12 * az1
    out[26] = az + R20 * ax1 + R21 * ay1 + R22 * az1
    # quaternion from euler 3-2-1
    c1 = math.cos(0.5 * psi)
    s1 = math.sin(0.5 * psi)
    c2 = math.cos(0.5 * th)
    s2 = math.sin(0.5 * th)
    c3 = math.cos(0.5 * phi)
    s3 = math.sin(0.5 * phi)
    out[27] = c1 * c2 * c3 + s1 * s2 * s3
    out[28] = c1 * c2 * s3 - s1 * s2 * c3
    out[29] = c1 * s2 * c3 + s1 * c2 * s3
    out[30] = s1 * c2 * c3 - c1 * s2 * s3


class Tug:
    """Prescribed tug motion built from a :class:`TugConfig`."""

    def __init__(self, cfg, g: float = G0):
        self.cfg = cfg
        V = float(cfg.speed_mps)
        self.scal = np.array([V, g, math.radians(cfg.angle_of_attack_deg), *cfg.tow_point_body_m],
                             dtype=np.float64)
        rows = []
        # initial straight and level flight, heading 0, at the initial altitude
        psd, gam = 0.0, 0.0
        conds = []
        for m in cfg.maneuvers:
            if m.kind == "turn":
                if m.turn_rate_dps is not None:
                    psd_new = math.radians(m.turn_rate_dps)
                else:
                    psd_new = g * math.tan(math.radians(m.bank_deg)) / V
            else:
                psd_new = 0.0
            conds.append((m.t_start_s, m.t_start_s + m.transition_s, psd_new, math.radians(m.climb_angle_deg)))
        rows.append([0.0, conds[0][0] if conds else 1e300, 0.0, psd, psd, gam, gam, 0.0, 0.0, 0.0,
                     -float(cfg.initial_altitude_m)])
        for i, (ts, te, psd_new, gam_new) in enumerate(conds):
            rows.append([ts, te, 1.0, psd, psd_new, gam, gam_new, 0.0, 0.0, 0.0, 0.0])
            t_next = conds[i + 1][0] if i + 1 < len(conds) else 1e300
            rows.append([te, t_next, 0.0, psd_new, psd_new, gam_new, gam_new, 0.0, 0.0, 0.0, 0.0])
            psd, gam = psd_new, gam_new
        pieces = np.array(rows, dtype=np.float64)
        # fill start heading/position of each piece by evaluating the previous one at its end
        for k in range(1, pieces.shape[0]):
            t0 = pieces[k, _T0]
            psi, *_ = _psi_gamma(pieces, k - 1, t0)
            pieces[k, _PSI0] = psi
            x, y, z = _position(pieces, self.scal, k - 1, t0, _GL_X, _GL_W)
            pieces[k, _X0:_Z0 + 1] = (x, y, z)
        self.pieces = pieces
        self.glx = _GL_X.copy()
        self.glw = _GL_W.copy()

    def raw(self, t: float) -> np.ndarray:
        out = np.zeros(31)
        tug_kinematics(self.pieces, self.scal, float(t), self.glx, self.glw, out)
        return out

    def state(self, t: float) -> TugState:
        o = self.raw(t)
        return TugState(t=float(t), pos_ned=o[0:3].copy(), vel_ned=o[3:6].copy(), acc_ned=o[6:9].copy(),
                        quat=o[27:31].copy(), euler=o[9:12].copy(), omega_body=o[12:15].copy(),
                        p_pos_ned=o[18:21].copy(), p_vel_ned=o[21:24].copy(), p_acc_ned=o[24:27].copy())

    def rotation(self, t: float) -> np.ndarray:
        """Body->NED rotation matrix of the tug at t."""
        phi, th, psi = self.raw(t)[9:12]
        return euler_to_matrix(phi, th, psi)


def euler_to_matrix(phi: float, th: float, psi: float) -> np.ndarray:
    """Body FRD -> NED rotation for 3-2-1 Euler angles."""
    cph, sph = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(th), math.sin(th)
    cps, sps = math.cos(psi), math.sin(psi)
    return np.array([
        [cth * cps, sph * sth * cps - cph * sps, cph * sth * cps + sph * sps],
        [cth * sps, sph * sth * sps + cph * cps, cph * sth * sps - sph * cps],
        [-sth, sph * cth, cph * cth],
    ])
