"""Energy budget of Case 2's end (issue 16, item 3), relative to P, from the kernel's own forces
(bench/bench_case2_energy.py prints the whole table): the budget closes, the vehicle's aerodynamics
dissipate and the reel's work is what feeds the motion."""
from __future__ import annotations

import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "bench"))

import bench_case2_energy as B  # noqa: E402


def test_case2_energy_budget_closes_and_the_reel_feeds_the_motion(capsys):
    acc = B.budget("case2_retrieval.yaml", [], 7.0, 11.0, checks=())
    out = capsys.readouterr().out
    closure = float(out.split("closure: dE - sum = ")[1].split(" J")[0])
    big = max(abs(v) for v in acc.values())
    assert abs(closure) < 0.005 * big, (closure, acc)          # measured 7-15 s: -5.2 J of 6454 J
    assert acc["tension (reel)"] > 0.0 and acc["vehicle aero F"] < 0.0 and acc["cable aero"] < 0.0, acc
    assert acc["tension (reel)"] > -acc["vehicle aero F"], acc
