"""Phi_T and Theta_T are defined in the tug-fixed axes x_A y_A z_A (the paper, Sec. II: "fixed in
the towing aircraft ... the x_A axis is the longitudinal axis"), heading, pitch and bank applied,
by one function (tow_sim.core.cableangles) that the plant, the sensors node's truth, the trim
solver and the reports share."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from tow_sim.core.cableangles import cable_angles_ned, to_tug_axes
from tow_sim.core.config import load_scenario
from tow_sim.core.plant import Plant, quat_to_matrix
from tow_sim.core.trim import trim_for_cable_angles

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TURN = os.path.join(ROOT, "config", "scenarios", "tug_turn.yaml")
T_TURN = 10.0                       # in the steady 2 deg/s turn (transition 2-5 s)


def _turning_plant():
    plant = Plant(load_scenario(TURN, []))
    ts = plant.tug.state(T_TURN)
    return plant, ts


def test_tug_banks_in_its_turn_and_the_tow_point_turns_with_it():
    plant, ts = _turning_plant()
    phi, theta, _psi = ts.euler
    V = plant.cfg.tug.speed_mps
    want = math.atan(V * math.radians(2.0) / plant.g)      # coordinated level turn
    assert phi == pytest.approx(want, rel=1e-12) and math.degrees(phi) > 19.0
    rho = np.array(plant.cfg.tug.tow_point_body_m)
    np.testing.assert_allclose(ts.p_pos_ned - ts.pos_ned, quat_to_matrix(ts.quat) @ rho, atol=1e-9)
    # the offset (-5, 0, 1) m: in the right bank its 1 m "down" (the belly) leans out of the turn
    right = np.array([-math.sin(ts.euler[2]), math.cos(ts.euler[2]), 0.0])
    assert float(right @ (ts.p_pos_ned - ts.pos_ned)) == pytest.approx(-math.sin(phi), abs=1e-9)
    assert to_tug_axes(ts.p_pos_ned - ts.pos_ned, ts.quat) == pytest.approx(rho, abs=1e-9)


def test_cable_hanging_straight_down_in_earth_axes_has_phi_t_minus_bank():
    plant, ts = _turning_plant()
    phi, theta, _psi = ts.euler
    ph, th = cable_angles_ned([0.0, 0.0, 1.0], ts.quat)
    assert ph == pytest.approx(-phi, abs=1e-12)
    assert th == pytest.approx(math.pi / 2 - theta, abs=1e-12)


def test_plant_and_sensor_truth_give_the_tug_axes_angles_in_the_banked_turn():
    """The plant's outputs (numba kernel) and the sensors node's truth rebuilt from messages: a
    vehicle placed straight below the mass above it reads Phi_T = -bank."""
    from tow_sim.nodes.common import truth_from_messages
    plant, ts = _turning_plant()
    n = plant.n
    P = ts.p_pos_ned
    X = P + np.outer(np.arange(n, 0, -1) * 5.0, [-1.0, 0.0, 1.0]) / math.sqrt(2)
    X[0] = X[1] + [0.0, 0.0, 5.0]          # the vehicle hangs straight down below m_2
    plant.set_state(X, np.tile(ts.p_vel_ned, (n, 1)), [1.0, 0.0, 0.0, 0.0], np.zeros(3), t=T_TURN)
    out = plant.outputs()
    phi, theta, _ = ts.euler
    assert out.cable_phi_t == pytest.approx(-phi, abs=1e-12)
    assert out.cable_theta_t == pytest.approx(math.pi / 2 - theta, abs=1e-12)
    w = truth_from_messages(T_TURN, ts, {"quat_ned_frd": out.veh_quat, "pos_ned": out.veh_pos_ned,
                                         "vel_ned": out.veh_vel_ned, "omega_frd": out.veh_omega_body},
                            {"acc_ned": out.veh_acc_ned, "omega_dot_frd": np.zeros(3)},
                            {"force": out.force_on_tug_ned}, {"node_pos_ned": out.node_pos_ned, "p_pos_ned": P},
                            {"length_m": out.reel_length, "rate_mps": out.reel_rate},
                            {"defl": out.surfaces}, plant.cfg.vehicle.attach_point_body_m, plant.g)
    assert w.cable_phi_t == out.cable_phi_t and w.cable_theta_t == out.cable_theta_t


def test_level_flight_theta_t_is_measured_from_the_pitched_tug_axis():
    """The tug flies at its angle of attack (3 deg, generic_tug.yaml): x_A points 3 deg above the
    horizon, so a trim at Theta_T = 45 deg in tug axes puts the cable at 48 deg below the horizon
    in Earth axes (in heading-only axes it would read 48 deg)."""
    cfg = load_scenario(os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml"), [])
    alpha_tug = math.radians(cfg.tug.angle_of_attack_deg)
    assert alpha_tug > 0.0
    plant = Plant(cfg)
    r = trim_for_cable_angles(plant, 0.0, math.radians(45.0))
    assert math.degrees(r.theta_t) == pytest.approx(45.0, abs=1e-7)
    d = plant.X[0] - plant.X[1]                                  # down the cable at the vehicle
    below = math.atan2(d[2], -d[0])
    assert math.degrees(below) == pytest.approx(45.0 + math.degrees(alpha_tug), abs=1e-6)
    assert abs(d[1]) < 1e-9


# ----------------------------------------------------------------------------- air
def test_air_is_the_isa_at_the_tug_altitude_for_every_mass():
    """ASSUMPTION (docs/physics.md "Air"): one ISA air at the tug's altitude; the vehicle's
    aerodynamics and the cable drag scale with that density (here a tug at 3000 m)."""
    from tow_sim.core import dynamics as dyn
    from tow_sim.core.atmosphere import isa
    base = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")
    lo = Plant(load_scenario(base, []))
    hi = Plant(load_scenario(base, ["tug.initial_altitude_m=3000.0"]))
    rho0, _p, _T, a0 = isa(0.0)
    rho3, _p, _T, a3 = isa(3000.0)
    assert lo.rho == rho0 and hi.rho == rho3 and hi.sound_speed == a3 and lo.sound_speed == a0
    assert hi.envp[dyn.E_RHO] == rho3 and hi.envp[dyn.E_A] == a3
    out_lo, out_hi = np.zeros(9), np.zeros(9)
    dyn.vehicle_aero(lo.vehp, lo.envp, 100.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.01, 0.0, out_lo)
    dyn.vehicle_aero(hi.vehp, hi.envp, 100.0, 0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.01, 0.0, out_hi)
    np.testing.assert_allclose(out_hi[:6], out_lo[:6] * rho3 / rho0, rtol=1e-12)
    # the vehicle, below the tug, sees the tug's air, not the ISA of its own altitude
    trim_for_cable_angles(hi, 0.0, math.radians(45.0))
    assert hi.X[0][2] - hi.tug.raw(0.0)[2] > 0.25 * hi.cfg.cable.length_m and hi.envp[dyn.E_RHO] == rho3


def test_atmosphere_altitude_that_disagrees_with_the_tug_is_rejected():
    from tow_runtime.config import ConfigError
    base = os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml")
    with pytest.raises(ConfigError, match=r"atmosphere\.altitude_m.*tug\.initial_altitude_m = 0 m"):
        load_scenario(base, ["atmosphere.altitude_m=1000.0"])
    assert load_scenario(base, ["atmosphere.altitude_m=0.0"]).air_altitude_m == 0.0


def test_shipped_scenarios_fly_the_paper_sea_level():
    """Every shipped scenario loads (none gives an atmosphere altitude off the tug's) and the
    paper's cases fly at Table 1's sea level."""
    import glob
    for f in sorted(glob.glob(os.path.join(ROOT, "config", "scenarios", "*.yaml"))):
        cfg = load_scenario(f, [])
        assert cfg.atmosphere.altitude_m in (None, cfg.tug.initial_altitude_m), f
        if os.path.basename(f).startswith(("case", "pitch_", "roll_", "towed_trim", "deployment")):
            assert cfg.air_altitude_m == 0.0, f


def test_cable_angles_against_scipy_rotation_for_random_attitudes():
    """The one definition (core.cableangles) against an independent one: scipy's Rotation for R^T d,
    and the angles from their geometric definitions (Theta_T from the dot product with -x_A, Phi_T
    as the azimuth of the cable's projection on the y_A z_A plane, 0 straight down)."""
    from scipy.spatial.transform import Rotation
    from tow_sim.core import cableangles as CA
    rng = np.random.default_rng(16)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        d = rng.normal(size=3) * rng.uniform(0.1, 50.0)
        rot = Rotation.from_quat([q[1], q[2], q[3], q[0]])       # scipy: scalar last
        v = rot.inv().apply(d)
        assert np.allclose(CA.ned_to_tug(*d, *q), v, rtol=0, atol=1e-12 * np.linalg.norm(d))
        u = v / np.linalg.norm(v)
        theta = np.arccos(np.clip(-u[0], -1.0, 1.0))
        phi = np.arctan2(-u[1], u[2])
        got_phi, got_theta = CA.cable_angles_ned(d, q)
        assert got_theta == pytest.approx(theta, abs=1e-9)
        assert np.angle(np.exp(1j * (got_phi - phi))) == pytest.approx(0.0, abs=1e-9)
        origin = rng.normal(size=3)
        pts = rng.normal(size=(5, 3))
        assert np.allclose(CA.to_tug_axes(list(d), list(q)), v, rtol=0, atol=1e-12 * np.linalg.norm(d))
        assert np.allclose(CA.points_to_tug(pts, q, origin), rot.inv().apply(pts - origin), atol=1e-12)
