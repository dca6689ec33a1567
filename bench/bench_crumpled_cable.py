#!/usr/bin/env python3
"""Flutter of a crumpled cable after the slack pay-out: tow_sim vs MoorDyn from one crumpled state.

    python bench/bench_crumpled_cable.py [--t-snap 10] [--duration 30] [--ns 10,40] [--quick] [--no-moordyn] [--no-closedloop]

1. The crumpled state: ``config/scenarios/deployment_slack.yaml`` (unilateral cable, 0.6 -> 50 m
   at up to 7.6 m/s) with the SCAS alone (mission override), run by ``ClosedLoop`` to t_snap;
   the cable node positions and velocities relative to the tow point P (n = 10, 5 m segments).
   For n = 10 k every 5 m segment is cut into k straight pieces (positions and velocities
   interpolated linearly along it: lengths and length rates stay exact), so every n starts from
   the same polygon.
2. Cable alone (the peer problem of tow_sim.peer: 50 m Sec. IV cable, constant C_n = 1.17,
   piCf = 0.021, a 30.91 kg point end mass without aerodynamics, P at 100 m/s level, sea level):
   tow_sim (bilateral and unilateral) and MoorDyn v2 (its own node drag lumping, EA = 2e7 N)
   started from that state, P at constant velocity.
3. tow_sim closed loop (vehicle, SCAS alone) continued from t_snap: as is (n = 10), the chain
   cut to n = 20 (2.5 m segments), the cable drag doubled (cable diameter x 2: in tow_sim the
   diameter enters only the drag prefactor 1/2 rho d l, the mass per length is separate).

Printed per run, over windows of the time after the start: the largest speed relative to P of
the inner cable masses (all but the end mass / vehicle) and the kinetic energy relative to P of
the cable masses (lumped node masses, end mass excluded) and of the end mass; the e-folding
time of the cable's kinetic energy from a log-linear fit; the energy balance of the cable-alone
tow_sim run (drag power relative to the moving air, gravity, tension at P).  Prints, asserts
nothing.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import replace

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src", "tow_sim"))

from tow_sim.peer import TowPointMotion, TowProblem, towsim  # noqa: E402
from tow_sim.peer import moordyn_peer as mp  # noqa: E402

SCENARIO = os.path.join(ROOT, "config", "scenarios", "deployment_slack.yaml")
SCAS_ONLY = "autopilot.mission=[{t_s: 0.0, mode: scas, nz_cmd_mps2: -9.80665}]"
PROBLEM = TowProblem(motion=TowPointMotion(kind="steady"))
SAMPLE = 0.02
# The study (docs/physics.md, 'Flutter of a crumpled cable') is of the midpoint drag lumping, the
# default when it was made: its start state is made with the settings of then.  With the paper's
# lumping (the default since issue 16) the slack pay-out does not leave the chain crumpled (at 10 s
# the vehicle is 49.997 m from P on the 50 m cable): bench/bench_lumping.py.
STUDY = ["cable.drag_lumping=midpoint",
         "autopilot.trim_table=" + os.path.join(ROOT, "config", "trim_tables", "paper_vehicle_50m_midpoint.json"),
         "actuator.aileron_max_deflection_rad=0.349", "autopilot.limits.aileron_max_rad=0.35"]
WINDOWS = ((0.0, 1.0), (1.0, 5.0), (5.0, 10.0), (10.0, 20.0), (20.0, 30.0), (30.0, 40.0))


# ---------------------------------------------------------------------- the crumpled state
def closed_loop_to(t_snap: float, overrides: list[str] | None = None):
    """ClosedLoop of deployment_slack (SCAS alone) advanced to t_snap (s)."""
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    cfg = load_scenario(SCENARIO, STUDY + [SCAS_ONLY, "sim.duration_s=200.0"] + list(overrides or []))
    cl = ClosedLoop(cfg)
    while cl.t < t_snap - 1e-9:
        cl.tick()
    return cl


def state_rel_P(plant):
    """(pos, vel) relative to P, (n+1, 3), index 0 = vehicle / end mass, index n = P (zeros)."""
    o = plant.outputs()
    P, PV = np.asarray(o.tug.p_pos_ned), np.asarray(o.tug.p_vel_ned)
    pos = np.vstack([np.asarray(o.node_pos_ned) - P, np.zeros((1, 3))])
    vel = np.vstack([np.asarray(o.node_vel_ned) - PV, np.zeros((1, 3))])
    return pos, vel


def refine(pos, vel, k: int):
    """Cut every segment into k straight pieces (linear interpolation of positions and velocities)."""
    if k == 1:
        return pos.copy(), vel.copy()
    f = np.arange(k)[:, None] / k
    P = [pos[i] + f * (pos[i + 1] - pos[i]) for i in range(len(pos) - 1)]
    V = [vel[i] + f * (vel[i + 1] - vel[i]) for i in range(len(pos) - 1)]
    return np.vstack(P + [pos[-1:]]), np.vstack(V + [vel[-1:]])


def geometry(pos):
    """(distance end - P, largest node offset from the chord, largest |segment length - nominal|)."""
    e = pos[0] / np.linalg.norm(pos[0])
    off = pos - np.outer(pos @ e, e)
    seg = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    return float(np.linalg.norm(pos[0])), float(np.linalg.norm(off, axis=1).max()), float(np.ptp(seg))


# ---------------------------------------------------------------------- metrics
class Record:
    def __init__(self, name: str, masses: np.ndarray):
        self.name = name
        self.m = np.asarray(masses, float)   # node masses, index 0 = end mass / vehicle (its own mass)
        self.t, self.vmax, self.ke_cable, self.ke_end, self.dist = [], [], [], [], []
        self.pdrag = []                      # drag power on the cable relative to P (W), if recorded
        self.wall = 0.0

    def add(self, t, pos, vel, pdrag=None):
        """pos, vel relative to P, (n+1, 3) or (n, 3) (P excluded)."""
        self.pdrag.append(np.nan if pdrag is None else pdrag)
        v = np.linalg.norm(vel[: len(self.m)], axis=1)
        self.t.append(t)
        self.vmax.append(float(v[1:].max()))
        self.ke_cable.append(float(0.5 * np.sum(self.m[1:] * v[1:] ** 2)))
        self.ke_end.append(float(0.5 * self.m[0] * v[0] ** 2))
        self.dist.append(float(np.linalg.norm(pos[0])))

    def arrays(self):
        return (np.array(self.t), np.array(self.vmax), np.array(self.ke_cable), np.array(self.ke_end),
                np.array(self.dist))

    def window(self, a, b):
        t, vm, kc, ke, d = self.arrays()
        s = (t >= a - 1e-9) & (t <= b + 1e-9)
        if not s.any():
            return None
        return vm[s].max(), vm[s].mean(), kc[s].mean(), ke[s].mean(), d[s].min(), d[s].max()

    def efold(self, a, b):
        """e-folding time (s) of the cable's kinetic energy over [a, b] (log-linear fit of its
        0.5 s window means: removes the oscillation at twice the flutter frequency); + = decay."""
        t, _vm, kc, _ke, _d = self.arrays()
        edges = np.arange(a, b + 1e-9, 0.5)
        tm, km = [], []
        for lo, hi in zip(edges[:-1], edges[1:]):
            s = (t >= lo) & (t < hi)
            if s.any():
                tm.append(0.5 * (lo + hi))
                km.append(kc[s].mean())
        if len(tm) < 3 or min(km) <= 0:
            return float("nan")
        slope = np.polyfit(tm, np.log(km), 1)[0]
        return -1.0 / slope if slope != 0 else float("inf")

    def report(self, duration):
        print(f"  {self.name}  (stepping wall {self.wall:.1f} s)")
        print("    window (s)   max|v_inner| mean|v_inner|max (m/s)  KE cable (J)  KE end (J)  |end-P| (m)")
        for a, b in WINDOWS:
            if a >= duration - 1e-9:
                break
            w = self.window(a, min(b, duration))
            if w is None:
                continue
            print(f"    {a:4.0f}-{min(b, duration):<4.0f}    {w[0]:9.2f}    {w[1]:9.2f}            {w[2]:10.3g}   {w[3]:9.3g}"
                  f"   {w[4]:.2f}-{w[5]:.2f}")
        if np.isfinite(self.pdrag).any():
            t = np.array(self.t)
            pd = np.array(self.pdrag)
            t, pd = t[np.isfinite(pd)], pd[np.isfinite(pd)]
            parts = []
            for a, b in ((0.0, 5.0), (5.0, 10.0), (10.0, duration)):
                sel = (t >= a) & (t <= b)
                if sel.any():
                    parts.append(f"{a:.0f}-{b:.0f} s: mean {pd[sel].mean():+.1f} W, positive {100.0 * (pd[sel] > 0).mean():.0f} % of samples")
            print("    cable drag power relative to P (+ = the flow does work on the motion; cable alone it is the only non-conservative force): " + "; ".join(parts))
        ef = [self.efold(a, b) for a, b in ((1.0, 10.0), (10.0, duration))]
        t, vm, kc, ke, d = self.arrays()
        below = t[np.nonzero(vm >= 1.0)[0][-1]] if (vm >= 1.0).any() else 0.0
        print(f"    KE cable e-folding time: {ef[0]:.3g} s over 1-10 s, {ef[1]:.3g} s over 10-{duration:.0f} s;"
              f" last time an inner mass is faster than 1 m/s: {below:.2f} s")


# ---------------------------------------------------------------------- cable alone
def towsim_drag_power(plant, pos, vel, PV):
    """Power relative to P of tow_sim's cable drag: per segment Eq. (10) with the segment's
    direction and the mean velocity of its ends (dynamics.deriv), half to each end, so the
    power is f_s . (mean velocity relative to P); tow_sim's own kernel function."""
    from tow_sim.core import dynamics as dyn
    if plant.cablep[dyn.C_AERO] == 0.0:
        return None
    tot = 0.0
    for s_ in range(len(pos) - 1):
        d = pos[s_ + 1] - pos[s_]
        L = np.linalg.norm(d)
        e = d / L
        vm = 0.5 * (vel[s_] + vel[s_ + 1])
        rv = vm + PV                     # air at rest in NED
        f = dyn._segment_aero(plant.cablep, plant.envp, e[0], e[1], e[2], rv[0], rv[1], rv[2], L)
        tot += float(np.dot(f, vm))
    return tot


