"""Stationkeeping autopilot (SKA): holds the trim point with Phi_T (measured at the vehicle)
and the tension T (measured at the tug), the latter as indirect feedback of Theta_T (Fig. 8).

Geometry (tug axes ~ vehicle body axes with the roll SCAS holding phi = 0): the vehicle sits
on the cone of half-angle Theta_T about -x_A, at azimuth Phi_T (0 below, + clockwise seen from
behind, i.e. towards -y).  In the (y, z) plane
  * increasing Phi_T needs a force along the tangent  t = (-cos Phi_T, -sin Phi_T),
  * increasing T (and Theta_T) needs a force outward   n = (-sin Phi_T, +cos Phi_T).
Side force Y comes from the rudder (+dr -> +Y), normal force Z from the elevator
(+de -> -Z), so with e_Phi = Phi_T,target - Phi_T and e_T = T_target - T:

    d_elev = + K_PhiT sin(Phi_T) e_Phi - K_T cos(Phi_T) e_T
    d_rud  = - K_PhiT cos(Phi_T) e_Phi - K_T sin(Phi_T) e_T

delta_c2 = delta_trim(target) + g (d_ail=0, d_elev, d_rud), g the phase-in factor.

Extension (not in the paper, labelled assumptions in StationkeepingConfig): the azimuth term
may be a PID, K_PhiT e + K_I int(e) + K_D de/dt, instead of the paper's proportional gain: the
integral removes the steady azimuth error under a steady side load (a tug turn, a crosswind),
the derivative (first-order filtered) adds damping to the lightly damped cable pendulum mode.
The integral is clamped to +-integral_limit_rad of surface deflection (anti-windup).

Extension (not in the paper): the tension term may be a PI, K_T e_T + K_T,i int(e_T), instead
of the paper's K_T e_T:

    u_T    = K_T e_T + i_T,        i_T = clamp(int K_T,i e_T dt, +-tension_integral_limit_rad)
    d_elev = + u_Phi sin(Phi_T) - u_T cos(Phi_T)
    d_rud  = - u_Phi cos(Phi_T) - u_T sin(Phi_T)

i_T is a scalar "outward" correction, resolved with the same Phi_T as the proportional term.
It integrates only once the SKA is fully phased in (``g`` = 1, conditional integration): during
the phase-in the correction is applied only in part, and integrating the large tension error of
the arrival transient then winds the integrator up against the overshoot.
Why: K_T is limited by a cable oscillation, and the proportional law then leaves a steady
tension error wherever a steady elevator/rudder offset must be carried.  After the deployment
the washed-out pitch SCAS keeps such an offset (its acceleration integrator holds what it
integrated during the transient: -3.0 deg of elevator), and with K_T = 2e-4 rad/N the vehicle
settled at T = 390 N, Theta_T = 59.3 deg instead of T* = 246 N, Theta_T = 45 deg
(docs/autopilot.md).  K_T,i = 0 (the default) is the paper's law exactly.  Both integrators
(i_phi, i_T) are reset together by :meth:`reset`, i.e. on every maneuver/stationkeep command.

Extension (not in the paper): limits against a fluttering cable (docs/autopilot.md, slack-cable
deployment).  After a slack pay-out the chain flutters where it trails almost straight back
(Theta_T ~ 0-10 deg, little cross-flow to damp transverse waves); the cable angle at the vehicle
then swings by tens of degrees at 1-2 Hz and the tug tension by 50-1000 N.

    e_T,used = clamp(e_T, -tension_error_limit_above_N, +tension_error_limit_below_N)
    u_D      = clamp(K_PhiT_d de/dt, +-derivative_limit_rad)

e_T,used feeds both the proportional and the integral tension term; the status keeps the raw
e_T (``ska_e_tension_N``) and reports the used one (``ska_e_tension_used_N``).  A limit of 0
means none: with all three at 0 (the defaults) the arithmetic is the law above bit for bit.
"""
from __future__ import annotations

import math

import numpy as np

