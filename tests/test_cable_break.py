"""Cable break (fault ``cable: break``; docs/faults.md, Plant.break_cable): the cable parts at the
tow point P and the vehicle flies on with its cable trailing as a free chain.

Against the fault-free run: bit-identical before the break; from the break tick no force on the
tug, one more mass (the free end, at P), the segment lengths conserved.  Without any aerodynamics
the free chain + vehicle is a closed system under uniform gravity: the centre of mass falls at g,
the horizontal momentum and the energy are conserved.  In-process runs of Case 1, < 1 s each."""
import math

import numpy as np
import pytest

from tow_runtime.config import ConfigError
from tow_sim.closedloop import ClosedLoop
from tow_sim.core import dynamics as dyn
from tow_sim.core.config import load_scenario
from tow_sim.core.plant import Plant
from tow_sim.core.reference import reference_derivative
from tow_sim.core.trim import trim_by_angles

CASE1 = "config/scenarios/case1_lateral_maneuver.yaml"
KICK = ["sim.duration_s=1.0", "perturbation.body_rates_radps=[0.2, 0.1, -0.1]"]
BREAK = "id=brk,target=cable,kind=break,start_s=0.5"
K_ON = 50


def _run(sets, faults=()):
    loop = ClosedLoop(load_scenario(CASE1, list(sets), list(faults)))
    recs = []
    while not loop.done():
        r = loop.tick()
        recs.append((r.out.flat.copy(), r.out.n_masses, loop.faults and loop.faults.statuses(r.k), r.meas.tension_N,
                     loop.plant.segment_length_errors().copy()))
    return loop, recs


@pytest.mark.parametrize("model", ["bilateral", "unilateral"])
def test_break_identical_before_then_no_tension_at_the_tug(model):
    sets = KICK + [f"cable.tension_model={model}"]
    _l0, base = _run(sets)
    loop, recs = _run(sets, [BREAK])
    n0 = base[0][1]
    for k in range(K_ON):
        assert recs[k][0].tobytes() == base[k][0].tobytes(), k
    assert base[K_ON][0][dyn.O_FTUGN] > 100.0           # the fault-free cable pulls at the tug
    L0 = base[K_ON][0][dyn.O_L]
    for k in range(K_ON, len(recs)):
        ob, n, _st, tension_meas, errs = recs[k]
        assert n == n0 + 1                               # the free end: the cable's end at P
        aux = ob[dyn.O_AUX:dyn.O_AUX + dyn.AUX_FIXED]
        assert ob[dyn.O_FTUGN] == 0.0 and not aux[dyn.X_FTUG:dyn.X_FTUG + 3].any()
        T = ob[dyn.O_FIXED + 6 * n:dyn.O_FIXED + 7 * n]
        assert T[n - 1] == 0.0                           # no segment above the free end
        seg = ob[dyn.O_FIXED + 7 * n:dyn.O_FIXED + 8 * n]
        assert seg[n - 1] == 0.0 and seg[:n - 1].sum() == pytest.approx(L0, rel=1e-12)
        assert ob[dyn.O_L] == pytest.approx(L0, rel=1e-12) and ob[dyn.O_LD] == 0.0
        assert ob[dyn.O_TMIN] == T[:n - 1].min()          # the segments that exist
        # the free chain conserves its segment lengths (unilateral: never longer)
        if model == "bilateral":
            assert np.abs(errs).max() < 1e-9
        else:
            assert errs.max() < 1e-9
        assert tension_meas < 1.0                        # the load cell reads ~0 (its noise/bias)
    # the free end starts at P with P's velocity (the reel is stopped in Case 1)
    ob, n = recs[K_ON][0], recs[K_ON][1]
    tug = ob[dyn.O_TUG:dyn.O_TUG + 31]
    assert np.array_equal(ob[dyn.O_FIXED + 3 * (n - 1):dyn.O_FIXED + 3 * n], tug[18:21])
    np.testing.assert_allclose(ob[dyn.O_FIXED + 3 * n + 3 * (n - 1):dyn.O_FIXED + 6 * n], tug[21:24], rtol=0, atol=1e-9)
    ev = [e for e in loop.plant.events if e.kind == "break"]
    assert len(ev) == 1 and ev[0].t == 0.5 and ev[0].momentum_change_Ns < 1e-9
    # /tow/faults: WARN from the break on, permanent
    assert recs[K_ON - 1][2][0]["level"] == "OK" and recs[K_ON][2][0]["level"] == "WARN"
    assert recs[-1][2][0]["message"] == "active"
    rows, warns = loop.faults.summary()
    assert rows[0]["activated_s"] == 0.5 and rows[0]["ended_s"] is None and not warns
    assert rows[0]["active_ticks"] == len(recs) - K_ON


