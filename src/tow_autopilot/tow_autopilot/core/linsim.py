"""Linear closed-loop simulation of the discrete autopilot on the free-vehicle models.

For tests and bench scripts: the surface command is held over each control period (ZOH), so
actuator + vehicle (+ accelerometer lag) are discretised exactly at the control period.
Produces :class:`Measurements` only, like the real sensors.  No rclpy.
"""
from __future__ import annotations

from typing import Callable, Optional

import control as ct
import numpy as np

from . import design
from .config import AutopilotConfig
from tow_runtime.types import Measurements


def _stack(blocks):
    """MIMO state space from a nested list blocks[out][in] of SISO tfs (no slycot needed)."""
    no, ni = len(blocks), len(blocks[0])
    As, Bs, Cs, D = [], [], [], np.zeros((no, ni))
    for i in range(no):
        for j in range(ni):
            ss = ct.ss(blocks[i][j])
            n = ss.A.shape[0]
            As.append(np.asarray(ss.A))
            b = np.zeros((n, ni)); b[:, j] = np.asarray(ss.B)[:, 0]; Bs.append(b)
            c = np.zeros((no, n)); c[i, :] = np.asarray(ss.C)[0]; Cs.append(c)
            D[i, j] += float(np.asarray(ss.D)[0, 0])
    from scipy.linalg import block_diag
    return block_diag(*As), np.vstack(Bs), np.hstack(Cs), D


class _DSys:
    def __init__(self, blocks, dt):
        from scipy.signal import cont2discrete
        A, B, C, D = _stack(blocks)
        self.A, self.B, self.C, self.D, _ = cont2discrete((A, B, C, D), dt, method="zoh")
        self.x = np.zeros(self.A.shape[0])

    def output(self, u):
        return self.C @ self.x + self.D @ np.atleast_1d(u)

    def advance(self, u):
        self.x = self.A @ self.x + self.B @ np.atleast_1d(u)


def roll_plant(cfg: AutopilotConfig, phi_da=None, epsilon: float = 0.0):
    """Inputs (delta_a,c, L_ext N m) -> output phi; actuator Eq. (14) with epsilon."""
    P = design.tf(phi_da if phi_da is not None else design.paper_plant()["phi_da"])
    a = float(P.num[0][0][-1] / P.den[0][0][0])
    act = design.actuator(cfg) + epsilon
    return [[ct.minreal(act * P, verbose=False), ct.minreal(P / (a * design.TABLE1["Ix_kgm2"]), verbose=False)]]


def axis_plant(cfg: AutopilotConfig, rate_tf, accel_tf):
    """Input delta_c -> outputs (rate, accelerometer reading with the Eq. (19) lag)."""
    act = design.actuator(cfg)
    Gr = ct.minreal(act * design.tf(rate_tf), verbose=False)
    Ga = ct.minreal(act * design.tf(accel_tf) * design.accelerometer(cfg), verbose=False)
    return [[Gr], [Ga]]


def simulate(cfg: AutopilotConfig, t_end: float, cmd_fn: Callable[[float], object],
             tfs: Optional[dict] = None, L_ext_Nm: float = 0.0, gyro_offset_rad: float = 0.0,
             epsilon: float = 0.0, autopilot=None) -> dict:
    """Run the discrete Autopilot against the decoupled linear roll, pitch and yaw models.

    ``cmd_fn(t)`` returns an AutopilotCommand (or None).  The vertical gyro offset n is applied
    as the sensor model does (n K_VG/K'_VG added to phi)."""
    from .autopilot import Autopilot
    p = design.complete_plant(tfs)
    dt = 1.0 / cfg.rate_hz
    ap = autopilot or Autopilot(cfg)
    roll = _DSys(roll_plant(cfg, p["phi_da"], epsilon), dt)
    pitch = _DSys(axis_plant(cfg, p["q_de"], p["nz_de"]), dt)
    yaw = _DSys(axis_plant(cfg, p["r_dr"], p["ny_dr"]), dt)
    n = int(round(t_end / dt)) + 1
    out = {k: np.zeros(n) for k in ("t", "phi", "q", "nz", "r", "ny", "da", "de", "dr")}
    for k in range(n):
        t = k * dt
        phi = float(roll.output([0.0, L_ext_Nm])[0])
        yq = pitch.output([0.0])
        yr = yaw.output([0.0])
        meas = Measurements(t=t, p=0.0, q=float(yq[0]), r=float(yr[0]), fx=0.0, fy=float(yr[1]), fz=float(yq[1]),
                            phi=phi + gyro_offset_rad / cfg.roll.K_VG_factor, theta=0.0)
        sc = ap.step(t, meas, cmd_fn(t))
        for key, val in (("t", t), ("phi", phi), ("q", yq[0]), ("nz", yq[1]), ("r", yr[0]), ("ny", yr[1]),
                         ("da", sc.aileron), ("de", sc.elevator), ("dr", sc.rudder)):
            out[key][k] = val
        roll.advance([sc.aileron, L_ext_Nm])
        pitch.advance([sc.elevator])
        yaw.advance([sc.rudder])
    out["autopilot"] = ap
    return out
