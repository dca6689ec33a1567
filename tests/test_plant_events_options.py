"""tow_sim.core.plant: the cable events and the options the Plant passes to the kernels, against
physics and the documented contract (issue 15's plant.py mutation survivors, docs/testing.md).

* split: the new mass lies on the straight chord from the mass below to P at arc length l from
  the mass below, with the material velocity of the straight cable there (linear in arc
  length), so the cable's geometry and its momentum (the lumped masses plus the tug's share
  mu r_top / 2 at v_P) are conserved exactly; a slack top segment of a unilateral cable is
  divided at the arc-length fraction l / r_top, both parts equally slack, and stays slack;
* merge: at the first step at which the top segment is shorter than merge_fraction x l, down
  to one mass; ``step(N)`` is ``N`` x ``step(1)``;
* break with the reel running: the free end leaves P at the cable's material velocity
  v_P - (dL/dt) e_top, so the new top segment keeps its length;
* options: the nonlinear aerodynamics against its formula, the constant drag model, the drag
  lumping, the cable aerodynamics, the wake strips, the unilateral cable and free flight each
  change the derivative exactly as the kernel with that parameter says;
* the accessors' explicit arguments (t, y, aux), segment_length_errors' definition, the asin
  clamp at pitch -90 deg, the temperature offset and g passed on.

The states are built by hand (straight or bent chains of given segment lengths and length
rates); no integration longer than ~1000 steps.  A few seconds with the JIT on."""
from __future__ import annotations

import copy
import math
import os

import numpy as np
import pytest

from tow_sim.core import dynamics as dyn
from tow_sim.core.atmosphere import isa
from tow_sim.core.config import load_scenario
from tow_sim.core.plant import FlatPlantOutputs, Plant, euler_to_quat, quat_to_euler, quat_to_matrix

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")
FREE = os.path.join(ROOT, "config", "scenarios", "free_flight_base.yaml")
D = math.pi / 180.0
RHO_ATT = [0.3, 0.02, -0.05]          # an attachment point away from the c.g. (body axes, m)


def plant_of(*sets, path=BASE, g=None):
    cfg = load_scenario(path, list(sets))
    return Plant(cfg) if g is None else Plant(cfg, g)


def unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def chain(p, t, inner, top, dirs, rates=None, perp=None, quat=None):
    """A chain state at time t: segment j (j = 0: vehicle attachment point to mass 1, ...,
    n-1: mass n-1 to P) along the unit vector dirs[j] (from its lower to its upper end), of
    length inner[j] (top: ``top``).  Velocities: the upper end of segment j moves at the lower
    end's velocity + rates[j] e_j + perp[j] (perp[j] is made normal to e_j), so each segment's
    length changes at rates[j]; omega = 0 (the attachment point moves with the c.g.)."""
    n = len(inner) + 1
    q = euler_to_quat(0.0, 2.0 * D, 0.0) if quat is None else np.asarray(quat, float)
    R = quat_to_matrix(q)
    ts = p.tug.raw(t)
    P, vP = ts[18:21], ts[21:24]
    rates = np.zeros(n) if rates is None else np.asarray(rates, float)
    perp = np.zeros((n, 3)) if perp is None else np.asarray(perp, float)
    X, V = np.zeros((n, 3)), np.zeros((n, 3))
    up, vup = P.copy(), vP.copy()
    for j in range(n - 1, -1, -1):
        e = unit(dirs[j])
        length = top if j == n - 1 else inner[j]
        w = perp[j] - (perp[j] @ e) * e
        lo, vlo = up - length * e, vup - rates[j] * e - w
        if j >= 1:
            X[j], V[j] = lo, vlo
        else:
            X[0], V[0] = lo - R @ np.asarray(p.cfg.vehicle.attach_point_body_m), vlo
        up, vup = lo, vlo
    return X, V, q


def set_chain(p, t, inner, top, dirs, **kw):
    X, V, q = chain(p, t, inner, top, dirs, **kw)
    p.set_state(X, V, q, np.zeros(3), seglen=list(inner) + [0.0], t=t)
    return X, V


def carried_momentum(p):
    return (p.node_masses()[:, None] * p.V).sum(axis=0)


DIRS = [[1.0, 0.1, -0.5], [1.0, -0.2, -0.7], [1.0, 0.15, -0.6], [1.0, 0.0, -0.4], [1.0, 0.05, -0.8]]
DEPLOY = ["reel.profile=constant_rate", "reel.rate_max_mps=2.0", "reel.end_s=10.0", "reel.max_length_m=200",
          "cable.deploy_segment_length_m=2.0"]


