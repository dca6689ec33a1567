"""The end of Case 2 (retrieval 50 m -> 0.6 m): what drives the loop over the tow point.

docs/physics.md "End of retrieval (Case 2)".  The runs go through ``ClosedLoop`` in-process (the
composition the headless runner and the nodes use) and record the truth per control tick.

This analysis was made with the midpoint drag lumping and the 20 deg aileron, the defaults before
issue 16; it is kept as that study (every run below uses those settings, ``STUDY``).  With the
paper's lumping Case 2 (SCAS on) swings without looping over P: tests/test_paper_cases.py.
"""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

from tow_sim.closedloop import ClosedLoop, build_plant
from tow_sim.core.config import load_scenario as _load_scenario
from tow_sim.stability import reduced_jacobian

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCEN = os.path.join(ROOT, "config", "scenarios")
CASE2 = os.path.join(SCEN, "case2_retrieval.yaml")
ALPHA_50M_DEG = 0.6139459703958724          # the 50 m trim of the study (cable 45 deg below the horizon)
# The study's trim point is the one it was made at: the cable 45 deg below the horizon, which the
# heading-only cable axes of the time called Theta_T = 45 deg; in the tug-fixed axes (issue 16 item
# 5, the tug pitched up by its 3 deg angle of attack) that is Theta_T = 42 deg.
STUDY = ["cable.drag_lumping=midpoint", "trim.theta_t_deg=42.0",
         "autopilot.trim_table=" + os.path.join(ROOT, "config", "trim_tables", "paper_vehicle_50m_midpoint.json"),
         "actuator.aileron_max_deflection_rad=0.349", "autopilot.limits.aileron_max_rad=0.35"]


def load_scenario(path, overrides=()):
    return _load_scenario(path, STUDY + list(overrides))


SHORT = ["reel.profile=hold", "cable.n_segments=1", "trim.by=angles", f"trim.alpha_deg={ALPHA_50M_DEG}"]


def trace(path, *overrides):
    """Per tick: t, Theta_T, Phi_T (deg), tension at the vehicle (N), at the tug (N), reel length,
    vehicle position relative to P (NED, m)."""
    cl = ClosedLoop(load_scenario(path, list(overrides)))
    rows, rel = [], []
    while not cl.done():
        r = cl.tick()
        o = r.out
        rows.append((r.t, math.degrees(o.cable_theta_t), math.degrees(o.cable_phi_t), float(o.tensions[0]),
                     float(o.tensions[-1]), o.reel_length))
        rel.append(o.veh_pos_ned - o.tug.p_pos_ned)
    a = np.array(rows)
    return dict(t=a[:, 0], theta=a[:, 1], phi=a[:, 2], Tv=a[:, 3], Tt=a[:, 4], L=a[:, 5], rel=np.array(rel))


@pytest.fixture(scope="module")
def case2():
    return trace(CASE2)


def test_short_cable_equilibrium_of_the_held_deflections():
    """Same alpha (same deflections, cable at the c.g.) as the 50 m trim: on 0.6 m the cable at the
    vehicle sits at 61.2 deg, not 45. The 45 deg of the 50 m trim include the drag of half the
    first 5 m segment, lumped at the vehicle: one 5 m segment gives 45 deg again."""
    plant06, r06 = build_plant(load_scenario(CASE2, SHORT + ["cable.length_m=0.6"]))
    # REGRESSION VALUES (this model's snapshot, docs/physics.md; regenerate with a physics
    # change such as the cable drag lumping): 1.1579 deg, 58.18 deg, 189.6 N (Theta_T in the tug-fixed
    # axes: 61.18 deg in the heading-only axes of the time, the 3 deg of the tug's pitch apart)
    assert math.degrees(r06.deflections[1]) == pytest.approx(1.1579, abs=1e-3)
    assert math.degrees(r06.theta_t) == pytest.approx(58.18, abs=0.05)
    assert r06.tension_vehicle_N == pytest.approx(189.6, abs=0.5)
    # physical checks behind them: the same alpha as the 50 m trim means the same deflections
    # (the trim solver held them), and the state is an equilibrium of the equations of motion
    # (the vehicle and the single cable mass unaccelerated, no angular acceleration)
    n = plant06.n
    d = plant06.derivative(0.0, plant06.y.copy(), r06.commands)
    assert np.abs(d[3 * n:6 * n]).max() < 1e-6 and np.abs(d[6 * n + 4:6 * n + 7]).max() < 1e-6
    r50 = build_plant(load_scenario(CASE2))[1]
    assert math.degrees(r50.alpha) == pytest.approx(ALPHA_50M_DEG, abs=1e-9)
    assert r06.deflections[1] == pytest.approx(r50.deflections[1], rel=1e-6)
    r5 = build_plant(load_scenario(CASE2, SHORT + ["cable.length_m=5.0"]))[1]
    assert math.degrees(r5.theta_t) == pytest.approx(42.0, abs=0.05)   # the study's 50 m trim point