from .config import StationkeepingConfig


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Stationkeeper:
    def __init__(self, cfg: StationkeepingConfig, dt: float = 0.01):
        self.cfg = cfg
        self.dt = float(dt)
        self.e_phi = 0.0
        self.e_T = 0.0
        self.e_T_used = 0.0
        self._corr = (0.0, 0.0)
        self.reset()

    @property
    def correction(self) -> np.ndarray:
        """The last (d_ail = 0, d_elev, d_rud)."""
        return np.array([0.0, self._corr[0], self._corr[1]])

    def reset(self) -> None:
        self.i_phi = 0.0           # integral term of the azimuth error (rad of surface)
        self.i_T = 0.0             # integral term of the tension error (rad of surface, outward)
        self.d_phi = 0.0           # filtered derivative of e_phi (rad/s)
        self._last_e = None

    def corrections(self, phi_t_meas: float, tension_meas_N: float, phi_t_target: float,
                    tension_target_N: float | None, g: float = 1.0) -> np.ndarray:
        self.corrections2(phi_t_meas, tension_meas_N, phi_t_target, tension_target_N, g)
        return self.correction

    def corrections2(self, phi_t_meas: float, tension_meas_N: float, phi_t_target: float,
                     tension_target_N: float | None, g: float = 1.0) -> tuple[float, float]:
        """:meth:`corrections` as (d_elev, d_rud) Python floats (d_ail is 0).  ``g`` is the
        autopilot's phase-in factor; the tension integrator runs only at g >= 1."""
        c = self.cfg
        self.e_phi = e_phi = wrap_pi(phi_t_target - phi_t_meas)
        self.e_T = e_T = 0.0 if tension_target_N is None else float(tension_target_N - tension_meas_N)
        # limits of the tension error (extension; 0 = none, the paper's law)
        lim_b, lim_a = c.tension_error_limit_below_N, c.tension_error_limit_above_N
        if lim_b > 0.0 and e_T > lim_b:
            e_T = lim_b
        if lim_a > 0.0 and e_T < -lim_a:
            e_T = -lim_a
        self.e_T_used = e_T
        ph = phi_t_meas if c.azimuth_source == "measured" else phi_t_target
        sp, cp = math.sin(ph), math.cos(ph)
        # PID on the azimuth error (the paper's law is the proportional term alone)
        if self._last_e is not None and c.K_PhiT_d_rad_per_radps > 0.0:
            raw = wrap_pi(e_phi - self._last_e) / self.dt
            a = self.dt / (c.derivative_filter_s + self.dt)
            self.d_phi += a * (raw - self.d_phi)
        self._last_e = e_phi
        if c.K_PhiT_i_rad_per_rad_s > 0.0:
            lim = c.integral_limit_rad
            self.i_phi = min(lim, max(-lim, self.i_phi + c.K_PhiT_i_rad_per_rad_s * e_phi * self.dt))
        u_d = c.K_PhiT_d_rad_per_radps * self.d_phi
        lim_d = c.derivative_limit_rad          # authority limit of the derivative term (0 = none)
        if lim_d > 0.0:
            u_d = lim_d if u_d > lim_d else (-lim_d if u_d < -lim_d else u_d)
        u_phi = c.K_PhiT_rad_per_rad * e_phi + self.i_phi + u_d
        kT = c.K_T_rad_per_N
        d_e = sp * u_phi - kT * cp * e_T
        d_r = -cp * u_phi - kT * sp * e_T
        # PI on the tension error (the paper's law is the proportional term alone; with
        # K_T_i = 0 the arithmetic above is the paper's law bit for bit)
        if c.K_T_i_rad_per_N_s > 0.0:
            i_T = self.i_T
            if g >= 1.0:
                lim = c.tension_integral_limit_rad
                self.i_T = i_T = min(lim, max(-lim, i_T + c.K_T_i_rad_per_N_s * e_T * self.dt))
            d_e -= cp * i_T
            d_r -= sp * i_T
        self._corr = (d_e, d_r)
        return self._corr
