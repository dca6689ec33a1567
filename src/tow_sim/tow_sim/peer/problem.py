"""The one towed-cable problem both codes are given (tow_sim and the MoorDyn peer).

A cable of length L hangs from a tow point P that flies through still air at constant speed V;
a point mass (no aerodynamics) hangs at its free end.  The cable has the Sec. IV diameter and
mass per length and *constant* normal and tangential drag coefficients:

    normal      f_n = -1/2 rho d C_n  |v_n| v_n        per unit length
    tangential  f_t = -1/2 rho d piCf |v_t| v_t        per unit length

(tow_sim: ``cable.drag_model=constant``, ``crossflow_cd = C_n``, ``tangential_picf = piCf``;
MoorDyn: ``Cd = C_n`` and, since MoorDyn writes its tangential drag on the surface area,
1/2 rho pi d CdAx |v_t| v_t, ``CdAx = piCf / pi`` -- checked in MoorDyn's Line.cpp, the line
``Dq[i] = vq_mag * Cdt * pi * shared_part * vq`` with ``shared_part = 0.5 rho_w d l``).

Tow-point motion (:class:`TowPointMotion`).  tow_sim's tug flies at constant airspeed; its
path is changed by cosine transitions of the flight-path angle gamma (vertical plane) or of
the heading rate psi_dot (lateral plane).  A velocity "step" is therefore a change of the
velocity *direction* at constant speed, done in ``transition_s`` with a cosine blend:

* vertical step: gamma 0 -> angle in transition_s (one tug "climb" maneuver);
* lateral step:  psi_dot 0 -> r -> 0 in two back-to-back halves of transition_s (a "turn"
  then a "level" maneuver), heading change r * transition_s / 2 = angle;
* sine: back-to-back cosine transitions between +A and -A (each half a period) after an entry
  transition 0 -> +A of a quarter period: after the entry, gamma (vertical) or psi_dot
  (lateral; A = 2 pi angle / period, so the heading swings by +-angle about a mean offset)
  is exactly sinusoidal.

The same motion is written here independently of ``tow_sim.core.tug`` (closed-form angles,
Gauss-Legendre quadrature of the velocity for the position), so the translation of the problem
into the tug's maneuver table can be checked against it (tests/test_moordyn_peer.py).

Axes: NED, origin below P at t = 0, P at altitude ``altitude_m``, initial heading north.

``cable_drag=False`` switches the cable's aerodynamics off in both codes (tow_sim
``cable.aerodynamics=false``, MoorDyn ``Cd = CdAx = 0``): the control run of
tests/test_moordyn_peer.py.  Without drag the cable hangs straight below P, and what is left of
the two discrete problems (half-segment mass lumping, the end mass, weights, the tow point's
path) is the same in both codes, so they must agree to the level of MoorDyn's axial strain;
with drag they differ only in where along the polygon the drag is evaluated.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from ..core.atmosphere import G0, isa

# Sec. IV cable (NOTES.md): d = 0.0239 ft, 0.04 lb/ft
PAPER_DIAMETER_M = 0.0072847
PAPER_MASS_PER_LENGTH = 0.059527
# Table 1 vehicle mass
PAPER_VEHICLE_MASS = 30.91


@dataclass(frozen=True)
class TowPointMotion:
    speed_mps: float = 100.0
    kind: Literal["steady", "step", "sine"] = "step"
    plane: Literal["vertical", "lateral"] = "vertical"
    start_s: float = 1.0          # the first transition starts here (s)
    transition_s: float = 0.4     # step: duration of the direction change (s)
    angle_deg: float = 5.0        # step: change of gamma (vertical) / heading (lateral); sine: amplitude
    period_s: float = 2.0         # sine: period (s)
    cycles: int = 3               # sine: number of full periods after the entry transition

    def transitions(self) -> list[tuple[float, float, float]]:
        """(t_start, duration, target) of the driven variable: gamma (rad) for the vertical
        plane, psi_dot (rad/s) for the lateral plane; held constant between transitions."""
        a = math.radians(self.angle_deg)
        t0 = self.start_s
        if self.kind == "steady":
            return []
        if self.kind == "step":
            if self.plane == "vertical":
                return [(t0, self.transition_s, a)]
            half = 0.5 * self.transition_s
            r = a / half
            return [(t0, half, r), (t0 + half, half, 0.0)]
        P = self.period_s
        amp = a if self.plane == "vertical" else 2.0 * math.pi * a / P
        out = [(t0, 0.25 * P, amp)]
        t = t0 + 0.25 * P
        sign = -1.0
        for _ in range(2 * self.cycles):
            out.append((t, 0.5 * P, sign * amp))
            t += 0.5 * P
            sign = -sign
        # back to the straight path, gently
        out.append((t, 0.25 * P, 0.0))
        return out

    # ------------------------------------------------------------------ kinematics
    def _driven(self, t: float) -> tuple[float, float]:
        """Driven variable u(t) (gamma or psi_dot) and the integral of u from 0 to t."""
        u = 0.0
        integ = 0.0
        t_prev = 0.0
        for ts, T, b in self.transitions():
            if t <= ts:
                break
            integ += u * (ts - t_prev)           # held value before this transition
            a = u
            tau = min(t, ts + T) - ts
            # cosine blend a -> b: u = a + (b - a)(1 - cos(pi tau / T)) / 2
            integ += a * tau + (b - a) * (0.5 * tau - T / (2.0 * math.pi) * math.sin(math.pi * tau / T))
            if t < ts + T:
                return a + (b - a) * 0.5 * (1.0 - math.cos(math.pi * tau / T)), integ
            u = b
            t_prev = ts + T
        integ += u * (t - t_prev)
        return u, integ

    def angles(self, t: float) -> tuple[float, float]:
        """(gamma, psi) of the tow point's velocity at t (rad)."""
        u, integ = self._driven(t)
        if self.plane == "vertical":
            return u, 0.0
        return 0.0, integ

    def velocity(self, t: float) -> np.ndarray:
        gam, psi = self.angles(t)
        V = self.speed_mps
        return V * np.array([math.cos(gam) * math.cos(psi), math.cos(gam) * math.sin(psi), -math.sin(gam)])

    def breakpoints(self) -> list[float]:
        pts = [0.0]
        for ts, T, _b in self.transitions():
            pts += [ts, ts + T]
        return sorted(set(pts))


