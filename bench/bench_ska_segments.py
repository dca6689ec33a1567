#!/usr/bin/env python3
"""Station-keeping against the segment count (issue 16, item 2).  Prints, asserts nothing.

    python bench/bench_ska_segments.py [--ns 10,20,40] [--set KEY=VALUE ...] [--tables DIR]

For each n: a trim table for the run's own cable (tow-sil trim-table's builder on
towed_trim.yaml with cable.n_segments = n and the --set overrides; grid Phi_T -15..60 by 15,
Theta_T 35..55 by 5 deg), then with that table
  deployment.yaml, 45 s, deployment segments 50/n m:  Theta_T range and max |Phi_T| over t >= 35 s;
  case1_lateral_maneuver.yaml, 30 s, n segments:       Theta_T range and max |Phi_T - 45| over t >= 20 s;
both with the bilateral cable and (n >= 20) the slack-capable one (cable.tension_model=unilateral).
"held" = Theta_T within 45 +- 2 deg and the azimuth error < 1 deg over the window.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from tow_sim.closedloop import ClosedLoop               # noqa: E402
from tow_sim.commands.trim_table import build_table     # noqa: E402
from tow_sim.core.config import load_scenario           # noqa: E402

SCEN = os.path.join(ROOT, "config", "scenarios")


def table_for(n, sets, d):
    path = os.path.join(d, f"trim_n{n}.json")
    if not os.path.exists(path):
        t = build_table(os.path.join(SCEN, "towed_trim.yaml"), [f"cable.n_segments={n}", *sets],
                        [-15, 0, 15, 30, 45, 60], [35, 40, 45, 50, 55], None, progress=False)
        with open(path, "w") as fh:
            json.dump(t, fh)
    with open(path) as fh:
        t = json.load(fh)
    f = t["fields"]
    return path, f["tension_tug_N"][0][1][2], f["elevator_rad"][0][1][2]


def run(name, sets, t_from, phi_ref):
    loop = ClosedLoop(load_scenario(os.path.join(SCEN, name), sets), None)
    th, ph, peak = [], [], 0.0
    while True:
        out = loop.observe()
        if loop.t >= t_from:
            th.append(math.degrees(out.cable_theta_t))
            ph.append(abs(math.degrees(out.cable_phi_t) - phi_ref))
        peak = max(peak, float(np.linalg.norm(out.force_on_tug_ned)))
        if loop.done():
            break
        cmd, _st = loop.control(loop.sense(out))
        loop.advance(cmd)
    lo, hi, pm = min(th), max(th), max(ph)
    return lo, hi, pm, peak, abs(lo - 45) < 2 and abs(hi - 45) < 2 and pm < 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ns", default="10,20,40")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--tables", default=None, help="directory for the trim tables (default: a temporary one)")
    a = ap.parse_args()
    import tempfile
    d = a.tables or tempfile.mkdtemp(prefix="ska_tables_")
    os.makedirs(d, exist_ok=True)
    for n in (int(v) for v in a.ns.split(",")):
        path, T0, e0 = table_for(n, a.set, d)
        print(f"n = {n} ({50.0 / n:g} m segments): trim table T* {T0:.1f} N, elevator {math.degrees(e0):.2f} deg at (0, 45 deg)", flush=True)
        for model in (("bilateral", "unilateral") if n >= 20 else ("bilateral",)):
            base = [*a.set, f"cable.tension_model={model}", f"autopilot.trim_table={path}"]
            r = run("deployment.yaml", [*base, "sim.duration_s=45", f"cable.deploy_segment_length_m={50.0 / n}"], 35.0, 0.0)
            print(f"  {model:10s} deployment: Theta_T {r[0]:6.2f}..{r[1]:6.2f} deg, max |Phi_T| {r[2]:6.3f} deg, "
                  f"peak tug force {r[3]:6.0f} N, held {r[4]}", flush=True)
            r = run("case1_lateral_maneuver.yaml", [*base, "sim.duration_s=30", f"cable.n_segments={n}"], 20.0, 45.0)
            print(f"  {model:10s} Case 1:     Theta_T {r[0]:6.2f}..{r[1]:6.2f} deg, max |Phi_T - 45| {r[2]:6.3f} deg, "
                  f"peak tug force {r[3]:6.0f} N, held {r[4]}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
