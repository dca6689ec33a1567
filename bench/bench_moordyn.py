#!/usr/bin/env python3
"""tow_sim against MoorDyn v2 on the peer problem (tow_sim.peer), side by side in one run:
wall time per simulated second of each code at matched accuracy, for n = 10, 20, 50, 100.

    python bench/bench_moordyn.py [--ns 10,20,50,100] [--schemes RK2,RK4] [--quick] [--no-agreement] [--json FILE]
    python bench/bench_moordyn.py --convergence [--ns 10,20,40,80,160] [--segment-drag 10,20,40] [--quick] [--json FILE]

Problem: 50 m Sec. IV cable, 30.91 kg end mass, 100 m/s, then the tow point's velocity turns
5 deg upwards in 0.4 s (the vertical step of tests/test_moordyn_peer.py); 11 s simulated.

Matched accuracy.  For each code and n, a ladder of steps is run; the reference is the same
code at a much smaller step.  A step is admissible when the run is finite and its end-mass
response (displacement relative to P from the pre-step equilibrium) stays within ACC = 0.2 %
of the excursion of the reference: a tenth of the 2 % cross-code agreement of the test, so the
time step spends almost none of the agreement budget.  Each code is timed at its largest
admissible step.  tow_sim: RK4 (its only higher-order scheme), one ``Plant.step`` call per
40 ms sample.  MoorDyn: RK2 (its default) and RK4, EA = 2e7 N (strain ~2e-5), coupled every
10 ms; the step ladder is in units of its axial-wave step l sqrt(mu / EA).  MoorDyn's steady
state is relaxed once per (n, scheme) and not timed; tow_sim's is its trim (not timed).
Both: time of the stepping only, process CPU time and wall time (the machine is shared;
CPU time is the robust figure).  Pinned to one CPU.  Prints figures, asserts nothing.

Agreement on every motion of the test.  After the speed ladders, each code is run at its
chosen (largest admissible) step, MoorDyn with its cheaper scheme, on the four motions of
tests/test_moordyn_peer.py: vertical step, lateral step, lateral sine (heading +-1 deg at 3 s:
1.75 m/s of lateral velocity), vertical sine (flight-path angle +-1 deg at 3 s).  Printed per
motion and n: the two codes against each other, each against its own largest n, each against
the Richardson extrapolation of its own two largest n (when they are n and 2n), and the two
extrapolations against each other (both codes' n -> infinity estimates).

``--convergence``: no speed ladders; the study behind the test with the test's settings, at
--ns: the four motions and the drag-free control, steady shapes; ``--segment-drag NS`` adds
the diagnostic run of MoorDyn given tow_sim's drag lumping (moordyn_peer.SegmentDragRun).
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

from tow_sim.peer import TowPointMotion, TowProblem, compare, towsim  # noqa: E402
from tow_sim.peer import moordyn_peer as mp  # noqa: E402

ACC = 0.002
SAMPLE = 0.04
TS_LADDER = (0.04, 0.02, 0.01, 0.005, 0.0025, 0.00125)
TS_REF = 0.0005
MD_LADDER = (1.4, 1.2, 1.0, 0.85, 0.7, 0.5)     # x l sqrt(mu/EA)
MD_REF = 0.35


def _try(fn):
    try:
        tr = fn()
    except Exception as exc:  # noqa: BLE001 - an unstable step is a result, not an error
        return None, f"{type(exc).__name__}"
    if not np.all(np.isfinite(tr.rel)):
        return None, "non-finite"
    return tr, ""


def ladder(name, run_at, steps, ref, t_step):
    """Run ``run_at(dt)`` from the smallest step up; return (rows, chosen row)."""
    rows = []
    for dt in sorted(steps):
        tr, why = _try(lambda: run_at(dt))
        if tr is None:
            rows.append({"code": name, "dt": dt, "ok": False, "why": why})
            continue
        err = compare.response_error(ref, tr, t_step)[1]
        rows.append({"code": name, "dt": dt, "ok": err <= ACC, "err": err, "why": "" if err <= ACC else "inaccurate",
                     "cpu_per_sim_s": tr.cpu_s / (tr.t[-1]), "wall_per_sim_s": tr.wall_s / tr.t[-1],
                     "us_per_step": tr.cpu_s / max(tr.steps, 1) * 1e6})
    ok = [r for r in rows if r["ok"]]
    chosen = max(ok, key=lambda r: r["dt"]) if ok else None
    return rows, chosen


def bench_n(prob, n, schemes, t_step, quick):
    out = {"n": n}
    # ---------------- tow_sim
    ts_ref = towsim.run(prob, n, TS_REF, sample_dt=SAMPLE)
    ts_rows, ts_best = ladder("tow_sim RK4", lambda dt: towsim.run(prob, n, dt, sample_dt=SAMPLE),
                              TS_LADDER if not quick else TS_LADDER[:4], ts_ref, t_step)
    out["tow_sim"] = {"rows": ts_rows, "best": ts_best, "excursion_m": compare.excursion(ts_ref, t_step)}
    # ---------------- MoorDyn
    out["moordyn"] = {}
    md_refs = {}
    for sch in schemes:
        st = mp.MoorDynSettings(scheme=sch)
        dt_ref = mp.stable_dt(prob, n, st, MD_REF)
        w0 = time.perf_counter()
        blob, info = mp.relax(prob, n, dt_ref, st)
        info["wall_s"] = time.perf_counter() - w0
        ref = mp.run(prob, n, dt_ref, sample_dt=SAMPLE, st=st, state=blob)
        md_refs[sch] = ref
        facs = MD_LADDER if not quick else (1.2, 1.0, 0.7)
        rows, best = ladder(f"MoorDyn {sch}", lambda dt: mp.run(prob, n, dt, sample_dt=SAMPLE, st=st, state=blob),
                            [mp.stable_dt(prob, n, st, f) for f in facs], ref, t_step)
        for r in rows:
            r["factor"] = r["dt"] / mp.stable_dt(prob, n, st, 1.0)
        out["moordyn"][sch] = {"rows": rows, "best": best, "relax": info, "dt_ref": dt_ref,
                               "max_strain": ref.max_strain, "_state": blob}
    # ---------------- cross-code agreement at the reference steps
    ref_md = md_refs[schemes[0]]
    out["agreement"] = {
        "steady_m": compare.shape_deviation(ts_ref.nodes0, ref_md.nodes0),
        "step_rel": compare.response_error(ts_ref, ref_md, t_step)[1],
    }
    return out


def motions(duration_s: float) -> dict:
    """The four motions of tests/test_moordyn_peer.py."""
    def sine(plane):
        return TowProblem(motion=TowPointMotion(kind="sine", plane=plane, angle_deg=1.0, period_s=3.0, cycles=3),
                          duration_s=duration_s)
    return {"vertical step": TowProblem(motion=TowPointMotion(kind="step", plane="vertical"), duration_s=duration_s),
            "lateral step": TowProblem(motion=TowPointMotion(kind="step", plane="lateral"), duration_s=duration_s),
            "lateral sine 3 s": sine("lateral"), "vertical sine 3 s": sine("vertical")}


def agreement_runs(r, schemes, duration_s):
    """Both codes at their chosen steps on every motion: {motion: (tow_sim, MoorDyn)}."""
    n = r["n"]
    tb = r["tow_sim"]["best"]
    mds = [(s, r["moordyn"][s]["best"]) for s in schemes if r["moordyn"][s]["best"] is not None]
    if tb is None or not mds:
        return None
    sch, mb = min(mds, key=lambda sm: sm[1]["cpu_per_sim_s"])
    st = mp.MoorDynSettings(scheme=sch)
    blob = r["moordyn"][sch]["_state"]
    out = {}
    for name, prob in motions(duration_s).items():
        out[name] = (towsim.run(prob, n, tb["dt"], sample_dt=SAMPLE),
                     mp.run(prob, n, mb["dt"], sample_dt=SAMPLE, st=st, state=blob))
    r["agreement_steps"] = {"tow_sim_dt": tb["dt"], "moordyn_scheme": sch, "moordyn_dt": mb["dt"]}
    return out


def agreement_table(runs_by_n, mots: dict, title: str):
    """Print and return the agreement figures (fractions of the excursion, max over the
    response); ``runs_by_n[n][motion] = (tow_sim, MoorDyn)``.  'extrap.' is a code's
    Richardson extrapolation from its two largest n (when they are n and 2n)."""
    ns = sorted(n for n in runs_by_n if runs_by_n[n] is not None)
    table = {}
    if not ns:
        return table
    nmax = ns[-1]
    rich = len(ns) >= 2 and ns[-1] == 2 * ns[-2]
    print(f"\n{title}")
    hdr = "     n   TS vs MD   TS vs own n=%d  MD vs own n=%d" % (nmax, nmax)
    if rich:
        hdr += "  TS vs own extrap.  MD vs own extrap.  TS vs MD extrap.  MD vs TS extrap."
    for name, prob in mots.items():
        t0 = prob.motion.start_s
        ts = {n: runs_by_n[n][name][0] for n in ns}
        md = {n: runs_by_n[n][name][1] for n in ns}
        exc = compare.excursion(ts[nmax], t0)
        line = f"  {name}: excursion {exc:.2f} m"
        if rich:
            ts_x = compare.richardson(ts[ns[-2]], ts[nmax])
            md_x = compare.richardson(md[ns[-2]], md[nmax])
            cont = compare.response_error(ts_x, md_x, t0)[1]
            line += f"; the codes' extrapolations from n = {ns[-2]}, {nmax} agree to {cont:.4%}"
        print(line)
        print(hdr)
        rows = []
        for n in ns:
            row = {"n": n, "ts_vs_md": compare.response_error(ts[n], md[n], t0)[1],
                   "ts_vs_own_max": compare.response_error(ts[nmax], ts[n], t0)[1],
                   "md_vs_own_max": compare.response_error(md[nmax], md[n], t0)[1]}
            txt = f"  {n:4d}   {row['ts_vs_md']:7.3%}   {row['ts_vs_own_max']:13.3%}  {row['md_vs_own_max']:13.3%}"
            if rich:
                row["ts_vs_own_extrap"] = compare.response_error(ts_x, ts[n], t0)[1]
                row["md_vs_own_extrap"] = compare.response_error(md_x, md[n], t0)[1]
                row["ts_vs_md_extrap"] = compare.response_error(md_x, ts[n], t0)[1]
                row["md_vs_ts_extrap"] = compare.response_error(ts_x, md[n], t0)[1]
                txt += (f"  {row['ts_vs_own_extrap']:17.3%}  {row['md_vs_own_extrap']:17.3%}"
                        f"  {row['ts_vs_md_extrap']:16.3%}  {row['md_vs_ts_extrap']:16.3%}")
            rows.append(row)
            print(txt)
        table[name] = {"excursion_m": exc, "rows": rows}
        if rich:
            table[name]["extrapolations_agree"] = cont
    return table


def segment_drag_table(ns, duration_s, factor=0.9):
    """Diagnostic: MoorDyn made to solve tow_sim's discrete problem (moordyn_peer.SegmentDragRun:
    tow_sim's segment-lumped drag through MoorDyn's external flow input) against tow_sim."""
    st = mp.MoorDynSettings(scheme="RK2")
    mots = motions(duration_s)
    print("\nMoorDyn given tow_sim's segment-lumped drag (diagnostic, flow correction held "
          f"{mp.SegmentDragRun.FLOW_DT * 1e3:g} ms): against tow_sim, % of the excursion; steady shapes (m)")
    print("     n   steady   " + "  ".join(f"{name:>17s}" for name in mots))
    rows = []
    for n in ns:
        dt = mp.stable_dt(next(iter(mots.values())), n, st, factor)
        blob, info = mp.relax_segment_drag(next(iter(mots.values())), n, dt, st)
        row = {"n": n, "relax_max_node_speed_mps": info["max_node_speed_mps"]}
        for name, prob in mots.items():
            a = towsim.run(prob, n, 0.002)
            b = mp.run(prob, n, dt, st=st, state=blob, segment_drag=True)
            row[name] = compare.response_error(a, b, prob.motion.start_s)[1]
            row["steady_m"] = compare.shape_deviation(a.nodes0, b.nodes0)
        rows.append(row)
        print(f"  {n:4d}   {row['steady_m']:.4f}   " + "  ".join(f"{row[name]:17.4%}" for name in mots), flush=True)
    return rows


def convergence(ns, duration_s, factor=0.9):
    """The study behind tests/test_moordyn_peer.py, with the test's settings (tow_sim RK4 at
    2 ms, MoorDyn RK2 at ``factor`` l sqrt(mu/EA), 10 ms samples): the four motions and the
    drag-free control at every n; the steady shapes.  Prints the tables, returns them."""
    st = mp.MoorDynSettings(scheme="RK2")
    mots = motions(duration_s)
    control = "lateral step, no cable drag (control)"
    mots[control] = TowProblem(cable_drag=False, motion=TowPointMotion(kind="step", plane="lateral"),
                               duration_s=duration_s)
    # the drag-free control up to n = 80: at n = 160 MoorDyn's undamped drag-free chain, released
    # straight and unstretched, grows a transverse oscillation from round-off (1e-3 m in 1.5 s,
    # the axial ringing pumping it), so its relaxation does not converge
    control_ns = [n for n in ns if n <= 80]
    runs = {}
    steady = {}
    for n in ns:
        w0 = time.perf_counter()
        dt = mp.stable_dt(next(iter(mots.values())), n, st, factor)
        blobs = {}
        runs[n] = {}
        for name, prob in mots.items():
            if name == control and n not in control_ns:
                continue
            if prob.cable_drag not in blobs:
                blobs[prob.cable_drag] = mp.relax(prob, n, dt, st)[0]
            runs[n][name] = (towsim.run(prob, n, 0.002), mp.run(prob, n, dt, st=st, state=blobs[prob.cable_drag]))
        a, b = runs[n]["vertical step"]
        steady[n] = (a.nodes0, b.nodes0)
        print(f"  n = {n}: {time.perf_counter() - w0:.0f} s wall", flush=True)
    nmax = max(ns)
    L = next(iter(mots.values())).length_m
    print("\nsteady towed shapes: largest node distance (m); own n=%d compared on the common nodes" % nmax)
    print("     n   TS vs MD          TS vs own n=%d   MD vs own n=%d   end mass: TS    MD" % (nmax, nmax))
    srows = []
    for n in sorted(ns):
        ts, md = steady[n]
        k = nmax // n if nmax % n == 0 else None
        row = {"n": n, "ts_vs_md_m": compare.shape_deviation(ts, md)}
        txt = f"  {n:4d}   {row['ts_vs_md_m']:.4f} ({row['ts_vs_md_m'] / L:.2%} L)"
        if k is not None:
            tf, mf = steady[nmax][0][::k], steady[nmax][1][::k]
            row.update(ts_vs_own_max_m=compare.shape_deviation(ts, tf), md_vs_own_max_m=compare.shape_deviation(md, mf),
                       ts_end_m=float(np.linalg.norm(ts[0] - tf[0])), md_end_m=float(np.linalg.norm(md[0] - mf[0])))
            txt += (f"   {row['ts_vs_own_max_m']:13.4f}   {row['md_vs_own_max_m']:13.4f}"
                    f"   {row['ts_end_m']:10.4f}  {row['md_end_m']:.4f}")
        srows.append(row)
        print(txt)
    title = "end-mass response after the motion starts: % of the excursion (max over the response)"
    table = agreement_table(runs, {k: v for k, v in mots.items() if k != control}, title)
    table.update(agreement_table({n: runs[n] for n in control_ns}, {control: mots[control]},
                                 "the drag-free control (same discrete problem in both codes)"))
    return {"steady": srows, "response": table}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ns", default="10,20,50,100")
    ap.add_argument("--schemes", default="RK2,RK4")
    ap.add_argument("--quick", action="store_true", help="4 s instead of 11 s, shorter ladders")
    ap.add_argument("--json")
    ap.add_argument("--cpu", type=int, default=None)
    ap.add_argument("--no-agreement", action="store_true", help="speed ladders only (no four-motion agreement table)")
    ap.add_argument("--convergence", action="store_true",
                    help="no speed ladders: the convergence study of the test (its settings) at --ns, e.g. 10,20,40,80,160")
    ap.add_argument("--segment-drag", default="",
                    help="with --convergence: also MoorDyn given tow_sim's drag lumping (diagnostic) at these n, e.g. 10,20,40")
    args = ap.parse_args()
    cpu = args.cpu if args.cpu is not None else sorted(os.sched_getaffinity(0))[-1]
    os.sched_setaffinity(0, {cpu})
    # MoorDyn's C++ core writes its log to fd 1 and node dumps of unstable runs (expected on
    # the ladders) to fd 2: keep Python's stdout/stderr on the original descriptors and send
    # fds 1 and 2 to /dev/null
    sys.stdout.flush()
    sys.stderr.flush()
    real_out = os.fdopen(os.dup(1), "w", buffering=1)
    real_err = os.fdopen(os.dup(2), "w", buffering=1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    sys.stdout, sys.stderr = real_out, real_err
    ns = [int(v) for v in args.ns.split(",")]
    schemes = [v.strip() for v in args.schemes.split(",")]
    if args.convergence:
        t0 = time.perf_counter()
        dur = 4.0 if args.quick else 11.0
        print(f"bench_moordyn --convergence: pinned to CPU {cpu}; n = {ns}; {dur} s simulated; tow_sim RK4 2 ms, "
              f"MoorDyn RK2 at 0.9 l sqrt(mu/EA), EA = {mp.MoorDynSettings().EA_N:.0e} N")
        res = convergence(ns, dur)
        if args.segment_drag:
            res["segment_drag"] = segment_drag_table([int(v) for v in args.segment_drag.split(",")], dur)
        print(f"\nbench wall time {time.perf_counter() - t0:.0f} s")
        if args.json:
            with open(args.json, "w") as fh:
                json.dump(res, fh, indent=2)
        return 0
    prob = TowProblem(motion=TowPointMotion(kind="step", plane="vertical"), duration_s=4.0 if args.quick else 11.0)
    t_step = prob.motion.start_s
    print(f"bench_moordyn: pinned to CPU {cpu}; problem: {prob.length_m} m cable, end mass {prob.end_mass_kg} kg, "
          f"{prob.motion.speed_mps} m/s, {prob.motion.angle_deg} deg {prob.motion.plane} step at {t_step} s in "
          f"{prob.motion.transition_s} s, {prob.duration_s} s simulated; ACC = {ACC:.1%} of the excursion; "
          f"MoorDyn EA = {mp.MoorDynSettings().EA_N:.0e} N")
    t0 = time.perf_counter()
    results = []
    for n in ns:
        r = bench_n(prob, n, schemes, t_step, args.quick)
        results.append(r)
        print(f"\nn = {n}: excursion {r['tow_sim']['excursion_m']:.2f} m; cross-code agreement at reference steps: "
              f"steady shape {r['agreement']['steady_m']:.3f} m ({r['agreement']['steady_m'] / prob.length_m:.2%} of L), "
              f"step response {r['agreement']['step_rel']:.2%} of the excursion")
        print("   code          dt (s)     x l/c_ax  err/exc    us/step  CPU s per sim s  wall s per sim s")
        for code in [r["tow_sim"]] + [r["moordyn"][s] for s in schemes]:
            for row in code["rows"]:
                fac = f"{row['factor']:8.2f}" if "factor" in row else "        "
                if "err" in row:
                    mark = " <- largest admissible" if row is code["best"] else ("" if row["ok"] else f"   ({row['why']})")
                    print(f"   {row['code']:13s} {row['dt']:.3e} {fac}  {row['err']:8.1e}  {row['us_per_step']:8.2f}  "
                          f"{row['cpu_per_sim_s']:15.4f}  {row['wall_per_sim_s']:16.4f}{mark}")
                else:
                    print(f"   {row['code']:13s} {row['dt']:.3e} {fac}  {'-':>8s}  {'-':>8s}  {'-':>15s}  {'-':>16s}   ({row['why']})")
        for s in schemes:
            rx = r["moordyn"][s]["relax"]
            print(f"   MoorDyn {s} relaxation (not timed above): {rx['relax_time_s']:.1f} s simulated, {rx['wall_s']:.1f} s wall; "
                  f"max strain {r['moordyn'][s]['max_strain']:.1e}")
    print("\nsummary: CPU seconds per simulated second at matched accuracy (one core)")
    print("     n   tow_sim (dt)            best MoorDyn (scheme, dt)        MoorDyn / tow_sim")
    summary = []
    for r in results:
        tb = r["tow_sim"]["best"]
        mds = [(s, r["moordyn"][s]["best"]) for s in schemes if r["moordyn"][s]["best"] is not None]
        if tb is None or not mds:
            print(f"  {r['n']:4d}   (no admissible step)")
            continue
        s, mb = min(mds, key=lambda sm: sm[1]["cpu_per_sim_s"])
        ratio = mb["cpu_per_sim_s"] / tb["cpu_per_sim_s"]
        summary.append({"n": r["n"], "tow_sim_cpu_per_sim_s": tb["cpu_per_sim_s"], "tow_sim_dt": tb["dt"],
                        "moordyn_cpu_per_sim_s": mb["cpu_per_sim_s"], "moordyn_scheme": s, "moordyn_dt": mb["dt"],
                        "ratio_moordyn_over_tow_sim": ratio})
        print(f"  {r['n']:4d}   {tb['cpu_per_sim_s']:.4f} ({tb['dt']:.2e} s)    {mb['cpu_per_sim_s']:.4f} ({s}, {mb['dt']:.2e} s)"
              f"         {ratio:8.1f}x")
    goal = {x["n"]: x["ratio_moordyn_over_tow_sim"] >= 1.0 for x in summary}
    print("  goal tow_sim >= MoorDyn at n = 20 and 100: "
          + (", ".join(f"n={k}: {'met' if v else 'NOT met'}" for k, v in goal.items() if k in (20, 100))
             or "(n = 20, 100 not run)"))
    agreement = {}
    if not args.no_agreement:
        agreement = agreement_table({r["n"]: agreement_runs(r, schemes, prob.duration_s) for r in results},
                                    motions(prob.duration_s), "agreement of the end-mass response (% of the excursion, "
                                    "max over the response; each code at its chosen step)")
    print(f"\nbench wall time {time.perf_counter() - t0:.0f} s")
    if args.json:
        def clean(o):
            if isinstance(o, dict):
                return {k: clean(v) for k, v in o.items() if not str(k).startswith("_")}
            if isinstance(o, list):
                return [clean(v) for v in o]
            if isinstance(o, (np.floating, np.integer)):
                return o.item()
            return o
        with open(args.json, "w") as fh:
            json.dump(clean({"cpu": cpu, "results": results, "summary": summary, "agreement": agreement}), fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
