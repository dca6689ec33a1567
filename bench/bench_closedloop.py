"""Closed-loop cost per control tick, split by stage, and the headless real-time factor.

Replays headless.py's loop (same calls, same order, same Recorder into a temporary bag) on a
scenario and times each stage with perf_counter:

  observe  ClosedLoop.observe()        (scenario schedule + Plant.outputs())
  sense    ClosedLoop.sense(out)       (Sensors.sample)
  control  ClosedLoop.control(meas)    (Autopilot.step + status when due)
  record   Recorder.tick (truth, sensors, surface_cmd: compiled, buffered), status at 10 Hz,
           the final flush and close
  advance  ClosedLoop.advance(cmd)     (plant integration, numba)
  runner   the rest of headless.py's loop body (alpha/beta range, peak tension, tick_ns)

then runs ``tow_sim.headless.run_headless`` itself and prints summary.json's real_time_factor
(set-up excluded).  Wall-clock numbers: run on a quiet machine, best of --repeat.

    python bench/bench_closedloop.py [--scenario config/scenarios/case1_lateral_maneuver.yaml]
                                     [--duration 20] [--repeat 3]
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time


HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
STAGES = ("observe", "sense", "control", "record", "advance", "runner")


def _every(rate_hz, control_rate_hz):
    return max(1, int(round(control_rate_hz / rate_hz)))


def staged(cfg, bag_path: str) -> tuple[dict, int]:
    from tow_msgs_py.bag import BagWriter
    from tow_msgs_py.convert import tick_ns
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.dynamics import O_FTUGN
    from tow_sim.recording import Recorder
    pc = time.perf_counter
    loop = ClosedLoop(cfg, None)
    rate = loop.rate
    r = cfg.record
    d_state, d_cable, d_clock, d_status = (_every(r.state_rate_hz, rate), _every(r.cable_rate_hz, rate),
                                           _every(r.clock_rate_hz, rate), _every(10.0, rate))
    acc = dict.fromkeys(STAGES, 0.0)
    writer = BagWriter(bag_path, custom_data={"scenario": cfg.name, "mode": "headless"})
    rec = Recorder(writer)
    min_ab = [math.inf, -math.inf, math.inf, -math.inf]
    peak_T = 0.0
    ticks = 0
    while True:
        t0 = pc()
        k = loop.k
        t_ns = tick_ns(k, rate)
        t1 = pc()
        out = loop.observe()
        t2 = pc()
        clk, sta, cab = k % d_clock == 0, k % d_state == 0, k % d_cable == 0
        a_, b_ = out.alpha, out.beta
        min_ab[0] = min(min_ab[0], a_)
        min_ab[1] = max(min_ab[1], a_)
        min_ab[2] = min(min_ab[2], b_)
        min_ab[3] = max(min_ab[3], b_)
        peak_T = max(peak_T, float(out.flat[O_FTUGN]))
        if loop.done():
            rec.truth(out, t_ns, clock=clk, state=sta, cable=cab)
            break
        t4 = pc()
        meas = loop.sense(out)
        t5 = pc()
        cmd, status = loop.control(meas)
        t7 = pc()
        rec.tick(out, meas, cmd, t_ns, clock=clk, state=sta, cable=cab)
        if status is not None and k % d_status == 0:
            rec.status(status, t_ns)
        t8 = pc()
        loop.advance(cmd)
        t9 = pc()
        acc["runner"] += (t1 - t0) + (t4 - t2)
        acc["observe"] += t2 - t1
        acc["record"] += t8 - t7
        acc["sense"] += t5 - t4
        acc["control"] += t7 - t5
        acc["advance"] += t9 - t8
        ticks += 1
    t0 = pc()
    rec.close()
    acc["record"] += pc() - t0
    return acc, ticks


def per_call(cfg, n: int = 3000) -> dict:
    """CPU time per call (us) of the pieces a tick calls, on a Case 1 state after 20 ticks."""
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core import dynamics as dyn
    loop = ClosedLoop(cfg, None)
    for _ in range(20):
        loop.tick()
    p = loop.plant
    out = p.outputs()
    meas = loop.sense(out)
    cmd, _ = loop.control(meas)
    tg = p.tug
    y0 = p.y.copy()

    def kernel():
        dyn.integrate(p.t, y0.copy(), p.n, p.seglen, loop.nsub, p.h, p.method, p.project_on,
                      -1e300, 1e300, tg.pieces, tg.scal, tg.glx, tg.glw, p.reel.params, p.flowp,
                      p.vehp, p.cablep, p.envp, p.actp, p.extm, p.cmd, p.lcp_stats.copy())

    def step():
        p.y = y0.copy()
        t, k = p.t, p.step_index
        p.step(loop.nsub, cmd)
        p.t, p.step_index = t, k

    res = {}
    for name, f in (("Plant.outputs", p.outputs), ("Plant.step (one tick)", step),
                    ("  its integrate kernel", kernel), ("Sensors.sample", lambda: loop.sensors.sample(out)),
                    ("Autopilot.step", lambda: loop.autopilot.step(loop.t, meas, None))):
        f()
        t0 = time.process_time()
        for _ in range(n):
            f()
        res[name] = (time.process_time() - t0) / n * 1e6
    p.y = y0
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml"))
    ap.add_argument("--duration", type=float, default=None, help="override sim.duration_s")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-headless", action="store_true", help="skip the run_headless real-time factor")
    a = ap.parse_args(argv)
    from tow_sim.core.config import load_scenario
    from tow_sim.headless import run_headless
    ov = [] if a.duration is None else [f"sim.duration_s={a.duration}"]
    cfg = load_scenario(a.scenario, ov)
    best = None
    with tempfile.TemporaryDirectory() as d:
        staged(load_scenario(a.scenario, ["sim.duration_s=0.2"]), os.path.join(d, "warm.mcap"))  # numba/caches
        for _ in range(a.repeat):
            acc, n = staged(cfg, os.path.join(d, "run.mcap"))
            tot = sum(acc.values())
            if best is None or tot < best[2]:
                best = (acc, n, tot)
        acc, n, tot = best
        print(f"{cfg.name}: {n} ticks, per tick (best of {a.repeat} by total, wall clock):")
        for s in STAGES:
            print(f"  {s:8s} {acc[s] / n * 1e6:8.1f} us   {100 * acc[s] / tot:5.1f} %")
        print(f"  {'total':8s} {tot / n * 1e6:8.1f} us   -> {1.0 / cfg.sim.control_rate_hz / (tot / n):6.1f}x real time")
        print("per call (CPU time, same state repeated):")
        for name, us in per_call(cfg).items():
            print(f"  {name:24s} {us:7.2f} us")
        if not a.no_headless:
            rtf = []
            for _ in range(a.repeat):
                s = run_headless(cfg, os.path.join(d, "hl"), progress=False)
                if not s["ok"]:
                    print("headless run failed:", s["error"])
                    return 1
                rtf.append((s["real_time_factor"], s["real_time_factor_cpu"]))
            w = sorted(r[0] for r in rtf)
            c = sorted(r[1] for r in rtf)
            print(f"  run_headless real_time_factor: best {w[-1]:.1f}x, median {w[len(w) // 2]:.1f}x "
                  f"(wall); on CPU time best {c[-1]:.1f}x, median {c[len(c) // 2]:.1f}x "
                  f"(sim {s['sim_time_s']:.1f} s; load average {os.getloadavg()[0]:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
