"""tow_sim's cable against an independent code, MoorDyn v2, on one towed-cable problem.

The problem (tow_sim.peer.problem): 50 m of the Sec. IV cable with constant drag coefficients,
a 30.91 kg point mass at the free end, towed at 100 m/s at sea level; then the tow point's
velocity turns by 5 deg in 0.4 s (a cosine transition), in the vertical or the lateral plane,
or it oscillates: heading or flight-path angle +-1 deg with a 3 s period (1.75 m/s amplitude
of the lateral or vertical velocity), three periods.  MoorDyn is an elastic lumped-mass code
(axial springs, node-lumped drag with node tangents); tow_sim is inextensible (constraint
tensions, segment-lumped drag); both converge with n.

Findings that set what is asserted here (figures in docs/performance.md; each code against
its own n = 160 run and against the Richardson extrapolation of its n = 80/160 runs):
* the two discrete problems differ only in the drag lumping: with the cable drag switched off
  in both codes (the control) they agree to 1e-4 of the lateral-step excursion (MoorDyn's
  stretch), so masses, end mass, weights, P's path and both solvers are the same;
* conversely, MoorDyn made to use tow_sim's segment-lumped drag (moordyn_peer.SegmentDragRun,
  a diagnostic) agrees with tow_sim to 0.02-0.04 % at n = 10 and 20, where the codes' own
  lumpings are 6.7 % and 2.3 % apart: the whole difference is the drag lumping;
* both converge (2nd order) to the same continuum: the n -> infinity extrapolations agree to
  0.003 % (lateral step), 0.012 % (vertical step), 0.001 % (lateral sine), 0.03 % (vertical
  sine) of the excursion;
* at n = 20, MoorDyn's node lumping is the larger error: against the continuum tow_sim is
  0.81 % off (lateral step), 0.79 % (vertical step), 0.47 % (lateral sine), MoorDyn 2.97 %,
  2.15 %, 2.26 %; steady end-mass position 0.07 m vs 0.33 m from each code's n = 160 shape.
  Time steps, MoorDyn's scheme, stiffness, axial damping and coupling interval move the
  figures in the 4th digit or less.
* cross-code agreement at n = 10/20/40/80 (% of the excursion): vertical step 7.6/1.5/0.51/
  0.14; lateral step 6.7/2.3/0.66/0.17; lateral sine 4.8/1.8/0.53/0.14; vertical sine
  28/3.7/1.4/0.40 (the response peaks near this period: each code's own n = 20 error is
  6.4 % and 9.1 % there).
So: steady shapes, the vertical step and the lateral sine are asserted at n = 20 (the sine with
its convergence from n = 10); the lateral step (2.3 % at n = 20, MoorDyn alone being 2.97 % from
the continuum) and the vertical sine at n = 40, each with its convergence from n = 20 to 40
and the agreement of the two codes' extrapolations; tow_sim's n = 20 lateral step against
MoorDyn's extrapolated solution; and both controls.
Cost of this module: ~14 s CPU on one core (MoorDyn is the cost: 8e3 steps per simulated
second at n = 20, 1.6e4 at n = 40; its RK2 gives the same figures as RK4 to 4 digits).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

moordyn = pytest.importorskip("moordyn")

from tow_sim.peer import TowPointMotion, TowProblem  # noqa: E402
from tow_sim.peer import compare, towsim  # noqa: E402
from tow_sim.peer import moordyn_peer as mp  # noqa: E402

STEP_V = TowProblem(motion=TowPointMotion(kind="step", plane="vertical"))
STEP_L = TowProblem(motion=TowPointMotion(kind="step", plane="lateral"))
SINE_L = TowProblem(motion=TowPointMotion(kind="sine", plane="lateral", angle_deg=1.0, period_s=3.0, cycles=3))
SINE_V = TowProblem(motion=TowPointMotion(kind="sine", plane="vertical", angle_deg=1.0, period_s=3.0, cycles=3))
STEP_L_NODRAG = TowProblem(cable_drag=False, motion=TowPointMotion(kind="step", plane="lateral"))
L = STEP_V.length_m
T_STEP = STEP_V.motion.start_s
DT_TS = 0.002                      # tow_sim RK4 step (s)
# MoorDyn: its default RK2 at 0.9 l sqrt(mu/EA) (stable to ~1.0; its time-step error there is
# ~1e-8 of the excursion, bench/bench_moordyn.py)
MD = mp.MoorDynSettings(scheme="RK2")
MD_DT = {n: mp.stable_dt(STEP_V, n, MD, 0.9) for n in (10, 20, 40)}


@pytest.fixture(scope="module")
def md_steady():
    """MoorDyn's relaxed towed state per n (the steady state does not depend on the motion)."""
    cache = {}

    def get(n):
        if n not in cache:
            cache[n] = mp.relax(STEP_V, n, MD_DT[n], MD)
        return cache[n]
    return get


