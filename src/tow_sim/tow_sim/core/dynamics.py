"""Equations of motion of the towed system (Sec. II, Eqs. 1-11), numba-compiled, O(n).

Formulation
-----------
The cable is n point masses joined by straight, inextensible, massless segments (Fig. 3);
mass 0 is the towed vehicle (the paper's m_1), mass n-1 the one next to the tow point P.
Segment s joins mass s (for s = 0: the cable attachment point on the vehicle) to mass s+1
(for s = n-1: P).  The top segment has the reel length r_top(t) = L(t) - sum(inner lengths).

Instead of the paper's segment angles theta_1j/theta_2j (singular at cos theta_2j = 0) the
state holds the Cartesian positions and velocities of the masses (NED).  The segment tensions
T_s are the constraint forces, exactly as in Eqs. (4)-(5): differentiating |d_s|^2 = r_s^2
twice and inserting Newton's law for each mass gives a tridiagonal linear system for the n
tensions (the matrix J M^-1 J^T of the chain, symmetric positive definite), solved with the
Thomas algorithm in O(n) per derivative evaluation.  No axial springs.  Any orientation is
regular (trailing, vertical, sideways).  Constraint drift is removed after every step by a
mass-weighted projection of positions (Gauss-Newton) and velocities onto the constraint
manifold, also O(n) (see ``project``).

Unilateral cable (option ``cable.tension_model: unilateral``; the default bilateral cable is
the paper's): T_s >= 0 and |d_s| <= r_s.  A slack segment carries no tension; the tensions of
the taut ones solve a linear complementarity problem with the same tridiagonal matrix
(``_lcp_tridiag``: block principal pivoting, one Thomas solve per pass); a slack segment that
comes out too long after a step is snapped taut inelastically by ``project_unilateral``.
docs/physics.md, 'Slack cable'.

Vehicle: rigid body, Eq. (7) with Eq. (9) replaced by the quaternion kinematics (Euler angles
are reported); the cable attaches at ``rho`` in body axes (0 = c.g., Secs. II-IV; Sec. V
offsets it, then the tension's moment rho x T enters Eq. (7) and the vehicle's effective
inverse mass along the cable becomes 1/m + (rho x f)^T I^-1 (rho x f)).

Lumping (a modelling choice, documented in docs/physics.md): each segment's mass mu r_s and
its aerodynamic force (Eq. 10, evaluated with the segment's direction and the mean velocity of
its two ends relative to the local air at its midpoint) are split half to each end mass; the
P-end half of the top segment is carried by the tug.  The top mass therefore changes with
r_top(t); mass leaves/joins it with its own velocity (no thrust term).

State vector y (length 6 n + 13):
  y[0:3n]      positions of the masses, NED (m), mass-major
  y[3n:6n]     velocities (m/s)
  y[6n:6n+4]   vehicle attitude quaternion (w, x, y, z), body FRD -> NED
  y[6n+4:6n+7] body rates p, q, r (rad/s)
  y[6n+7:6n+13] actuator states: (x_a, x_e, x_r, xdot_a, xdot_e, xdot_r)
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .cableangles import cable_angles
from .reel import reel_eval
from .tug import tug_kinematics

# --- parameter vector layouts -----------------------------------------------------------
# vehicle
V_M, V_IX, V_IY, V_IZ, V_S, V_C = 0, 1, 2, 3, 4, 5
V_CLA, V_CMA, V_CMQ, V_CLDE, V_CMDE, V_CLP, V_CLDA = 6, 7, 8, 9, 10, 11, 12
V_CYB, V_CNB, V_CNR, V_CYDR, V_CNDR, V_CLB, V_CD0, V_K, V_CNMAX, V_NL = 13, 14, 15, 16, 17, 18, 19, 20, 21, 22
V_RHOX, V_RHOY, V_RHOZ = 23, 24, 25
V_THRUST = 26
# wake strip integration (beyond the paper; docs/physics.md 'Wake across the span'): the wing
# span b and the number N of spanwise stations; N <= 1 = the paper's c.g. evaluation
V_SPAN, V_NSTRIP = 27, 28
NVEH = 29
# cable
C_D, C_MU, C_MODEL, C_CC, C_PICF, C_AERO, C_ATTACHED, C_TENSION, C_LUMP, C_BROKEN = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9
NCAB = 10
# C_BROKEN: 1.0 after a cable break at P (fault ``cable: break``; Plant.break_cable): the chain is
# free at its top: mass n-1 is the free end (the cable's end at P when it parted), there are n-1
# constrained segments 0..n-2 (fixed lengths seglen[0..n-2]), no segment n-1, no force on the
# tug, the reel plays no part.  T[n-1] = 0; the top segment length is 0.
# C_LUMP: where Eq. (10)'s drag of a segment acts (cable.drag_lumping, docs/physics.md 'Lumping')
LUMP_MIDPOINT = 0.0       # mean end velocity, air at the midpoint, half to each end (P's half on the tug)
LUMP_PAPER = 1.0          # Eqs. (4), (10): velocity and air of the lower mass m_j, all of it on m_j
LUMP_NODE = 2.0           # MoorDyn's: each end carries half, with its own velocity and air
# C_TENSION: 0 bilateral (the paper's model); 1 unilateral, deriv classifies the segments from
# its state; 2 unilateral with the classification given in wk[:, WK_TAUT] (RK4 stages 2-4)
WK_COLS = 24              # deriv's workspace columns, bilateral
WK_TAUT = 24              # unilateral: 1.0 = segment taut (a constraint candidate), 0.0 = slack
WK_LCP = 25               # unilateral: wk[0, WK_LCP] = LCP solves of the last call (< 0: not converged)
WK_COLS_UNILATERAL = 26
SLACK_TOL = 1e-9          # unilateral: |d_s| < (1 - SLACK_TOL) r_s is slack
SEP_TOL = 1e-9            # ... and a taut segment with d.d' - r r' < -SEP_TOL r (|v_lower| + |v_upper|) separates
LCP_TOL = 1e-10           # relative tolerance of the complementarity conditions
# environment
E_RHO, E_A, E_G = 0, 1, 2
# flow
F_MODEL, F_WX, F_WY, F_WZ, F_GAMMA, F_RC, F_HALF = 0, 1, 2, 3, 4, 5, 6
NFLOW = 7
# optional turbulence tail of the flow vector (core/turbulence.py: flow_tail): present only when
# the scenario has disturbance.turbulence (flowp longer than NFLOW); samples (N, 3) from F_TURB_DATA
F_TURB, F_TURB_T0, F_TURB_V, F_TURB_XI0, F_TURB_DXI, F_TURB_N = 7, 8, 9, 10, 11, 12
F_TURB_DATA = 13
# actuator
A_W, A_Z, A_K, A_EPS, A_MAX, A_RATE, A_MAXA = 0, 1, 2, 3, 4, 5, 6   # A_MAX elevator/rudder, A_MAXA aileron limit
# external moments (body, N m) and forces (NED, N) on the vehicle
# aux output layout (per evaluation), see AUX_* below
AUX_FIXED = 40
X_ALPHA, X_BETA, X_VA = 0, 1, 2
X_FAERO = 3       # 3 body aero force
X_MAERO = 6       # 3 body aero moment
X_ACC0 = 9        # 3 vehicle c.g. inertial acceleration NED
X_WDOT = 12       # 3 body angular acceleration
X_FTUG = 15       # 3 cable force on the tug at P, NED
X_FVEH = 18       # 3 cable force on the vehicle, NED
X_AIR = 21        # 3 air velocity at the vehicle, NED
X_DEFL = 24       # 3 actual deflections
X_RTOP = 27       # top segment length, rate, accel
X_PPOS = 30       # 3 P position
X_PVEL = 33       # 3
X_MTOP = 36       # top-mass mass
X_ATT = 37        # 3 attachment point position NED


@njit(cache=True)
def _quat_R(q0, q1, q2, q3):
    """Rotation body -> NED of a unit quaternion, as 9 scalars (row-major): no allocation."""
    return (q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2.0 * (q1 * q2 - q0 * q3), 2.0 * (q1 * q3 + q0 * q2),
            2.0 * (q1 * q2 + q0 * q3), q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3, 2.0 * (q2 * q3 - q0 * q1),
            2.0 * (q1 * q3 - q0 * q2), 2.0 * (q2 * q3 + q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3)


@njit(cache=True)
def inner_length(seglen, n):
    """Sum of the n-1 inner (fixed) segment lengths."""
    inner = 0.0
    for s in range(n - 1):
        inner += seglen[s]
    return inner


@njit(cache=True)
def top_segment(reelp, seglen, n, t):
    """(r_top, dr_top/dt, d2r_top/dt2): the reel length L(t) less the inner segments."""
    L, Ld, Ldd = reel_eval(reelp, t)
    return L - inner_length(seglen, n), Ld, Ldd


@njit(cache=True)
def quat_to_R(q0, q1, q2, q3, R):
    (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2],
     R[2, 0], R[2, 1], R[2, 2]) = _quat_R(q0, q1, q2, q3)


@njit(cache=True)
def air_velocity(flowp, tug, x, y, z, out):
    """Local air velocity (NED) at point (x, y, z): steady wind plus the tug's wake.

    Wake: two semi-infinite trailing vortices from the tug's wing tips (spacing 2*half,
    circulation Gamma), parallel to the tug's velocity, Lamb-Oseen cores of radius rc.
    """
    out[0], out[1], out[2] = _air(flowp, tug, x, y, z)


@njit(cache=True)
def _air(flowp, tug, x, y, z):
    """:func:`air_velocity` returning (u, v, w): no output array."""
    ox = flowp[F_WX]
    oy = flowp[F_WY]
    oz = flowp[F_WZ]
    if flowp[F_MODEL] == 0.0:
        return ox, oy, oz
    gam = flowp[F_GAMMA]
    rc = flowp[F_RC]
    half = flowp[F_HALF]
    vx = tug[3]
    vy = tug[4]
    vz = tug[5]
    vn = math.sqrt(vx * vx + vy * vy + vz * vz)
    lx = vx / vn
    ly = vy / vn
    lz = vz / vn
    # span direction: horizontal, right of the flight direction (wings level wake)
    sx = -ly
    sy = lx
    sn = math.sqrt(sx * sx + sy * sy)
    if sn < 1e-9:
        sx, sy = 0.0, 1.0
        sn = 1.0
    sx /= sn
    sy /= sn
    for side in range(2):
        sgn = 1.0 if side == 0 else -1.0      # +: right tip vortex, circulation -Gamma*l
        px = tug[0] + sgn * half * sx
        py = tug[1] + sgn * half * sy
        pz = tug[2]
        hx = x - px
        hy = y - py
        hz = z - pz
        xi = -(hx * lx + hy * ly + hz * lz)   # distance behind the tip along the wake
        rx = hx + xi * lx
        ry = hy + xi * ly
        rz = hz + xi * lz                     # radial offset from the vortex line
        r2 = rx * rx + ry * ry + rz * rz
        if r2 < 1e-24:
            continue
        core = 1.0 - math.exp(-r2 / (rc * rc))
        semi = 0.5 * (1.0 + xi / math.sqrt(xi * xi + r2))
        circ = -sgn * gam
        # v = circ/(2 pi r^2) * (l x r) * core * semi
        f = circ / (2.0 * math.pi * r2) * core * semi
        ox += f * (ly * rz - lz * ry)
        oy += f * (lz * rx - lx * rz)
        oz += f * (lx * ry - ly * rx)
    return ox, oy, oz


@njit(cache=True)
def _gust(flowp, t, tug, wx, wy, wz, x, y, z):
    """Turbulence velocity (NED) at (x, y, z) at time t: the frozen Dryden field of
    core/turbulence.py at xi = V t + (r - r_tug) . e (e: the tug's air-velocity direction; gust
    axes u along e, v to its right in the horizontal, w = e x v), linearly interpolated."""
    if t < flowp[F_TURB_T0]:
        return 0.0, 0.0, 0.0
    ex = tug[3] - wx
    ey = tug[4] - wy
    ez = tug[5] - wz
    en = math.sqrt(ex * ex + ey * ey + ez * ez)
    ex /= en
    ey /= en
    ez /= en
    rx = -ey
    ry = ex
    rn = math.sqrt(rx * rx + ry * ry)
    if rn < 1e-9:
        rx, ry, rn = 0.0, 1.0, 1.0
    rx /= rn
    ry /= rn
    dx = ey * 0.0 - ez * ry          # d = e x r (r has no z component)
    dy = ez * rx - ex * 0.0
    dz = ex * ry - ey * rx
    xi = flowp[F_TURB_V] * t + (x - tug[0]) * ex + (y - tug[1]) * ey + (z - tug[2]) * ez
    f = (xi - flowp[F_TURB_XI0]) / flowp[F_TURB_DXI]
    nmax = flowp[F_TURB_N] - 1.0
    if f < 0.0:
        f = 0.0
    elif f > nmax:
        f = nmax
    i = int(f)
    if i >= nmax:
        i = int(nmax) - 1
    a = f - i
    b = F_TURB_DATA + 3 * i
    gu = (1.0 - a) * flowp[b] + a * flowp[b + 3]
    gv = (1.0 - a) * flowp[b + 1] + a * flowp[b + 4]
    gw = (1.0 - a) * flowp[b + 2] + a * flowp[b + 5]
    return (gu * ex + gv * rx + gw * dx, gu * ey + gv * ry + gw * dy, gu * ez + gw * dz)


@njit(cache=True)
def _air_t(flowp, t, tug, turb, x, y, z):
    """:func:`_air` plus, when ``turb`` (the flow vector has the turbulence tail), the gust."""
    ax, ay, az = _air(flowp, tug, x, y, z)
    if turb:
        gx, gy, gz = _gust(flowp, t, tug, flowp[F_WX], flowp[F_WY], flowp[F_WZ], x, y, z)
        return ax + gx, ay + gy, az + gz
    return ax, ay, az


def strip_stations(span, nstrip):
    """Spanwise stations y_i (body y, m) of :func:`_wake_strips`: the midpoints of N equal-width
    strips of the wing span b, y_i = b ((i + 1/2)/N - 1/2), i = 0..N-1 (symmetric, sum y_i = 0)."""
    return [span * ((i + 0.5) / nstrip - 0.5) for i in range(int(nstrip))]


@njit(cache=True)
def _wake_strips(flowp, t, tug, turb, vehp, x, y, z, jx, jy, jz, kx, ky, kz):
    """Beyond the paper (docs/physics.md 'Wake across the span'): the air velocity at N spanwise
    stations y_i of the wing (body y axis j = (jx, jy, jz) NED, body z axis k), strip theory.

    Returns (mean air velocity NED over the stations, p_wash): the mean replaces the c.g. air
    velocity in the relative wind; p_wash is the roll rate whose strip angle-of-attack change
    p y_i / V best fits (least squares, uniform chord) the wake's, -w_i / V with w_i = a_i . k
    the body-z air velocity at station i:

        p_wash = - sum_i y_i w_i / sum_i y_i^2

    so the wake's rolling moment is the Table 1 roll damping's, qbar S c C_l_p (p_wash c / 2V)
    (the strip-theory rolling moment -qbar a c_s sum y_i dalpha_i dy of a rectangular wing is
    linear in dalpha, and C_l_p is its value for dalpha_i = p y_i / V).
    """
    nst = int(vehp[V_NSTRIP])
    span = vehp[V_SPAN]
    sx = 0.0
    sy = 0.0
    sz = 0.0
    num = 0.0
    den = 0.0
    for i in range(nst):
        yi = span * ((i + 0.5) / nst - 0.5)
        ax, ay, az = _air_t(flowp, t, tug, turb, x + yi * jx, y + yi * jy, z + yi * jz)
        sx += ax
        sy += ay
        sz += az
        num += yi * (ax * kx + ay * ky + az * kz)
        den += yi * yi
    return sx / nst, sy / nst, sz / nst, -num / den


@njit(cache=True)
def cable_coeffs(cablep, mn, mp):
    """Crossflow C_c(M_n) and pi*C_f(M_p) of Sec. IV (or the constants)."""
    if cablep[C_MODEL] != 0.0:
        return cablep[C_CC], cablep[C_PICF]
    cc = 1.17 + mn / 40.0 - mn * mn / 4.0 + 5.0 * mn * mn * mn / 8.0
    if mp < 0.4:
        picf = 0.038 - 0.0425 * mp
    else:
        picf = 0.013 + 0.0395 * (mp - 0.85) ** 2
    return cc, picf


@njit(cache=True)
def segment_aero(cablep, envp, ex, ey, ez, rvx, rvy, rvz, length, out):
    """Eq. (10): aerodynamic force on a segment of direction e, velocity rv relative to the air.

    Drag opposes the relative velocity: crossflow part -1/2 rho d C_c |v_c| v_c r and
    tangential part -1/2 rho d pi C_f |v_t| v_t r.
    """
    out[0], out[1], out[2] = _segment_aero(cablep, envp, ex, ey, ez, rvx, rvy, rvz, length)


@njit(cache=True)
def _segment_aero(cablep, envp, ex, ey, ez, rvx, rvy, rvz, length):
    """:func:`segment_aero` returning the force as a tuple."""
    vt = rvx * ex + rvy * ey + rvz * ez
    vcx = rvx - vt * ex
    vcy = rvy - vt * ey
    vcz = rvz - vt * ez
    vc = math.sqrt(vcx * vcx + vcy * vcy + vcz * vcz)
    a = envp[E_A]
    cc, picf = cable_coeffs(cablep, vc / a, abs(vt) / a)
    k = 0.5 * envp[E_RHO] * cablep[C_D] * length
    kc = k * cc * vc
    kt = k * picf * abs(vt) * vt
    return -(kc * vcx + kt * ex), -(kc * vcy + kt * ey), -(kc * vcz + kt * ez)


@njit(cache=True)
def vehicle_aero(vehp, envp, ub, vb, wb, p, q, r, da, de, dr, out):
    """Stability-derivative aerodynamics (Table 1) in body axes.

    (ub, vb, wb): vehicle velocity relative to the local air, body FRD.  Returns via ``out``:
    [X, Y, Z, L, M, N, alpha, beta, V].
    """
    (out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7],
     out[8]) = _vehicle_aero(vehp, envp, ub, vb, wb, p, q, r, da, de, dr)


@njit(cache=True)
def _vehicle_aero(vehp, envp, ub, vb, wb, p, q, r, da, de, dr):
    """:func:`vehicle_aero` returning the 9 values as a tuple."""
    V = math.sqrt(ub * ub + vb * vb + wb * wb)
    if V < 1e-6:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    alpha = math.atan2(wb, ub)
    beta = math.asin(max(-1.0, min(1.0, vb / V)))
    c = vehp[V_C]
    k = c / (2.0 * V)
    ph = p * k
    qh = q * k
    rh = r * k
    cz = -(vehp[V_CLA] * alpha + vehp[V_CLDE] * de)
    cy = vehp[V_CYB] * beta + vehp[V_CYDR] * dr
    if vehp[V_NL] != 0.0:
        cm = vehp[V_CNMAX]
        cz = cm * math.tanh(cz / cm)
        cy = cm * math.tanh(cy / cm)
        cx = -(vehp[V_CD0] + vehp[V_K] * (cy * cy + cz * cz))
    else:
        cx = -vehp[V_CD0]
    cl = vehp[V_CLB] * beta + vehp[V_CLP] * ph + vehp[V_CLDA] * da
    cmm = vehp[V_CMA] * alpha + vehp[V_CMQ] * qh + vehp[V_CMDE] * de
    cn = vehp[V_CNB] * beta + vehp[V_CNR] * rh + vehp[V_CNDR] * dr
    qbar = 0.5 * envp[E_RHO] * V * V
    qs = qbar * vehp[V_S]
    return qs * cx, qs * cy, qs * cz, qs * c * cl, qs * c * cmm, qs * c * cn, alpha, beta, V


@njit(cache=True)
def actuator_output(actp, xs, cmd, axis):
    """Eq. (14): delta = x + eps*delta_c with x the 2nd-order filter state; position-limited
    (axis 0, the aileron, by actp[A_MAXA]; 1, 2 by actp[A_MAX])."""
    lim = actp[A_MAXA] if axis == 0 else actp[A_MAX]
    d = xs + actp[A_EPS] * cmd
    return max(-lim, min(lim, d))


@njit(cache=True)
def deriv(t, y, n, seglen, tugpieces, tugscal, glx, glw, reelp, flowp, vehp, cablep, envp, actp,
          extm, cmd, dy, aux, T, wk):
    """dy/dt of the full system at time t.  ``seglen`` (n) holds the inner segment lengths;
    its last entry is ignored (the top length comes from the reel).  ``T`` receives the n
    tensions; ``aux`` (>= AUX_FIXED) receives diagnostic outputs; ``wk`` is workspace (n, WK_COLS; WK_COLS_UNILATERAL for the
    unilateral cable, cablep[C_TENSION] != 0: see :func:`_unilateral_tensions`).
    """
    tug = np.empty(31)
    tug_kinematics(tugpieces, tugscal, t, glx, glw, tug)
    rtop, Ld, Ldd = top_segment(reelp, seglen, n, t)
    broken = cablep[C_BROKEN] != 0.0
    ns = n                       # constrained segments: n, or n-1 for a broken cable (free top mass)
    if broken:
        rtop, Ld, Ldd = 0.0, 0.0, 0.0
        ns = n - 1
    turb = flowp.shape[0] > NFLOW and flowp[F_TURB] != 0.0
    mu = cablep[C_MU]
    g = envp[E_G]
    i6 = 6 * n
    q0 = y[i6]
    q1 = y[i6 + 1]
    q2 = y[i6 + 2]
    q3 = y[i6 + 3]
    qn = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    q0 /= qn
    q1 /= qn
    q2 /= qn
    q3 /= qn
    p = y[i6 + 4]
    q = y[i6 + 5]
    r = y[i6 + 6]
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = _quat_R(q0, q1, q2, q3)
    # ---- segment lengths, masses
    # wk columns: 0-2 e_s, 3 |d_s|, 4 mass_j, 5-7 F_j (external force on mass j), 8 rhs,
    # 9-11 d_s, 12-14 ddot_s, 15 r_s, 16 rdot_s, 17 rddot_s, 18-20 segment aero, 21-23 accel
    for s in range(n):
        if s == n - 1:
            wk[s, 15] = rtop
            wk[s, 16] = Ld
            wk[s, 17] = Ldd
        else:
            wk[s, 15] = seglen[s]
            wk[s, 16] = 0.0
            wk[s, 17] = 0.0
    for j in range(n):
        m = 0.5 * mu * wk[j, 15]
        if j > 0:
            m += 0.5 * mu * wk[j - 1, 15]
        else:
            m += vehp[V_M]
        wk[j, 4] = m
    # attachment point
    rhx = vehp[V_RHOX]
    rhy = vehp[V_RHOY]
    rhz = vehp[V_RHOZ]
    attx = y[0] + R00 * rhx + R01 * rhy + R02 * rhz
    atty = y[1] + R10 * rhx + R11 * rhy + R12 * rhz
    attz = y[2] + R20 * rhx + R21 * rhy + R22 * rhz
    wxr_x = q * rhz - r * rhy
    wxr_y = r * rhx - p * rhz
    wxr_z = p * rhy - q * rhx
    vattx = y[3 * n] + R00 * wxr_x + R01 * wxr_y + R02 * wxr_z
    vatty = y[3 * n + 1] + R10 * wxr_x + R11 * wxr_y + R12 * wxr_z
    vattz = y[3 * n + 2] + R20 * wxr_x + R21 * wxr_y + R22 * wxr_z
    # centripetal term of the attachment point: R (w x (w x rho))
    cx_ = q * wxr_z - r * wxr_y
    cy_ = r * wxr_x - p * wxr_z
    cz_ = p * wxr_y - q * wxr_x
    centx = R00 * cx_ + R01 * cy_ + R02 * cz_
    centy = R10 * cx_ + R11 * cy_ + R12 * cz_
    centz = R20 * cx_ + R21 * cy_ + R22 * cz_
    for s in range(ns):
        if s == 0:
            bx, by, bz = attx, atty, attz
            bvx, bvy, bvz = vattx, vatty, vattz
        else:
            bx = y[3 * s]
            by = y[3 * s + 1]
            bz = y[3 * s + 2]
            bvx = y[3 * n + 3 * s]
            bvy = y[3 * n + 3 * s + 1]
            bvz = y[3 * n + 3 * s + 2]
        if s == n - 1:
            ux, uy, uz = tug[18], tug[19], tug[20]
            uvx, uvy, uvz = tug[21], tug[22], tug[23]
        else:
            ux = y[3 * s + 3]
            uy = y[3 * s + 4]
            uz = y[3 * s + 5]
            uvx = y[3 * n + 3 * s + 3]
            uvy = y[3 * n + 3 * s + 4]
            uvz = y[3 * n + 3 * s + 5]
        dx = ux - bx
        dyy = uy - by
        dz = uz - bz
        dn = math.sqrt(dx * dx + dyy * dyy + dz * dz)
        if dn < 1e-300:        # coincident ends (only possible in free flight): any direction
            dx, dn = -1e-300, 1e-300
        wk[s, 0] = dx / dn
        wk[s, 1] = dyy / dn
        wk[s, 2] = dz / dn
        wk[s, 3] = dn
        wk[s, 9] = dx
        wk[s, 10] = dyy
        wk[s, 11] = dz
        ddx = uvx - bvx
        ddy = uvy - bvy
        ddz = uvz - bvz
        wk[s, 12] = ddx
        wk[s, 13] = ddy
        wk[s, 14] = ddz
        rs = wk[s, 15]
        # e . d_ddot = (r rddot + rdot^2 - |d_dot|^2) / |d|
        wk[s, 8] = (rs * wk[s, 17] + wk[s, 16] * wk[s, 16] - (ddx * ddx + ddy * ddy + ddz * ddz)) / dn
        # segment aero: wk 18-20 the share on the lower end, 21-23 the share on the upper end
        # (21-23 are reused for the tridiagonal system below, after the external forces are summed)
        if cablep[C_AERO] != 0.0:
            lump = cablep[C_LUMP]
            if lump == LUMP_MIDPOINT:
                ax_, ay_, az_ = _air_t(flowp, t, tug, turb, 0.5 * (bx + ux), 0.5 * (by + uy), 0.5 * (bz + uz))
                fax, fay, faz = _segment_aero(
                    cablep, envp, wk[s, 0], wk[s, 1], wk[s, 2],
                    0.5 * (bvx + uvx) - ax_, 0.5 * (bvy + uvy) - ay_, 0.5 * (bvz + uvz) - az_, rs)
                wk[s, 18] = 0.5 * fax
                wk[s, 19] = 0.5 * fay
                wk[s, 20] = 0.5 * faz
                wk[s, 21] = 0.5 * fax
                wk[s, 22] = 0.5 * fay
                wk[s, 23] = 0.5 * faz
            elif lump == LUMP_PAPER:
                ax_, ay_, az_ = _air_t(flowp, t, tug, turb, bx, by, bz)
                wk[s, 18], wk[s, 19], wk[s, 20] = _segment_aero(
                    cablep, envp, wk[s, 0], wk[s, 1], wk[s, 2], bvx - ax_, bvy - ay_, bvz - az_, rs)
                wk[s, 21] = 0.0
                wk[s, 22] = 0.0
                wk[s, 23] = 0.0
            else:
                ax_, ay_, az_ = _air_t(flowp, t, tug, turb, bx, by, bz)
                wk[s, 18], wk[s, 19], wk[s, 20] = _segment_aero(
                    cablep, envp, wk[s, 0], wk[s, 1], wk[s, 2], bvx - ax_, bvy - ay_, bvz - az_, 0.5 * rs)
                ax_, ay_, az_ = _air_t(flowp, t, tug, turb, ux, uy, uz)
                wk[s, 21], wk[s, 22], wk[s, 23] = _segment_aero(
                    cablep, envp, wk[s, 0], wk[s, 1], wk[s, 2], uvx - ax_, uvy - ay_, uvz - az_, 0.5 * rs)
        else:
            for i in range(18, 24):
                wk[s, i] = 0.0
    if broken:
        # no segment above the free end: no direction, constraint, or aero share
        for i in range(24):
            if i != 4 and not (15 <= i <= 17):
                wk[n - 1, i] = 0.0
    # the top segment's upper share acts on the tug at P
    ptx = wk[n - 1, 21]
    pty = wk[n - 1, 22]
    ptz = wk[n - 1, 23]
    # external forces on the masses: gravity + the aero shares of the adjacent segments
    for j in range(n):
        fx = wk[j, 18]
        fy = wk[j, 19]
        fz = wk[j, 20] + wk[j, 4] * g
        if j > 0:
            fx += wk[j - 1, 21]
            fy += wk[j - 1, 22]
            fz += wk[j - 1, 23]
        wk[j, 5] = fx
        wk[j, 6] = fy
        wk[j, 7] = fz
    # vehicle aerodynamics at the c.g. (or, wake strips, the span mean and the wash roll rate)
    p_aero = p
    if flowp[F_MODEL] != 0.0 and vehp[V_NSTRIP] > 1.0:
        air0, air1, air2, p_wash = _wake_strips(flowp, t, tug, turb, vehp, y[0], y[1], y[2], R01, R11, R21,
                                                R02, R12, R22)
        p_aero = p + p_wash
    else:
        air0, air1, air2 = _air_t(flowp, t, tug, turb, y[0], y[1], y[2])
    rvx = y[3 * n] - air0
    rvy = y[3 * n + 1] - air1
    rvz = y[3 * n + 2] - air2
    ub = R00 * rvx + R10 * rvy + R20 * rvz
    vb = R01 * rvx + R11 * rvy + R21 * rvz
    wb = R02 * rvx + R12 * rvy + R22 * rvz
    ia = i6 + 7
    da = actuator_output(actp, y[ia], cmd[0], 0)
    de = actuator_output(actp, y[ia + 1], cmd[1], 1)
    dr = actuator_output(actp, y[ia + 2], cmd[2], 2)
    Fab_x, Fab_y, Fab_z, MA_x, MA_y, MA_z, v_alpha, v_beta, v_V = _vehicle_aero(
        vehp, envp, ub, vb, wb, p_aero, q, r, da, de, dr)
    Fab_x += vehp[V_THRUST]
    wk[0, 5] += R00 * Fab_x + R01 * Fab_y + R02 * Fab_z
    wk[0, 6] += R10 * Fab_x + R11 * Fab_y + R12 * Fab_z
    wk[0, 7] += R20 * Fab_x + R21 * Fab_y + R22 * Fab_z
    Ix = vehp[V_IX]
    Iy = vehp[V_IY]
    Iz = vehp[V_IZ]
    # M0 = M_A + M_ext - w x I w  (body)
    M0x = MA_x + extm[0] - (q * Iz * r - r * Iy * q)
    M0y = MA_y + extm[1] - (r * Ix * p - p * Iz * r)
    M0z = MA_z + extm[2] - (p * Iy * q - q * Ix * p)
    k0x = M0x / Ix
    k0y = M0y / Iy
    k0z = M0z / Iz
    # R (I^-1 M0 x rho)
    tx = k0y * rhz - k0z * rhy
    ty = k0z * rhx - k0x * rhz
    tz = k0x * rhy - k0y * rhx
    m0 = wk[0, 4]
    G0x = wk[0, 5] / m0 + R00 * tx + R01 * ty + R02 * tz + centx
    G0y = wk[0, 6] / m0 + R10 * tx + R11 * ty + R12 * tz + centy
    G0z = wk[0, 7] / m0 + R20 * tx + R21 * ty + R22 * tz + centz
    # e_0 in body, rho x f, effective inverse mass
    e0x = wk[0, 0]
    e0y = wk[0, 1]
    e0z = wk[0, 2]
    fbx = R00 * e0x + R10 * e0y + R20 * e0z
    fby = R01 * e0x + R11 * e0y + R21 * e0z
    fbz = R02 * e0x + R12 * e0y + R22 * e0z
    cfx = rhy * fbz - rhz * fby
    cfy = rhz * fbx - rhx * fbz
    cfz = rhx * fby - rhy * fbx
    invm0 = 1.0 / m0 + cfx * cfx / Ix + cfy * cfy / Iy + cfz * cfz / Iz
    # ---- tridiagonal system  Dg_s T_s + Lo_s T_{s-1} + Up_s T_{s+1} = b_s
    # (stored in wk columns 21..23 temporarily: 21 diag, 22 lower, 23 upper; b in T)
    # (broken cable: rows 0..n-2; row n-2's upper end is the free mass n-1, e_{n-1} = 0 so Up = 0)
    for s in range(ns):
        ex = wk[s, 0]
        ey = wk[s, 1]
        ez = wk[s, 2]
        # upper end known acceleration part
        if s == n - 1:
            aux_u = ex * tug[24] + ey * tug[25] + ez * tug[26]
            diag = 0.0
            up = 0.0
        else:
            mu1 = wk[s + 1, 4]
            aux_u = (ex * wk[s + 1, 5] + ey * wk[s + 1, 6] + ez * wk[s + 1, 7]) / mu1
            diag = 1.0 / mu1
            up = -(ex * wk[s + 1, 0] + ey * wk[s + 1, 1] + ez * wk[s + 1, 2]) / mu1
        if s == 0:
            aux_b = ex * G0x + ey * G0y + ez * G0z
            diag += invm0
            lo = 0.0
        else:
            ms = wk[s, 4]
            aux_b = (ex * wk[s, 5] + ey * wk[s, 6] + ez * wk[s, 7]) / ms
            diag += 1.0 / ms
            lo = -(ex * wk[s - 1, 0] + ey * wk[s - 1, 1] + ez * wk[s - 1, 2]) / ms
        wk[s, 21] = diag
        wk[s, 22] = lo
        wk[s, 23] = up
        T[s] = -wk[s, 8] + aux_u - aux_b
    if broken:
        T[n - 1] = 0.0
    if cablep[C_TENSION] != 0.0:
        # unilateral: T >= 0, a slack or separating segment carries none (complementarity)
        _unilateral_tensions(y, n, tug, vattx, vatty, vattz, cablep, envp, T, wk)
    else:
        # Thomas algorithm (forward sweep in place)
        for s in range(1, ns):
            w = wk[s, 22] / wk[s - 1, 21]
            wk[s, 21] -= w * wk[s - 1, 23]
            T[s] -= w * T[s - 1]
        T[ns - 1] /= wk[ns - 1, 21]
        for s in range(ns - 2, -1, -1):
            T[s] = (T[s] - wk[s, 23] * T[s + 1]) / wk[s, 21]
    if cablep[C_ATTACHED] == 0.0:
        # free flight (no cable): no constraint forces
        for s in range(n):
            T[s] = 0.0
    # ---- accelerations
    for j in range(n):
        fx = wk[j, 5] + T[j] * wk[j, 0]
        fy = wk[j, 6] + T[j] * wk[j, 1]
        fz = wk[j, 7] + T[j] * wk[j, 2]
        if j > 0:
            fx -= T[j - 1] * wk[j - 1, 0]
            fy -= T[j - 1] * wk[j - 1, 1]
            fz -= T[j - 1] * wk[j - 1, 2]
        mj = wk[j, 4]
        dy[3 * j] = y[3 * n + 3 * j]
        dy[3 * j + 1] = y[3 * n + 3 * j + 1]
        dy[3 * j + 2] = y[3 * n + 3 * j + 2]
        dy[3 * n + 3 * j] = fx / mj
        dy[3 * n + 3 * j + 1] = fy / mj
        dy[3 * n + 3 * j + 2] = fz / mj
    # vehicle rotation, Eq. (7) with the tension moment rho x (R^T T_0 e_0)
    T0 = T[0]
    Mx = M0x + T0 * cfx
    My = M0y + T0 * cfy
    Mz = M0z + T0 * cfz
    pd = Mx / Ix
    qd = My / Iy
    rd = Mz / Iz
    dy[i6] = 0.5 * (-q1 * p - q2 * q - q3 * r)
    dy[i6 + 1] = 0.5 * (q0 * p + q2 * r - q3 * q)
    dy[i6 + 2] = 0.5 * (q0 * q - q1 * r + q3 * p)
    dy[i6 + 3] = 0.5 * (q0 * r + q1 * q - q2 * p)
    dy[i6 + 4] = pd
    dy[i6 + 5] = qd
    dy[i6 + 6] = rd
    # actuators: x'' = w^2 (K c - x) - 2 zeta w x', command position-limited, rate-limited state
    wa = actp[A_W]
    za = actp[A_Z]
    rl = actp[A_RATE]
    for i in range(3):
        lim = actp[A_MAXA] if i == 0 else actp[A_MAX]
        c = max(-lim, min(lim, cmd[i]))
        x = y[ia + i]
        xd = y[ia + 3 + i]
        dy[ia + i] = max(-rl, min(rl, xd))
        dy[ia + 3 + i] = wa * wa * (actp[A_K] * c - x) - 2.0 * za * wa * xd
    if aux.shape[0] >= AUX_FIXED:
        aux[X_ALPHA] = v_alpha
        aux[X_BETA] = v_beta
        aux[X_VA] = v_V
        aux[X_FAERO], aux[X_FAERO + 1], aux[X_FAERO + 2] = Fab_x, Fab_y, Fab_z
        aux[X_MAERO], aux[X_MAERO + 1], aux[X_MAERO + 2] = MA_x, MA_y, MA_z
        aux[X_AIR], aux[X_AIR + 1], aux[X_AIR + 2] = air0, air1, air2
        for i in range(3):
            aux[X_ACC0 + i] = dy[3 * n + i]
            aux[X_PPOS + i] = tug[18 + i]
            aux[X_PVEL + i] = tug[21 + i]
            # force on the tug: -T e_top plus the P-end share of the top segment's aero
            aux[X_FTUG + i] = -T[n - 1] * wk[n - 1, i] + (ptx if i == 0 else (pty if i == 1 else ptz))
            aux[X_FVEH + i] = T[0] * wk[0, i]
        aux[X_WDOT] = pd
        aux[X_WDOT + 1] = qd
        aux[X_WDOT + 2] = rd
        aux[X_DEFL] = da
        aux[X_DEFL + 1] = de
        aux[X_DEFL + 2] = dr
        aux[X_RTOP] = rtop
        aux[X_RTOP + 1] = Ld
        aux[X_RTOP + 2] = Ldd
        aux[X_MTOP] = wk[n - 1, 4]
        aux[X_ATT] = attx
        aux[X_ATT + 1] = atty
        aux[X_ATT + 2] = attz


@njit(cache=True)
def _lcp_tridiag(dg, lo, up, q, cand, act, ztol, wtol, z, w, cd, cb, n, maxit):
    """Linear complementarity problem of a symmetric positive-definite tridiagonal K (diagonal
    ``dg``, ``lo[s]`` couples row s to s-1, ``up[s]`` to s+1; the inputs are not modified):

        z_s >= -ztol_s,  w_s = (K z - q)_s >= -wtol_s,  z_s w_s = 0   for cand_s != 0;  z_s = 0 else.

    Block principal pivoting (Judice & Pires 1994): every infeasible index changes sides while
    their count falls, at most 3 passes without progress, then Murty's single exchange of the
    largest infeasible index (finite for a P-matrix, which K is).  One pass = one O(n) Thomas
    solve of the active rows; an inactive row is z_s = 0, so the chain splits into independent
    tridiagonal sub-chains.  With all candidates active and z >= 0 the first pass is exactly the
    bilateral solve.  ``act``: initial active set in, final out (1.0/0.0).  ``w`` holds w_s of
    the inactive candidates.  Returns the number of passes, negated if ``maxit`` passes did not
    reach a consistent set (z, act: the last pass)."""
    best = n + 1
    backup = 3
    for it in range(maxit):
        for s in range(n):
            if act[s] != 0.0:
                cd[s] = dg[s]
                cb[s] = q[s]
            else:
                cd[s] = 1.0
                cb[s] = 0.0
        for s in range(1, n):
            if act[s] != 0.0 and act[s - 1] != 0.0:
                f = lo[s] / cd[s - 1]
                cd[s] -= f * up[s - 1]
                cb[s] -= f * cb[s - 1]
        z[n - 1] = cb[n - 1] / cd[n - 1]
        for s in range(n - 2, -1, -1):
            if act[s] != 0.0 and act[s + 1] != 0.0:
                z[s] = (cb[s] - up[s] * z[s + 1]) / cd[s]
            else:
                z[s] = cb[s] / cd[s]
        ninf = 0
        last = -1
        for s in range(n):
            w[s] = 0.0
            if cand[s] == 0.0:
                continue
            if act[s] != 0.0:
                if z[s] < -ztol[s]:
                    ninf += 1
                    last = s
            else:
                ws = -q[s]
                if s > 0:
                    ws += lo[s] * z[s - 1]
                if s < n - 1:
                    ws += up[s] * z[s + 1]
                w[s] = ws
                if ws < -wtol[s]:
                    ninf += 1
                    last = s
        if ninf == 0:
            return it + 1
        if ninf < best or backup > 0:
            if ninf < best:
                best = ninf
                backup = 3
            else:
                backup -= 1
            for s in range(n):
                if cand[s] == 0.0:
                    continue
                if act[s] != 0.0:
                    if z[s] < -ztol[s]:
                        act[s] = 0.0
                elif w[s] < -wtol[s]:
                    act[s] = 1.0
        else:
            act[last] = 0.0 if act[last] != 0.0 else 1.0
    return -maxit


@njit(cache=True)
def _unilateral_tensions(y, n, tug, vattx, vatty, vattz, cablep, envp, T, wk):
    """deriv's tensions for the unilateral cable.  On entry wk holds deriv's columns (0-23:
    the segment geometry, the tridiagonal system in 21-23) and T its right-hand side q.
    Classification (C_TENSION = 1; with 2 the one in wk[:, WK_TAUT] is used): a segment is taut
    when |d_s| >= (1 - SLACK_TOL) r_s and it is not separating (d.d' - r r' >= -SEP_TOL r
    (|v_lower| + |v_upper|)); a slack one has T_s = 0.  The taut ones solve the LCP
    T >= 0, K T - q >= 0 (the segment does not lengthen), T (K T - q) = 0."""
    if wk.shape[1] < WK_COLS_UNILATERAL:
        raise ValueError("unilateral tension model: deriv's workspace needs WK_COLS_UNILATERAL columns")
    ns = n - 1 if cablep[C_BROKEN] != 0.0 else n      # a broken cable: segments 0..n-2
    if cablep[C_TENSION] == 1.0:
        for s in range(ns):
            rs = wk[s, 15]
            taut = wk[s, 3] >= rs * (1.0 - SLACK_TOL)
            if taut:
                c = wk[s, 9] * wk[s, 12] + wk[s, 10] * wk[s, 13] + wk[s, 11] * wk[s, 14] - rs * wk[s, 16]
                if s == 0:
                    bvx, bvy, bvz = vattx, vatty, vattz
                else:
                    bvx, bvy, bvz = y[3 * n + 3 * s], y[3 * n + 3 * s + 1], y[3 * n + 3 * s + 2]
                if s == n - 1:
                    uvx, uvy, uvz = tug[21], tug[22], tug[23]
                else:
                    uvx, uvy, uvz = y[3 * n + 3 * s + 3], y[3 * n + 3 * s + 4], y[3 * n + 3 * s + 5]
                vs = math.sqrt(bvx * bvx + bvy * bvy + bvz * bvz) + math.sqrt(uvx * uvx + uvy * uvy + uvz * uvz)
                if c < -SEP_TOL * rs * vs:
                    taut = False
            wk[s, WK_TAUT] = 1.0 if taut else 0.0
    ws = np.empty((12, n))
    dg = ws[0]
    lo = ws[1]
    up = ws[2]
    q = ws[3]
    cand = ws[4]
    act = ws[5]
    ztol = ws[6]
    wtol = ws[7]
    z = ws[8]
    w = ws[9]
    cd = ws[10]
    cb = ws[11]
    tscale = 0.0
    for s in range(ns):
        dg[s] = wk[s, 21]
        lo[s] = wk[s, 22]
        up[s] = wk[s, 23]
        q[s] = T[s]
        cand[s] = wk[s, WK_TAUT]
        act[s] = cand[s]
        if cand[s] != 0.0:
            a = abs(q[s]) / dg[s]
            if a > tscale:
                tscale = a
    tscale += 1e-12                    # N: round-off floor of a chain in free fall (all q ~ 0)
    for s in range(ns):
        ztol[s] = LCP_TOL * tscale
        wtol[s] = LCP_TOL * (abs(q[s]) + dg[s] * tscale)
    res = _lcp_tridiag(dg, lo, up, q, cand, act, ztol, wtol, z, w, cd, cb, ns, 4 * n + 20)
    for s in range(ns):
        T[s] = z[s] if z[s] > ztol[s] else 0.0
    if ns < n:
        T[n - 1] = 0.0
    wk[0, WK_LCP] = res


@njit(cache=True)
def _tridiag_solve(dg, lo, up, b, n):
    for s in range(1, n):
        w = lo[s] / dg[s - 1]
        dg[s] -= w * up[s - 1]
        b[s] -= w * b[s - 1]
    b[n - 1] /= dg[n - 1]
    for s in range(n - 2, -1, -1):
        b[s] = (b[s] - up[s] * b[s + 1]) / dg[s]


PROJ_TOL = 1e-13   # relative segment-length error at which the position projection stops


@njit(cache=True)
def project(t, y, n, seglen, tugpieces, tugscal, glx, glw, reelp, vehp, cablep, iters):
    """Mass-weighted projection of positions then velocities onto the segment constraints.

    Positions: Gauss-Newton on g_s = |d_s|^2 - r_s^2 with dX = W J^T lambda; velocities:
    d_s . d_dot_s = r_s rdot_s with dV = W J^T mu.  The vehicle is moved in translation only
    (its attachment offset is held rigid), which is a valid (positive-definite) metric.
    Gauss-Newton stops after ``iters`` corrections, or once the largest relative length error
    is below PROJ_TOL, or when a correction no longer divides it by 10 (the round-off floor,
    ~eps |X| / r_s, is reached: far from the origin it exceeds PROJ_TOL).  After an RK4 step
    one correction is the rule (the error is quadratic in the drift).
    Returns the max relative length error after projection.  The unilateral cable
    (cablep[C_TENSION] != 0) is projected by :func:`project_unilateral`.
    """
    if cablep[C_TENSION] != 0.0:
        return project_unilateral(t, y, n, seglen, tugpieces, tugscal, glx, glw, reelp, vehp, cablep, iters,
                                  np.ones(n), np.zeros(6))
    tug = np.empty(31)
    tug_kinematics(tugpieces, tugscal, t, glx, glw, tug)
    rtop, Ld, Ldd = top_segment(reelp, seglen, n, t)
    ns = n
    if cablep[C_BROKEN] != 0.0:      # broken cable: segments 0..n-2, mass n-1 free
        rtop, Ld = 0.0, 0.0
        ns = n - 1
    mu = cablep[C_MU]
    i6 = 6 * n
    q0, q1, q2, q3 = y[i6], y[i6 + 1], y[i6 + 2], y[i6 + 3]
    qn = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    y[i6] = q0 / qn
    y[i6 + 1] = q1 / qn
    y[i6 + 2] = q2 / qn
    y[i6 + 3] = q3 / qn
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = _quat_R(y[i6], y[i6 + 1], y[i6 + 2], y[i6 + 3])
    rhx, rhy, rhz = vehp[V_RHOX], vehp[V_RHOY], vehp[V_RHOZ]
    ox = R00 * rhx + R01 * rhy + R02 * rhz
    oy = R10 * rhx + R11 * rhy + R12 * rhz
    oz = R20 * rhx + R21 * rhy + R22 * rhz
    p = y[i6 + 4]
    qq = y[i6 + 5]
    r = y[i6 + 6]
    wrx = qq * rhz - r * rhy
    wry = r * rhx - p * rhz
    wrz = p * rhy - qq * rhx
    ovx = R00 * wrx + R01 * wry + R02 * wrz
    ovy = R10 * wrx + R11 * wry + R12 * wrz
    ovz = R20 * wrx + R21 * wry + R22 * wrz
    # one workspace, rows: 0-2 d_s, 3 |d_s|^2, 4 diag, 5 lower, 6 upper, 7 rhs, 8 r_s, 9 1/m_j
    ws = np.empty((10, n))
    dX = ws[0]
    dY = ws[1]
    dZ = ws[2]
    dd = ws[3]
    dg = ws[4]
    lo = ws[5]
    up = ws[6]
    b = ws[7]
    rs = ws[8]
    wgt = ws[9]
    for s in range(n):
        rs[s] = seglen[s] if s < n - 1 else rtop
    for j in range(n):
        m = 0.5 * mu * rs[j]
        if j > 0:
            m += 0.5 * mu * rs[j - 1]
        else:
            m += vehp[V_M]
        wgt[j] = 1.0 / m
    if ns < n:                       # no segment above the free end: no correction term
        dX[n - 1] = 0.0
        dY[n - 1] = 0.0
        dZ[n - 1] = 0.0
        b[n - 1] = 0.0
    err = 0.0
    prev = math.inf
    for it in range(iters + 1):
        err = 0.0
        for s in range(ns):
            if s == 0:
                bx, by, bz = y[0] + ox, y[1] + oy, y[2] + oz
            else:
                bx, by, bz = y[3 * s], y[3 * s + 1], y[3 * s + 2]
            if s == n - 1:
                ux, uy, uz = tug[18], tug[19], tug[20]
            else:
                ux, uy, uz = y[3 * s + 3], y[3 * s + 4], y[3 * s + 5]
            ex = ux - bx
            ey = uy - by
            ez = uz - bz
            dX[s] = ex
            dY[s] = ey
            dZ[s] = ez
            d2 = ex * ex + ey * ey + ez * ez
            dd[s] = d2
            b[s] = -(d2 - rs[s] * rs[s])
            e = abs(math.sqrt(d2) - rs[s]) / rs[s]
            if e > err:
                err = e
        if it == iters or err < PROJ_TOL or err > 0.1 * prev:
            break
        prev = err
        for s in range(ns):
            wu = wgt[s + 1] if s < n - 1 else 0.0
            dg[s] = 4.0 * dd[s] * (wgt[s] + wu)
            lo[s] = 0.0
            up[s] = 0.0
            if s > 0:
                lo[s] = -4.0 * (dX[s] * dX[s - 1] + dY[s] * dY[s - 1] + dZ[s] * dZ[s - 1]) * wgt[s]
            if s < n - 1:
                up[s] = -4.0 * (dX[s] * dX[s + 1] + dY[s] * dY[s + 1] + dZ[s] * dZ[s + 1]) * wgt[s + 1]
        _tridiag_solve(dg, lo, up, b, ns)
        # dX_j = w_j (J^T lam)_j with dg_s/dX_{s+1} = 2 d_s, dg_s/dX_s = -2 d_s
        for j in range(n):
            cx = -2.0 * b[j] * dX[j]
            cy = -2.0 * b[j] * dY[j]
            cz = -2.0 * b[j] * dZ[j]
            if j > 0:
                cx += 2.0 * b[j - 1] * dX[j - 1]
                cy += 2.0 * b[j - 1] * dY[j - 1]
                cz += 2.0 * b[j - 1] * dZ[j - 1]
            y[3 * j] += wgt[j] * cx
            y[3 * j + 1] += wgt[j] * cy
            y[3 * j + 2] += wgt[j] * cz
    # velocities (with the d_s of the last position pass)
    for s in range(ns):
        if s == 0:
            bvx, bvy, bvz = y[3 * n] + ovx, y[3 * n + 1] + ovy, y[3 * n + 2] + ovz
        else:
            bvx, bvy, bvz = y[3 * n + 3 * s], y[3 * n + 3 * s + 1], y[3 * n + 3 * s + 2]
        if s == n - 1:
            uvx, uvy, uvz = tug[21], tug[22], tug[23]
            rd = Ld
        else:
            uvx, uvy, uvz = y[3 * n + 3 * s + 3], y[3 * n + 3 * s + 4], y[3 * n + 3 * s + 5]
            rd = 0.0
        b[s] = -((uvx - bvx) * dX[s] + (uvy - bvy) * dY[s] + (uvz - bvz) * dZ[s] - rs[s] * rd)
        wu = wgt[s + 1] if s < n - 1 else 0.0
        dg[s] = dd[s] * (wgt[s] + wu)
        lo[s] = 0.0
        up[s] = 0.0
        if s > 0:
            lo[s] = -(dX[s] * dX[s - 1] + dY[s] * dY[s - 1] + dZ[s] * dZ[s - 1]) * wgt[s]
        if s < n - 1:
            up[s] = -(dX[s] * dX[s + 1] + dY[s] * dY[s + 1] + dZ[s] * dZ[s + 1]) * wgt[s + 1]
    _tridiag_solve(dg, lo, up, b, ns)
    for j in range(n):
        cx = -b[j] * dX[j]
        cy = -b[j] * dY[j]
        cz = -b[j] * dZ[j]
        if j > 0:
            cx += b[j - 1] * dX[j - 1]
            cy += b[j - 1] * dY[j - 1]
            cz += b[j - 1] * dZ[j - 1]
        y[3 * n + 3 * j] += wgt[j] * cx
        y[3 * n + 3 * j + 1] += wgt[j] * cy
        y[3 * n + 3 * j + 2] += wgt[j] * cz
    return err


@njit(cache=True)
def project_unilateral(t, y, n, seglen, tugpieces, tugscal, glx, glw, reelp, vehp, cablep, iters, held, stats):
    """:func:`project` for the unilateral cable: |d_s| <= r_s, and a taut segment does not lengthen.

    ``held`` (n): 1.0 for the segments that carried tension at the step's last derivative
    evaluation.  They are constraints as in the bilateral cable (their drift is removed both
    ways: the RK4 drift of a segment under a large tension exceeds any velocity tolerance).
    The others are unilateral:
    positions: Gauss-Newton on g_s = |d_s|^2 - r_s^2; each correction dX = -W J^T z solves the
    LCP z_s >= 0 (z pulls only; free sign for a held segment), g_s - (K z)_s <= 0, complementary:
    a slack segment that came out longer than r_s is pulled back onto r_s;
    velocities, for the segments taut after that (held, or |d_s| >= (1 - SLACK_TOL) r_s): the LCP
    of the impulses z_s >= 0 with c_s = d_s . d_s' - r_s r_s' <= 0 afterwards, complementary:
    the inelastic snap.  It is the mass-weighted projection of the velocities onto a convex
    cone (a subspace for the held ones; with P at rest and the reel stopped), so kinetic
    energy can only be lost.  With every segment held the arithmetic is that of :func:`project`.
    stats[2] counts LCPs that did not converge, stats[4] the projections with a snap (a segment
    not held pulled taut by an impulse), stats[5] the largest snap impulse (N s).  Returns the
    max relative length error (held segments both ways, the others only longer than r_s).
    """
    tug = np.empty(31)
    tug_kinematics(tugpieces, tugscal, t, glx, glw, tug)
    rtop, Ld, Ldd = top_segment(reelp, seglen, n, t)
    ns = n
    if cablep[C_BROKEN] != 0.0:      # broken cable: segments 0..n-2, mass n-1 free
        rtop, Ld = 0.0, 0.0
        ns = n - 1
    mu = cablep[C_MU]
    i6 = 6 * n
    q0, q1, q2, q3 = y[i6], y[i6 + 1], y[i6 + 2], y[i6 + 3]
    qn = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    y[i6] = q0 / qn
    y[i6 + 1] = q1 / qn
    y[i6 + 2] = q2 / qn
    y[i6 + 3] = q3 / qn
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = _quat_R(y[i6], y[i6 + 1], y[i6 + 2], y[i6 + 3])
    rhx, rhy, rhz = vehp[V_RHOX], vehp[V_RHOY], vehp[V_RHOZ]
    ox = R00 * rhx + R01 * rhy + R02 * rhz
    oy = R10 * rhx + R11 * rhy + R12 * rhz
    oz = R20 * rhx + R21 * rhy + R22 * rhz
    p = y[i6 + 4]
    qq = y[i6 + 5]
    r = y[i6 + 6]
    wrx = qq * rhz - r * rhy
    wry = r * rhx - p * rhz
    wrz = p * rhy - qq * rhx
    ovx = R00 * wrx + R01 * wry + R02 * wrz
    ovy = R10 * wrx + R11 * wry + R12 * wrz
    ovz = R20 * wrx + R21 * wry + R22 * wrz
    # rows: 0-2 d_s, 3 |d_s|^2, 4 diag, 5 lower, 6 upper, 7 solution, 8 r_s, 9 1/m_j,
    # 10 q, 11 candidate, 12 active, 13 ztol, 14 wtol, 15 w, 16-17 LCP scratch
    ws = np.empty((18, n))
    dX = ws[0]
    dY = ws[1]
    dZ = ws[2]
    dd = ws[3]
    dg = ws[4]
    lo = ws[5]
    up = ws[6]
    b = ws[7]
    rs = ws[8]
    wgt = ws[9]
    qv = ws[10]
    cand = ws[11]
    act = ws[12]
    ztol = ws[13]
    wtol = ws[14]
    wv = ws[15]
    cd = ws[16]
    cb = ws[17]
    maxit = 4 * n + 20
    for s in range(n):
        rs[s] = seglen[s] if s < n - 1 else rtop
    for j in range(n):
        m = 0.5 * mu * rs[j]
        if j > 0:
            m += 0.5 * mu * rs[j - 1]
        else:
            m += vehp[V_M]
        wgt[j] = 1.0 / m
    if ns < n:                       # no segment above the free end: no correction term
        dX[n - 1] = 0.0
        dY[n - 1] = 0.0
        dZ[n - 1] = 0.0
        b[n - 1] = 0.0
    err = 0.0
    prev = math.inf
    for it in range(iters + 1):
        err = 0.0
        for s in range(ns):
            if s == 0:
                bx, by, bz = y[0] + ox, y[1] + oy, y[2] + oz
            else:
                bx, by, bz = y[3 * s], y[3 * s + 1], y[3 * s + 2]
            if s == n - 1:
                ux, uy, uz = tug[18], tug[19], tug[20]
            else:
                ux, uy, uz = y[3 * s + 3], y[3 * s + 4], y[3 * s + 5]
            ex = ux - bx
            ey = uy - by
            ez = uz - bz
            dX[s] = ex
            dY[s] = ey
            dZ[s] = ez
            d2 = ex * ex + ey * ey + ez * ez
            dd[s] = d2
            qv[s] = d2 - rs[s] * rs[s]
            cand[s] = 1.0
            ln = math.sqrt(d2)
            if held[s] != 0.0:
                act[s] = 1.0
                e = abs(ln - rs[s]) / rs[s]
            else:
                act[s] = 1.0 if ln >= rs[s] * (1.0 - SLACK_TOL) else 0.0
                e = (ln - rs[s]) / rs[s]
            if e > err:
                err = e
        if it == iters or err < PROJ_TOL or err > 0.1 * prev:
            break
        prev = err
        for s in range(ns):
            wu = wgt[s + 1] if s < n - 1 else 0.0
            dg[s] = 4.0 * dd[s] * (wgt[s] + wu)
            lo[s] = 0.0
            up[s] = 0.0
            if s > 0:
                lo[s] = -4.0 * (dX[s] * dX[s - 1] + dY[s] * dY[s - 1] + dZ[s] * dZ[s - 1]) * wgt[s]
            if s < n - 1:
                up[s] = -4.0 * (dX[s] * dX[s + 1] + dY[s] * dY[s + 1] + dZ[s] * dZ[s + 1]) * wgt[s + 1]
            ztol[s] = math.inf if held[s] != 0.0 else 2.0 * PROJ_TOL * rs[s] * rs[s] / dg[s]
            wtol[s] = 2.0 * PROJ_TOL * rs[s] * rs[s]
        res = _lcp_tridiag(dg, lo, up, qv, cand, act, ztol, wtol, b, wv, cd, cb, ns, maxit)
        if res < 0:
            stats[2] += 1.0
        for j in range(n):
            b[j] = -b[j]
        # dX_j = w_j (J^T lam)_j with dg_s/dX_{s+1} = 2 d_s, dg_s/dX_s = -2 d_s
        for j in range(n):
            cx = -2.0 * b[j] * dX[j]
            cy = -2.0 * b[j] * dY[j]
            cz = -2.0 * b[j] * dZ[j]
            if j > 0:
                cx += 2.0 * b[j - 1] * dX[j - 1]
                cy += 2.0 * b[j - 1] * dY[j - 1]
                cz += 2.0 * b[j - 1] * dZ[j - 1]
            y[3 * j] += wgt[j] * cx
            y[3 * j + 1] += wgt[j] * cy
            y[3 * j + 2] += wgt[j] * cz
    # velocities (with the d_s of the last position pass), taut segments only
    for s in range(ns):
        if s == 0:
            bvx, bvy, bvz = y[3 * n] + ovx, y[3 * n + 1] + ovy, y[3 * n + 2] + ovz
        else:
            bvx, bvy, bvz = y[3 * n + 3 * s], y[3 * n + 3 * s + 1], y[3 * n + 3 * s + 2]
        if s == n - 1:
            uvx, uvy, uvz = tug[21], tug[22], tug[23]
            rd = Ld
        else:
            uvx, uvy, uvz = y[3 * n + 3 * s + 3], y[3 * n + 3 * s + 4], y[3 * n + 3 * s + 5]
            rd = 0.0
        c0 = (uvx - bvx) * dX[s] + (uvy - bvy) * dY[s] + (uvz - bvz) * dZ[s] - rs[s] * rd
        qv[s] = c0
        wu = wgt[s + 1] if s < n - 1 else 0.0
        dg[s] = dd[s] * (wgt[s] + wu)
        lo[s] = 0.0
        up[s] = 0.0
        if s > 0:
            lo[s] = -(dX[s] * dX[s - 1] + dY[s] * dY[s - 1] + dZ[s] * dZ[s - 1]) * wgt[s]
        if s < n - 1:
            up[s] = -(dX[s] * dX[s + 1] + dY[s] * dY[s + 1] + dZ[s] * dZ[s + 1]) * wgt[s + 1]
        vs = math.sqrt(bvx * bvx + bvy * bvy + bvz * bvz) + math.sqrt(uvx * uvx + uvy * uvy + uvz * uvz)
        cband = SEP_TOL * rs[s] * vs
        taut = held[s] != 0.0 or math.sqrt(dd[s]) >= rs[s] * (1.0 - SLACK_TOL)
        cand[s] = 1.0 if taut else 0.0
        act[s] = 1.0 if (taut and (held[s] != 0.0 or c0 >= -cband)) else 0.0
        ztol[s] = math.inf if held[s] != 0.0 else 2.0 * (cband + 1e-15 * rs[s]) / dg[s]
        wtol[s] = LCP_TOL * rs[s] * vs + 1e-15 * rs[s]
    res = _lcp_tridiag(dg, lo, up, qv, cand, act, ztol, wtol, b, wv, cd, cb, ns, maxit)
    if res < 0:
        stats[2] += 1.0
    snap = 0.0
    for j in range(n):
        if held[j] == 0.0 and b[j] > 0.0:
            imp = b[j] * math.sqrt(dd[j])      # the impulse of a segment that snapped taut (N s)
            if imp > snap:
                snap = imp
        b[j] = -b[j]
    if snap > 0.0:
        stats[4] += 1.0
        if snap > stats[5]:
            stats[5] = snap
    for j in range(n):
        cx = -b[j] * dX[j]
        cy = -b[j] * dY[j]
        cz = -b[j] * dZ[j]
        if j > 0:
            cx += b[j - 1] * dX[j - 1]
            cy += b[j - 1] * dY[j - 1]
            cz += b[j - 1] * dZ[j - 1]
        y[3 * n + 3 * j] += wgt[j] * cx
        y[3 * n + 3 * j + 1] += wgt[j] * cy
        y[3 * n + 3 * j + 2] += wgt[j] * cz
    return err


@njit(cache=True)
def _lcp_stats(wk, T, n, stats):
    """Unilateral bookkeeping after a deriv call: stats[0] += 1 if its LCP did not converge,
    stats[1] = max LCP passes; returns the number of segments with T = 0."""
    res = wk[0, WK_LCP]
    if res < 0.0:
        stats[0] += 1.0
    elif res > stats[1]:
        stats[1] = res
    k = 0
    for s in range(n):
        if T[s] == 0.0:
            k += 1
    return k


@njit(cache=True)
def integrate(t0, y, n, seglen, nsteps, h, method, do_project, r_lo, r_hi,
              tugpieces, tugscal, glx, glw, reelp, flowp, vehp, cablep, envp, actp, extm, cmd, stats):
    """Advance y in place by up to ``nsteps`` fixed steps of size h (method 0 RK4, 1 Euler).

    Stops early (returning the steps taken) once the top segment leaves [r_lo, r_hi], so the
    caller can add or remove a mass.  Returns (steps_taken, max projection residual).
    Unilateral cable: the segments are classified (taut / slack) once per step, at its start
    (stage 1); RK4 stages 2-4 keep that classification and solve the LCP of the taut ones (a
    slack segment that comes out too long is snapped taut by the projection after the step).
    ``stats`` (6): [0] deriv LCPs not converged, [1] most LCP passes in one evaluation,
    [2] projection LCPs not converged, [3] most segments without tension at a step start,
    [4] steps ending with a snap, [5] largest snap impulse (N s); untouched by the bilateral
    cable.
    """
    m = y.shape[0]
    k1 = np.empty(m)
    k2 = np.empty(m)
    k3 = np.empty(m)
    k4 = np.empty(m)
    yt = np.empty(m)
    aux = np.empty(0)
    T = np.empty(n)
    uni = cablep[C_TENSION] != 0.0
    wk = np.empty((n, WK_COLS_UNILATERAL if uni else WK_COLS))
    cpf = cablep
    held = np.zeros(n)
    if uni:
        cpf = cablep.copy()
        cpf[C_TENSION] = 2.0          # stages 2-4: the classification of stage 1
    inner = inner_length(seglen, n)
    worst = 0.0
    for k in range(nsteps):
        t = t0 + k * h
        deriv(t, y, n, seglen, tugpieces, tugscal, glx, glw, reelp, flowp, vehp, cablep, envp, actp, extm, cmd, k1, aux, T, wk)
        if uni:
            nz = _lcp_stats(wk, T, n, stats)
            if nz > stats[3]:
                stats[3] = nz
        if method == 1:
            for i in range(m):
                y[i] += h * k1[i]
            if uni:
                for s in range(n):
                    held[s] = 1.0 if T[s] > 0.0 else 0.0
        else:
            for i in range(m):
                yt[i] = y[i] + 0.5 * h * k1[i]
            deriv(t + 0.5 * h, yt, n, seglen, tugpieces, tugscal, glx, glw, reelp, flowp, vehp, cpf, envp, actp, extm, cmd, k2, aux, T, wk)
            if uni:
                _lcp_stats(wk, T, n, stats)
            for i in range(m):
                yt[i] = y[i] + 0.5 * h * k2[i]
            deriv(t + 0.5 * h, yt, n, seglen, tugpieces, tugscal, glx, glw, reelp, flowp, vehp, cpf, envp, actp, extm, cmd, k3, aux, T, wk)
            if uni:
                _lcp_stats(wk, T, n, stats)
            for i in range(m):
                yt[i] = y[i] + h * k3[i]
            deriv(t + h, yt, n, seglen, tugpieces, tugscal, glx, glw, reelp, flowp, vehp, cpf, envp, actp, extm, cmd, k4, aux, T, wk)
            if uni:
                _lcp_stats(wk, T, n, stats)
                for s in range(n):
                    held[s] = 1.0 if T[s] > 0.0 else 0.0
            for i in range(m):
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if do_project:
            if uni:
                e = project_unilateral(t + h, y, n, seglen, tugpieces, tugscal, glx, glw, reelp, vehp, cablep, 3,
                                       held, stats)
            else:
                e = project(t + h, y, n, seglen, tugpieces, tugscal, glx, glw, reelp, vehp, cablep, 3)
            if e > worst:
                worst = e
        L, Ld, Ldd = reel_eval(reelp, t + h)
        rtop = L - inner
        if rtop < r_lo or rtop > r_hi:
            return k + 1, worst
    return nsteps, worst


# ---------------------------------------------------------------------------- outputs
#: Layout of the flat buffer ``outputs`` fills (length O_FIXED + 8 n); Plant.outputs' fields
#: are views of it and the fast recorder reads it directly.
O_TUG = 0          # 31  tug_kinematics output (pos, vel, acc, euler, omega, ..., P pos/vel/acc, quat)
O_AUX = 31         # AUX_FIXED  deriv's diagnostics (X_* offsets)
O_SF = 71          # 3   specific force at the c.g., body FRD: R^T (a - g)
O_EUL = 74         # 3   vehicle Euler angles (phi, theta, psi)
O_PHIT = 77        # cable azimuth Phi_T at the vehicle, tug-fixed axes (cableangles)
O_THT = 78         # cable elevation Theta_T
O_L = 79           # reel length L(t)
O_LD = 80          # reel rate dL/dt
O_FTUGN = 81       # |cable force on the tug|
O_TMIN = 82        # smallest segment tension
O_Q = 83           # 4   attitude quaternion as in the state (w, x, y, z)
O_OM = 87          # 3   body rates
O_CMD = 90         # 3   surface command held by the actuators
O_N = 93           # number of masses (as a float)
O_FIXED = 94       # then X (3n), V (3n), T (n), segment lengths (n)


@njit(cache=True)
def outputs(t, y, n, seglen, tugpieces, tugscal, glx, glw, reelp, flowp, vehp, cablep, envp, actp,
            extm, cmd, ob):
    """Everything Plant.outputs reports at (t, y), into the flat buffer ``ob`` (layout O_*).

    Arithmetic written out in a fixed order (the cable angles: ``cableangles.cable_angles``, the
    same compiled function the Python side calls; the pure-Python twin of the specific force is
    ``types.specific_force``): sequential sums, libm
    atan2/asin/sqrt, no BLAS."""
    m = y.shape[0]
    dy = np.empty(m)
    wk = np.empty((n, WK_COLS_UNILATERAL if cablep[C_TENSION] != 0.0 else WK_COLS))
    aux = ob[O_AUX:O_AUX + AUX_FIXED]
    xo = O_FIXED
    vo = O_FIXED + 3 * n
    to = O_FIXED + 6 * n
    so = O_FIXED + 7 * n
    T = ob[to:to + n]
    deriv(t, y, n, seglen, tugpieces, tugscal, glx, glw, reelp, flowp, vehp, cablep, envp, actp,
          extm, cmd, dy, aux, T, wk)
    tug_kinematics(tugpieces, tugscal, t, glx, glw, ob[O_TUG:O_TUG + 31])
    i6 = 6 * n
    q0 = y[i6]
    q1 = y[i6 + 1]
    q2 = y[i6 + 2]
    q3 = y[i6 + 3]
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = _quat_R(q0, q1, q2, q3)
    a0 = aux[X_ACC0] - 0.0
    a1 = aux[X_ACC0 + 1] - 0.0
    a2 = aux[X_ACC0 + 2] - envp[E_G]
    ob[O_SF] = (R00 * a0 + R10 * a1) + R20 * a2
    ob[O_SF + 1] = (R01 * a0 + R11 * a1) + R21 * a2
    ob[O_SF + 2] = (R02 * a0 + R12 * a1) + R22 * a2
    # cable direction at the vehicle (next mass up -> attachment point), in tug-fixed axes
    # x_A y_A z_A (heading, pitch and bank: cableangles.cable_angles, the one definition)
    if n > 1:
        ux, uy, uz = y[3], y[4], y[5]
    else:
        ux, uy, uz = ob[O_TUG + 18], ob[O_TUG + 19], ob[O_TUG + 20]
    ob[O_PHIT], ob[O_THT] = cable_angles(aux[X_ATT] - ux, aux[X_ATT + 1] - uy, aux[X_ATT + 2] - uz,
                                         ob[O_TUG + 27], ob[O_TUG + 28], ob[O_TUG + 29], ob[O_TUG + 30])
    L, Ld, Ldd = reel_eval(reelp, t)
    if cablep[C_BROKEN] != 0.0:
        # broken cable: the length of the cable trailing from the vehicle (fixed), not the reel's
        L = inner_length(seglen, n)
        Ld = 0.0
    ob[O_L] = L
    ob[O_LD] = Ld
    ob[O_EUL] = math.atan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    ob[O_EUL + 1] = math.asin(max(-1.0, min(1.0, 2.0 * (q0 * q2 - q3 * q1))))
    ob[O_EUL + 2] = math.atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))
    f0 = aux[X_FTUG]
    f1 = aux[X_FTUG + 1]
    f2 = aux[X_FTUG + 2]
    ob[O_FTUGN] = math.sqrt((f0 * f0 + f1 * f1) + f2 * f2)
    tmin = T[0]
    # the smallest tension of the segments that exist (a broken cable: 0..n-2; T[n-1] = 0 is none)
    for j in range(1, n - 1 if cablep[C_BROKEN] != 0.0 else n):
        if T[j] < tmin:
            tmin = T[j]
    ob[O_TMIN] = tmin
    for i in range(4):
        ob[O_Q + i] = y[i6 + i]
    for i in range(3):
        ob[O_OM + i] = y[i6 + 4 + i]
        ob[O_CMD + i] = cmd[i]
    ob[O_N] = n
    for i in range(3 * n):
        ob[xo + i] = y[i]
        ob[vo + i] = y[3 * n + i]
    inner = 0.0
    for j in range(n - 1):
        ob[so + j] = seglen[j]
        inner += seglen[j]
    ob[so + n - 1] = L - inner


@njit(cache=True)
def all_finite(y):
    """True if no entry of y is NaN or infinite."""
    for i in range(y.shape[0]):
        if not math.isfinite(y[i]):
            return False
    return True
