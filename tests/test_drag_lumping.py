"""cable.drag_lumping: where Eq. (10)'s drag of a segment acts (docs/physics.md, 'Lumping').

* paper:    Eqs. (4), (10) as written: segment j's drag with the velocity of m_j (the lower mass)
            relative to the air there, all of it on m_j; nothing on P, so the cable force on the
            tug is exactly the top segment's tension along the reel segment;
* midpoint: the mean end velocity at the segment's midpoint, half to each end (P's half on the tug);
* node:     MoorDyn's, half a segment at each end with that end's own velocity and air.

Each is checked on the kernel itself: the non-tension, non-gravity force the kernel puts on each
mass (m a - T_j e_j + T_{j-1} e_{j-1} - m g, from its own accelerations and tensions) against
Eq. (10) written out here with numpy, in the tug's wake (air differs at every point) with the
reel moving.  Physics: the zig-zag mode (a segment turning about its midpoint) is undamped by the
midpoint lumping and damped by the other two; steady shapes converge in n at second order
(midpoint, node) and first order (paper).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tow_sim.core import dynamics as dyn
from tow_runtime.config import ConfigError
from tow_sim.core.config import load_scenario
from tow_sim.core.plant import Plant, quat_to_matrix
from tow_sim.core.reference import reference_derivative
from tow_sim.core.trim import trim_by_angles

from test_plant_physics import BASE, NO_AERO, rest_state_hanging

LUMPINGS = ("paper", "midpoint", "node")
CC, PICF = 1.1, 0.03
WAKE = ["cable.n_segments=6", "reel.profile=constant_rate", "reel.rate_max_mps=-2.0", "reel.end_s=5.0",
        "flow.model=wake", "flow.wake_core_radius_m=0.8", "cable.drag_model=constant",
        f"cable.crossflow_cd={CC}", f"cable.tangential_picf={PICF}"]


def _plant(lumping, *ov):
    return Plant(load_scenario(BASE, [f"cable.drag_lumping={lumping}", *ov]))


def _eq10(plant, e, v_rel, length):
    """Eq. (10) with constant coefficients, |v_t| v_t tangential part (docs/physics.md)."""
    vt = float(v_rel @ e)
    vc = v_rel - vt * e
    k = 0.5 * plant.rho * plant.cfg.cable.diameter_m * length
    return -k * (CC * np.linalg.norm(vc) * vc + PICF * abs(vt) * vt * e)


def _air(plant, tug, x):
    out = np.zeros(3)
    dyn.air_velocity(plant.flowp, tug, float(x[0]), float(x[1]), float(x[2]), out)
    return out


def _random_state(plant, rng):
    n = plant.n
    X, V = rest_state_hanging(plant, rng.uniform(-1.2, 1.2, n))
    V = V + rng.normal(0, 3.0, V.shape)
    q = rng.normal(size=4)
    plant.set_state(X, V, q / np.linalg.norm(q), rng.normal(0, 1.0, 3), rng.normal(0, 0.05, 6))


def kernel_cable_forces(plant, t):
    """(per-mass cable aero force from the kernel's own accelerations and tensions, force on the
    tug, top-segment tension vector -T e_top, ends, velocities, tug kinematics)."""
    n = plant.n
    aux = np.zeros(dyn.AUX_FIXED)
    dy, T = plant.evaluate(t, plant.y, np.zeros(3), aux)
    tug = plant.tug.raw(t)
    P, vP = tug[18:21], tug[21:24]
    X, V = plant.X.copy(), plant.V.copy()
    ends = np.vstack([X, P])
    vels = np.vstack([V, vP])
    E = (ends[1:] - ends[:-1]) / np.linalg.norm(ends[1:] - ends[:-1], axis=1)[:, None]
    m = plant.node_masses(t)
    acc = dy[3 * n:6 * n].reshape(n, 3)
    g = np.array([0.0, 0.0, plant.g])
    F = m[:, None] * acc - m[:, None] * g - T[:, None] * E
    F[1:] += T[:-1, None] * E[:-1]
    # the vehicle's own aerodynamic force (body -> NED) is not the cable's
    F[0] -= quat_to_matrix(plant.quat) @ aux[dyn.X_FAERO:dyn.X_FAERO + 3]
    return F, aux[dyn.X_FTUG:dyn.X_FTUG + 3].copy(), -T[n - 1] * E[n - 1], ends, vels, E, tug


@pytest.mark.parametrize("lumping", LUMPINGS)
def test_kernel_puts_the_segment_drag_where_the_lumping_says(lumping):
    rng = np.random.default_rng(16)
    plant = _plant(lumping, *WAKE)
    n = plant.n
    r = np.array([*plant.seglen[:n - 1], 0.0])
    for _trial in range(4):
        _random_state(plant, rng)
        t = float(rng.uniform(0.0, 3.0))
        r[n - 1] = plant.r_top(t)
        F, Ftug, Ttop, ends, vels, E, tug = kernel_cable_forces(plant, t)
        want = np.zeros((n + 1, 3))            # row n: the share on P (the tug)
        for s in range(n):
            lo, up = ends[s], ends[s + 1]
            if lumping == "paper":
                want[s] += _eq10(plant, E[s], vels[s] - _air(plant, tug, lo), r[s])
            elif lumping == "node":
                want[s] += _eq10(plant, E[s], vels[s] - _air(plant, tug, lo), 0.5 * r[s])
                want[s + 1] += _eq10(plant, E[s], vels[s + 1] - _air(plant, tug, up), 0.5 * r[s])
            else:
                A = _eq10(plant, E[s], 0.5 * (vels[s] + vels[s + 1]) - _air(plant, tug, 0.5 * (lo + up)), r[s])
                want[s] += 0.5 * A
                want[s + 1] += 0.5 * A
        scale = max(1.0, np.abs(want).max())
        # m a is ~1e4 N for the random states: the recovered force carries that round-off
        assert np.abs(F - want[:n]).max() < 1e-9 * max(scale, np.abs(plant.node_masses(t)[:, None] * 1e3).max())
        assert np.abs(Ftug - (Ttop + want[n])).max() < 1e-9 * scale
        if lumping == "paper":
            # the force on P is the top segment's tension along the reel segment, to the bit
            assert np.array_equal(Ftug, Ttop)
        else:
            assert np.linalg.norm(want[n]) > 1e-3      # the case tells the lumpings apart


@pytest.mark.parametrize("lumping", LUMPINGS)
def test_reference_formulation_agrees_for_every_lumping(lumping):
    rng = np.random.default_rng(1234)
    plant = _plant(lumping, *WAKE, "vehicle.aero_model=nonlinear", "vehicle.attach_point_body_m=[0.3, 0.02, -0.05]")
    for _trial in range(3):
        _random_state(plant, rng)
        cmd = rng.normal(0, 0.05, 3)
        t = float(rng.uniform(0.0, 3.0))
        fast = plant.derivative(t, plant.y, cmd)
        ref = reference_derivative(plant, t, plant.y, cmd)
        assert np.max(np.abs(fast - ref) / np.maximum(1.0, np.abs(ref))) < 1e-8


@pytest.mark.parametrize("flow", ["uniform", "wake"])
@pytest.mark.parametrize("lumping", LUMPINGS)
def test_trim_is_the_kernels_equilibrium(lumping, flow):
    ov = ["flow.model=wake", "flow.wake_core_radius_m=0.8", "cable.length_m=20", "cable.n_segments=4"] \
        if flow == "wake" else []
    plant = _plant(lumping, *ov)
    r = trim_by_angles(plant, math.radians(1.0), math.radians(0.5))
    assert r.residual < 1e-8, r.residual
    if lumping == "paper":
        # the trim's tug tension is the measured one: the whole force on P is the top tension
        assert abs(np.linalg.norm(plant.outputs().force_on_tug_ned) - r.tension_tug_N) < 1e-9 * r.tension_tug_N


def _zigzag_power(lumping, n=10, w=5.0):
    """Drag power relative to P of alternate inner masses moving +-w m/s sideways on a straight
    cable 20 deg below P at 100 m/s (end mass without aerodynamics, at rest relative to P)."""
    plant = _plant(lumping, *NO_AERO[1:], f"cable.n_segments={n}", "cable.length_m=50")
    tug = plant.tug.raw(0.0)
    P, vP = tug[18:21], tug[21:24]
    l = 50.0 / n
    a = math.radians(20.0)
    X = np.array([P + [-(n - i) * l * math.cos(a), 0.0, (n - i) * l * math.sin(a)] for i in range(n)])
    out = {}
    for ww in (0.0, w):
        Vr = np.array([[0.0, ww * (-1.0) ** i, 0.0] for i in range(n)])
        Vr[0] = 0.0
        plant.set_state(X, vP + Vr, [1.0, 0.0, 0.0, 0.0], np.zeros(3))
        F = kernel_cable_forces(plant, 0.0)[0]
        out[ww] = float(np.sum(F * Vr))
    return out[w], 0.5 * plant.cfg.cable.mass_per_length_kg_per_m * l * w * w * (n - 1)


def test_zigzag_mode_is_damped_by_the_paper_and_node_lumpings():
    """A segment turning about its midpoint has no drag with the midpoint lumping (docs/physics.md,
    'Flutter of a crumpled cable'): only the two end segments damp the zig-zag.  The paper's and
    the node lumping evaluate the drag with each mass's own velocity and damp every segment."""
    p = {lump: _zigzag_power(lump)[0] for lump in LUMPINGS}
    ke = _zigzag_power("node")[1]
    assert all(v < 0.0 for v in p.values()), p
    assert p["node"] < 10.0 * p["midpoint"], p           # -203 W against -11 W (bench_crumpled_cable)
    assert p["paper"] < 10.0 * p["midpoint"], p
    assert ke / -p["node"] < 0.5                          # damped within a fraction of a second


