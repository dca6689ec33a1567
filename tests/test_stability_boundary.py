"""Sec. V lateral stability boundary of the tethered model (Fig. 13): physics of the two methods.

The done-when check (>= 5 lengths, simulation and eigenvalue critical speeds within 5 %) runs
the real ``tow-sil stability-boundary`` command on 2 worker processes, with a coarser grid and
bisection tolerance than the documented full run (docs/stability.md).
"""
from __future__ import annotations

import csv
import math
import os

import numpy as np
import pytest

from tow_sim.cli import main
from tow_sim.core.plant import Plant
from tow_sim.stability import (G0, SimSettings, lateral_eigen, load_case, passive_equilibrium,
                               reduced_jacobian, sim_growth)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CFG = os.path.join(ROOT, "config", "scenarios", "stability_model.yaml")
LENGTHS = [0.6, 0.9, 1.2, 1.8, 2.4, 3.0]


def case(L, V, *ov):
    return load_case(CFG, L, V, list(ov))


# ----------------------------------------------------------------------------- linearization
@pytest.fixture(scope="module")
def lin16():
    plant = Plant(case(1.2, 16.0))
    eq = passive_equilibrium(plant)
    return plant, eq, reduced_jacobian(plant, full=True)


def test_passive_equilibrium_is_an_equilibrium(lin16):
    plant, eq, _lin = lin16
    n = plant.n
    assert eq.residual < 1e-7                      # accelerations and angular accelerations
    assert np.all(plant.cmd == 0.0) and np.all(plant.act == 0.0)   # no surfaces, nothing deflected
    assert abs(math.degrees(eq.alpha)) < 10.0
    # the model hangs in the vertical plane of the tow direction, below and behind P
    P = plant.tug.raw(0.0)[18:21]
    rel = plant.X - P
    assert np.max(np.abs(rel[:, 1])) < 1e-12
    assert rel[0, 0] < 0 and rel[0, 2] > 0
    assert 0.0 < math.degrees(eq.theta_t) < 90.0          # tether rises forward from the model to P
    assert np.max(np.abs(plant.segment_length_errors())) < 1e-12
    assert plant.n == n == 5                        # n = 5 as in Sec. V


def test_projection_removes_exactly_the_constraint_drift(lin16):
    """The Cartesian Jacobian has 2n+1 spurious near-zero eigenvalues (n segment lengths, their
    rates, |q|); the Jacobian restricted to the constraint manifold has the rest, unchanged."""
    plant, _eq, lin = lin16
    n = plant.n
    assert lin.A.shape == (4 * n + 6, 4 * n + 6)
    assert lin.invariance < 1e-6                    # J maps the tangent space into itself
    full = lin.full_eigvals
    small = np.abs(full) < 1e-2
    assert small.sum() == 2 * n + 1
    rest = full[~small]
    red = lin.eigvals
    assert np.all(np.abs(red) > 1e-2)               # no drift eigenvalue survives the projection
    # every reduced eigenvalue is one of the physical eigenvalues of the full Jacobian
    for lam in red:
        assert np.min(np.abs(rest - lam)) < 1e-5 * max(1.0, abs(lam))
    assert rest.size == red.size


def test_symmetric_equilibrium_splits_lateral_and_longitudinal(lin16):
    """Mirror symmetry: each mode is purely lateral or purely longitudinal; the constraints act
    only on the longitudinal coordinates, so the lateral system keeps all 2n + 4 of its own."""
    plant, _eq, lin = lin16
    n = plant.n
    f = lin.lateral_fraction
    assert np.all((f < 1e-6) | (f > 1 - 1e-6))
    assert (f > 0.5).sum() == 2 * n + 4
    assert (f < 0.5).sum() == 2 * n + 2


def test_without_gravity_eigenvalues_scale_with_speed():
    """With the weights removed every force scales with rho V^2, so the eigenvalues scale with V
    and stability no longer depends on speed: gravity is what makes the boundary speed-dependent."""
    lo = lateral_eigen(case(1.2, 12.0), g=1e-9)
    hi = lateral_eigen(case(1.2, 36.0), g=1e-9)
    assert hi.growth / 36.0 == pytest.approx(lo.growth / 12.0, rel=1e-5)
    assert hi.omega / 36.0 == pytest.approx(lo.omega / 12.0, rel=1e-5)
    assert lo.growth > 0 and hi.growth > 0          # 1.2 m is shorter than the weightless critical length
    # with gravity the same tether is stable at the lower and unstable at the higher speed
    assert lateral_eigen(case(1.2, 12.0)).growth < 0 < lateral_eigen(case(1.2, 36.0)).growth