def _md_nodes(n, blob):
    with mp.MoorDynRun(STEP_V, n, MD_DT[n], MD) as r:
        r.deserialize(blob)
        return r.nodes_rel_ned(), r.strain(), r


@pytest.mark.parametrize("kind,plane", [("step", "vertical"), ("step", "lateral"),
                                        ("sine", "vertical"), ("sine", "lateral")])
def test_tug_translation_reproduces_the_tow_point_path(kind, plane):
    """tow_sim's tug (maneuver table) flies the path of the problem description, which is
    computed independently (closed-form angles, quadrature of the velocity)."""
    prob = TowProblem(motion=TowPointMotion(kind=kind, plane=plane, period_s=2.0, cycles=2), duration_s=8.0)
    _cfg, plant = towsim.build(prob, 10, DT_TS)
    path = prob.path()
    worst_p = worst_v = 0.0
    for t in np.linspace(0.0, prob.duration_s, 161):
        raw = plant.tug.raw(t)
        worst_p = max(worst_p, float(np.linalg.norm(raw[18:21] - path.position(t))))
        worst_v = max(worst_v, float(np.linalg.norm(raw[21:24] - prob.motion.velocity(t))))
    assert worst_p < 1e-6 and worst_v < 1e-9, (worst_p, worst_v)
    # and the description turns the velocity by the intended angle
    v_end = prob.motion.velocity(prob.duration_s)
    if kind == "step":
        ang = math.degrees(math.atan2(-v_end[2], v_end[0]) if plane == "vertical" else math.atan2(v_end[1], v_end[0]))
        assert abs(ang - prob.motion.angle_deg) < 1e-9
        assert abs(np.linalg.norm(v_end) - prob.motion.speed_mps) < 1e-9


def test_moordyn_translation_weights_drag_and_stretch(md_steady):
    """MoorDyn's own node loads are the problem's: weight mu g l (air buoyancy compensated),
    drag 1/2 rho d l (C_n |v_n| v_n + piCf |v_t| v_t) with MoorDyn's node tangent, and the
    cable is nearly inextensible."""
    n = 20
    blob, info = md_steady(n)
    l = L / n
    with mp.MoorDynRun(STEP_V, n, MD_DT[n], MD) as r:
        r.deserialize(blob)
        pos, vel = r.positions_M(), r.velocities_M()
        U = mp.R_NED_TO_M @ (-STEP_V.motion.velocity(0.0))
        k = 0.5 * STEP_V.air_density * STEP_V.diameter_m * l
        for i in range(1, n):
            w = np.array(moordyn.GetLineNodeWeight(r.line, i))
            assert np.allclose(w, [0.0, 0.0, -STEP_V.mass_per_length_kg_m * STEP_V.gravity_mps2 * l], rtol=1e-12, atol=1e-12)
            q = pos[i + 1] - pos[i - 1]
            q /= np.linalg.norm(q)
            vi = U - vel[i]
            vq = (vi @ q) * q
            vp = vi - vq
            want = k * (STEP_V.normal_cd * np.linalg.norm(vp) * vp + STEP_V.tangential_picf * np.linalg.norm(vq) * vq)
            got = np.array(moordyn.GetLineNodeDrag(r.line, i))
            assert np.allclose(got, want, rtol=1e-9, atol=1e-9 * np.linalg.norm(want)), (i, got, want)
        assert np.abs(r.strain()).max() < 1e-4
    assert info["max_node_speed_mps"] < 1e-5