def test_steady_shape_converges_second_order_midpoint_node_first_order_paper():
    """Trim shapes (uniform flow: node and midpoint are the same discrete problem) against the
    midpoint shape at n = 160: the error falls ~4x per doubling of n for midpoint/node, ~2x for
    the paper's lumping (all of a segment's drag at one end shifts the load by half a segment)."""
    def rel(lump, n):
        plant = _plant(lump, f"cable.n_segments={n}")
        return trim_by_angles(plant, math.radians(0.6), 0.0).vehicle_rel_P_tug_axes
    ref = rel("midpoint", 160)
    err = {(lump, n): np.linalg.norm(rel(lump, n) - ref) for lump in LUMPINGS for n in (10, 20, 40)}
    for lump in LUMPINGS:
        ratio = err[lump, 20] / err[lump, 40]
        if lump == "paper":
            assert 1.4 < ratio < 2.3, (lump, err)
        else:
            assert 3.0 < ratio < 5.0, (lump, err)
    assert err["node", 10] == pytest.approx(err["midpoint", 10], rel=1e-9)


def test_drag_lumping_is_required_and_validated():
    with pytest.raises(ConfigError, match="drag_lumping"):
        load_scenario(BASE, ["cable.drag_lumping=centre"])
    # the paper's cable file names it (no silent default for a modelling choice)
    import os
    import yaml
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    for f in ("paper.yaml", "tether.yaml"):
        with open(os.path.join(root, "config", "cables", f)) as fh:
            assert yaml.safe_load(fh)["drag_lumping"] in LUMPINGS