def test_boundary_follows_froude_similarity():
    """Dimensional analysis, independent of either method's numerics: with constant force
    coefficients (the tether's), every force scales with rho V^2 or m g, so the system at
    (k V, k^2 g) is the system at (V, g) with time compressed by k.  Eigenvalues scale by k
    exactly and the critical speed by sqrt(g): the 20.7 m/s boundary at 2.4 m becomes 41.5 m/s
    under 4 g.  A force term with a wrong power of V or a misplaced g breaks the ratio."""
    for V in (15.0, 25.0):
        a = lateral_eigen(case(2.4, V))
        b = lateral_eigen(case(2.4, 2.0 * V), g=4.0 * G0)
        assert b.growth == pytest.approx(2.0 * a.growth, rel=1e-6)
        assert b.omega == pytest.approx(2.0 * a.omega, rel=1e-6)
    # the boundary itself: damped below, growing above, at both gravities
    assert lateral_eigen(case(2.4, 20.0)).growth < 0 < lateral_eigen(case(2.4, 21.5)).growth
    assert lateral_eigen(case(2.4, 40.0), g=4.0 * G0).growth < 0 < lateral_eigen(case(2.4, 43.0), g=4.0 * G0).growth


def test_bridle_ahead_of_cg_drives_the_instability():
    """docs/stability.md: the tension acting ahead of the c.g. is the destabilising agent, the
    weight hanging below the bridle a stabilising one."""
    base = lateral_eigen(case(1.2, 25.0)).growth
    over_cg = lateral_eigen(case(1.2, 25.0, "vehicle.attach_point_body_m=[0.0,0.0,-0.06]")).growth
    assert base > 0.1 and over_cg < 0
    higher = lateral_eigen(case(1.2, 16.0, "vehicle.attach_point_body_m=[0.04,0.0,-0.08]")).growth
    assert lateral_eigen(case(1.2, 16.0)).growth > 0 > higher


@pytest.mark.parametrize("L,V", [(2.4, 15.0), (2.4, 25.0)])
def test_simulation_growth_matches_the_eigenvalue(L, V):
    cfg = case(L, V)
    e = lateral_eigen(cfg)
    s = sim_growth(cfg, SimSettings(settle_s=15.0, window_s=25.0))
    assert s.growth == pytest.approx(e.growth, rel=0.02, abs=2e-3)
    assert s.frequency_hz == pytest.approx(e.frequency_hz, rel=5e-3)
    # REGRESSION VALUE: the boundary at 2.4 m lies near 20.7 m/s (docs/stability.md table);
    # the physical check behind it is test_boundary_follows_froude_similarity
    assert (s.growth > 0) == (V > 21.0)
    assert s.extra["max_excursion_m"] < 0.1         # small perturbation: linear regime


# ----------------------------------------------------------------------------- done-when
@pytest.fixture(scope="module")
def boundary(tmp_path_factory):
    out = tmp_path_factory.mktemp("stability_boundary")
    rc = main(["stability-boundary", CFG, "--lengths", *map(str, LENGTHS), "--speeds", "8", "40",
               "--jobs", "2", "--grid", "6", "--rtol", "3e-3", "--settle", "15", "--window", "25",
               "--out", str(out)])
    assert rc == 0
    with open(out / "stability_boundary.csv") as fh:
        rows = list(csv.DictReader(fh))
    return out, rows


def test_done_when_simulation_and_eigenvalues_agree(boundary):
    out, rows = boundary
    assert len(rows) >= 5
    assert [float(r["length_m"]) for r in rows] == LENGTHS
    for r in rows:
        assert r["status_sim"] == "ok" and r["status_eig"] == "ok", r
        vs, ve = float(r["speed_sim_mps"]), float(r["speed_eig_mps"])
        assert 8.0 < ve < 40.0
        assert abs(vs - ve) / ve < 0.05
        assert float(r["rel_diff"]) == pytest.approx(abs(vs - ve) / ve, abs=1e-6)
        assert 0.2 < float(r["frequency_hz"]) < 1.5
    png = out / "fig13_stability_boundary.png"
    assert png.exists() and png.stat().st_size > 10_000


def test_boundary_shape(boundary):
    """Longer tethers stay stable to higher speeds, steeply so towards the weightless critical
    length (~4.9 m, 8 model lengths)."""
    _out, rows = boundary
    v = np.array([float(r["speed_eig_mps"]) for r in rows])
    assert np.all(np.diff(v) > 0)
    assert v[-1] > 1.8 * v[0]


def test_longitudinal_modes_stay_stable_at_the_boundary(boundary):
    """The lateral mode is the one that destabilises: at each critical speed every longitudinal
    eigenvalue is well inside the left half plane."""
    _out, rows = boundary
    for r in rows:
        e = lateral_eigen(case(float(r["length_m"]), float(r["speed_eig_mps"])))
        lam, frac = e.extra["eigvals"], e.extra["lateral_fraction"]
        assert lam[frac < 0.5].real.max() < -0.05
        assert abs(e.growth) < 0.02


def test_rejects_a_scenario_without_lateral_symmetry(tmp_path, capsys):
    rc = main(["stability-boundary", CFG, "--lengths", "1.2", "--speeds", "8", "40", "--jobs", "1",
               "--set", "flow.wind_ned_mps=[0.0,1.0,0.0]", "--out", str(tmp_path)])
    assert rc == 2
    assert "side wind" in capsys.readouterr().err
    assert not (tmp_path / "stability_boundary.csv").exists()
