"""The trim solver (tow_sim.core.trim) against the equations of motion it must satisfy, written
independently of it: every trim is checked with the slow reference formulation
(tow_sim.core.reference: dense Lagrange-multiplier solve, no code shared with the solver's
march), not with the solver's own residual.

At a trim state every mass moves with the tow point (no acceleration), the vehicle does not
rotate (no angular acceleration), the actuators are at rest with their steady deflection
(K_ACT + epsilon) u of Eq. (14), the vehicle sees the requested (alpha, beta, roll), every
segment has its length and the top one ends at P, and the solver's tensions are the EOM's
multipliers.  The cable-angle inverse must put the cable at the requested (Phi_T, Theta_T),
measured by the plant's own outputs.  Written for issue 15's mutation run of trim.py
(docs/testing.md)."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tow_sim.core.config import load_scenario
from tow_sim.core.plant import Plant
from tow_sim.core.reference import reference_solve, reference_system
from tow_sim.core.trim import (TrimError, attitude_from_wind, trim_by_angles, trim_for_cable_angles,
                               trim_free_flight)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")
FREE = os.path.join(ROOT, "config", "scenarios", "free_flight_base.yaml")
D = math.pi / 180.0
SHORT = ["cable.n_segments=4", "cable.length_m=20"]


def plant_of(*sets, path=BASE):
    return Plant(load_scenario(path, list(sets)))


def check_equilibrium(plant, res, alpha, beta, roll, reference=True):
    """``reference=False``: the plant's own kernel instead (the reference formulation has no
    wake strips)."""
    n = plant.n
    y = plant.y
    if reference:
        sysm = reference_system(plant, plant.t, y, plant.cmd)
        dy, T, _ = reference_solve(sysm, np.ones(n, bool))
    else:
        dy, T = plant.evaluate(plant.t, y)
    acc = dy[3 * n:6 * n].reshape(n, 3)
    ts = plant.tug.raw(plant.t)
    P, vP = ts[18:21], ts[21:24]
    Tscale = max(1.0, float(np.max(np.abs(T))))
    # mass j's acceleration is (sum of forces)/m_j: a residual force of 1e-7 |T| or less
    m = plant.node_masses(plant.t)
    assert np.max(np.abs(acc) * m[:, None]) < 1e-7 * Tscale, acc
    assert np.max(np.abs(dy[6 * n + 4:6 * n + 7])) < 1e-7, dy[6 * n + 4:6 * n + 7]       # angular acceleration
    assert np.max(np.abs(dy[6 * n + 7:])) < 1e-9, dy[6 * n + 7:]                          # actuators at rest
    assert np.allclose(plant.V, vP, atol=1e-12)
    assert np.allclose(plant.omega, 0.0)
    # the solver's tensions are the EOM's multipliers, the plant's too
    assert np.allclose(res.tensions, T, rtol=1e-7, atol=1e-6 * Tscale)
    assert np.allclose(plant.tensions(), T, rtol=1e-7, atol=1e-6 * Tscale)
    assert res.tension_vehicle_N == pytest.approx(T[0], rel=1e-7) and res.tension_tug_N == pytest.approx(T[-1], rel=1e-7)
    # geometry: segment lengths, the top one ends at P
    X = plant.X
    att = plant.attach_point()
    pts = np.vstack([att, X[1:], P])
    r = plant.seglen.copy()
    r[n - 1] = plant.r_top(plant.t)
    assert np.allclose(np.linalg.norm(np.diff(pts, axis=0), axis=1), r, rtol=1e-9)
    # what the vehicle sees, what the surfaces are
    out = plant.outputs()
    assert out.alpha == pytest.approx(alpha, abs=1e-9) and out.beta == pytest.approx(beta, abs=1e-9)
    assert out.veh_euler[0] == pytest.approx(roll, abs=1e-12)
    assert np.allclose(out.surfaces, res.deflections, atol=1e-12)
    act = plant.cfg.actuator
    assert np.allclose(res.commands * (act.gain + act.scale_error), res.deflections, rtol=1e-12)
    assert np.allclose(plant.cmd, res.commands)
    assert (out.cable_phi_t, out.cable_theta_t) == pytest.approx((res.phi_t, res.theta_t), abs=1e-9)
    R_tug = Rotation.from_quat(np.roll(ts[27:31], -1)).as_matrix()
    assert np.allclose(res.vehicle_rel_P_tug_axes, R_tug.T @ (X[0] - P), atol=1e-9)
    assert np.allclose(res.positions, X) and np.allclose(res.velocities, plant.V)
    assert np.allclose(res.quat, plant.quat, atol=1e-15) and np.allclose(res.euler, out.veh_euler, atol=1e-12)
    assert res.residual < 1e-6 and res.extra["max_acceleration_residual"] == res.residual
    assert np.allclose(res.extra["dynamic_tensions"], T, rtol=1e-7, atol=1e-6 * Tscale)
    return out, T


def test_trim_of_the_shipped_cable_is_an_equilibrium_of_the_reference_equations():
    plant = plant_of()                                                 # the shipped 10-segment cable
    res = trim_by_angles(plant, 1.0 * D, 0.5 * D)
    check_equilibrium(plant, res, 1.0 * D, 0.5 * D, 0.0)
    assert plant.n == 10 and res.iterations == 2


@pytest.mark.parametrize("sets, alpha, beta, roll", [
    (SHORT + ["cable.drag_lumping=midpoint"], 2.0, -1.0, 0.0),
    (SHORT + ["cable.drag_lumping=node"], -1.0, 1.5, 0.0),
    (SHORT + ["vehicle.attach_point_body_m=[0.3, 0.02, -0.05]"], 1.5, 1.0, 5.0),    # the tension's moment
    (SHORT + ["vehicle.attach_point_body_m=[0.3, 0.02, -0.05]", "cable.drag_lumping=midpoint"], 1.0, 0.0, 0.0),
    (SHORT + ["vehicle.aero_model=nonlinear", "actuator.scale_error=0.05"], 3.0, 0.0, -10.0),
    (SHORT + ["flow.wind_ned_mps=[3.0, -2.0, 1.0]"], 1.0, 0.0, 0.0),
    (SHORT + ["cable.aerodynamics=false"], 1.0, 0.5, 0.0),             # a bare chain below the vehicle
])
def test_trim_by_angles_is_an_equilibrium_of_the_reference_equations(sets, alpha, beta, roll):
    plant = plant_of(*sets)
    res = trim_by_angles(plant, alpha * D, beta * D, roll * D)
    assert (res.alpha, res.beta, res.roll) == (alpha * D, beta * D, roll * D)
    check_equilibrium(plant, res, alpha * D, beta * D, roll * D)
    # uniform flow: one march after the first guess (the shape does not change the air)
    assert res.iterations == 2


def test_trim_with_unequal_segments_as_after_a_deployment():
    """The solver takes the plant's segment lengths (and the top one from the reel): 4 + 5 + 6 m
    inner segments and a 5 m top segment of a 20 m cable."""
    plant = plant_of(*SHORT)
    plant.set_state(plant.X, plant.V, plant.quat, plant.omega, seglen=[4.0, 5.0, 6.0, 0.0])
    assert plant.r_top(0.0) == pytest.approx(5.0)
    res = trim_for_cable_angles(plant, 10.0 * D, 40.0 * D)
    check_equilibrium(plant, res, res.alpha, res.beta, 0.0)
    m = plant.node_masses(0.0)
    mu = plant.cfg.cable.mass_per_length_kg_per_m
    assert m[1:] == pytest.approx([mu * 4.5, mu * 5.5, mu * 5.5])


@pytest.mark.parametrize("lumping", ["paper", "midpoint", "node"])
def test_trim_in_the_wake_iterates_the_shape_to_an_equilibrium(lumping):
    """In the wake the air differs along a segment: the midpoint and node lumpings evaluate it
    where their shares act (the segment's midpoint, each end), checked on the reference EOM."""
    plant = plant_of(*SHORT, "flow.model=wake", "flow.wake_core_radius_m=0.8", f"cable.drag_lumping={lumping}")
    res = trim_by_angles(plant, 1.0 * D, 0.0)
    assert res.iterations > 2                                  # the shape moved the air the masses see
    out, _ = check_equilibrium(plant, res, 1.0 * D, 0.0, 0.0)
    # the air at the vehicle is not the free stream: the wake (downwash behind the tug)
    assert np.linalg.norm(out.air_vel_ned) > 0.1


def test_the_reported_residual_is_that_of_the_equations_of_motion():
    """TrimResult.residual is the largest acceleration of the kernel's EOM at the trim state."""
    plant = plant_of(*SHORT, "flow.model=wake", "flow.wake_core_radius_m=0.8",
                     "vehicle.attach_point_body_m=[0.3, 0.02, -0.05]")
    res = trim_by_angles(plant, 1.0 * D, 0.5 * D)
    n = plant.n
    acc = plant.derivative(plant.t, plant.y)[3 * n:6 * n]
    assert res.residual == pytest.approx(float(np.max(np.abs(acc))), rel=1e-9, abs=1e-15)


@pytest.mark.parametrize("lumping", ["paper", "midpoint", "node"])
def test_trim_in_the_wake_with_an_offset_attachment_is_an_equilibrium(lumping):
    """The wake with the cable attached 0.3 m from the c.g.: the moment trim (the tension's
    moment about the c.g.) and the march balance segment 0's aerodynamic share with the air
    where the lumping puts it, from the attachment point; the state is an equilibrium of the
    reference EOM.  (Before session 7 the moment trim took the air at the c.g.: 1.7e-4 m/s^2
    and 4e-4 rad/s^2 remained.)"""
    plant = plant_of(*SHORT, "flow.model=wake", "flow.wake_core_radius_m=0.8", f"cable.drag_lumping={lumping}",
                     "vehicle.attach_point_body_m=[0.3, 0.02, -0.05]")
    res = trim_by_angles(plant, 1.0 * D, 0.5 * D)
    assert res.iterations > 2 and res.residual < 1e-8
    check_equilibrium(plant, res, 1.0 * D, 0.5 * D, 0.0)


def test_trim_with_wake_strips_rolls_to_an_equilibrium():
    plant = plant_of(*SHORT, "flow.model=wake", "flow.wake_core_radius_m=0.5", "vehicle.wake_strip_points=5",
                     "vehicle.wing_span_m=0.6")
    res = trim_for_cable_angles(plant, 90.0 * D, 35.0 * D)
    check_equilibrium(plant, res, res.alpha, res.beta, 0.0, reference=False)
    assert (res.phi_t, res.theta_t) == pytest.approx((90.0 * D, 35.0 * D), abs=1e-9)
    assert abs(res.deflections[0]) > 1e-3                     # the spanwise upwash gradient needs aileron


@pytest.mark.parametrize("phi_t, theta_t, roll", [(45.0, 40.0, 0.0), (-30.0, 20.0, 0.0), (0.0, 60.0, 5.0)])
def test_trim_for_cable_angles_puts_the_cable_there(phi_t, theta_t, roll):
    plant = plant_of(*SHORT)
    res = trim_for_cable_angles(plant, phi_t * D, theta_t * D, roll * D)
    assert plant.t == 0.0
    out, _ = check_equilibrium(plant, res, res.alpha, res.beta, roll * D)
    assert (out.cable_phi_t, out.cable_theta_t) == pytest.approx((phi_t * D, theta_t * D), abs=1e-9)


def test_trim_later_in_steady_flight_and_with_one_segment_and_an_integer_guess():
    """At t = 2 s of straight flight the same equilibrium, moved with the tug; a one-segment
    cable; a guess given as integers."""
    p0, p2 = plant_of(*SHORT), plant_of(*SHORT)
    r0 = trim_for_cable_angles(p0, 30.0 * D, 40.0 * D)
    r2 = trim_for_cable_angles(p2, 30.0 * D, 40.0 * D, t=2.0, guess=(0, 0))
    assert p2.t == 2.0 and (r2.alpha, r2.beta) == pytest.approx((r0.alpha, r0.beta), abs=1e-12)
    shift = p2.tug.raw(2.0)[18:21] - p0.tug.raw(0.0)[18:21]
    assert np.allclose(r2.positions, r0.positions + shift, atol=1e-9)
    check_equilibrium(p2, r2, r2.alpha, r2.beta, 0.0)
    p1 = plant_of("cable.n_segments=1", "cable.length_m=20")
    r1 = trim_for_cable_angles(p1, -20.0 * D, 35.0 * D)
    out, _ = check_equilibrium(p1, r1, r1.alpha, r1.beta, 0.0)
    assert (out.cable_phi_t, out.cable_theta_t) == pytest.approx((-20.0 * D, 35.0 * D), abs=1e-9)


def test_trim_for_cable_angles_in_the_wake_from_a_guess():
    plant = plant_of(*SHORT, "flow.model=wake", "flow.wake_core_radius_m=0.8")
    res = trim_for_cable_angles(plant, 20.0 * D, 30.0 * D, 4.0 * D, guess=(0.01, -0.01))
    out, _ = check_equilibrium(plant, res, res.alpha, res.beta, 4.0 * D)
    assert (out.cable_phi_t, out.cable_theta_t) == pytest.approx((20.0 * D, 30.0 * D), abs=1e-9)


@pytest.mark.parametrize("sets, climbs", [
    (["vehicle.thrust_N=0.0"], -1),                                   # unpowered: a glide
    (["vehicle.thrust_N=150.0", "actuator.scale_error=0.05", "actuator.gain=0.9"], 1),   # a climb
    (["vehicle.thrust_N=0.0", "vehicle.aero_model=nonlinear"], -1),
])
def test_free_flight_trim_is_steady_straight_flight(sets, climbs):
    """X + thrust = m g sin(theta), Z = -m g cos(theta), M = 0 with theta = alpha + gamma: checked
    on the plant's own equations of motion (no acceleration, no rotation), the flight path
    along the velocity, and the glide angle of an unpowered vehicle: tan(-gamma) = D / L."""
    plant = plant_of(*sets, path=FREE)
    res = trim_free_flight(plant, t=1.0)
    assert plant.t == 1.0
    n = plant.n
    dy = plant.derivative(plant.t, plant.y)
    V = float(np.linalg.norm(plant.tug.raw(1.0)[3:6]))
    assert np.max(np.abs(dy[3:6])) < 1e-9 and np.max(np.abs(dy[4 + 6 * n:7 + 6 * n])) < 1e-9, dy
    assert np.max(np.abs(dy[6 * n + 7:])) < 1e-9
    out = plant.outputs()
    gam = res.extra["flight_path_angle_rad"]
    assert out.alpha == pytest.approx(res.alpha, abs=1e-10) and out.beta == pytest.approx(0.0, abs=1e-12)
    assert out.airspeed == pytest.approx(V, rel=1e-12)
    assert res.euler[1] == pytest.approx(res.alpha + gam, abs=1e-14) and res.euler[0] == res.euler[2] == 0.0
    assert np.allclose(plant.V[0], V * np.array([math.cos(gam), 0.0, -math.sin(gam)]), rtol=1e-12)
    assert gam * climbs > 0.005                                    # glides down, climbs up
    if climbs < 0:
        L = -out.aero_force_body[2] * math.cos(res.alpha) + out.aero_force_body[0] * math.sin(res.alpha)
        Dr = -out.aero_force_body[0] * math.cos(res.alpha) - out.aero_force_body[2] * math.sin(res.alpha)
        assert math.tan(-gam) == pytest.approx(Dr / L, rel=1e-8)
    act = plant.cfg.actuator
    assert res.deflections[0] == 0.0 and res.deflections[2] == 0.0 and res.deflections[1] != 0.0
    assert np.allclose(res.commands * (act.gain + act.scale_error), res.deflections, rtol=1e-14)
    assert np.array_equal(plant.cmd, res.commands)
    assert np.allclose(out.surfaces, res.deflections, atol=1e-12)
    # the result: no cable, one mass one cable length behind P, the state set in the plant
    P = plant.tug.raw(1.0)[18:21]
    assert np.allclose(plant.X[0], P - [plant.cfg.cable.length_m, 0.0, 0.0])
    assert np.array_equal(res.positions, plant.X) and np.array_equal(res.velocities, plant.V)
    assert np.allclose(res.quat, plant.quat, atol=1e-15)
    assert (res.beta, res.roll, res.tension_vehicle_N, res.tension_tug_N, res.phi_t, res.theta_t) == (0.0,) * 6
    assert np.array_equal(res.tensions, [0.0]) and np.array_equal(res.vehicle_rel_P_tug_axes, [0.0] * 3)
    assert res.iterations == 1 and 0.0 <= res.residual < 1e-8
    assert res.to_json()["n_masses"] == 1


def test_free_flight_trim_errors():
    with pytest.raises(TrimError, match="^free-flight trim needs cable.attached=false$"):
        trim_free_flight(plant_of(*SHORT))
    # no elevator: the pitching moment vanishes only at alpha = 0, where there is no lift
    with pytest.raises(TrimError, match="^free-flight trim failed: "):
        trim_free_flight(plant_of("vehicle.Cm_de=0.0", "vehicle.CL_de=0.0", path=FREE))


def test_attitude_from_wind_gives_the_body_those_angles():
    rng = np.random.default_rng(3)
    for _ in range(40):
        v = rng.normal(size=3) * [60.0, 10.0, 10.0] + [80.0, 0.0, 0.0]
        a, b, ph = rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), rng.uniform(-1.0, 1.0)
        e = attitude_from_wind(v, a, b, ph)
        assert e[0] == ph and -math.pi <= e[2] < math.pi
        R = Rotation.from_euler("ZYX", [e[2], e[1], e[0]]).as_matrix()       # 3-2-1, body -> NED
        vb = R.T @ v
        V = np.linalg.norm(v)
        assert np.allclose(vb, V * np.array([math.cos(a) * math.cos(b), math.sin(b), math.sin(a) * math.cos(b)]),
                           atol=1e-9 * V)