def towsim_point(pos, vel, dt, duration, unilateral=False, name=None, drag_scale=1.0, problem=None):
    n = len(pos) - 1
    prob = PROBLEM if problem is None else problem
    if drag_scale != 1.0:
        prob = replace(prob, diameter_m=prob.diameter_m * drag_scale)
    ov = towsim.overrides(prob, n, dt)
    if unilateral:
        ov.append("cable.tension_model=unilateral")
    from tow_sim.core.config import load_scenario
    from tow_sim.core.plant import Plant
    from tow_sim.core.trim import trim_by_angles
    cfg = load_scenario(towsim.BASE_SCENARIO, ov)
    plant = Plant(cfg, g=prob.gravity_mps2)
    trim_by_angles(plant, 0.0, 0.0)
    o = plant.outputs()
    P0, U0 = np.asarray(o.tug.p_pos_ned), np.asarray(o.tug.p_vel_ned)
    plant.set_state(P0 + pos[:-1], U0 + vel[:-1], plant.quat.copy(), np.zeros(3), plant.act.copy(),
                    seglen=np.full(n, prob.length_m / n), t=0.0)
    rec = Record(name or f"tow_sim n={n} dt={dt * 1e3:g} ms {'unilateral' if unilateral else 'bilateral'}",
                 plant.node_masses())
    per = int(round(SAMPLE / dt))
    p, v = state_rel_P(plant)
    rec.add(0.0, p, v, towsim_drag_power(plant, p, v, U0))
    w = time.perf_counter()
    for k in range(1, int(round(duration / SAMPLE)) + 1):
        plant.step(per)
        p, v = state_rel_P(plant)
        rec.add(k * SAMPLE, p, v, towsim_drag_power(plant, p, v, U0))
    rec.wall = time.perf_counter() - w
    return rec