def test_steady_towed_shapes_agree(md_steady):
    """n = 20: every node within 1 % of L; and the two lumpings converge to each other."""
    dev = {}
    for n in (10, 20):
        _cfg, plant = towsim.build(STEP_V, n, DT_TS)
        P = plant.tug.raw(0.0)[18:21]
        ts_nodes = np.vstack([plant.X - P, np.zeros((1, 3))])
        md_nodes, strain, _r = _md_nodes(n, md_steady(n)[0])
        dev[n] = compare.shape_deviation(ts_nodes, md_nodes)
        # the shape is a real towed shape: the end mass trails well behind and below P
        assert ts_nodes[0, 0] < -0.8 * L and ts_nodes[0, 2] > 0.2 * L
    assert dev[20] < 0.01 * L, dev
    assert dev[10] / dev[20] > 2.0, dev


@pytest.fixture(scope="module")
def runs(md_steady):
    """(tow_sim, MoorDyn) trajectories of a problem at n, each run once per module."""
    cache = {}

    def get(prob, n):
        key = (prob, n)
        if key not in cache:
            a = towsim.run(prob, n, DT_TS)
            state = md_steady(n)[0] if prob.cable_drag else mp.relax(prob, n, MD_DT[n], MD)[0]
            b = mp.run(prob, n, MD_DT[n], st=MD, state=state)
            cache[key] = (a, b)
        return cache[key]
    return get


def _agreement(prob, n, runs):
    a, b = runs(prob, n)
    t0 = prob.motion.start_s
    return compare.response_error(a, b, t0)[1], compare.excursion(a, t0), a, b


def _extrapolated(prob, runs, n=20):
    """Each code's Richardson extrapolation from n and 2 n (second order)."""
    (a1, b1), (a2, b2) = runs(prob, n), runs(prob, 2 * n)
    return compare.richardson(a1, a2), compare.richardson(b1, b2)


def test_without_drag_the_two_discrete_problems_are_the_same(runs):
    """Control: the cable drag off in both codes.  The lateral step swings the end mass like a
    pendulum (~20 m); everything but the drag lumping (half-segment masses, the end mass,
    weights with MoorDyn's buoyancy compensated, P's path, constraints vs stiff springs) is the
    same discrete problem, so the codes agree to MoorDyn's stretch (strain ~2e-5, ~1 mm)."""
    rel, exc, a, b = _agreement(STEP_L_NODRAG, 20, runs)
    assert exc > 10.0, exc
    assert rel < 5e-4, rel            # 0.009 %; with drag the same case differs by 2.3 %
    assert compare.shape_deviation(a.nodes0, b.nodes0) < 3e-3
    # the shape is the drag-free one: straight below P
    assert np.abs(a.nodes0[0] - [0.0, 0.0, L]).max() < 1e-9


def test_given_tow_sims_drag_lumping_moordyn_agrees_with_it(md_steady):
    """The converse control: MoorDyn made to solve tow_sim's discrete problem
    (:class:`moordyn_peer.SegmentDragRun` sets each node's air velocity so that MoorDyn's node
    drag is tow_sim's segment-lumped drag, written independently of tow_sim.core).  At n = 10,
    where the two lumpings are 4.7 % apart over the first 5 s of the lateral step (6.7 % over
    10 s), the codes then agree to 0.02 % (0.04 % over 10 s; the 1 ms hold of the flow
    correction is most of it): the whole cross-code difference is the drag lumping, and
    tow_sim's solver with drag matches MoorDyn's.  5 s of response keep it cheap."""
    n = 10
    t_end = T_STEP + 5.0
    blob, _info = mp.relax_segment_drag(STEP_L, n, MD_DT[n], MD, state=md_steady(n)[0])
    b = mp.run(STEP_L, n, MD_DT[n], st=MD, state=blob, segment_drag=True, t_end=t_end)
    a = towsim.run(STEP_L, n, DT_TS, t_end=t_end)
    with mp.SegmentDragRun(STEP_L, n, MD_DT[n], MD) as r:
        r.deserialize(blob)
        want = r.set_flow()
        r.hold(1e-3)
        got = np.array([moordyn.GetLineNodeDrag(r.line, i) for i in range(n + 1)])
    assert np.abs(got - want)[:-1].max() < 1e-5 * np.abs(want).max()   # MoorDyn applies tow_sim's drag
    assert compare.shape_deviation(a.nodes0, b.nodes0) < 5e-3            # own lumping: 0.65 m
    rel = compare.response_error(a, b, T_STEP)[1]
    assert compare.excursion(a, T_STEP) > 5.0
    assert rel < 1e-3, rel                                                # own lumping: 4.7 %


