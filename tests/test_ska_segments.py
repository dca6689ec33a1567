"""Station-keeping does not depend on the segment count (issue 16, item 2): with the paper's drag
lumping and a trim table made for the run's own cable, the shipped SKA holds Theta_T = 45 +- 2 deg
and |Phi_T| < 1 deg after the deployment on 1.25 m segments (n = 40), where the midpoint lumping
diverges (bench/bench_ska_segments.py prints the whole n = 10/20/40 table); a table made for
another cable is reported as a warning."""
from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from tow_sim.closedloop import ClosedLoop
from tow_sim.commands.trim_table import build_table
from tow_sim.core.config import load_scenario

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCEN = os.path.join(ROOT, "config", "scenarios")


@pytest.fixture(scope="module")
def table40(tmp_path_factory):
    t = build_table(os.path.join(SCEN, "towed_trim.yaml"), ["cable.n_segments=40", "cable.drag_lumping=paper"],
                    [-15, 0, 15], [40, 45, 50], None, progress=False)
    p = str(tmp_path_factory.mktemp("tables") / "trim_n40.json")
    with open(p, "w") as fh:
        json.dump(t, fh)
    return p


def _deploy(sets, t_from=35.0):
    loop = ClosedLoop(load_scenario(os.path.join(SCEN, "deployment.yaml"),
                                    ["sim.duration_s=45", "cable.deploy_segment_length_m=1.25", *sets]), None)
    th, ph, peak = [], [], 0.0
    while not loop.done():
        out = loop.observe()
        if loop.t >= t_from:
            th.append(math.degrees(out.cable_theta_t))
            ph.append(abs(math.degrees(out.cable_phi_t)))
        peak = max(peak, float(np.linalg.norm(out.force_on_tug_ned)))
        cmd, _st = loop.control(loop.sense(out))
        loop.advance(cmd)
    return min(th), max(th), max(ph), peak, loop.warnings


def test_deployment_on_1_25_m_segments_is_held_with_the_papers_lumping(table40):
    lo, hi, ph, peak, warn = _deploy(["cable.drag_lumping=paper", f"autopilot.trim_table={table40}"])
    assert 43.0 < lo and hi < 47.0 and ph < 1.0, (lo, hi, ph, peak)       # measured 45.02-45.12, 0.001
    assert warn == []
    # the same run with the midpoint lumping and its own n = 40 table diverges at the station the
    # measurement was made at, the cable 45 deg below the horizon (Theta_T = 42 deg in the tug-fixed
    # axes of issue 16; measured: Theta_T 2.4-41 deg after 35 s, |Phi_T| to 179 deg, 11.1 kN), where
    # the paper's lumping holds (42.18-42.28 deg, 0.002 deg): the lumping, not the table, decides.
    # (At Theta_T = 45 deg in tug axes, 48 deg below the horizon, the midpoint run holds too:
    # 44.81-44.89 deg, 1.28 kN.)
    mid = build_table(os.path.join(SCEN, "towed_trim.yaml"), ["cable.n_segments=40", "cable.drag_lumping=midpoint"],
                      [-15, 0, 15], [40, 45, 50], None, progress=False)
    p = table40.replace("trim_n40", "trim_n40_mid")
    with open(p, "w") as fh:
        json.dump(mid, fh)
    at42 = ["trim.theta_t_deg=42.0", "autopilot.mission=[{t_s: 0.0, mode: scas, nz_cmd_mps2: -9.80665}, "
            "{t_s: 10.0, mode: stationkeep, phi_t_deg: 0.0, theta_t_deg: 42.0}]"]
    lo, hi, ph, peak, _ = _deploy(["cable.drag_lumping=midpoint", f"autopilot.trim_table={p}", *at42])
    assert not (40.0 < lo and hi < 44.0 and ph < 1.0), (lo, hi, ph, peak)


def test_a_trim_table_for_another_cable_is_a_warning(table40):
    cfg = load_scenario(os.path.join(SCEN, "case1_lateral_maneuver.yaml"),
                        ["cable.drag_lumping=midpoint", f"autopilot.trim_table={table40}"])
    w = ClosedLoop(cfg, None).warnings
    assert any("1.25 m segments" in x and "5 m" in x for x in w), w
    assert any("drag_lumping=paper" in x for x in w), w