def set_md_state(r, pos_M, vel_M):
    """Put node positions and velocities (frame M, node 0 = end point, node n = P) into a MoorDyn
    instance through its serialized state: the free end point's (r, v) follows its [1][6] header,
    the line's inner nodes (r, v) the [n-1][6] header (MoorDyn 2.7 layout, checked on the node
    read back after a step)."""
    blob = r.serialize()
    nd = len(blob) // 8
    a = np.frombuffer(blob[: nd * 8], dtype=np.float64).copy()
    u = np.frombuffer(blob[: nd * 8], dtype=np.uint64)
    cur = r.positions_M()

    def find(vec, start=0):
        for i in range(start, nd - 3):
            if a[i] == vec[0] and a[i + 1] == vec[1] and a[i + 2] == vec[2]:
                return i
        raise RuntimeError("MoorDyn state layout not recognised")
    i0 = find(cur[0])
    i1 = find(cur[1], i0 + 3)
    if not (u[i0 - 2] == 1 and u[i0 - 1] == 6 and u[i1 - 2] == r.n - 1 and u[i1 - 1] == 6):
        raise RuntimeError("MoorDyn state layout not recognised")
    a[i0:i0 + 3], a[i0 + 3:i0 + 6] = pos_M[0], vel_M[0]
    for k in range(1, r.n):
        j = i1 + 6 * (k - 1)
        a[j:j + 3], a[j + 3:j + 6] = pos_M[k], vel_M[k]
    r.deserialize(a.tobytes() + blob[nd * 8:])