def test_to_json_reports_the_same_numbers_in_degrees():
    plant = plant_of(*SHORT)
    res = trim_by_angles(plant, 1.0 * D, 0.5 * D, 2.0 * D)
    j = res.to_json()
    assert j["alpha_deg"] == pytest.approx(1.0) and j["beta_deg"] == pytest.approx(0.5) and j["roll_deg"] == pytest.approx(2.0)
    assert (j["alpha_rad"], j["beta_rad"]) == (res.alpha, res.beta)
    assert [j["deflections_rad"][k] for k in ("aileron", "elevator", "rudder")] == list(res.deflections)
    assert [j["commands_rad"][k] for k in ("aileron", "elevator", "rudder")] == list(res.commands)
    assert j["tension_vehicle_N"] == res.tension_vehicle_N and j["tension_tug_N"] == res.tension_tug_N
    assert j["vehicle_position_rel_P_tug_axes_m"] == list(res.vehicle_rel_P_tug_axes)
    assert j["phi_t_deg"] == pytest.approx(math.degrees(res.phi_t)) and j["theta_t_rad"] == res.theta_t
    assert j["phi_t_rad"] == res.phi_t and j["theta_t_deg"] == pytest.approx(math.degrees(res.theta_t))
    assert j["euler_deg"] == pytest.approx(list(np.degrees(res.euler)))
    assert j["n_masses"] == 4 and j["iterations"] == res.iterations and j["force_residual_N"] == res.residual


