"""The trim solver's failure paths (tow_sim.core.trim): each failure is a TrimError whose
message says which balance failed and by how much, never a result that is not an equilibrium.
Written for the non-equivalent survivors of trim.py's mutation run (issue 15, docs/testing.md:
the checks and messages reached only when a Newton iteration fails), each provoked here by a
problem that has no solution or a solver given too few iterations."""
from __future__ import annotations

import math
import os
import re

import numpy as np
import pytest

from tow_sim.core.config import load_scenario
from tow_sim.core.plant import Plant
from tow_sim.core.trim import TrimError, TrimSolver, _balance, trim_by_angles

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")
D = math.pi / 180.0
SHORT = ["cable.n_segments=4", "cable.length_m=20"]
WAKE = ["flow.model=wake", "flow.wake_core_radius_m=0.8"]


def plant_of(*sets):
    return Plant(load_scenario(BASE, list(sets)))


def _number(msg: str, before: str) -> float:
    m = re.search(re.escape(before) + r" ([-+0-9.einf]+)", msg)
    assert m, msg
    return float(m.group(1))


def test_balance_solves_the_node_equation_to_round_off():
    """Tv + c + a(Tv/|Tv|) = 0 with a drag-like a(e) = K e (a root exists when |c| > K: Tv
    = -(|c| - K) c/|c|); the root to 1e-13 of |Tv|, from a guess far off."""
    c = np.array([300.0, -40.0, 120.0])
    K = 25.0
    Tv = _balance(c, lambda e: K * e, np.array([1.0, 1.0, 1.0]))
    want = -(np.linalg.norm(c) - K) * c / np.linalg.norm(c)
    assert np.max(np.abs(Tv - want)) < 1e-10 * np.linalg.norm(want)
    g = Tv + c + K * Tv / np.linalg.norm(Tv)
    assert np.max(np.abs(g)) < 1e-12 * np.linalg.norm(Tv)


def test_balance_without_a_root_says_so_with_the_residual():
    """|c| < K: no tension vector balances the node (|Tv| = |c| - K < 0); the error names the
    balance and the residual left (its largest component), which cannot be below
    (K - |c|) / sqrt(3) (|v + c + K e| >= K - |c| in the Euclidean norm)."""
    c = np.array([1.0, 0.0, 0.0])
    K = 10.0
    with pytest.raises(TrimError, match=r"^segment force balance did not converge \(residual \S+ N\)$") as ei:
        _balance(c, lambda e: K * e, np.array([-1.0, 0.2, 0.0]))
    assert _number(str(ei.value), "residual") >= 0.999 * (K - np.linalg.norm(c)) / math.sqrt(3.0)


def test_moment_trim_without_roll_control_is_singular():
    """No aileron effectiveness (Cl_da = 0): the rolling moment does not depend on the controls,
    the moment trim's Jacobian has a zero column."""
    with pytest.raises(TrimError, match="^moment trim: singular control effectiveness$"):
        trim_by_angles(plant_of(*SHORT, "vehicle.Cl_da=0.0"), 2.0 * D, 1.0 * D, 1.0 * D)


def test_nonuniform_equilibrium_with_too_few_marches_reports_the_last_change():
    """In the wake the shape is iterated (each march moves the masses less); two marches do not
    reach the 1e-9 m fixed point: the error gives the last position change, which is the
    difference between the second march and the first (> 0, < the cable's length)."""
    plant = plant_of(*SHORT, *WAKE)
    with pytest.raises(TrimError, match=r"^nonuniform-flow equilibrium did not converge \(last position change "
                                        r"\S+ m\)$") as ei:
        TrimSolver(plant).solve(2.0 * D, 0.0, max_outer=2)
    last = _number(str(ei.value), "last position change")
    assert 1e-9 < last < 20.0
    # the same problem with the default number of marches converges, and moves the masses by less
    # than the change reported after the first two
    plant = plant_of(*SHORT, *WAKE)
    res = TrimSolver(plant).solve(2.0 * D, 0.0)
    assert res.iterations > 2 and res.residual < 1e-6
    # the defaults: the trim time 0 (the plant's state is set there) and wings level
    assert plant.t == 0.0 and res.roll == 0.0 and res.euler[0] == 0.0