# --------------------------------------------------------------------------- split
@pytest.mark.parametrize("n", [1, 2, 3])
def test_split_puts_the_new_mass_on_the_chord_at_l_with_the_cable_velocity(n):
    """Projection off, so the split's own placement is seen: the new mass on the chord from the
    mass below (the attachment point for n = 1) to P, at l from the mass below; its velocity
    the straight cable's at that arc length, v_b + (l / r) (v_P - v_b).  The chain above and
    below is untouched, the inner segments gain one of length l, and the momentum of the cable
    and vehicle (the lumped masses plus the tug's share mu r_top / 2 at v_P) is unchanged; the
    reported change is what leaves the tug's share, mu l |v_P| / 2."""
    p = plant_of(f"cable.length_m={1.0 + 2.0 * (n - 1)}", f"cable.n_segments={n}", *DEPLOY,
                 "sim.project_constraints=false", f"vehicle.attach_point_body_m={RHO_ATT}")
    l_nom = 2.0
    t = 1.3
    L = p.reel(t)[0]
    inner = [2.0] * (n - 1)
    r = L - sum(inner)
    assert r > 1.5 * l_nom and r - l_nom < 1.5 * l_nom   # one split, and only one
    rng = np.random.default_rng(n)
    X, V = set_chain(p, t, inner, r, DIRS[:n], rates=[0.0] * (n - 1) + [2.0], perp=rng.normal(0, 3.0, (n, 3)))
    p.y[3 * n:6 * n] += rng.normal(0.0, 1.0, 3 * n)        # and velocities off the constraints
    V = p.V.copy()
    P, vP = p.tug.raw(t)[18:21], p.tug.raw(t)[21:24]
    xb = X[n - 1] if n > 1 else p.attach_point()
    vb = V[n - 1]
    mu = p.mu
    total0 = carried_momentum(p) + 0.5 * mu * p.r_top() * vP
    p._handle_events()
    assert p.n == n + 1 and [e.kind for e in p.events] == ["split"]
    ev = p.events[0]
    assert ev.t == t and ev.n_after == n + 1
    xn, vn = p.X[n], p.V[n]
    np.testing.assert_array_equal(p.X[:n], X)
    np.testing.assert_array_equal(p.V[:n], V)
    assert np.linalg.norm(xn - xb) == pytest.approx(l_nom, rel=1e-13)
    assert np.linalg.norm(P - xn) == pytest.approx(r - l_nom, rel=1e-12)   # on the chord: l + (r - l) = r
    assert np.linalg.norm(np.cross(xn - xb, P - xb)) < 1e-12
    np.testing.assert_allclose(vn, vb + (l_nom / r) * (vP - vb), rtol=0, atol=1e-12)
    assert list(p.seglen) == inner + [l_nom, 0.0]
    assert p.r_top() == pytest.approx(r - l_nom, rel=1e-13)
    total1 = carried_momentum(p) + 0.5 * mu * p.r_top() * vP
    np.testing.assert_allclose(total1, total0, rtol=0, atol=1e-12 * np.linalg.norm(total0))
    assert ev.momentum_change_Ns == pytest.approx(0.5 * mu * l_nom * np.linalg.norm(vP), rel=1e-9)
    assert np.abs(p.segment_length_errors()).max() < 1e-12       # every segment at its length


def test_split_of_a_slack_unilateral_top_segment_divides_its_slack():
    """Unilateral cable, top segment slack (chord 0.8 x r_top): the new mass goes on the chord
    at the arc-length fraction l / r_top, both parts equally slack (chord / length = 0.8 each),
    with the velocity at that fraction; the projection holds only the taut segments, so the two
    slack parts stay as they are (a projection holding them would pull them taut)."""
    n = 3
    p = plant_of(f"cable.length_m={1.0 + 2.0 * (n - 1)}", f"cable.n_segments={n}", *DEPLOY,
                 "cable.tension_model=unilateral")
    t = 1.3
    L = p.reel(t)[0]
    inner = [2.0] * (n - 1)
    r = L - sum(inner)
    chord = 0.8 * r
    dv = np.array([0.5, -1.0, 2.0])                       # the chain moves rigidly: no length rate
    X, _ = chain(p, t, inner, chord, DIRS[:n])[:2]
    vP = p.tug.raw(t)[21:24]
    q = euler_to_quat(0.0, 2.0 * D, 0.0)
    p.set_state(X, np.tile(vP + dv, (n, 1)), q, np.zeros(3), seglen=inner + [0.0], t=t)
    P = p.tug.raw(t)[18:21]
    xb, vb = X[n - 1].copy(), vP + dv
    p._handle_events()
    assert p.n == n + 1 and [e.kind for e in p.events] == ["split"]
    f = 2.0 / r
    np.testing.assert_allclose(p.X[n], xb + f * (P - xb), rtol=0, atol=1e-12)
    np.testing.assert_allclose(p.V[n], vb + f * (vP - vb), rtol=0, atol=1e-12)
    assert np.linalg.norm(p.X[n] - xb) / 2.0 == pytest.approx(0.8, rel=1e-12)
    assert np.linalg.norm(P - p.X[n]) / p.r_top() == pytest.approx(0.8, rel=1e-12)
    np.testing.assert_allclose(p.X[:n], X, rtol=0, atol=1e-12)   # the taut chain below: already at its lengths
    T = p.tensions()
    assert T[n - 1] == 0.0 and T[n] == 0.0                 # the two parts carry nothing


