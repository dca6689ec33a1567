#!/usr/bin/env python3
"""The three cable drag lumpings (cable.drag_lumping: paper | midpoint | node) against MoorDyn's
converged solution on the peer problem (tow_sim.peer; tests/test_moordyn_peer.py's settings).

    python bench/bench_lumping.py [--ns 10,20,40,80] [--md-ns 40,80] [--duration 6] [--json FILE]

Printed:
1. steady towed shape (tow_sim's trim): end-mass distance (m) from MoorDyn's relaxed shape at the
   largest --md-ns, and from tow_sim midpoint at n = 320;
2. end-mass response to the vertical and lateral tow-point steps: largest deviation from MoorDyn's
   Richardson extrapolation of its two --md-ns runs (n, 2n), in % of the excursion;
3. the zig-zag check (alternate inner masses +-5 m/s sideways, n = 10): drag power per lumping.
tow_sim RK4 2 ms; MoorDyn RK2 at 0.9 l sqrt(mu/EA).  Prints figures, asserts nothing
(tests/test_drag_lumping.py asserts the physics).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src", "tow_sim"))
sys.path.insert(0, os.path.join(ROOT, "tests"))

from tow_sim.peer import TowPointMotion, TowProblem, compare, towsim  # noqa: E402
from tow_sim.peer import moordyn_peer as mp  # noqa: E402

LUMPINGS = ("paper", "midpoint", "node")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ns", default="10,20,40,80")
    ap.add_argument("--md-ns", default="40,80")
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--json")
    a = ap.parse_args()
    ns = [int(v) for v in a.ns.split(",")]
    mdn = [int(v) for v in a.md_ns.split(",")]
    mots = {"vertical step": TowProblem(motion=TowPointMotion(kind="step", plane="vertical"), duration_s=a.duration),
            "lateral step": TowProblem(motion=TowPointMotion(kind="step", plane="lateral"), duration_s=a.duration)}
    st = mp.MoorDynSettings(scheme="RK2")
    md = {}
    md_steady = {}
    for n in mdn:
        w0 = time.perf_counter()
        dt = mp.stable_dt(next(iter(mots.values())), n, st, 0.9)
        blob = mp.relax(next(iter(mots.values())), n, dt, st)[0]
        md[n] = {name: mp.run(prob, n, dt, st=st, state=blob) for name, prob in mots.items()}
        md_steady[n] = md[n]["vertical step"].nodes0
        print(f"MoorDyn n = {n}: {time.perf_counter() - w0:.0f} s wall", flush=True)
    md_x = {name: compare.richardson(md[mdn[0]][name], md[mdn[1]][name]) for name in mots} if len(mdn) == 2 else \
        {name: md[mdn[-1]][name] for name in mots}
    md_end = md_steady[mdn[-1]][0]
    ref_ts = towsim.build(next(iter(mots.values())), 320, 0.002, drag_lumping="midpoint")[1]
    P0 = ref_ts.tug.raw(0.0)[18:21]
    ts_ref_end = ref_ts.X[0] - P0
    print(f"\nsteady end mass relative to P: MoorDyn n = {mdn[-1]} {np.round(md_end, 4).tolist()} m, "
          f"tow_sim midpoint n = 320 {np.round(ts_ref_end, 4).tolist()} m (apart {np.linalg.norm(md_end - ts_ref_end):.4f} m)")
    out = {"steady": {}, "response": {}, "zigzag": {}}
    print("\n1. steady end mass: distance (m) from MoorDyn n = %d | from tow_sim midpoint n = 320" % mdn[-1])
    print("     n " + "".join(f"{lump:>24s}" for lump in LUMPINGS))
    for n in ns:
        row = {}
        txt = f"  {n:4d} "
        for lump in LUMPINGS:
            pl = towsim.build(next(iter(mots.values())), n, 0.002, drag_lumping=lump)[1]
            e = pl.X[0] - pl.tug.raw(0.0)[18:21]
            row[lump] = (float(np.linalg.norm(e - md_end)), float(np.linalg.norm(e - ts_ref_end)))
            txt += f"   {row[lump][0]:9.4f} | {row[lump][1]:9.4f}"
        out["steady"][n] = row
        print(txt, flush=True)
    print(f"\n2. end-mass response: largest deviation from MoorDyn's extrapolation (n = {mdn}), % of the excursion")
    print("     n " + "".join(f"{name + ' ' + lump:>26s}" for name in mots for lump in LUMPINGS))
    for n in ns:
        row = {}
        txt = f"  {n:4d} "
        for name, prob in mots.items():
            for lump in LUMPINGS:
                tr = towsim.run(prob, n, 0.002, drag_lumping=lump)
                row[f"{name}/{lump}"] = compare.response_error(md_x[name], tr, prob.motion.start_s)[1]
                txt += f"   {row[f'{name}/{lump}']:23.3%}"
        out["response"][n] = row
        print(txt, flush=True)
    for name in mots:
        for k in mdn:
            print(f"  MoorDyn n = {k} {name}: {compare.response_error(md_x[name], md[k][name], mots[name].motion.start_s)[1]:.3%} "
                  "from its own extrapolation")
    from test_drag_lumping import _zigzag_power
    print("\n3. zig-zag (n = 10, inner masses alternately +-5 m/s sideways, straight cable 20 deg below P, 100 m/s):")
    for lump in LUMPINGS:
        pw, ke = _zigzag_power(lump)
        out["zigzag"][lump] = pw
        print(f"  {lump:9s} drag power {pw:+8.1f} W, mode KE {ke:.1f} J, time scale {ke / -pw:.3g} s")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
