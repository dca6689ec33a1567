#!/usr/bin/env python3
"""tug_turn.yaml in its banked turn: Phi_T / Theta_T in the tug-fixed axes (the definition,
tow_sim.core.cableangles) against the same cable direction in heading-only axes (the definition
before issue 16 item 5).  Prints, asserts nothing.

    python bench/bench_tug_turn_axes.py [--set KEY=VALUE ...]

Closed loop (ClosedLoop, no bag); every 0.5 s the plant's outputs: the tug's bank, the cable at
the vehicle (next mass up -> attachment point) in both axes, and the plant's own angles.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _angles(v):
    """The project's angle formula (core.cableangles) applied to a direction in the given axes."""
    from tow_sim.core.cableangles import angles_from_tug_direction
    return tuple(math.degrees(x) for x in angles_from_tug_direction(float(v[0]), float(v[1]), float(v[2])))


def main() -> int:
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    from tow_sim.core.plant import quat_to_matrix
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    cfg = load_scenario(os.path.join(ROOT, "config", "scenarios", "tug_turn.yaml"), a.set)
    loop = ClosedLoop(cfg, None)
    rows = []
    every = int(round(0.5 * cfg.sim.control_rate_hz))
    for k in range(int(round(cfg.sim.duration_s * cfg.sim.control_rate_hz))):
        loop.tick()
        if k % every != every - 1:
            continue
        o = loop.plant.outputs()
        d = o.attach_pos_ned - (o.node_pos_ned[1] if o.n_masses > 1 else o.tug.p_pos_ned)
        psi = o.tug.euler[2]
        c, s = math.cos(psi), math.sin(psi)
        dh = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]])
        dt = quat_to_matrix(o.tug.quat).T @ d
        rows.append((o.t, math.degrees(o.tug.euler[0]), *_angles(dt), *_angles(dh),
                     math.degrees(o.cable_phi_t), math.degrees(o.cable_theta_t)))
    print("  t (s)   bank   Phi_T tug  Theta_T tug   Phi_T heading  Theta_T heading   (plant's Phi_T, Theta_T)")
    for r in rows:
        if abs(r[0] % 2.5) < 1e-6:
            print(f"{r[0]:7.1f} {r[1]:6.2f} {r[2]:10.2f} {r[3]:12.2f} {r[4]:15.2f} {r[5]:16.2f}   ({r[6]:.2f}, {r[7]:.2f})")
    late = np.array([r for r in rows if r[0] >= 15.0])
    print(f"t >= 15 s: tug-fixed axes Phi_T {late[:, 2].min():.2f}..{late[:, 2].max():.2f}, Theta_T "
          f"{late[:, 3].min():.2f}..{late[:, 3].max():.2f} deg; heading axes Phi_T {late[:, 4].min():.2f}.."
          f"{late[:, 4].max():.2f}, Theta_T {late[:, 5].min():.2f}..{late[:, 5].max():.2f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
