#!/usr/bin/env python3
"""Energy budget of Case 2's end (issue 16, item 3), in the frame of the tow point P (the tug flies
straight and level at constant speed: that frame is inertial).  Prints, asserts nothing.

    python bench/bench_case2_energy.py [--from 7] [--to 15] [--set KEY=VALUE ...]

E = kinetic energy relative to P (cable masses + vehicle translation + vehicle rotation).  Per
2 ms plant step (trapezoid), from the kernel's own forces (tests/test_drag_lumping.py's
recovery: m a - tensions - gravity): work of
  gravity           sum m_j g . v_j,rel
  vehicle aero F    A_veh . v_0,rel          vehicle aero moment  M_A . omega
  cable aero        sum F_cable,j . v_j,rel
  tension (reel)    sum (T_j e_j - T_{j-1} e_{j-1}) . v_j,rel = the reel's work on the top mass
  mass flux         1/2 (dm_top/dt) |v_top,rel|^2 (cable leaving at the top mass with its velocity)
  events            the jumps of E at the mass merges (re-lumping, projection)
and the closure E(to) - E(from) - sum.  Runs: case2_retrieval.yaml (SCAS on) and
case2_retrieval_scas_off.yaml, each with the paper's and the midpoint lumping.  Also a hand check
of the relative wind at the vehicle at three instants (alpha, beta, V from the state, against the
kernel's) and the size of the rate terms q c / (2 V).
"""
from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests"))

from tow_sim.closedloop import ClosedLoop               # noqa: E402
from tow_sim.core import dynamics as dyn                # noqa: E402
from tow_sim.core.config import load_scenario           # noqa: E402
from tow_sim.core.plant import quat_to_matrix           # noqa: E402

from test_case2_end import STUDY                        # noqa: E402
from test_drag_lumping import kernel_cable_forces       # noqa: E402

SCEN = os.path.join(ROOT, "config", "scenarios")


def powers(plant, t, vP):
    n = plant.n
    F, _ftug, _ttop, ends, vels, E, tug = kernel_cable_forces(plant, t)
    aux = np.zeros(dyn.AUX_FIXED)
    dy, T = plant.evaluate(t, plant.y, plant.cmd, aux)
    m = plant.node_masses(t)
    vr = plant.V - vP
    R = quat_to_matrix(plant.quat)
    Aveh = R @ aux[dyn.X_FAERO:dyn.X_FAERO + 3]
    w = plant.omega
    ten = T[:, None] * E
    ten[1:] -= T[:-1, None] * E[:-1]
    g = np.array([0.0, 0.0, plant.g])
    mdot = 0.5 * plant.mu * aux[dyn.X_RTOP + 1] if n > 1 else 0.0     # top mass: mu (r_{n-2} + r_top)/2
    return {"gravity": float(np.sum(m[:, None] * g * vr)),
            "vehicle aero F": float(Aveh @ vr[0]),
            "vehicle aero M": float(aux[dyn.X_MAERO:dyn.X_MAERO + 3] @ w),
            "cable aero": float(np.sum(F * vr)),
            "tension (reel)": float(np.sum(ten * vr)),
            "mass flux": 0.5 * mdot * float(vr[n - 1] @ vr[n - 1])}


def energy(plant, t, vP):
    m = plant.node_masses(t)
    vr = plant.V - vP
    I = np.asarray(plant.cfg.vehicle.inertia_kg_m2)
    w = plant.omega
    return 0.5 * float(np.sum(m * np.sum(vr * vr, axis=1))) + 0.5 * float(np.sum(I * w * w))


def budget(name, sets, t0, t1, checks=(8.0, 9.0, 10.0)):
    cl = ClosedLoop(load_scenario(os.path.join(SCEN, name), sets), None)
    pl = cl.plant
    vP = pl.tug.raw(0.0)[21:24].copy()
    acc = {}
    ev = 0.0
    E0 = None
    hand = []
    while not cl.done() and cl.t < t1 - 1e-9:
        out = cl.observe()
        cmd, _st = cl.control(cl.sense(out))
        pl.set_command(cmd)
        for _ in range(cl.nsub):
            t = pl.t
            if t >= t0 - 1e-9 and E0 is None:
                E0 = energy(pl, t, vP)
            p0 = powers(pl, t, vP)
            n0 = pl.n
            e_before = energy(pl, t, vP)
            pl.step(1)
            e_after_step = energy(pl, pl.t, vP)
            p1 = powers(pl, pl.t, vP)
            if t >= t0 - 1e-9:
                for k in p0:
                    acc[k] = acc.get(k, 0.0) + 0.5 * (p0[k] + p1[k]) * pl.h
                if pl.n != n0:
                    # a merge inside the step: its jump is what the powers do not explain
                    ev += (e_after_step - e_before) - 0.5 * sum(p0[k] + p1[k] for k in p0) * pl.h
        cl.k += 1
        if any(abs(cl.t - c) < 1e-9 for c in checks):
            o = pl.outputs()
            R = quat_to_matrix(pl.quat)
            vb = R.T @ (pl.V[0] - np.asarray(o.air_vel_ned))
            Vh = float(np.linalg.norm(vb))
            hand.append((cl.t, math.degrees(math.atan2(vb[2], vb[0])), math.degrees(math.asin(vb[1] / Vh)), Vh,
                         math.degrees(o.alpha), math.degrees(o.beta), float(o.airspeed),
                         float(pl.omega[1]) * pl.cfg.vehicle.ref_length_m / (2 * Vh),
                         float(np.linalg.norm(pl.V[0] - vP))))
    E1 = energy(pl, pl.t, vP)
    tot = sum(acc.values())
    print(f"\n{name} {' '.join(s for s in sets if 'lumping' in s) or '(shipped: paper lumping)'}: "
          f"E relative to P {E0:.0f} J at {t0:g} s -> {E1:.0f} J at {pl.t:g} s")
    for k, v in acc.items():
        print(f"  {k:16s} {v:+10.0f} J")
    print(f"  {'merge events':16s} {ev:+10.0f} J")
    print(f"  closure: dE - sum = {E1 - E0 - tot - ev:+.1f} J")
    for row in hand:
        print("  t = %.1f s: hand alpha %.2f beta %.2f V %.2f | kernel alpha %.2f beta %.2f V %.2f deg/m/s; "
              "q c/(2V) %.4f; vehicle speed relative to P %.1f m/s" % row)
    return acc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--from", dest="t0", type=float, default=7.0)
    ap.add_argument("--to", dest="t1", type=float, default=15.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    for name in ("case2_retrieval.yaml", "case2_retrieval_scas_off.yaml"):
        budget(name, a.set, a.t0, a.t1)
        budget(name, [*STUDY, *a.set], a.t0, a.t1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
