"""Data exchanged between the sensors, the autopilot and the plant (no rclpy).

SI units, body axes FRD (x forward, y right, z down).  The autopilot sees only
:class:`Measurements` and :class:`AutopilotCommand`; it never sees the plant's true state.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Optional

import numpy as np

Mode = Literal["off", "scas", "maneuver", "stationkeep"]
MODES = ("off", "scas", "maneuver", "stationkeep")


@dataclass
class Measurements:
    """One control period's sensor readings (what :class:`tow_sim.core.sensors.Sensors` returns)."""

    t: float                          # time the sample was taken (s)
    # IMU (rate gyros + accelerometers at the vehicle c.g.), body FRD
    p: float                          # roll rate (rad/s)
    q: float                          # pitch rate (rad/s)
    r: float                          # yaw rate (rad/s)
    fx: float                         # specific force (m/s^2); fz = N_z, fy = N_y of the paper
    fy: float
    fz: float
    # vertical gyro
    phi: float                        # roll attitude (rad)
    theta: float                      # pitch attitude (rad)
    # tension load cell at the tug's tow point: cable force on the tug, tug body FRD (N)
    tension_body_N: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tension_N: float = 0.0            # its magnitude (N)
    # cable angle sensor at the vehicle, tug-fixed axes (definition: tow_sim.core.cableangles)
    phi_t: float = 0.0                # cable azimuth Phi_T (rad)
    theta_t: float = 0.0              # cable elevation Theta_T (rad)
    # sensor topics without a sample this period (dropout): "imu", "vertical_gyro", "tension",
    # "cable_angle"; their values are NaN.  The autopilot holds the last valid value.
    missing: tuple = ()

    @property
    def rates(self) -> np.ndarray:
        return np.array([self.p, self.q, self.r])

    @property
    def specific_force(self) -> np.ndarray:
        return np.array([self.fx, self.fy, self.fz])


@dataclass
class SurfaceCommand:
    """Commanded surface deflections (rad), as sent to the actuators.

    Signs: + aileron -> right-wing-down rolling moment; + elevator -> nose-up pitching moment;
    + rudder -> nose-right yawing moment.
    """

    aileron: float = 0.0
    elevator: float = 0.0
    rudder: float = 0.0

    def as_array(self) -> np.ndarray:
        return np.array([self.aileron, self.elevator, self.rudder])


@dataclass
class AutopilotCommand:
    """A command to the autopilot (from the mission list or from outside).

    ``mode``: off (surfaces at 0 / held), scas (SCAS only, command following of phi, N_z, N_y),
    maneuver (MA: cosine blend of the trim deflections to the trim point of
    (phi_t, theta_t), Eq. (21), then automatically stationkeep), stationkeep (SKA about the trim
    point of (phi_t, theta_t)).
    """

    mode: Mode = "scas"
    phi_t_rad: Optional[float] = None      # target cable azimuth Phi_T (maneuver/stationkeep)
    theta_t_rad: Optional[float] = None    # target cable elevation Theta_T
    maneuver_time_s: float = 4.0           # t_M of Eq. (21)
    delay_s: float = 0.0                   # t_0: the blend starts at t_1 = t_command + t_0
    scas_roll: bool = True
    scas_pitch: bool = True
    scas_yaw: bool = True
    phi_cmd_rad: float = 0.0               # roll SCAS command phi_c (usually 0)
    nz_cmd_mps2: float = 0.0               # pitch SCAS command N_z,c (scas mode; body z specific force)
    ny_cmd_mps2: float = 0.0               # yaw SCAS command N_y,c (scas mode)

    def validate(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode: must be one of {MODES} ({self.mode!r})")
        if self.mode in ("maneuver", "stationkeep") and (self.phi_t_rad is None or self.theta_t_rad is None):
            raise ValueError(f"phi_t_rad: mode {self.mode} needs phi_t_rad and theta_t_rad")
        if self.maneuver_time_s <= 0.0:
            raise ValueError(f"maneuver_time_s: must be > 0 ({self.maneuver_time_s})")
        if self.delay_s < 0.0:
            raise ValueError(f"delay_s: must be >= 0 ({self.delay_s})")


@dataclass
class AutopilotStatus:
    """Inspectable autopilot state: mode, per-axis SCAS state, MA/SKA internals.

    ``values`` is a flat dict key -> str | float (diagnostics topic / recorder);
    ``transitions`` the list of recorded mode/enable transitions (t, what, from, to, reason).
    """

    t: float
    mode: str
    values: dict = field(default_factory=dict)
    transitions: list = field(default_factory=list)

    def as_flat_dict(self) -> dict:
        d = {"t": float(self.t), "mode": self.mode}
        d.update(self.values)
        return d