# --------------------------------------------------------------------------- merge
RETRIEVE = ["cable.length_m=6.0", "cable.n_segments=3", "reel.profile=constant_rate", "reel.rate_max_mps=-4.0",
            "reel.end_s=1.35", "reel.min_length_m=0.5"]        # l = 2 m; 6 m -> 0.6 m


def _retrieving(project=True):
    p = plant_of(*RETRIEVE, f"sim.project_constraints={'true' if project else 'false'}")
    X, V = chain(p, 0.0, [2.0, 2.0], 2.0, DIRS[:3], rates=[0.0, 0.0, -4.0])[:2]
    p.set_state(X, V, euler_to_quat(0.0, 2.0 * D, 0.0), np.zeros(3), seglen=[2.0, 2.0, 0.0])
    return p


def test_merges_at_the_threshold_down_to_one_mass_and_step_n_is_n_single_steps():
    """Reeling in 6 m of cable (3 segments of 2 m) at 4 m/s to 0.6 m: the top segment merges
    into the next at the first step at which it is shorter than merge_fraction x l = 0.5 m
    (never later), down to one mass.  A single ``step(N)`` takes the same events at the same
    times and ends in the same state as N single steps."""
    a, b = _retrieving(), _retrieving()
    lo = a.cfg.cable.merge_fraction * a.l_nom
    assert lo == 0.5
    h = a.h
    nsteps = 600
    for _ in range(nsteps):
        a.step(1)
        if a.n > 1:
            assert a.r_top() >= lo
    assert a.n == 1 and [e.n_after for e in a.events] == [2, 1]
    b.step(nsteps)
    assert [(e.t, e.kind, e.n_after) for e in b.events] == [(e.t, e.kind, e.n_after) for e in a.events]
    np.testing.assert_allclose(b.y, a.y, rtol=0, atol=1e-12)
    # each merge happened on the first step grid point with r_top < lo
    for e in a.events:
        k = round(e.t / h)
        L_k, L_prev = a.reel(k * h)[0], a.reel((k - 1) * h)[0]
        inner_before = 2.0 * e.n_after        # the inner segments (2 m each) before this merge
        assert L_k - inner_before < lo <= L_prev - inner_before
    assert a.max_projection_residual < 1e-8 and isinstance(a.max_projection_residual, float)


def test_merge_event_reports_its_time_and_the_momentum_change_of_the_carried_masses():
    """Projection off: the merge removes the mass next to P, its segment joins the top one
    (r_top + 2 m), and the event carries the time and |change of sum m_i v_i|."""
    p = _retrieving(project=False)
    t = 0.40                                              # L = 4.4 m: r_top = 0.4 m < 0.5 m
    X, V = chain(p, t, [2.0, 2.0], p.reel(t)[0] - 4.0, DIRS[:3], rates=[0.0, 0.0, -4.0],
                 perp=np.random.default_rng(3).normal(0, 2.0, (3, 3)))[:2]
    p.set_state(X, V, euler_to_quat(0.0, 2.0 * D, 0.0), np.zeros(3), seglen=[2.0, 2.0, 0.0], t=t)
    p0 = carried_momentum(p)
    p._handle_events()
    assert p.n == 2 and [(e.kind, e.n_after, e.t) for e in p.events] == [("merge", 2, t)]
    np.testing.assert_array_equal(p.X, X[:2])
    np.testing.assert_array_equal(p.V, V[:2])
    assert p.r_top() == pytest.approx(2.4, rel=1e-12)
    assert p.events[0].momentum_change_Ns == pytest.approx(np.linalg.norm(carried_momentum(p) - p0), rel=1e-12)
    # dominated by the mu l / 2 of cable that leaves the carried masses for the tug's share at ~v_P
    vP = np.linalg.norm(p.tug.raw(t)[21:24])
    assert p.events[0].momentum_change_Ns == pytest.approx(0.5 * p.mu * 2.0 * vP, rel=0.1)


