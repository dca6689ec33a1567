"""Data exchanged between the cores (plant -> sensors -> autopilot -> plant).

Frames inside the cores are the paper's: Earth axes NED (X along the tug's initial heading,
Z down), body axes FRD (x forward, y right, z down).  Quaternions are scalar-first
(w, x, y, z) and rotate body-frame vectors into NED: v_ned = R(q) @ v_body.
Conversions to the wire (ENU ``map``, FLU bodies) live only in ``tow_msgs_py``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .cableangles import angles_from_tug_direction, cable_angles_ned  # noqa: F401  (re-exported)


@dataclass
class TugState:
    """Prescribed tug motion at one instant (all analytic in t)."""

    t: float
    pos_ned: np.ndarray          # tug c.g. position (m)
    vel_ned: np.ndarray          # (m/s)
    acc_ned: np.ndarray          # (m/s^2)
    quat: np.ndarray             # body FRD -> NED, scalar first
    euler: np.ndarray            # (phi, theta, psi) rad, 3-2-1
    omega_body: np.ndarray       # body rates (p, q, r) rad/s
    p_pos_ned: np.ndarray        # tow point P (m)
    p_vel_ned: np.ndarray        # (m/s)
    p_acc_ned: np.ndarray        # (m/s^2)


@dataclass
class PlantOutputs:
    """Everything the sensors, the recorder and the reports need at one instant."""

    t: float
    tug: TugState
    # towed vehicle (the paper's m_1)
    veh_pos_ned: np.ndarray
    veh_vel_ned: np.ndarray
    veh_acc_ned: np.ndarray          # inertial acceleration of the c.g.
    veh_quat: np.ndarray             # body FRD -> NED, scalar first
    veh_euler: np.ndarray            # (phi, theta, psi) rad
    veh_omega_body: np.ndarray       # (p, q, r) rad/s
    veh_omega_dot_body: np.ndarray   # (rad/s^2)
    specific_force_body: np.ndarray  # (a - g) in body FRD (m/s^2): what an accelerometer at the c.g. feels
    alpha: float                     # rad, from the local relative wind
    beta: float                      # rad
    airspeed: float                  # m/s
    air_vel_ned: np.ndarray          # local air velocity at the vehicle (wind + wake) (m/s)
    aero_force_body: np.ndarray      # (X, Y, Z) N
    aero_moment_body: np.ndarray     # (L, M, N) N m
    # cable: index 0 is the vehicle (attachment point), index n-1 the mass next to P
    node_pos_ned: np.ndarray         # (n, 3) positions of the masses (index 0: the vehicle c.g.)
    node_vel_ned: np.ndarray         # (n, 3)
    attach_pos_ned: np.ndarray       # where the cable meets the vehicle (= c.g. unless attach_point_body_m != 0)
    tensions: np.ndarray             # (n,) segment tensions T_j (N); T[0] at the vehicle, T[n-1] at P
    force_on_tug_ned: np.ndarray     # cable force on the tug at P (N)
    force_on_vehicle_ned: np.ndarray # cable force on the vehicle (N)
    reel_length: float               # deployed length (m)
    reel_rate: float                 # dr_n/dt (m/s), + = paying out
    surfaces: np.ndarray             # actual (aileron, elevator, rudder) rad
    surfaces_cmd: np.ndarray         # commanded (aileron, elevator, rudder) rad, as received by the actuators
    cable_phi_t: float               # cable azimuth at the vehicle (rad), tug-fixed axes (core.cableangles)
    cable_theta_t: float             # cable elevation at the vehicle (rad), tug-fixed axes
    n_masses: int = 0
    mass_in_air_kg: float = 0.0      # cable mass deployed (kg)
    mass_reeled_kg: float = 0.0      # cable mass reeled in since t=0 (kg, negative when paid out)
    extra: dict = field(default_factory=dict)
    #: the flat buffer the fields are views of (layout ``tow_sim.core.dynamics.O_*``), or None
    #: for outputs not made by Plant.outputs (e.g. rebuilt from wire messages)
    flat: np.ndarray | None = None


def cable_angles_from_direction(d_tug: np.ndarray) -> tuple[float, float]:
    """Cable azimuth/elevation (Phi_T, Theta_T) from the down-cable direction in tug axes.

    ``d_tug``: the vector along the cable at the vehicle pointing *towards the vehicle* (from the
    next mass up the cable down to the vehicle), expressed in the tug-fixed axes x_A (forward),
    y_A (right), z_A (down) of the paper.  The definition (and the NED entry point
    ``cable_angles_ned``) lives in :mod:`tow_sim.core.cableangles`; this is its tug-axes half.
    """
    return angles_from_tug_direction(float(d_tug[0]), float(d_tug[1]), float(d_tug[2]))


def specific_force(R, acc_ned, g: float) -> np.ndarray:
    """R^T (a - (0, 0, g)): the specific force in body axes, with the sequential sums of
    ``tow_sim.core.dynamics.outputs`` (not a BLAS matrix-vector product, whose rounding differs)."""
    a0, a1, a2 = float(acc_ned[0]) - 0.0, float(acc_ned[1]) - 0.0, float(acc_ned[2]) - g
    r = np.asarray(R, dtype=float).tolist()
    return np.array([(r[0][0] * a0 + r[1][0] * a1) + r[2][0] * a2,
                     (r[0][1] * a0 + r[1][1] * a1) + r[2][1] * a2,
                     (r[0][2] * a0 + r[1][2] * a1) + r[2][2] * a2])


def direction_from_cable_angles(phi_t: float, theta_t: float) -> np.ndarray:
    """Inverse of :func:`cable_angles_from_direction` (unit vector, tug axes)."""
    s = np.sin(theta_t)
    return np.array([-np.cos(theta_t), -s * np.sin(phi_t), s * np.cos(phi_t)])


def direction_ned_from_cable_angles(phi_t: float, theta_t: float, tug_quat) -> np.ndarray:
    """Inverse of :func:`cable_angles_ned`: the unit down-cable vector in NED for the tug
    attitude ``tug_quat`` (body->NED, scalar first)."""
    from .plant import quat_to_matrix
    return quat_to_matrix(np.asarray(tug_quat, dtype=float)) @ direction_from_cable_angles(phi_t, theta_t)
