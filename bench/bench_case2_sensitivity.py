#!/usr/bin/env python3
"""Case 2 sensitivity (issue 16 item 3): which assumption drives the end of retrieval?

    python bench/bench_case2_sensitivity.py [--only NAME ...] [--set KEY=VALUE ...]

Runs case2_retrieval.yaml (SCAS on) and case2_retrieval_scas_off.yaml through the closed loop
(no bag) for each variant of an assumption the paper does not fix: the vehicle's axial force C_D0
(not in Table 1), the initial Theta_T of the trim (not given), the reading of the printed reel
profile (24.05 read as ft/s: 7.33 m/s, ends at 2.4 m), the peak reel rate r_max (halved, the
profile stretched in time by 2), and the segment count n.  Prints per run, from the plant's truth
after the reel stops: the largest Theta_T, the ticks with |Phi_T| > 150 deg (the vehicle over P),
the peak force on the tug, and the q envelope ratio (the 3 s window from 4 s after the reel stops
over the 3 s window from its stop).  Prints figures, asserts nothing.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCEN = os.path.join(ROOT, "config", "scenarios")

# name -> (overrides, time the reel stops (s))
VARIANTS = {
    "base": ([], 8.5),
    "CD0=0.2": (["vehicle.CD0=0.2"], 8.5),
    "CD0=0.8": (["vehicle.CD0=0.8"], 8.5),
    "Theta_T0=35": (["trim.theta_t_deg=35.0"], 8.5),
    "Theta_T0=55": (["trim.theta_t_deg=55.0"], 8.5),
    "r_max=7.33 (ft/s reading)": (["reel.rate_max_mps=-7.33"], 8.5),
    "r_max/2 (profile x2 in time)": (["reel.rate_max_mps=-3.8", "reel.ramp_s=4.0", "reel.ramp_down_start_s=14.0",
                                      "reel.end_s=16.0", "sim.duration_s=23.5"], 16.5),
    "n=20": (["cable.n_segments=20"], 8.5),
}


def _env(t, x, t0, t1):
    s = (t >= t0) & (t < t1)
    return float(np.max(np.abs(x[s]))) if np.any(s) else math.nan


def run(scenario: str, ov: list[str], t_stop: float) -> dict:
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    loop = ClosedLoop(load_scenario(os.path.join(SCEN, scenario), ov), None)
    t_l, th_l, ph_l, q_l, f_l = [], [], [], [], []
    while True:
        out = loop.observe()
        t_l.append(loop.t)
        th_l.append(math.degrees(out.cable_theta_t))
        ph_l.append(math.degrees(out.cable_phi_t))
        q_l.append(float(out.veh_omega_body[1]))
        f_l.append(float(np.linalg.norm(out.force_on_tug_ned)))
        if loop.done():
            break
        cmd, _st = loop.control(loop.sense(out))
        loop.advance(cmd)
    t, th, ph, q, f = map(np.asarray, (t_l, th_l, ph_l, q_l, f_l))
    after = t >= t_stop
    return {"theta_max": float(th[after].max()), "over_p": int(np.sum(np.abs(ph[after]) > 150.0)),
            "peak_N": float(f.max()), "q_ratio": _env(t, q, t_stop + 4.0, t_stop + 7.0) / _env(t, q, t_stop, t_stop + 3.0)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", nargs="+", choices=list(VARIANTS), default=list(VARIANTS))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    print("| variant | SCAS | Θ_T max after the reel stops (deg) | ticks over P | peak tug force (kN) | q envelope ratio |")
    print("|---|---|---|---|---|---|")
    for name in a.only:
        ov, t_stop = VARIANTS[name]
        for label, scen in (("off", "case2_retrieval_scas_off.yaml"), ("on", "case2_retrieval.yaml")):
            r = run(scen, [*ov, *a.set], t_stop)
            print(f"| {name} | {label} | {r['theta_max']:.1f} | {r['over_p']} | {r['peak_N'] / 1000:.2f} | {r['q_ratio']:.2f} |")
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
