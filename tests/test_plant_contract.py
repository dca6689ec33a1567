"""tow_sim.core.plant (the Plant object around the kernels) against physics and its contract:
the wake circulation carries the tug's weight (Kutta-Joukowski), Eq. (14)'s actuator constants
read back from the kernel's derivative, the attitude conversions against scipy, the state and
command checks, the lumped masses, exact step times, the deployment split and its momentum
bound.  Short runs (a few hundred steps at most).  Written for issue 15's mutation testing
(docs/testing.md)."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tow_sim.core import dynamics as dyn
from tow_sim.core.atmosphere import isa
from tow_sim.core.config import load_scenario
from tow_sim.core.plant import Plant, euler_to_quat, quat_to_euler, quat_to_matrix
from tow_sim.core.trim import trim_by_angles

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")
SHORT = ["cable.n_segments=4", "cable.length_m=20"]


def plant_of(*sets, path=BASE):
    return Plant(load_scenario(path, list(sets)))


# --------------------------------------------------------------------------- parameters
def test_wake_circulation_carries_the_tug_weight():
    """Gamma = W / (rho V b') with b' = span factor x span: the lift rho V Gamma b' of the
    horseshoe vortex is the tug's weight; the cores at +-b'/2."""
    p = plant_of("flow.model=wake", "flow.wake_core_radius_m=0.7", "flow.wake_span_factor=0.8",
                 "tug.initial_altitude_m=2000")
    cfg = p.cfg
    rho = isa(2000.0, 0.0)[0]
    assert p.rho == rho
    bp = 0.8 * cfg.tug.wingspan_m
    lift = rho * cfg.tug.speed_mps * p.flowp[dyn.F_GAMMA] * bp
    assert lift == pytest.approx(cfg.tug.mass_kg * p.g, rel=1e-14)
    assert p.flowp[dyn.F_HALF] == pytest.approx(0.5 * bp) and p.flowp[dyn.F_RC] == 0.7
    assert p.flowp[dyn.F_MODEL] == 1.0
    u = plant_of("flow.wind_ned_mps=[1.0, -2.0, 0.5]")
    assert list(u.flowp[dyn.F_WX:dyn.F_WZ + 1]) == [1.0, -2.0, 0.5]
    assert u.flowp[dyn.F_MODEL] == 0.0 and u.flowp[dyn.F_GAMMA] == 0.0


def test_actuator_constants_read_back_from_the_kernel():
    """Eq. (14) x'' = w^2 (K c - x) - 2 zeta w x' (+ eps c feed-through): from rest a command c
    gives x'' = w^2 K c; a rate x' alone gives x'' = -2 zeta w x'; the aileron command is
    clipped at its own limit, the elevator at the common one."""
    p = plant_of(*SHORT, "actuator.natural_frequency_hz=8.0", "actuator.damping_ratio=0.6", "actuator.gain=0.9",
                 "actuator.scale_error=0.05", "actuator.max_deflection_rad=0.3", "actuator.max_rate_rad_s=4.0",
                 "actuator.aileron_max_deflection_rad=0.05")
    trim_by_angles(p, 1.0 * D, 0.0)
    n = p.n
    w = 2.0 * math.pi * 8.0
    y = p.y.copy()
    y[6 * n + 7:6 * n + 13] = 0.0
    dy = p.derivative(0.0, y, np.array([0.01, -0.02, 0.03]))
    assert dy[6 * n + 10:6 * n + 13] == pytest.approx(w * w * 0.9 * np.array([0.01, -0.02, 0.03]), rel=1e-12)
    y[6 * n + 10:6 * n + 13] = [0.5, -1.0, 2.0]                       # rates, no command
    dy = p.derivative(0.0, y, np.zeros(3))
    assert dy[6 * n + 10:6 * n + 13] == pytest.approx(-2 * 0.6 * w * np.array([0.5, -1.0, 2.0]), rel=1e-12)
    assert dy[6 * n + 7:6 * n + 10] == pytest.approx([0.5, -1.0, 2.0])   # x' = rate (within the rate limit)
    y[6 * n + 10:6 * n + 13] = 0.0
    dy = p.derivative(0.0, y, np.array([0.2, 0.2, -0.5]))           # aileron beyond 0.05, rudder beyond 0.3
    assert dy[6 * n + 10:6 * n + 13] == pytest.approx(w * w * 0.9 * np.array([0.05, 0.2, -0.3]), rel=1e-12)
    y[6 * n + 10:6 * n + 13] = [10.0, -10.0, 1.0]
    dy = p.derivative(0.0, y, np.zeros(3))
    assert dy[6 * n + 7:6 * n + 10] == pytest.approx([4.0, -4.0, 1.0])  # the rate limit
    assert p.cfg.actuator.limits_rad == (0.05, 0.3, 0.3)


D = math.pi / 180.0


# --------------------------------------------------------------------------- attitude conversions
def test_euler_quaternion_matrix_against_scipy():
    rng = np.random.default_rng(8)
    for _ in range(40):
        phi, th, psi = rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0)
        q = euler_to_quat(phi, th, psi)
        ref = Rotation.from_euler("ZYX", [psi, th, phi])
        assert np.allclose(quat_to_matrix(q), ref.as_matrix(), atol=1e-14)
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-15)
        assert quat_to_euler(q) == pytest.approx((phi, th, psi), abs=1e-9)
        qs = ref.as_quat()                                                 # scalar last
        assert np.allclose(np.abs(np.dot(q, np.roll(qs, 1))), 1.0, atol=1e-14)
    # gimbal lock clamped: theta = +-90 deg stays finite
    e = quat_to_euler(euler_to_quat(0.0, math.pi / 2, 0.0) * (1 + 1e-12))
    assert np.all(np.isfinite(e)) and e[1] == pytest.approx(math.pi / 2, abs=1e-5)
    assert quat_to_euler([1.0, 0.0, 0.0, 0.0]).tolist() == [0.0, 0.0, 0.0]


# --------------------------------------------------------------------------- state, masses, commands
def test_set_state_normalises_checks_and_resizes():
    p = plant_of(*SHORT)
    trim_by_angles(p, 1.0 * D, 0.0)
    X, V = p.X.copy(), p.V.copy()
    p.set_state(X, V, 3.0 * p.quat, [0.1, 0.2, 0.3], act=np.arange(6.0), t=1.5)
    assert np.linalg.norm(p.quat) == pytest.approx(1.0, abs=1e-15)
    assert list(p.omega) == [0.1, 0.2, 0.3] and list(p.act) == list(np.arange(6.0)) and p.t == 1.5
    assert np.array_equal(p.X, X) and np.array_equal(p.V, V) and p.y.shape == (6 * 4 + 13,)
    p.set_state(X, V, p.quat, np.zeros(3))                 # act not given: zeros
    assert not p.act.any() and p.t == 0.0
    with pytest.raises(ValueError, match="different number of masses needs seglen"):
        p.set_state(X[:3], V[:3], p.quat, np.zeros(3))
    p.set_state(X[:3], V[:3], p.quat, np.zeros(3), seglen=[5.0, 5.0, 0.0])
    assert p.n == 3 and p.y.shape == (6 * 3 + 13,) and list(p.seglen) == [5.0, 5.0, 0.0]
    assert p.r_top(0.0) == pytest.approx(10.0)             # L - inner segments
    with pytest.raises(FloatingPointError, match="non-finite during set_state"):
        p.set_state(X[:3], V[:3], p.quat, [np.nan, 0.0, 0.0])


def test_lumped_masses_are_half_of_each_adjacent_segment_plus_the_vehicle():
    p = plant_of(*SHORT)
    mu = p.cfg.cable.mass_per_length_kg_per_m
    p.set_state(p.X, p.V, p.quat, p.omega, seglen=[2.0, 3.0, 7.0, 0.0])
    r_top = p.r_top(0.0)
    assert r_top == pytest.approx(8.0)
    m = p.node_masses(0.0)
    assert m == pytest.approx([p.cfg.vehicle.mass_kg + mu * 1.0, mu * 2.5, mu * 5.0, mu * 7.5], rel=1e-14)
    # the tug carries the other half of the top segment: in the air mu L in all
    assert m.sum() + 0.5 * mu * r_top == pytest.approx(p.cfg.vehicle.mass_kg + mu * 20.0, rel=1e-14)
    free = plant_of(path=os.path.join(ROOT, "config", "scenarios", "free_flight_base.yaml"))
    assert free.mu == 0.0 and free.node_masses(0.0)[0] == free.cfg.vehicle.mass_kg
    assert free.cablep[dyn.C_MU] == 0.0 and free.cablep[dyn.C_AERO] == 0.0 and not free.project_on


def test_set_command_takes_three_finite_numbers_and_copies_them():
    p = plant_of(*SHORT)
    c = np.array([0.01, -0.02, 0.03])
    p.set_command(c)
    c[0] = 9.0
    assert list(p.cmd) == [0.01, -0.02, 0.03]               # a copy, not the caller's array
    p.set_command([0, 1, 0])
    assert p.cmd.dtype == np.float64 and list(p.cmd) == [0.0, 1.0, 0.0]
    p.set_command(np.array([1, 2, 3], dtype=np.int64))
    assert p.cmd.dtype == np.float64 and list(p.cmd) == [1.0, 2.0, 3.0]
    p.set_command((0.1, -0.2, 0.3))                           # a tuple of floats (the faults' fast path)
    assert p.cmd.dtype == np.float64 and list(p.cmd) == [0.1, -0.2, 0.3]
    p.set_command((1, 2, 3))                                  # a tuple of ints: converted
    assert p.cmd.dtype == np.float64 and list(p.cmd) == [1.0, 2.0, 3.0]
    for bad in ([0.0, 0.0], np.zeros(4), [0.0, np.inf, 0.0], np.array([np.nan, 0.0, 0.0]), np.zeros((3, 1)),
                (0.0, math.nan, 0.0), (0.0, 0.0), (0.0, 0.0, 0.0, 0.0)):
        with pytest.raises(ValueError, match="surface command must be 3 finite numbers"):
            p.set_command(bad)
    assert list(p.cmd) == [1.0, 2.0, 3.0]                   # a refused command changes nothing


def test_step_times_are_exact_multiples_and_the_command_is_held():
    p = plant_of(*SHORT)
    trim_by_angles(p, 1.0 * D, 0.0)
    c = p.cmd.copy() + [0.0, 0.01, 0.0]
    p.step(3, c)
    assert p.t == 3 * 0.002 and p.step_index == 3
    for _ in range(7):
        p.step()
    assert p.t == 10 * 0.002 and np.array_equal(p.cmd, c)   # t_k = k h exactly, not a sum of h
    assert np.max(np.abs(p.segment_length_errors())) < 1e-9
    p.y[0] = np.nan
    with pytest.raises(FloatingPointError, match="non-finite during integration at t="):
        p.step(1)


def test_deployment_splits_the_top_segment_with_a_small_momentum_change():
    """Paying out at 2 m/s from 6 m with a 2 m nominal segment: the top segment splits when it
    passes 1.5 x 2 m; each split adds one mass at 2 m from the one below and keeps every
    segment's length.  The reported momentum change is that of the masses the plant carries:
    a split moves mu l / 2 of cable from the tug's share of the top segment into the chain, at
    about the tow point's velocity (|v_P| = 100 m/s): mu l |v_P| / 2 = 5.95 N s, within 20 %."""
    p = plant_of("cable.length_m=6", "cable.n_segments=3", "cable.deploy_segment_length_m=2.0",
                 "reel.profile=constant_rate", "reel.rate_max_mps=2.0", "reel.end_s=3.0", "sim.duration_s=4")
    trim_by_angles(p, 1.0 * D, 0.0)
    p.step(1000)                                              # 2 s: 6 -> 10 m
    splits = [e for e in p.events if e.kind == "split"]
    assert len(splits) >= 1 and p.n == 3 + len(splits)
    assert [e.n_after for e in splits] == list(range(4, 4 + len(splits)))
    mu, l_nom = p.mu, 2.0
    vP = float(np.linalg.norm(p.tug.raw(0.0)[21:24]))
    for e in splits:
        assert e.momentum_change_Ns == pytest.approx(0.5 * mu * l_nom * vP, rel=0.2), e
    assert np.allclose(p.seglen[3:p.n - 1], l_nom)            # the new inner segments are nominal
    assert p.r_top() <= 1.5 * l_nom + 1e-9 and p.r_top() > 0.0
    assert np.max(np.abs(p.segment_length_errors())) < 1e-8
    L = p.reel(p.t)[0]
    assert L == pytest.approx(10.0, abs=1e-9)
    assert p.node_masses().sum() + 0.5 * mu * p.r_top() == pytest.approx(p.cfg.vehicle.mass_kg + mu * L, rel=1e-12)


def test_retrieval_merges_the_top_segment():
    p = plant_of("cable.length_m=10", "cable.n_segments=5", "reel.profile=constant_rate", "reel.rate_max_mps=-2.0",
                 "reel.end_s=3.0", "sim.duration_s=4")
    trim_by_angles(p, 1.0 * D, 0.0)
    p.step(1000)                                              # 2 s: 10 -> 6 m
    merges = [e for e in p.events if e.kind == "merge"]
    assert merges and p.n == 5 - len(merges) and [e.n_after for e in merges] == list(range(4, 4 - len(merges), -1))
    assert p.r_top() >= 0.25 * 2.0 - 1e-9
    assert np.max(np.abs(p.segment_length_errors())) < 1e-8