def _energy_momentum(pl):
    """(total momentum (3), centre of mass (3), kinetic + potential energy) of vehicle + chain."""
    m = pl.node_masses()
    V, X = pl.V, pl.X
    I = np.diag(pl.vehp[dyn.V_IX:dyn.V_IZ + 1])
    w = pl.omega
    M = m.sum()
    ke = 0.5 * float((m * (V * V).sum(axis=1)).sum()) + 0.5 * float(w @ I @ w)
    pe = -pl.g * float((m * X[:, 2]).sum())          # NED: z down
    return (m[:, None] * V).sum(axis=0), (m[:, None] * X).sum(axis=0) / M, ke + pe, M


@pytest.mark.parametrize("rho", [(0.0, 0.0, 0.0), (0.1, 0.02, -0.05)])
def test_free_chain_without_aerodynamics_falls_at_g_and_conserves_energy(rho):
    """Break at t = 0 from the Case 1 trim, then vehicle and cable aerodynamics off: only gravity
    and the internal constraint forces act.  The centre of mass falls at g exactly (the constraint
    forces and the mass-weighted projection act in pairs), the energy is conserved to the RK4 error
    (the velocity projection can only remove energy, here O(h^4)), the lengths are held.
    With an attachment offset rho the tension's moment spins the vehicle: still conserved."""
    cfg = load_scenario(CASE1, ["sim.duration_s=1.0", "cable.aerodynamics=false",
                                f"vehicle.attach_point_body_m=[{rho[0]}, {rho[1]}, {rho[2]}]",
                                ])
    loop = ClosedLoop(cfg)
    pl = loop.plant
    pl.break_cable()
    pl.vehp[dyn.V_S] = 0.0            # no vehicle aerodynamics (every force and moment ~ q S)
    pl.vehp[dyn.V_THRUST] = 0.0
    pl.omega[:] = [0.3, -0.2, 0.1]    # tumble it, and shake the chain: random velocities of the
    rng = np.random.default_rng(1)    # masses, projected onto the constraints (then it whips: tension)
    pl.V[:] += rng.normal(0.0, 2.0, pl.V.shape)
    pl._project()
    p0, c0, e0, M = _energy_momentum(pl)
    v0 = p0 / M
    t_end = 1.0
    worst_len = tmax = 0.0
    nsteps = int(round(t_end / pl.h))
    for _ in range(10):
        pl.step(nsteps // 10, np.zeros(3))
        worst_len = max(worst_len, np.abs(pl.segment_length_errors()).max())
        tmax = max(tmax, np.abs(pl.tensions()[:pl.n - 1]).max())
    t = pl.t
    p1, c1, e1, _ = _energy_momentum(pl)
    g = np.array([0.0, 0.0, pl.g])
    np.testing.assert_allclose(p1, p0 + M * g * t, rtol=0, atol=1e-9 * M * np.linalg.norm(v0))
    np.testing.assert_allclose(c1, c0 + v0 * t + 0.5 * g * t * t, rtol=0, atol=1e-9)
    assert abs(e1 - e0) < 1e-7 * (0.5 * M * (v0 @ v0))
    assert worst_len < 1e-12
    # the chain did move relative to its centre of mass (the test is not of a rigid translation)
    assert np.abs(pl.V - pl.V.mean(axis=0)).max() > 0.5
    assert tmax > 1.0


def test_break_schema():
    # permanent: no end_s
    with pytest.raises(ConfigError, match="permanent"):
        load_scenario(CASE1, [], ["id=b,target=cable,kind=break,start_s=1,end_s=2"])
    with pytest.raises(ConfigError, match="takes no parameters"):
        load_scenario(CASE1, [], ["id=b,target=cable,kind=break,start_s=1,value=2"])
    with pytest.raises(ConfigError, match="no cable"):
        load_scenario("config/scenarios/free_flight_base.yaml", [], ["id=b,target=cable,kind=break,start_s=1"])
    load_scenario(CASE1, [], ["id=b,target=cable,kind=break,start_s=1"])


def test_break_during_deployment_keeps_the_cable_it_had():
    """Break during the pay-out (reel running): the free end leaves P at the cable's material
    velocity v_P - L' e, so the new top segment keeps its length; no more splits."""
    loop = ClosedLoop(load_scenario("config/scenarios/deployment.yaml", ["sim.duration_s=4.6"],
                                    ["id=b,target=cable,kind=break,start_s=4.5"]))
    while not loop.done():
        r = loop.tick()
        if r.k == 449:
            L_break = float(loop.plant.reel(4.5)[0])
            Ld = float(loop.plant.reel(4.5)[1])
    pl = loop.plant
    assert pl.broken and Ld > 1.0
    assert float(pl.seglen[:pl.n - 1].sum()) == pytest.approx(L_break, rel=1e-12)
    assert np.abs(pl.segment_length_errors()).max() < 1e-9
    ev = [e for e in pl.events if e.kind == "break"][0]
    assert ev.momentum_change_Ns == pytest.approx(0.5 * pl.mu * pl.seglen[pl.n - 2] * Ld, rel=1e-3)
    assert [e.kind for e in pl.events if e.t > 4.5] == []
    assert math.isfinite(pl.outputs().alpha)


def test_scene_line_starts_at_the_free_end_after_a_break():
    """/tow/scene's cable line strip: from P before the break, from the free end after it (no
    chord to the tug); /tow/cable/points keeps P first (docs/interfaces.md 2.4)."""
    from tow_msgs_py import frames as F
    from tow_sim.nodes.plant_node import scene_markers
    loop = ClosedLoop(load_scenario(CASE1, ["sim.duration_s=0.2"], ["id=b,target=cable,kind=break,start_s=0.1"]))
    lines = []
    while not loop.done():
        r = loop.tick()
        if r.k in (9, 10):
            line = scene_markers(r.out, 0, 1.0)[1]["points"]
            lines.append((np.array(line), F.ned_to_enu(np.asarray(r.out.tug.p_pos_ned)),
                          F.ned_to_enu(np.asarray(r.out.node_pos_ned)[-1]), r.out.n_masses))
    (l0, p0, _e0, n0), (l1, _p1, e1, n1) = lines
    assert len(l0) == n0 + 1 and np.array_equal(l0[0], p0)
    assert n1 == n0 + 1 and len(l1) == n1 and np.array_equal(l1[0], e1)


@pytest.mark.parametrize("lump", ["midpoint", "paper", "node"])
def test_broken_kernel_agrees_with_the_dense_reference(lump):
    """The O(n) kernel of the broken cable against the dense Lagrange-multiplier reference
    (tow_sim.core.reference: constraint mechanics written separately), with the cable drag on
    (each lumping), wake flow, an attachment offset and random states of the free chain."""
    cfg = load_scenario(CASE1, [f"cable.drag_lumping={lump}", "cable.n_segments=6", "flow.model=wake",
                                "flow.wake_core_radius_m=0.8", "vehicle.attach_point_body_m=[0.3, 0.02, -0.05]"])
    plant = Plant(cfg)
    trim_by_angles(plant, math.radians(1.0), 0.0)
    plant.break_cable()
    rng = np.random.default_rng(7)
    n = plant.n
    for _trial in range(4):
        y = plant.y.copy()
        y[:3 * n] += rng.normal(0.0, 0.5, 3 * n)
        y[3 * n:6 * n] += rng.normal(0.0, 3.0, 3 * n)
        y[6 * n + 4:6 * n + 7] = rng.normal(0.0, 1.0, 3)
        cmd = rng.normal(0.0, 0.05, 3)
        t = float(rng.uniform(0.0, 3.0))
        fast, T = plant.evaluate(t, y, cmd)
        ref = reference_derivative(plant, t, y, cmd)
        assert np.max(np.abs(fast - ref) / np.maximum(1.0, np.abs(ref))) < 1e-8
        assert T[n - 1] == 0.0 and np.abs(T[:n - 1]).max() > 1.0