def test_vertical_step_response_agrees_n20(runs):
    rel, exc, a, b = _agreement(STEP_V, 20, runs)
    assert exc > 5.0, exc                 # a real response (the climb swings the mass ~12 m)
    assert abs(compare.excursion(b, T_STEP) - exc) < 0.02 * exc
    assert rel < 0.02, rel
    # nothing moves before the step: both start from their own equilibrium
    pre = a.t < T_STEP
    assert np.abs(compare.response(a)[pre]).max() < 1e-6 and np.abs(compare.response(b)[pre]).max() < 1e-4


def test_lateral_step_response_agrees_and_converges(runs):
    rel20, exc20, a20, b20 = _agreement(STEP_L, 20, runs)
    rel40, exc40, _a, _b = _agreement(STEP_L, 40, runs)
    assert exc40 > 5.0
    assert rel40 < 0.02, (rel20, rel40)
    # the n = 20 difference (2.3 %) is discretisation: it falls like ~n^-2 ...
    assert rel20 / rel40 > 2.5, (rel20, rel40)
    # ... towards one continuum: the codes' extrapolations agree (0.16 %)
    ts_x, md_x = _extrapolated(STEP_L, runs)
    assert compare.response_error(ts_x, md_x, T_STEP)[1] < 0.005
    # and most of it is MoorDyn's: against the other code's extrapolation, tow_sim at n = 20
    # is 0.66 % off, MoorDyn 2.97 %
    e_ts = compare.response_error(md_x, a20, T_STEP)[1]
    e_md = compare.response_error(ts_x, b20, T_STEP)[1]
    assert e_ts < 0.02 and e_md > 2.0 * e_ts, (e_ts, e_md)


def test_lateral_sine_response_agrees_n20_and_converges(runs):
    """Heading +-1 deg at 3 s (lateral velocity amplitude 1.75 m/s)."""
    rel20, exc20, a, b = _agreement(SINE_L, 20, runs)
    rel10, _exc, _a, _b = _agreement(SINE_L, 10, runs)
    assert exc20 > 2.0, exc20             # the end mass moves ~3.5 m relative to P
    assert abs(compare.excursion(b, SINE_L.motion.start_s) - exc20) < 0.02 * exc20
    assert rel20 < 0.02, (rel10, rel20)   # 1.8 %
    # convergence (from n = 10: cheaper than 40; 4.8 % -> 1.8 %, and 0.53 % at n = 40) ...
    assert rel10 / rel20 > 2.0, (rel10, rel20)
    # ... to one continuum: the extrapolations from n = 10, 20 agree to 0.84 % (from 20, 40: 0.12 %)
    ts_x, md_x = _extrapolated(SINE_L, runs, 10)
    assert compare.response_error(ts_x, md_x, SINE_L.motion.start_s)[1] < 0.015


def test_vertical_sine_response_agrees_n40_and_converges(runs):
    """Flight-path angle +-1 deg at 3 s (vertical velocity amplitude 1.75 m/s): the response
    peaks near this period and both codes' n = 20 errors are large (tow_sim 6.4 %, MoorDyn 9.1 %
    from the continuum; 3.7 % apart), so the agreement is asserted at n = 40 (1.4 %)."""
    rel20, _exc, _a, _b = _agreement(SINE_V, 20, runs)
    rel40, exc40, _a, b = _agreement(SINE_V, 40, runs)
    assert exc40 > 2.0, exc40
    assert rel40 < 0.02, (rel20, rel40)
    assert rel20 / rel40 > 2.0, (rel20, rel40)
    ts_x, md_x = _extrapolated(SINE_V, runs)
    assert compare.response_error(ts_x, md_x, SINE_V.motion.start_s)[1] < 0.02   # 1.2 %