def moordyn_point(pos, vel, duration, factor=0.7, name=None, segment_drag=False, problem=None):
    """MoorDyn from (pos, vel) relative to P; ``segment_drag``: the diagnostic SegmentDragRun
    (MoorDyn given tow_sim's segment drag lumping through its external flow input)."""
    n = len(pos) - 1
    prob = PROBLEM if problem is None else problem
    dt = mp.stable_dt(prob, n, factor=factor)
    R = mp.R_NED_TO_M
    with (mp.SegmentDragRun if segment_drag else mp.MoorDynRun)(prob, n, dt) as r:
        r.moving = True            # steady motion: P stays at P_M0 in the frame M
        set_md_state(r, pos @ R + r.P_M0, vel @ R)
        l = prob.length_m / n
        m = np.full(n + 1, prob.mass_per_length_kg_m * l)
        m[0] = prob.end_mass_kg + 0.5 * prob.mass_per_length_kg_m * l
        rec = Record(name or f"MoorDyn n={n} dt={dt * 1e6:.0f} us" + (" with tow_sim's segment drag lumping (SegmentDragRun)"
                                                                      if segment_drag else ""), m[:-1])

        def sample(t):
            p = (r.positions_M() - r.P_M0) @ R
            vM = r.velocities_M()
            F = np.array([r.md.GetLineNodeDrag(r.line, i) for i in range(n + 1)])
            rec.add(t, p, vM @ R, float(np.sum(F * vM)) if prob.cable_drag else None)
        rec.add(0.0, pos, vel)          # MoorDyn's node read-out is refreshed by the first step
        w = time.perf_counter()
        strain = 0.0
        for k in range(1, int(round(duration / SAMPLE)) + 1):
            r.advance(SAMPLE)
            sample(k * SAMPLE)
            strain = max(strain, float(np.abs(r.strain()).max()))
        rec.wall = time.perf_counter() - w
        rec.name += f" (max strain {strain:.2g})"
    return rec