def test_no_merge_just_above_the_threshold():
    for t, merged in ((0.37, False), (0.38, True)):       # r_top = 0.52 m, 0.48 m
        q = _retrieving(project=False)
        X, V = chain(q, t, [2.0, 2.0], q.reel(t)[0] - 4.0, DIRS[:3])[:2]
        q.set_state(X, V, euler_to_quat(0.0, 2.0 * D, 0.0), np.zeros(3), seglen=[2.0, 2.0, 0.0], t=t)
        q._handle_events()
        assert (q.n == 2) == merged, t


# --------------------------------------------------------------------------- break
@pytest.mark.parametrize("n", [1, 2, 3])
def test_break_with_the_reel_running_frees_the_end_at_the_cable_material_velocity(n):
    """Paying out at 2 m/s, a bent chain whose velocities meet the constraints (the top segment
    grows at dL/dt, the others keep their lengths): at the break the new free end at P moves
    at v_P - (dL/dt) e_top (e_top from the mass below P, the attachment point for n = 1): the
    new top segment then keeps its length, (v_end - v_b) . e_top = 0, and the state already
    meets every constraint, so the projection leaves the end's velocity as it is."""
    p = plant_of(f"cable.length_m={1.0 + 2.0 * (n - 1)}", f"cable.n_segments={n}", *DEPLOY,
                 f"vehicle.attach_point_body_m={RHO_ATT}")
    t = 0.3
    L, Ld = p.reel(t)[0], p.reel(t)[1]
    assert Ld == 2.0
    inner = [2.0] * (n - 1)
    rng = np.random.default_rng(11)
    set_chain(p, t, inner, L - sum(inner), DIRS[:n], rates=[0.0] * (n - 1) + [Ld], perp=rng.normal(0, 3.0, (n, 3)))
    xb = p.X[n - 1].copy() if n > 1 else p.attach_point()
    vb = p.V[n - 1].copy()
    P, vP = p.tug.raw(t)[18:21], p.tug.raw(t)[21:24]
    e = unit(P - xb)
    assert (vP - vb) @ e == pytest.approx(Ld, rel=1e-12)
    r_top = p.r_top()
    p.break_cable()
    assert p.broken and p.n == n + 1
    ev = p.events[-1]
    assert (ev.kind, ev.n_after, ev.t) == ("break", n + 1, t)
    np.testing.assert_array_equal(p.X[n], P)
    np.testing.assert_allclose(p.V[n], vP - Ld * e, rtol=0, atol=1e-9)
    assert abs((p.V[n] - p.V[n - 1]) @ e) < 1e-9
    assert p.seglen[n - 1] == pytest.approx(r_top, rel=1e-14)
    assert np.abs(p.segment_length_errors()).max() < 1e-12
    assert ev.momentum_change_Ns == pytest.approx(0.5 * p.mu * r_top * Ld, rel=1e-6)
    # a second break, and a break in free flight, change nothing
    y = p.y.copy()
    p.break_cable()
    assert p.n == n + 1 and len(p.events) == 1 and np.array_equal(p.y, y)
    free = plant_of(path=FREE)
    free.break_cable()
    assert free.n == 1 and not free.broken and not free.events


# --------------------------------------------------------------------------- options
def _aero_state(p, dv=(0.0, 9.0, 14.0)):
    """A short chain behind P, the vehicle's air velocity turned by dv (alpha ~ 8 deg, beta ~ 5 deg)."""
    X, V = chain(p, 0.0, [2.0], 2.0, DIRS[:2])[:2]
    V[0] += dv
    p.set_state(X, V, euler_to_quat(0.05, 2.0 * D, 0.02), [0.1, -0.2, 0.05], seglen=[2.0, 0.0])
    p.y[6 * p.n + 7:6 * p.n + 10] = [0.01, -0.02, 0.015]        # deflections
    p.set_command([0.01, -0.02, 0.015])


