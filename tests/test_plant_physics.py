"""Plant core against analytic results and an independent reference formulation."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tow_sim.core.config import load_scenario
from tow_sim.core.plant import Plant, euler_to_quat
from tow_sim.core.reference import reference_derivative
from tow_sim.core.trim import trim_by_angles, trim_for_cable_angles

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")

NO_AERO = [
    "cable.aerodynamics=false",
    "vehicle.CD0=0.0", "vehicle.CL_alpha=0.0", "vehicle.CL_de=0.0", "vehicle.CY_beta=0.0",
    "vehicle.CY_dr=0.0", "vehicle.Cm_alpha=0.0", "vehicle.Cm_q=0.0", "vehicle.Cm_de=0.0",
    "vehicle.Cn_beta=0.0", "vehicle.Cn_r=0.0", "vehicle.Cn_dr=0.0", "vehicle.Cl_p=0.0",
    "vehicle.Cl_da=0.0",
]


def scenario(*overrides):
    return load_scenario(BASE, list(overrides))


def rest_state_hanging(plant, angles_from_vertical):
    """Chain with segment s at angle a_s from the downward vertical in the x-z plane of P."""
    n = plant.n
    ts = plant.tug.raw(0.0)
    P, vP = ts[18:21], ts[21:24]
    r = plant.seglen.copy()
    r[n - 1] = plant.r_top(0.0)
    pts = [P]
    for s in range(n - 1, -1, -1):
        a = angles_from_vertical[s]
        pts.append(pts[-1] + r[s] * np.array([-math.sin(a), 0.0, math.cos(a)]))
    X = np.array(pts[1:][::-1])
    V = np.tile(vP, (n, 1))
    return X, V


def test_single_pendulum_period():
    l = 10.0
    plant = Plant(scenario(*NO_AERO, f"cable.length_m={l}", "cable.n_segments=1", "sim.plant_dt_s=0.001"))
    amp = math.radians(2.0)
    X, V = rest_state_hanging(plant, [amp])
    plant.set_state(X, V, [1, 0, 0, 0], [0, 0, 0])
    ts, xs = [], []
    P0 = plant.tug.raw(0)[18:21]
    for k in range(12000):
        plant.step(1)
        ts.append(plant.t)
        xs.append(plant.X[0, 0] - plant.tug.raw(plant.t)[18])
    xs = np.array(xs) - 0.0
    ts = np.array(ts)
    # zero crossings of the swing (x relative to P)
    s = np.sign(xs)
    idx = np.where(np.diff(s) != 0)[0]
    tc = ts[idx] - xs[idx] * (ts[idx + 1] - ts[idx]) / (xs[idx + 1] - xs[idx])
    period = 2 * np.mean(np.diff(tc))
    T0 = 2 * math.pi * math.sqrt(l / 9.80665)
    # finite-amplitude correction (1 + a^2/16) is 8e-5 at 2 deg: far inside the 0.2 % tolerance
    assert abs(period - T0) / T0 < 0.002, (period, T0)


def test_end_loaded_chain_matches_catenary():
    """No cable aero, the vehicle pulled back by its drag only: the discrete equilibrium is the
    catenary with horizontal tension H and an end weight (continuous formula, n = 50)."""
    ov = [o for o in NO_AERO if not o.startswith("vehicle.CD0")] + ["cable.n_segments=50", "vehicle.CD0=0.4"]
    plant = Plant(scenario(*ov))
    res = trim_by_angles(plant, 0.0, 0.0)
    mu, g = plant.mu, plant.g
    L = plant.cfg.cable.length_m
    H = 0.4 * 0.5 * plant.rho * 100.0 ** 2 * plant.cfg.vehicle.ref_area_m2
    W0 = plant.cfg.vehicle.mass_kg * g
    w = mu * g
    # arc length s from the vehicle up: V(s) = W0 + w s, x(s) = H/w asinh, z(s) = sqrt(H^2+V^2)/w
    s = np.linspace(0.0, L, 2001)
    Vs = W0 + w * s
    xs = (H / w) * (np.arcsinh(Vs / H) - np.arcsinh(W0 / H))
    zs = (np.sqrt(H ** 2 + Vs ** 2) - np.sqrt(H ** 2 + W0 ** 2)) / w
    # the model's shape relative to the vehicle (forward = +x, up = -z)
    P = plant.tug.raw(0)[18:21]
    pts = np.vstack([res.positions, P[None, :]])
    rel = pts - pts[0]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    xm = np.interp(arc, s, xs)
    zm = np.interp(arc, s, zs)
    err = np.hypot(rel[:, 0] - xm, -rel[:, 2] - zm).max()
    assert err < 0.005 * L, err
    # and the tension at P is sqrt(H^2 + (W0 + w L)^2)
    Ttop = math.hypot(H, W0 + w * L)
    assert abs(res.tension_tug_N - Ttop) / Ttop < 0.005


def test_energy_conserved_swinging_chain():
    plant = Plant(scenario(*NO_AERO, "cable.n_segments=6", "cable.length_m=30.0", "sim.plant_dt_s=0.0005"))
    angles = np.radians([40.0, 30.0, 25.0, 20.0, 10.0, 5.0])
    X, V = rest_state_hanging(plant, angles)
    plant.set_state(X, V, euler_to_quat(0.1, 0.05, 0.0), [0.3, -0.2, 0.1])
    vP = plant.tug.raw(0)[21:24]

    def energy():
        m = plant.node_masses()
        rel = plant.V - vP     # P moves at constant velocity: energy in P's inertial frame
        ke = 0.5 * float((m * (rel ** 2).sum(axis=1)).sum())
        I = np.asarray(plant.cfg.vehicle.inertia_kg_m2)
        w = plant.omega
        ke += 0.5 * float((I * w * w).sum())  # torque-free, attach at c.g.: constant
        pe = -float((m * (plant.X[:, 2] - plant.tug.raw(plant.t)[20])).sum()) * plant.g
        return ke + pe

    E0 = energy()
    # energy scale: swing energy above the hanging rest
    m = plant.node_masses()
    depth = np.cumsum(plant.seglen[::-1])[::-1]
    E_rest = -float((m * depth).sum()) * plant.g
    scale = E0 - E_rest
    worst_len = 0.0
    drift = 0.0
    for k in range(100):
        plant.step(2000)   # 1 s
        drift = max(drift, abs(energy() - E0))
        worst_len = max(worst_len, np.abs(plant.segment_length_errors()).max())
    assert drift / abs(scale) < 1e-6, (drift, scale)
    assert worst_len < 1e-9


def test_free_vehicle_and_towed_equilibrium_converges_with_n():
    res = {}
    for n in (10, 40):
        plant = Plant(scenario(f"cable.n_segments={n}"))
        r = trim_by_angles(plant, math.radians(1.0), 0.0)
        res[n] = r.vehicle_rel_P_tug_axes
    L = 50.0
    assert np.linalg.norm(res[10] - res[40]) < 0.005 * L, (res[10], res[40])


@pytest.mark.parametrize("by", ["angles", "cable_angles"])
def test_dynamic_run_from_equilibrium_stays(by):
    plant = Plant(scenario())
    if by == "angles":
        trim_by_angles(plant, math.radians(1.0), math.radians(0.5))
    else:
        trim_for_cable_angles(plant, math.radians(45.0), math.radians(40.0))
    rel0 = plant.X[0] - plant.tug.raw(0)[18:21]
    plant.step(5000)   # 10 s at 2 ms
    rel1 = plant.X[0] - plant.tug.raw(plant.t)[18:21]
    assert np.linalg.norm(rel1 - rel0) < 1e-4


def _random_state(plant, rng):
    n = plant.n
    X, V = rest_state_hanging(plant, rng.uniform(-1.2, 1.2, n))
    V = V + rng.normal(0, 3.0, V.shape)
    q = rng.normal(size=4)
    return X, V, q / np.linalg.norm(q), rng.normal(0, 1.0, 3), rng.normal(0, 0.05, 6)


@pytest.mark.parametrize("attach", ["cg", "offset"])
def test_reference_formulation_agrees(attach):
    rng = np.random.default_rng(1234)
    ov = ["cable.n_segments=7", "reel.profile=constant_rate", "reel.rate_max_mps=-2.0", "reel.end_s=5.0",
          "flow.model=wake", "flow.wake_core_radius_m=0.8", "vehicle.aero_model=nonlinear"]
    if attach == "offset":
        ov.append("vehicle.attach_point_body_m=[0.3, 0.02, -0.05]")
    plant = Plant(scenario(*ov))
    for trial in range(5):
        X, V, q, w, act = _random_state(plant, rng)
        plant.set_state(X, V, q, w, act)
        cmd = rng.normal(0, 0.05, 3)
        t = float(rng.uniform(0.0, 3.0))
        fast = plant.derivative(t, plant.y, cmd)
        ref = reference_derivative(plant, t, plant.y, cmd)
        scale = np.maximum(1.0, np.abs(ref))
        assert np.max(np.abs(fast - ref) / scale) < 1e-8


def test_rk4_agrees_with_solve_ivp():
    plant = Plant(scenario("cable.n_segments=5", "sim.project_constraints=false", "sim.plant_dt_s=0.001"))
    trim_by_angles(plant, math.radians(1.0), 0.0)
    y0 = plant.y.copy()
    y0[6 * plant.n + 4 + 2] += 0.1   # yaw-rate perturbation
    plant.set_state(y0[:3 * plant.n].reshape(-1, 3), y0[3 * plant.n:6 * plant.n].reshape(-1, 3),
                    y0[6 * plant.n:6 * plant.n + 4], y0[6 * plant.n + 4:6 * plant.n + 7], y0[6 * plant.n + 7:])
    y_start = plant.y.copy()
    plant.step(5000)
    sol = solve_ivp(lambda t, y: plant.derivative(t, y), (0.0, 5.0), y_start, method="DOP853",
                    rtol=1e-12, atol=1e-12)
    yend = sol.y[:, -1]
    n = plant.n
    pos_err = np.max(np.abs(plant.y[:3 * n] - yend[:3 * n]))
    rate_err = np.max(np.abs(plant.y[6 * n + 4:6 * n + 7] - yend[6 * n + 4:6 * n + 7]))
    assert pos_err < 1e-6 and rate_err < 1e-6, (pos_err, rate_err)


@pytest.mark.parametrize("shape", ["trailing", "vertical_up", "sideways"])
def test_singular_orientations_run(shape):
    plant = Plant(scenario("cable.n_segments=8"))
    n = plant.n
    ts = plant.tug.raw(0.0)
    P, vP = ts[18:21], ts[21:24]
    d = {"trailing": np.array([-1.0, 0, 0]), "vertical_up": np.array([0, 0, -1.0]),
         "sideways": np.array([0, 1.0, 0])}[shape]
    r = plant.seglen.copy()
    r[n - 1] = plant.r_top()
    dist = np.cumsum(r[::-1])[::-1]
    X = P + dist[:, None] * d
    V = np.tile(vP, (n, 1))
    plant.set_state(X, V, [1, 0, 0, 0], [0, 0, 0])
    plant.step(1000)
    assert np.all(np.isfinite(plant.y))
    assert np.abs(plant.segment_length_errors()).max() < 1e-9


def test_retrieval_profile_and_mass_bookkeeping():
    plant = Plant(scenario("reel.profile=ramp", "reel.rate_max_mps=-7.6", "reel.ramp_s=2.0",
                           "reel.ramp_down_start_s=7.0", "reel.end_s=8.0", "reel.start_s=0.0",
                           "sim.duration_s=15.0"))
    trim_by_angles(plant, math.radians(1.0), 0.0)
    mu = plant.mu
    L0 = plant.outputs().reel_length
    from scipy.integrate import quad

    def rate(tau):   # Sec. IV retrieval rate, R = -7.6 m/s, t1 = 2, t2 = 7, t3 = 8 s (reel.py docstring)
        R = -7.6
        if tau <= 2.0:
            return 0.5 * R * (1.0 - math.cos(math.pi * tau / 2.0))
        if tau <= 7.0:
            return R
        if tau <= 8.0:
            return 0.5 * R * (1.0 + math.cos(math.pi * (tau - 7.0)))
        return 0.0

    lengths = []
    for k in range(150):
        plant.step(50)   # 0.1 s
        o = plant.outputs()
        lengths.append(o.reel_length)
        # the cable in the air, from the lumped masses (the node masses less the vehicle, plus
        # the half top segment carried at P), is mu times the length the rate profile gives
        # (integrated numerically here, not reel.py's closed form): no cable mass is lost or made
        # by the re-lumping at the merges
        cable_nodes = plant.node_masses().sum() - plant.cfg.vehicle.mass_kg
        in_air = cable_nodes + 0.5 * mu * plant.r_top()
        L_hand = L0 + quad(rate, 0.0, plant.t, points=[2.0, 7.0, 8.0], limit=100)[0]
        assert abs(in_air - mu * L_hand) < 1e-9 * mu * L0
        assert abs(in_air - o.mass_in_air_kg) < 1e-12
        assert abs(o.mass_reeled_kg - mu * (L0 - L_hand)) < 1e-9 * mu * L0
        assert np.all(np.isfinite(plant.y))
    # a merge removes the mass next to P, mu (l + r_top)/2 <= mu 1.25 l / 2 (r_top < 0.25 l), and
    # re-lumps its cable to the neighbours: the momentum change it records cannot exceed that
    # mass's momentum at the tow speed (measured: 15.8-16.0 N s per merge, i.e. mu l x 54 m/s,
    # of the bound's 18.6 N s -- more than docs/physics.md's "of order mu l |dv|, small")
    l_nom = plant.l_nom
    merges = [e for e in plant.events if e.kind == "merge"]
    bound = 0.5 * mu * 1.25 * l_nom * plant.cfg.tug.speed_mps
    assert merges and all(0.0 < e.momentum_change_Ns <= bound for e in merges), (merges, bound)
    assert abs(lengths[79] - 0.6) < 1e-9      # t = 8 s
    assert abs(lengths[-1] - 0.6) < 1e-9
    assert plant.n == 1
    assert len([e for e in plant.events if e.kind == "merge"]) == 9