def test_short_cable_equilibrium_linear_modes_surfaces_held():
    """Linearization at the 0.6 m equilibrium, surfaces held (SCAS off): the pendulum in the
    vertical plane is barely damped (period 1.9 s), the lateral one grows slowly."""
    plant, res = build_plant(load_scenario(CASE2, SHORT + ["cable.length_m=0.6"]))
    plant.set_command(res.commands)
    lin = reduced_jacobian(plant)
    osc = (np.abs(lin.eigvals.imag) > 1.0) & (np.abs(lin.eigvals.imag) < 10.0)
    lon = lin.eigvals[osc & (lin.lateral_fraction < 0.5)]
    lat = lin.eigvals[osc & (lin.lateral_fraction > 0.5)]
    # REGRESSION VALUES (this model's snapshot): 3.282 / 3.156 rad/s, growth 0.041 1/s
    assert abs(lon[0].imag) == pytest.approx(3.282, abs=0.01)
    assert -0.03 < lon[0].real < 0.0
    assert abs(lat[0].imag) == pytest.approx(3.156, abs=0.01)
    assert lat[0].real == pytest.approx(0.041, abs=0.005)
    # physical check: both are the string pendulum of the vehicle on the taut 0.6 m cable,
    # omega^2 = T_v/(m L) = 189.6/(30.91 * 0.6) -> 3.20 rad/s (the aerodynamic stiffness of a
    # weathercocking vehicle is small next to it), within 5 %
    w_pend = math.sqrt(res.tension_vehicle_N / (plant.cfg.vehicle.mass_kg * 0.6))
    assert abs(lon[0].imag) == pytest.approx(w_pend, rel=0.05)
    assert abs(lat[0].imag) == pytest.approx(w_pend, rel=0.05)


def test_scas_holds_the_short_cable_equilibrium():
    """Started at the 0.6 m equilibrium and kicked (q 0.05, r 0.1 rad/s), the SCAS brings the
    vehicle back to Theta_T ~61 deg, Phi_T ~0: the end state of Case 2 is not an instability of
    the short-cable equilibrium under the SCAS."""
    s = trace(CASE2, *SHORT, "cable.length_m=0.6", "sim.duration_s=20", "perturbation.body_rates_radps=[0.0,0.05,0.1]")
    late = s["t"] >= 10.0
    assert np.abs(s["phi"][late]).max() < 0.1
    assert np.all(np.abs(s["theta"][late] - 58.1) < 0.5)    # 61.1 deg in heading-only axes
    assert np.abs(s["phi"][(s["t"] > 1) & (s["t"] < 5)]).max() > 1.0      # it was perturbed


def test_case2_loops_over_the_tow_point(case2):
    """Case 2 as specified: the vehicle passes under and ahead of P before the reel stops
    (Theta_T > 170 deg at L < 2 m), loops, the tension peaks at 18.2 kN; the compression comes
    after the reel has stopped, with the vehicle above P (Phi_T flipped), not during the ramp-down."""
    t, th = case2["t"], case2["theta"]
    assert th[t < 7.0].max() < 70.0
    assert th[(t >= 7.0) & (t <= 8.0)].max() > 170.0
    assert case2["Tt"].max() == pytest.approx(18164.0, rel=0.01)
    comp = case2["Tv"] < 0
    assert comp.sum() == 30
    assert t[comp].min() > 9.5                           # reel stopped at 8.5 s
    assert np.all(case2["rel"][comp, 2] < 0.0)            # vehicle above P
    late = t >= 11.5
    # (the windows of the heading-axes reading, 120-150 and 10-40 deg, less the tug's 3 deg pitch)
    assert 117.0 < th[late].max() < 147.0 and 7.0 < th[late].min() < 37.0


def test_case2_end_is_not_numerics(case2):
    """Plant step 2 ms -> 0.5 ms: the same trajectory (0.6 mm) through the loops."""
    fine = trace(CASE2, "sim.plant_dt_s=0.0005")
    assert np.linalg.norm(fine["rel"] - case2["rel"], axis=1).max() < 5e-3
    assert np.abs(fine["theta"] - case2["theta"]).max() < 0.5


def test_slow_retrieval_arrives_at_the_equilibrium():
    """The same profile at a quarter of the speed (case2_retrieval_slow.yaml): no loop, no
    compression, tension < 400 N, the vehicle swings by ~5 deg about the 58 deg equilibrium
    (61 deg in the heading-only axes of the time)."""
    s = trace(os.path.join(SCEN, "case2_retrieval_slow.yaml"))
    t = s["t"]
    assert s["L"][-1] == pytest.approx(0.6, abs=1e-9)
    assert s["Tv"].min() > 150.0 and s["Tt"].max() < 400.0
    assert s["theta"].max() < 85.0
    late = t >= 35.5
    assert 52.0 < s["theta"][late].min() and s["theta"][late].max() < 67.0     # 55-70 deg in heading-only axes
    assert np.abs(s["phi"][late]).max() < 1.0