@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_vehicle_aerodynamics_through_the_plant_against_the_formula(model):
    """The outputs' aerodynamic force against docs/physics.md's formulas at alpha ~ 8 deg:
    linear C_X = -C_D0, C_Z = -(C_L_alpha alpha + C_L_de de), C_Y = C_Y_beta beta + C_Y_dr dr;
    nonlinear: C_Z, C_Y -> C_N,max tanh(C / C_N,max), C_X = -(C_D0 + k (C_Y^2 + C_Z^2))."""
    p = plant_of("cable.length_m=4", "cable.n_segments=2", f"vehicle.aero_model={model}",
                 "vehicle.induced_drag_k=0.07", "vehicle.CN_max=0.6")
    _aero_state(p)
    o = p.outputs()
    v = p.cfg.vehicle
    a, b, V = o.alpha, o.beta, o.airspeed
    assert 6 * D < a < 12 * D and 3 * D < abs(b) < 10 * D
    da, de, dr = o.surfaces
    cz = -(v.CL_alpha * a + v.CL_de * de)
    cy = v.CY_beta * b + v.CY_dr * dr
    if model == "nonlinear":
        cz_l, cy_l = cz, cy
        cz, cy = 0.6 * math.tanh(cz / 0.6), 0.6 * math.tanh(cy / 0.6)
        cx = -(v.CD0 + 0.07 * (cy * cy + cz * cz))
        assert abs(cz - cz_l) > 0.05 * abs(cz_l)               # well into the saturation
    else:
        cx = -v.CD0
    qs = 0.5 * p.rho * V * V * v.ref_area_m2
    np.testing.assert_allclose(o.aero_force_body, [qs * cx, qs * cy, qs * cz], rtol=1e-12, atol=1e-9)
    assert V > 50.0


def _derivs(p):
    y = p.y.copy()
    return np.concatenate([p.derivative(0.7, y, p.cmd), p.tensions(0.7, y)])


def _same_except(p_opt, ref, entries):
    """p_opt's derivative equals that of the reference plant once the reference's cable
    parameters get ``entries`` (the kernel's meaning of the option), and differs without."""
    for q in (p_opt, ref):
        _aero_state(q)
    d_ref0 = _derivs(ref)
    for k, val in entries.items():
        ref.cablep[k] = val
    d_opt, d_ref = _derivs(p_opt), _derivs(ref)
    assert np.all(np.isfinite(d_opt))
    np.testing.assert_array_equal(d_opt, d_ref)
    assert np.max(np.abs(d_opt - d_ref0)) > 1e-6


SHORT = ["cable.length_m=4", "cable.n_segments=2"]


def test_constant_drag_model_is_the_kernel_with_the_constants():
    _same_except(plant_of(*SHORT, "cable.drag_model=constant", "cable.crossflow_cd=1.4", "cable.tangential_picf=0.02"),
                 plant_of(*SHORT), {dyn.C_MODEL: 1.0, dyn.C_CC: 1.4, dyn.C_PICF: 0.02})


@pytest.mark.parametrize("lump", ["midpoint", "node"])
def test_drag_lumping_is_the_kernel_with_that_lumping(lump):
    code = {"midpoint": dyn.LUMP_MIDPOINT, "node": dyn.LUMP_NODE}[lump]
    _same_except(plant_of(*SHORT, f"cable.drag_lumping={lump}"), plant_of(*SHORT, "cable.drag_lumping=paper"),
                 {dyn.C_LUMP: code})


def test_cable_aerodynamics_off_is_the_kernel_without_cable_drag():
    _same_except(plant_of(*SHORT, "cable.aerodynamics=false"), plant_of(*SHORT), {dyn.C_AERO: 0.0})