def test_trim_errors_say_why():
    # the tug must fly straight and steady at the trim time: not inside a turn's transition
    p = plant_of(*SHORT, "tug.maneuvers=[{t_start_s: 0.0, kind: turn, turn_rate_dps: 3.0, transition_s: 2.0}]")
    with pytest.raises(TrimError, match="^equilibrium needs the tug in steady straight flight at the trim time$"):
        trim_by_angles(p, 1.0 * D, 0.0, t=1.0)
    # deflections beyond the actuator's limits
    p = plant_of(*SHORT, "actuator.max_deflection_rad=0.002")
    with pytest.raises(TrimError, match="exceed the actuator limits"):
        trim_by_angles(p, 5.0 * D, 0.0)
    # a vehicle without aerodynamics: the cable angles do not depend on (alpha, beta)
    no_aero = ["cable.aerodynamics=false", "vehicle.CD0=0.0", "vehicle.CL_alpha=0.0", "vehicle.CL_de=0.0",
               "vehicle.CY_beta=0.0", "vehicle.CY_dr=0.0", "vehicle.Cm_alpha=0.0", "vehicle.Cm_q=0.0",
               "vehicle.Cm_de=0.0", "vehicle.Cn_beta=0.0", "vehicle.Cn_r=0.0", "vehicle.Cn_dr=0.0",
               "vehicle.Cl_p=0.0", "vehicle.Cl_da=0.0"]
    with pytest.raises(TrimError, match="^cable-angle trim: singular Jacobian$"):
        trim_for_cable_angles(plant_of(*SHORT, *no_aero), 30.0 * D, 40.0 * D)


def test_trim_for_an_unreachable_cable_angle_fails():
    # a cable leaning forward from the vehicle (Theta_T > 90 deg): out of the vehicle's reach
    with pytest.raises(TrimError, match="^cable-angle trim did not converge$"):
        trim_for_cable_angles(plant_of(*SHORT), 0.0, 120.0 * D)