# ---------------------------------------------------------------------- closed loop
def closed_loop_variant(cl, duration, name, refine_k=1, diameter_scale=1.0):
    import copy
    cl = copy.deepcopy(cl)
    plant = cl.plant
    if refine_k > 1:
        o = plant.outputs()
        pos, vel = np.asarray(o.node_pos_ned), np.asarray(o.node_vel_ned)
        P, PV = np.asarray(o.tug.p_pos_ned), np.asarray(o.tug.p_vel_ned)
        rp, rv = refine(np.vstack([pos - P, [np.zeros(3)]]), np.vstack([vel - PV, [np.zeros(3)]]), refine_k)
        # inner segments cut in k; the top one (seglen's last entry is a placeholder: its length
        # is the reel length minus the others) too, its k - 1 lower pieces becoming inner segments
        r_top = plant.r_top()
        seg = np.concatenate([np.repeat(plant.seglen[:-1], refine_k) / refine_k,
                              np.full(refine_k - 1, r_top / refine_k), [0.0]])
        plant.l_nom = plant.l_nom / refine_k
        plant.set_state(P + rp[:-1], PV + rv[:-1], plant.quat.copy(), plant.omega.copy(), plant.act.copy(),
                        seglen=seg, t=plant.t)
    if diameter_scale != 1.0:
        from tow_sim.core import dynamics as dyn
        plant.cablep[dyn.C_D] *= diameter_scale
    t0 = cl.t
    rec = Record(name, plant.node_masses())
    w = time.perf_counter()
    while cl.t < t0 + duration - 1e-9:
        k = cl.k
        cl.tick()
        if k % int(round(SAMPLE * cl.rate)) == 0:
            p, v = state_rel_P(plant)
            rec.add(cl.t - t0, p, v, towsim_drag_power(plant, p, v, np.asarray(plant.outputs().tug.p_vel_ned)))
    rec.wall = time.perf_counter() - w
    return rec