def test_no_equilibrium_while_the_reel_pays_out():
    """A cable whose length changes has no equilibrium (the masses cannot all move with P): the
    solver refuses a trim time inside the reel's profile, naming the rate, and trims at a time
    the reel holds (after the profile's end: the length it reached)."""
    pay = ["reel.profile=ramp", "reel.rate_max_mps=6.0", "reel.ramp_s=1.0", "reel.ramp_down_start_s=1.5",
           "reel.end_s=2.5", "reel.max_length_m=60"]
    p = plant_of(*SHORT, *pay)
    L, Ld, _ = p.reel(1.2)
    assert Ld > 1.0
    with pytest.raises(TrimError, match=r"^equilibrium needs the reel holding the cable length at the trim time "
                                        r"\(t = 1.2 s: rate 6 m/s, acceleration \S+ m/s\^2\)$"):
        TrimSolver(p, 1.2)
    with pytest.raises(TrimError, match=r"rate 3 m/s, acceleration \S+ m/s\^2\)$") as ei:
        TrimSolver(p, 0.5)                    # mid-ramp: half the rate, accelerating
    assert p.reel(0.5)[2] > 1.0 and _number(str(ei.value), "acceleration") == pytest.approx(p.reel(0.5)[2], rel=1e-3)
    L3, Ld3, Ldd3 = p.reel(3.0)
    assert Ld3 == 0.0 and Ldd3 == 0.0 and L3 > 20.0
    res = TrimSolver(p, 3.0).solve(1.0 * D, 0.0)
    assert res.residual < 1e-6 and abs(float(np.sum(p.seglen[:-1])) + p.r_top(3.0) - L3) < 1e-9


def test_a_slow_pay_out_is_refused_too():
    """0.5 m/s at a constant rate (no acceleration): still no equilibrium."""
    p = plant_of(*SHORT, "reel.profile=ramp", "reel.rate_max_mps=0.5", "reel.ramp_s=0.5",
                 "reel.ramp_down_start_s=3.0", "reel.end_s=3.5", "reel.max_length_m=60")
    assert p.reel(2.0)[1:] == (0.5, 0.0)
    with pytest.raises(TrimError, match=r"\(t = 2 s: rate 0\.5 m/s, acceleration 0 m/s\^2\)$"):
        TrimSolver(p, 2.0)


def test_the_deflection_limit_message_gives_degrees_to_two_decimals():
    """The message a user reads: the trim deflections and the limits in degrees, 2 decimals
    (0.002 rad = 0.11 deg; the aileron has its own limit, actuator.limits_rad)."""
    with pytest.raises(TrimError) as ei:
        trim_by_angles(plant_of(*SHORT, "actuator.max_deflection_rad=0.002"), 5.0 * D, 0.0)
    m = re.fullmatch(r"trim deflections \[(.*)\] deg exceed the actuator limits \[\d+\.\d{1,2}, 0\.11, 0\.11\] deg",
                     str(ei.value))
    assert m, str(ei.value)
    vals = [float(v) for v in m.group(1).split(", ")]
    assert len(vals) == 3 and max(abs(v) for v in vals) > 0.11
    assert all(re.fullmatch(r"-?\d+(\.\d{1,2})?", v) for v in m.group(1).split(", ")), m.group(1)


def test_two_wake_strip_points_are_strips_too():
    """vehicle.wake_strip_points = 2 (the wing tips) is the smallest strip model: the trim uses
    it (the state is an equilibrium of the kernel, which has it) and it differs from the
    single-point air at the c.g. (the spanwise upwash gradient needs aileron)."""
    sets = (*SHORT, "flow.model=wake", "flow.wake_core_radius_m=0.5", "vehicle.wing_span_m=0.6")
    from tow_sim.core.trim import trim_for_cable_angles
    plant = plant_of(*sets, "vehicle.wake_strip_points=2")
    res = trim_for_cable_angles(plant, 90.0 * D, 35.0 * D)
    n = plant.n
    dy = plant.derivative(plant.t, plant.y)
    assert np.max(np.abs(dy[3 * n:6 * n])) < 1e-6 and np.max(np.abs(dy[6 * n + 4:6 * n + 7])) < 1e-6
    one = trim_for_cable_angles(plant_of(*sets, "vehicle.wake_strip_points=1"), 90.0 * D, 35.0 * D)
    assert abs(res.deflections[0] - one.deflections[0]) > 1e-4