_GLX, _GLW = np.polynomial.legendre.leggauss(16)


class TowPointPath:
    """Position of P by piecewise Gauss-Legendre quadrature of the analytic velocity
    (panels no longer than ``panel_s`` and aligned with the transition breakpoints)."""

    def __init__(self, motion: TowPointMotion, altitude_m: float, panel_s: float = 0.05):
        self.m = motion
        self.p0 = np.array([0.0, 0.0, -float(altitude_m)])
        self.panel = panel_s
        self._t = [0.0]
        self._p = [self.p0.copy()]

    def _integrate(self, a: float, b: float) -> np.ndarray:
        h = 0.5 * (b - a)
        s = np.zeros(3)
        for x, w in zip(_GLX, _GLW):
            s += w * self.m.velocity(a + h * (x + 1.0))
        return h * s

    def position(self, t: float) -> np.ndarray:
        while self._t[-1] < t:
            a = self._t[-1]
            b = a + self.panel
            for bp in self.m.breakpoints():
                if a < bp < b:
                    b = bp
                    break
            self._t.append(b)
            self._p.append(self._p[-1] + self._integrate(a, b))
        k = int(np.searchsorted(self._t, t, side="right")) - 1
        k = max(0, min(k, len(self._t) - 1))
        return self._p[k] + (self._integrate(self._t[k], t) if t > self._t[k] else 0.0)


@dataclass(frozen=True)
class TowProblem:
    """One towed-cable problem; both codes are built from an instance of this."""

    length_m: float = 50.0
    diameter_m: float = PAPER_DIAMETER_M
    mass_per_length_kg_m: float = PAPER_MASS_PER_LENGTH
    normal_cd: float = 1.17           # C_n: the paper's C_c at M_n -> 0
    tangential_picf: float = 0.021    # pi*C_f: the paper's value at M_p = 0.4 (NOTES.md)
    end_mass_kg: float = PAPER_VEHICLE_MASS
    altitude_m: float = 0.0           # ISA: sets the air density of both codes
    gravity_mps2: float = G0
    motion: TowPointMotion = field(default_factory=TowPointMotion)
    cable_drag: bool = True           # False: no cable aerodynamics in either code (control run)
    duration_s: float = 11.0          # start_s + 10 s of response by default

    @property
    def air_density(self) -> float:
        return isa(self.altitude_m)[0]

    def with_motion(self, **kw) -> "TowProblem":
        return replace(self, motion=replace(self.motion, **kw))

    def path(self) -> TowPointPath:
        return TowPointPath(self.motion, self.altitude_m)