def zigzag_drag_check(n=10, w=5.0):
    """Drag power of a zig-zag velocity (alternate nodes +-w m/s sideways) on the straight cable
    trailing 20 deg below P at 100 m/s: tow_sim's segment lumping (its kernel function, mean
    velocity of a segment's ends) against MoorDyn's node lumping (node velocity and tangent,
    the formula of moordyn_peer checked against GetLineNodeDrag in tests/test_moordyn_peer.py)."""
    from tow_sim.core.plant import Plant
    from tow_sim.core.config import load_scenario
    from tow_sim.core.trim import trim_by_angles
    p = PROBLEM
    cfg = load_scenario(towsim.BASE_SCENARIO, towsim.overrides(p, n, 0.002))
    plant = Plant(cfg, g=p.gravity_mps2)
    trim_by_angles(plant, 0.0, 0.0)
    l = p.length_m / n
    a = math.radians(20.0)
    pos = np.array([[-(n - i) * l * math.cos(a), 0.0, (n - i) * l * math.sin(a)] for i in range(n + 1)])
    U0 = np.array([p.motion.speed_mps, 0.0, 0.0])
    out = {}
    for ww in (0.0, w):
        vel = np.array([[0.0, ww * (-1.0) ** i, 0.0] for i in range(n + 1)])
        vel[0] = vel[-1] = 0.0          # end mass and P at rest: the inner masses alternate
        pt = towsim_drag_power(plant, pos, vel, U0)
        k = 0.5 * p.air_density * p.diameter_m * l
        pm = 0.0
        for i in range(n):           # MoorDyn: the free end node (i = 0) has half a segment
            q = pos[1] - pos[0] if i == 0 else pos[i + 1] - pos[i - 1]
            q = q / np.linalg.norm(q)
            wv = vel[i] + U0
            wq = float(np.dot(wv, q))
            wp = wv - wq * q
            F = -(0.5 if i == 0 else 1.0) * k * (p.normal_cd * np.linalg.norm(wp) * wp + p.tangential_picf * abs(wq) * wq * q)
            pm += float(np.dot(F, vel[i]))
        out[ww] = (pt, pm)
    ke = 0.5 * p.mass_per_length_kg_m * l * w * w * (n - 1)
    print(f"zig-zag check (n = {n}, inner masses alternately +-{w:g} m/s sideways, straight cable 20 deg below P, 100 m/s): "
          f"drag power tow_sim {out[w][0]:+.3g} W, MoorDyn's node lumping {out[w][1]:+.3g} W "
          f"(only the end segments, whose ends do not alternate, feel it in tow_sim); kinetic energy of the mode {ke:.3g} J, "
          f"time scale KE / (-power): tow_sim {ke / max(1e-30, -out[w][0]):.3g} s, MoorDyn {ke / max(1e-30, -out[w][1]):.3g} s")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--t-snap", type=float, default=10.0)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--ns", default="10,40")
    ap.add_argument("--quick", action="store_true", help="10 s runs, n = 10 only")
    ap.add_argument("--no-moordyn", action="store_true")
    ap.add_argument("--no-closedloop", action="store_true")
    ap.add_argument("--no-convergence", action="store_true",
                    help="skip tow_sim n = 80, 160, MoorDyn n = 80, MoorDyn with tow_sim's lumping, the drag-free control")
    args = ap.parse_args()
    dur = 10.0 if args.quick else args.duration
    ns = [10] if args.quick else [int(s) for s in args.ns.split(",")]

    cl = closed_loop_to(args.t_snap)
    pos, vel = state_rel_P(cl.plant)
    d, off, _ = geometry(pos)
    ke = 0.5 * np.sum(cl.plant.node_masses()[1:] * np.sum(vel[1:-1] ** 2, axis=1))
    print(f"crumpled state: deployment_slack.yaml, SCAS alone, t = {args.t_snap:g} s, n = {len(pos) - 1}: "
          f"|vehicle - P| = {d:.2f} m on {cl.plant.seglen.sum() + cl.plant.r_top():.2f} m of cable, largest node offset "
          f"from the chord {off:.2f} m, inner masses up to {np.linalg.norm(vel[1:-1], axis=1).max():.1f} m/s "
          f"relative to P, cable KE relative to P {ke:.1f} J")

    zigzag_drag_check()
    print("\n== cable alone: point end mass 30.91 kg, P at 100 m/s level, constant C_n 1.17, piCf 0.021 ==")
    for n in ns:
        k = n // 10
        p, v = refine(pos, vel, k)
        print(f"\n n = {n}  (segments {50.0 / n:g} m)")
        towsim_point(p, v, 0.002, dur).report(dur)
        towsim_point(p, v, 0.002, dur, unilateral=True).report(dur)
        if n == ns[0] and not args.quick:
            towsim_point(p, v, 0.0005, dur).report(dur)
            towsim_point(p, v, 0.002, dur, drag_scale=2.0,
                         name=f"tow_sim n={n} dt=2 ms bilateral, cable drag x2").report(dur)
        if not args.no_moordyn:
            moordyn_point(p, v, dur).report(dur)

    if not (args.quick or args.no_convergence):
        print("\n== cable alone: convergence in n and the diagnostics ==")
        for n, dt in ((80, 0.002), (160, 0.001)):
            p, v = refine(pos, vel, n // 10)
            towsim_point(p, v, dt, dur).report(dur)
        if not args.no_moordyn:
            p, v = refine(pos, vel, 8)
            moordyn_point(p, v, dur).report(dur)
            for n in (10, 40):
                p, v = refine(pos, vel, n // 10)
                moordyn_point(p, v, dur, segment_drag=True).report(dur)
        nodrag = replace(PROBLEM, cable_drag=False)
        p, v = refine(pos, vel, 1)
        print(" drag-free control (no cable aerodynamics in either code), n = 10, 10 s:")
        towsim_point(p, v, 0.002, 10.0, problem=nodrag, name="tow_sim n=10 no cable drag").report(10.0)
        if not args.no_moordyn:
            moordyn_point(p, v, 10.0, problem=nodrag, name="MoorDyn n=10 no cable drag").report(10.0)

    if not args.no_closedloop:
        print(f"\n== closed loop: vehicle, SCAS alone, continued from t = {args.t_snap:g} s (time below = t - {args.t_snap:g} s) ==")
        closed_loop_variant(cl, dur, "ClosedLoop n=10 (as deployed)").report(dur)
        closed_loop_variant(cl, dur, "ClosedLoop n=20 (each 5 m segment cut in two)", refine_k=2).report(dur)
        closed_loop_variant(cl, dur, "ClosedLoop n=40 (each 5 m segment cut in four)", refine_k=4).report(dur)
        if not args.quick:
            closed_loop_variant(cl, dur, "ClosedLoop n=80 (each 5 m segment cut in eight)", refine_k=8).report(dur)
        closed_loop_variant(cl, dur, "ClosedLoop n=10, cable drag x2 (diameter x2)", diameter_scale=2.0).report(dur)


if __name__ == "__main__":
    main()
