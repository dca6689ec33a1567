"""The crumpled cable after the slack pay-out, tow_sim against MoorDyn (docs/physics.md,
"Flutter of a crumpled cable (after a slack pay-out)"; figures from bench/bench_crumpled_cable.py).

Start: the cable of config/scenarios/deployment_slack.yaml (SCAS alone) at t = 10 s, relative
to the tow point P (n = 10, 5 m segments, 46-49 m from P, nodes up to 2.2 m off the chord,
inner masses up to 24 m/s), with the peer problem's point end mass instead of the vehicle and
P at constant velocity (tow_sim.peer, constant drag coefficients).  For n = 10 k each segment
is cut in k straight pieces, so every n starts from the same polygon.

What holds and is asserted (kinetic energy relative to P of the cable masses, end mass
excluded, mean over time windows):
* without cable drag the two codes agree (conservative dynamics: tow_sim's constraints and
  MoorDyn's stiff springs give the same motion from the crumpled state);
* MoorDyn given tow_sim's segment drag lumping (moordyn_peer.SegmentDragRun) follows tow_sim
  at n = 10: the slow decay of tow_sim's n = 10 chain is its drag lumping;
* converged, both codes agree and the motion decays: tow_sim at n = 160 and MoorDyn at n = 40
  (its node lumping converges faster here), KE over 5-10 s 6.5 and 5.7 J from ~140 J at the
  start, e-folding time of the KE over 1-10 s 3.6 and 3.75 s.
Cost: ~8 s CPU (MoorDyn n = 40 for 10 s is most of it).
"""
from __future__ import annotations

import os
import sys
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("moordyn")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "bench"))
import bench_crumpled_cable as B  # noqa: E402


@pytest.fixture(scope="module")
def crumpled():
    cl = B.closed_loop_to(10.0)
    pos, vel = B.state_rel_P(cl.plant)
    d, off, _ = B.geometry(pos)
    assert 46.0 < d < 49.5 and off > 1.0            # crumpled: short of 50 m, nodes off the chord
    return pos, vel


def _mean_ke(rec, a, b):
    return rec.window(a, b)[2]


def test_drag_free_codes_agree(crumpled):
    pos, vel = crumpled
    nodrag = replace(B.PROBLEM, cable_drag=False)
    a = B.towsim_point(pos, vel, 0.002, 5.0, problem=nodrag)
    b = B.moordyn_point(pos, vel, 5.0, problem=nodrag)
    for w in ((0.0, 1.0), (1.0, 5.0)):
        ka, kb = _mean_ke(a, *w), _mean_ke(b, *w)
        assert abs(ka - kb) < 0.05 * ka, (w, ka, kb)           # measured 2 %


def test_segment_lumping_explains_tow_sim_at_n10(crumpled):
    pos, vel = crumpled
    a = B.towsim_point(pos, vel, 0.002, 10.0)
    b = B.moordyn_point(pos, vel, 10.0, segment_drag=True)
    c = B.moordyn_point(pos, vel, 10.0)
    ka, kb, kc = (_mean_ke(r, 5.0, 10.0) for r in (a, b, c))
    assert abs(ka - kb) < 0.15 * ka, (ka, kb)                  # measured 116 / 108 J
    assert kc < 0.1 * ka, (ka, kc)                            # MoorDyn's own lumping: 3 J


def test_converged_decay_agrees(crumpled):
    pos, vel = crumpled
    a = B.towsim_point(*B.refine(pos, vel, 16), 0.001, 10.0)   # n = 160
    b = B.moordyn_point(*B.refine(pos, vel, 4), 10.0)           # n = 40
    k0a, k0b = _mean_ke(a, 0.0, 1.0), _mean_ke(b, 0.0, 1.0)
    ka, kb = _mean_ke(a, 5.0, 10.0), _mean_ke(b, 5.0, 10.0)
    assert ka < 0.1 * k0a and kb < 0.1 * k0b                   # it decays in both codes
    assert abs(ka - kb) < 0.3 * kb, (ka, kb)                   # measured 6.5 / 5.7 J
    ea, eb = a.efold(1.0, 10.0), b.efold(1.0, 10.0)
    assert 0 < ea and 0 < eb and abs(ea - eb) < 0.2 * eb, (ea, eb)   # measured 3.6 / 3.75 s