def test_free_flight_has_no_cable_force():
    """cable.attached = false: no tension, no force on the tug or the vehicle; the vehicle's
    acceleration is (aerodynamic force, thrust included) / m + g."""
    p = plant_of(path=FREE)
    X = p.tug.raw(0.0)[18:21][None, :] + [[-30.0, 2.0, 8.0]]
    V = p.tug.raw(0.0)[21:24][None, :] + [[1.0, 3.0, 5.0]]
    p.set_state(X, V, euler_to_quat(0.1, 3.0 * D, 0.0), [0.1, 0.2, 0.0])
    o = p.outputs()
    assert not o.tensions.any() and not np.any(o.force_on_tug_ned) and not np.any(o.force_on_vehicle_ned)
    assert not p.tensions().any()
    R = quat_to_matrix(p.quat)
    qs = 0.5 * p.rho * o.airspeed ** 2 * p.cfg.vehicle.ref_area_m2
    assert p.cfg.vehicle.thrust_N > 10.0
    assert o.aero_force_body[0] == pytest.approx(-qs * p.cfg.vehicle.CD0 + p.cfg.vehicle.thrust_N, rel=1e-12)
    f = R @ np.asarray(o.aero_force_body)
    np.testing.assert_allclose(o.veh_acc_ned, f / p.cfg.vehicle.mass_kg + [0.0, 0.0, p.g], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(p.derivative(0.0, p.y)[3:6], o.veh_acc_ned, rtol=1e-12, atol=1e-12)


def _slack_chain(p):
    """4 masses; segment 1 (mass 1 to 2) compressed to 98 % of its length, the others straight
    at their lengths, everything moving with P."""
    X, V, q = chain(p, 0.0, [2.0, 2.0, 2.0], 2.0, DIRS[:4])
    X[1] = X[2] - 1.96 * unit(DIRS[1])           # masses 0 and 1 moved towards mass 2
    X[0] = X[1] - 2.0 * unit(DIRS[0]) - quat_to_matrix(q) @ np.asarray(RHO_ATT)
    p.set_state(X, V, euler_to_quat(0.0, 2.0 * D, 0.0), np.zeros(3), seglen=[2.0, 2.0, 2.0, 0.0])
    return X


@pytest.mark.parametrize("model", ["bilateral", "unilateral"])
def test_tension_model_through_the_plant(model):
    """A segment compressed to 98 % of its length: the unilateral cable carries no tension in it
    (and none negative anywhere) and its projection leaves it slack while holding the taut
    ones; the bilateral cable's is a rod: a tension of either sign, projected back to length."""
    p = plant_of("cable.length_m=8", "cable.n_segments=4", f"cable.tension_model={model}",
                 f"vehicle.attach_point_body_m={RHO_ATT}")
    X = _slack_chain(p)
    errs = p.segment_length_errors()
    assert errs[1] == pytest.approx(-0.02, rel=1e-12) and np.abs(np.delete(errs, 1)).max() < 1e-12
    T = p.tensions()
    if model == "unilateral":
        assert p.unilateral and p.cablep[dyn.C_TENSION] == 1.0
        assert T[1] == 0.0 and T.min() >= 0.0
    else:
        assert not p.unilateral and p.cablep[dyn.C_TENSION] == 0.0
        assert abs(T[1]) > 1.0
    p._project()
    errs = p.segment_length_errors()
    if model == "unilateral":
        assert errs[1] == pytest.approx(-0.02, rel=1e-9)     # left slack
        np.testing.assert_allclose(p.X, X, rtol=0, atol=1e-12)
    else:
        assert np.abs(errs).max() < 1e-9                     # a rod: back at its length


def test_wake_strips_average_the_air_over_the_span():
    """wake_strip_points N > 1: the relative wind uses the mean air velocity at the N strip
    midpoints y_i = b ((i + 1/2)/N - 1/2) along the body y axis (the outputs' air velocity),
    here ~1 m from the left tip vortex where it differs from the c.g.'s."""
    p = plant_of(*SHORT, "flow.model=wake", "flow.wake_core_radius_m=0.5", "vehicle.wake_strip_points=5",
                 "vehicle.wing_span_m=1.2")
    one = plant_of(*SHORT, "flow.model=wake", "flow.wake_core_radius_m=0.5")
    assert p.vehp[dyn.V_SPAN] == 1.2 and p.vehp[dyn.V_NSTRIP] == 5
    ts = p.tug.raw(0.0)
    half = p.flowp[dyn.F_HALF]
    q = euler_to_quat(0.2, 2.0 * D, 0.1)
    for pl in (p, one):
        X = ts[18:21] + np.array([[-14.0, -half + 0.9, 0.4], [-7.0, -half / 2, 0.2]])
        pl.set_state(X, np.tile(ts[21:24], (2, 1)), q, np.zeros(3), seglen=[7.0, 0.0])
    R = quat_to_matrix(q)
    out = np.zeros(3)
    mean = np.zeros(3)
    for i in range(5):
        yi = 1.2 * ((i + 0.5) / 5 - 0.5)
        x = p.X[0] + yi * R[:, 1]
        dyn.air_velocity(p.flowp, ts, x[0], x[1], x[2], out)
        mean += out / 5
    dyn.air_velocity(p.flowp, ts, p.X[0][0], p.X[0][1], p.X[0][2], out)
    np.testing.assert_allclose(p.outputs().air_vel_ned, mean, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(one.outputs().air_vel_ned, out, rtol=1e-12, atol=1e-12)
    assert np.linalg.norm(mean - out) > 0.05
    assert np.max(np.abs(p.derivative(0.0, p.y) - one.derivative(0.0, one.y))) > 1e-3


def test_air_and_gravity_of_the_plant():
    """The ISA air at the tug's altitude with the temperature offset; the Plant's g reaches the
    tug (coordinated turn: psi_dot = g tan(bank) / V)."""
    p = plant_of("atmosphere.temperature_offset_K=20.0", "tug.initial_altitude_m=1500")
    rho, _pr, _T, a = isa(1500.0, 20.0)
    assert p.rho == rho and p.sound_speed == a and rho < isa(1500.0, 0.0)[0]
    assert p.envp[0] == rho and p.envp[1] == a
    turn = plant_of("tug.maneuvers=[{t_start_s: 0.5, kind: turn, bank_deg: 25.0, transition_s: 1.0}]", g=5.0)
    s = turn.tug.raw(3.0)
    assert turn.g == 5.0 and turn.envp[2] == 5.0
    assert np.linalg.norm(s[6:9]) == pytest.approx(5.0 * math.tan(25.0 * D), rel=1e-9)   # V psi_dot


# --------------------------------------------------------------------------- accessors
def test_accessors_use_their_explicit_arguments():
    p = plant_of("cable.length_m=5", "cable.n_segments=2", *DEPLOY)
    set_chain(p, 0.0, [2.5], 2.5, DIRS[:2], rates=[0.0, 2.0])
    mu = p.mu
    # r_top and the lumped masses at another time: L(t) = 5 + 2 t
    assert p.r_top() == pytest.approx(2.5) and p.r_top(0.5) == pytest.approx(3.5, rel=1e-14)
    m = p.node_masses(0.5)
    assert m[1] == pytest.approx(0.5 * mu * (2.5 + 3.5), rel=1e-14)
    assert p.node_masses()[1] == pytest.approx(0.5 * mu * 5.0, rel=1e-14)
    # tensions and the derivative at a given (t, y), aux filled
    y2 = p.y.copy()
    y2[3 * p.n:6 * p.n] += np.random.default_rng(2).normal(0.0, 2.0, 3 * p.n)
    T_own, T2 = p.tensions(), p.tensions(0.5, y2)
    Te = p.evaluate(0.5, y2)[1]
    np.testing.assert_array_equal(T2, Te)
    assert np.max(np.abs(T2 - T_own)) > 1e-3
    np.testing.assert_array_equal(p.tensions(0.5), p.evaluate(0.5, p.y)[1])
    assert np.max(np.abs(p.tensions(0.5) - T_own)) > 1e-3   # t alone: a longer top segment, other rate
    aux = np.zeros(dyn.AUX_FIXED)
    d2 = p.derivative(0.0, p.y, p.cmd, aux)
    o = p.outputs()
    assert aux[dyn.X_VA] == o.airspeed > 50.0 and aux[dyn.X_ALPHA] == o.alpha
    np.testing.assert_array_equal(d2, p.derivative(0.0, p.y))
    aux2 = np.zeros(dyn.AUX_FIXED)
    p.evaluate(0.0, p.y, None, aux2)
    np.testing.assert_array_equal(aux2, aux)


def test_segment_length_errors_are_the_relative_length_errors():
    p = plant_of("cable.length_m=6", "cable.n_segments=3", f"vehicle.attach_point_body_m={RHO_ATT}")
    set_chain(p, 0.0, [2.0, 2.0], 2.0, DIRS[:3])
    assert np.abs(p.segment_length_errors()).max() < 1e-12
    p.X[2] += 0.1 * unit(DIRS[2])                         # mass 2 towards P: segment 1 longer, top shorter
    e = p.segment_length_errors()
    P = p.tug.raw(0.0)[18:21]
    assert e[1] == pytest.approx((np.linalg.norm(p.X[2] - p.X[1]) - 2.0) / 2.0, rel=1e-12)
    assert e[2] == pytest.approx(-0.05, rel=1e-9) and e[1] > 0.04
    assert e[2] == pytest.approx((np.linalg.norm(P - p.X[2]) - 2.0) / 2.0, rel=1e-12)
    p.break_cable()                                        # broken: segments 0..n-2, the free end none above
    e = p.segment_length_errors()
    assert e.shape == (p.n - 1,) and e[1] == pytest.approx((np.linalg.norm(p.X[2] - p.X[1]) - 2.0) / 2.0, rel=1e-9)
    p.X[3] += [0.0, 0.0, 0.19]
    e = p.segment_length_errors()
    assert e[2] == pytest.approx((np.linalg.norm(p.X[3] - p.X[2]) - p.seglen[2]) / p.seglen[2], rel=1e-12)
    assert abs(e[2]) > 1e-3


def test_quat_to_euler_at_minus_90_degrees_pitch():
    q = euler_to_quat(0.0, -math.pi / 2, 0.0) * (1 + 1e-12)
    assert 2.0 * (q[0] * q[2] - q[3] * q[1]) < -1.0           # rounds beyond the asin domain
    e = quat_to_euler(q)
    assert np.all(np.isfinite(e)) and e[1] == -math.pi / 2


def test_outputs_object_contract():
    p = plant_of("cable.length_m=4", "cable.n_segments=2")
    set_chain(p, 0.25, [2.0], 2.0, DIRS[:2])
    o = p.outputs()
    assert o.tug.t == 0.25 == o.t
    with pytest.raises(AttributeError, match=r"^no_such_field$"):
        o.no_such_field
    empty = FlatPlantOutputs.__new__(FlatPlantOutputs)     # as copy/pickle make it, before its state
    with pytest.raises(AttributeError, match=r"^veh_quat$"):
        empty.veh_quat
    c = copy.copy(o)
    assert np.array_equal(c.veh_quat, o.veh_quat) and c.n_masses == 2


def test_set_state_keeps_the_segments_and_names_the_missing_seglen():
    p = plant_of("cable.length_m=6.5", "cable.n_segments=3")
    X, V = set_chain(p, 0.0, [1.5, 2.5], 2.5, DIRS[:3])
    p.set_state(X, V, p.quat, np.zeros(3))
    assert list(p.seglen) == [1.5, 2.5, 0.0]
    p.set_state(X, V, [1, 0, 0, 0], [0, 0, 0], seglen=[1, 3, 0])   # integers: taken as floats
    assert p.seglen.dtype == np.float64 and p.r_top() == pytest.approx(2.5, rel=1e-14)
    assert p.node_masses()[2] == pytest.approx(0.5 * p.mu * (3.0 + 2.5), rel=1e-14)   # top: 2.5 m, not int(2.5)
    p.set_state(X, V, p.quat, np.zeros(3), seglen=[1.5, 2.5, 0.0])
    with pytest.raises(ValueError, match=r"^set_state with a different number of masses needs seglen$"):
        p.set_state(X[:2], V[:2], p.quat, np.zeros(3))
    assert Plant(p.cfg).max_projection_residual == 0.0


def test_unilateral_projection_holds_every_segment_in_tension_however_small():
    """A taut unilateral chain whose tensions are all below 1 N (g = 0.01 m/s^2, no aerodynamics,
    every mass at P's velocity), one segment stretched by 1e-4: the projection puts it back at
    its length.  Then segment 1 shortening at 1e-7 m/s, within the separation test's band
    (SEP_TOL r (|v_b| + |v_u|) ~ 4e-7 m/s here), so still taut and in tension: the projection
    holds every segment with T > 0 both ways and sets its length rate to zero (a segment not
    held could only be pulled, and would be left shortening)."""
    p = plant_of("cable.length_m=6", "cable.n_segments=3", "cable.tension_model=unilateral",
                 "cable.aerodynamics=false", g=0.01)
    p.vehp[dyn.V_S] = 0.0
    e = unit([0.3, 0.0, -1.0])
    X, V, q = chain(p, 0.0, [2.0, 2.0], 2.0, [e] * 3)
    X[0] -= 2e-4 * e                                      # segment 0 stretched by 1e-4
    p.set_state(X, V, q, np.zeros(3), seglen=[2.0, 2.0, 0.0])
    assert p.segment_length_errors()[0] == pytest.approx(1e-4, rel=1e-6)
    T = p.tensions()
    assert T.min() > 0.0 and T.max() < 1.0
    p._project()
    assert np.abs(p.segment_length_errors()).max() < 1e-9
    p.V[1] += 1e-7 * e                                    # mass 1 (and the vehicle) towards mass 2
    p.V[0] += 1e-7 * e
    T = p.tensions()
    assert T.min() > 0.0 and T.max() < 1.0
    assert (p.V[2] - p.V[1]) @ e == pytest.approx(-1e-7, rel=1e-6)
    p._project()
    for j in range(2):
        assert abs((p.V[j + 1] - p.V[j]) @ e) < 1e-12


def test_a_new_plant_is_a_valid_state_at_t_0():
    """Before any set_state (trim): t = 0, n = n_segments masses, the state of dynamics' layout
    (6 n + 13) with a unit quaternion, 3 surface commands at zero, not broken, no events; the
    unilateral cable's 6 LCP statistics start at zero."""
    for model in ("bilateral", "unilateral"):
        p = plant_of("cable.n_segments=5", f"cable.tension_model={model}")
        assert p.t == 0.0 and p.step_index == 0 and p.n == 5 and p.y.shape == (6 * 5 + 13,)
        assert np.linalg.norm(p.quat) == 1.0 and np.all(np.isfinite(p.y))
        assert p.cmd.shape == (3,) and not p.cmd.any()
        assert p.broken is False and p.events == [] and p.max_projection_residual == 0.0
        assert p.lcp_stats.shape == (6,) and not p.lcp_stats.any()
        assert p.outputs().t == 0.0
