#!/usr/bin/env python3
"""Plant benchmark (headless plant only): cost per derivative evaluation, RK4 step cost and
real-time factor for n = 5 .. 200, the exponent of the cost in n, and the start-up costs
(interpreter + imports, numba cache load, cold numba compile), each measured separately.

    python bench/bench_plant.py [--quick] [--json FILE] [--cpu K] [--set KEY=VALUE ...]

(``--set cable.tension_model=unilateral``: the figures of the slack-capable cable.)

Prints figures, asserts nothing (project rule: no timed asserts).  Pins itself to one CPU
(``--cpu``, default: the last allowed one) so the figures are single-core figures.  Every
timing is process CPU time (children: getrusage), minimum over repeats: the machine is shared,
and wall time of a preempted process is not the code's cost; on a dedicated core the code is
single-threaded and CPU time is wall time.
Goals (issue 2, done-when 10): n = 10, RK4 at 2 ms >= 50x real time; exponent of the cost in
n over n = 10..200 <= 1.1; warm start-up < 5 s.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIO = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")
NS = (5, 10, 20, 50, 100, 200)

_SNIPPET_IMPORT = """
import time, sys
t0 = time.process_time()
import tow_sim.core.plant, tow_sim.core.trim, tow_sim.core.config
t1 = time.process_time()
from tow_sim.core.config import load_scenario
from tow_sim.core.plant import Plant
from tow_sim.core.trim import trim_by_angles
import math
cfg = load_scenario(sys.argv[1], ["cable.n_segments=10"])
pl = Plant(cfg)
trim_by_angles(pl, math.radians(1.0), 0.0)
pl.step(1)
pl.outputs()
t2 = time.process_time()
print(t1 - t0, t2 - t1)
"""


def _env(cache_dir: str | None = None) -> dict:
    env = dict(os.environ)
    env.setdefault("NUMBA_CACHE_DIR", os.path.join(ROOT, ".venv", "numba_cache"))
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    env["NUMBA_NUM_THREADS"] = "1"
    return env


def startup(cpu: int, repeats: int) -> dict:
    """Wall times of fresh interpreters: bare, imports, first plant step (warm / cold cache)."""
    py = sys.executable
    pin = ["taskset", "-c", str(cpu)] if _has_taskset() else []

    def wall(cmd, env):
        """CPU time (user + sys) of the child, and its stdout.  The in-process split printed
        by the snippet is wall time of an otherwise idle child."""
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        out = subprocess.run(pin + cmd, env=env, check=True, capture_output=True, text=True).stdout
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        return (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime), out

    bare = min(wall([py, "-c", "pass"], _env())[0] for _ in range(repeats))
    numpy_numba = min(wall([py, "-c", "import numpy, numba, scipy.optimize"], _env())[0] for _ in range(repeats))
    # warm: the shared cache is populated by the first run
    wall([py, "-c", _SNIPPET_IMPORT, SCENARIO], _env())
    warm = []
    for _ in range(repeats):
        w, out = wall([py, "-c", _SNIPPET_IMPORT, SCENARIO], _env())
        imp, first = (float(v) for v in out.split())
        warm.append((w, imp, first))
    warm_total, warm_import, warm_first = min(warm)
    with tempfile.TemporaryDirectory(prefix="tow_numba_cold_") as d:
        cold_total, out = wall([py, "-c", _SNIPPET_IMPORT, SCENARIO], _env(d))
        cold_import, cold_first = (float(v) for v in out.split())
    return {
        "python_bare_s": bare, "python_numpy_numba_scipy_s": numpy_numba,
        "warm_total_s": warm_total, "warm_import_s": warm_import, "warm_cache_load_and_first_step_s": warm_first,
        "cold_total_s": cold_total, "cold_import_s": cold_import, "cold_compile_and_first_step_s": cold_first,
    }


def _has_taskset() -> bool:
    from shutil import which
    return which("taskset") is not None


def kernel_loops(unilateral: bool = False):
    """njit loops around the kernels (compiled here, not cached: their compile time is not a
    start-up cost of the plant)."""
    import numpy as np
    from numba import njit

    from tow_sim.core import dynamics as dyn
    wk_cols = getattr(dyn, "WK_COLS_UNILATERAL" if unilateral else "WK_COLS", 24)

    @njit
    def loop_deriv(N, t, y, n, seglen, tp, ts, glx, glw, reelp, flowp, vehp, cablep, envp, actp, extm, cmd):
        dy = np.empty_like(y)
        aux = np.empty(0)
        T = np.empty(n)
        wk = np.empty((n, wk_cols))
        s = 0.0
        for _k in range(N):
            dyn.deriv(t, y, n, seglen, tp, ts, glx, glw, reelp, flowp, vehp, cablep, envp, actp, extm, cmd,
                      dy, aux, T, wk)
            s += dy[0]
        return s

    @njit
    def loop_project(N, t, y, n, seglen, tp, ts, glx, glw, reelp, vehp, cablep):
        s = 0.0
        for _k in range(N):
            s += dyn.project(t, y, n, seglen, tp, ts, glx, glw, reelp, vehp, cablep, 3)
        return s

    return loop_deriv, loop_project


def best_of(fn, repeats: int) -> float:
    """Minimum over repeats of the process CPU time of fn() (s).  CPU time, not wall time: the
    machine is shared, and on a dedicated core the two agree for this single-threaded code."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def plant_figures(n: int, repeats: int, quick: bool, overrides=()) -> dict:
    import numpy as np

    from tow_sim.core.config import load_scenario
    from tow_sim.core.plant import Plant
    from tow_sim.core.trim import trim_by_angles

    cfg = load_scenario(SCENARIO, [f"cable.n_segments={n}", *overrides])
    pl = Plant(cfg)
    trim_by_angles(pl, math.radians(1.0), 0.0)
    y0 = pl.y.copy()
    tg = pl.tug
    loop_deriv, loop_project = kernel_loops(getattr(pl, "unilateral", False))
    args = (pl.n, pl.seglen, tg.pieces, tg.scal, tg.glx, tg.glw, pl.reel.params, pl.flowp, pl.vehp, pl.cablep,
            pl.envp, pl.actp, pl.extm, pl.cmd)
    N = 4000 if quick else 20000
    loop_deriv(2, 0.5, y0, *args)
    t_deriv = best_of(lambda: loop_deriv(N, 0.5, y0, *args), repeats) / N
    yp = y0.copy()
    loop_project(2, 0.0, yp, pl.n, pl.seglen, tg.pieces, tg.scal, tg.glx, tg.glw, pl.reel.params, pl.vehp, pl.cablep)
    t_proj = best_of(lambda: loop_project(N, 0.0, yp, pl.n, pl.seglen, tg.pieces, tg.scal, tg.glx, tg.glw,
                                          pl.reel.params, pl.vehp, pl.cablep), repeats) / N
    # RK4 at the scenario's 2 ms, one long call (kernel cost) ...
    h = cfg.sim.plant_dt_s
    steps = 1000 if quick else 5000
    pl.step(10)
    t_step = best_of(lambda: pl.step(steps), repeats) / steps
    # ... and the closed-loop calling pattern: one Plant.step call per 100 Hz control period
    per = int(round(0.01 / h))
    calls = 200 if quick else 1000

    def cl():
        for _ in range(calls):
            pl.step(per)
    t_call = best_of(cl, repeats) / calls
    # outputs() once per control period (what ClosedLoop.observe does)
    t_out = best_of(lambda: [pl.outputs() for _ in range(calls // 4)], repeats) / (calls // 4)
    assert np.all(np.isfinite(pl.y))
    return {
        "n": n, "deriv_us": t_deriv * 1e6, "project_us": t_proj * 1e6, "rk4_step_us": t_step * 1e6,
        "rtf_rk4_2ms": h / t_step, "step_call_per_10ms_us": t_call * 1e6, "rtf_100hz_calls": 0.01 / t_call,
        "outputs_us": t_out * 1e6, "rtf_100hz_calls_with_outputs": 0.01 / (t_call + t_out),
    }


def closed_loop(scenario: str, repeats: int) -> dict:
    """Where a headless closed-loop run (tow_sim.headless.run_headless) spends its time.

    The runner is run unchanged; the functions it calls are wrapped with CPU-time accumulators
    (the wrapper costs ~0.3 us a call, small against what it measures)."""
    import tempfile

    from tow_msgs_py import bag as bagmod
    from tow_sim import closedloop, headless, wire
    from tow_sim.core import plant as plantmod
    from tow_sim.core.config import load_scenario

    cfg = load_scenario(scenario)
    acc: dict[str, list] = {}
    clock = time.process_time

    def wrap(owner, name, label):
        orig = getattr(owner, name)

        def w(*a, **k):
            t0 = clock()
            try:
                return orig(*a, **k)
            finally:
                rec = acc.setdefault(label, [0.0, 0])
                rec[0] += clock() - t0
                rec[1] += 1
        setattr(owner, name, w)
        return owner, name, orig

    def run_once(instrument: bool):
        saved = []
        if instrument:
            for fn in ("tug_messages", "plant_state_messages", "cable_points_message", "clock_message",
                       "sensor_messages", "surface_cmd_message", "status_message"):
                saved.append(wrap(wire, fn, f"build messages (wire.{fn})"))
            try:   # the fast CDR recorder (tow_sim.recording, from 3576c2c on)
                from tow_sim import recording
                for fn in ("clock", "tug", "plant_state", "cable_points", "sensors", "surface_cmd", "status"):
                    saved.append(wrap(recording.Recorder, fn, f"record: Recorder.{fn} (fast CDR + raw MCAP append)"))
            except ImportError:
                pass
            saved.append(wrap(bagmod.BagWriter, "write", "bag: BagWriter.write (serialise + canonical CDR + mcap)"))
            saved.append(wrap(bagmod.BagWriter, "close", "bag: close"))
            saved.append(wrap(plantmod.Plant, "outputs", "plant: Plant.outputs"))
            saved.append(wrap(plantmod.Plant, "step", "plant: Plant.step (RK4 kernel + per-call Python)"))
            saved.append(wrap(closedloop.ClosedLoop, "sense", "sensors: ClosedLoop.sense"))
            saved.append(wrap(closedloop.ClosedLoop, "control", "autopilot/controls: ClosedLoop.control"))
            saved.append(wrap(headless, "tick_ns", "tick_ns"))
        try:
            with tempfile.TemporaryDirectory(prefix="tow_bench_cl_") as d:
                c0, w0 = clock(), time.perf_counter()
                summ = headless.run_headless(cfg, d, progress=False)
                return summ, clock() - c0, time.perf_counter() - w0
        finally:
            for owner, name, orig in saved:
                setattr(owner, name, orig)

    run_once(False)   # warm (numba cache, imports)
    best = min((run_once(False) for _ in range(repeats)), key=lambda r: r[1])
    summ, cpu, wall = best
    acc.clear()
    _s, cpu_i, _w = run_once(True)
    n_msgs = sum(summ["messages"].values())
    return {"scenario": os.path.relpath(scenario, ROOT), "sim_s": summ["sim_time_s"], "cpu_s": cpu, "wall_s": wall,
            "rtf_cpu": summ["sim_time_s"] / cpu, "rtf_reported": summ["real_time_factor"], "messages": n_msgs,
            "ticks": int(round(summ["sim_time_s"] * summ["control_rate_hz"])),
            "instrumented_cpu_s": cpu_i, "parts": {k: {"cpu_s": v[0], "calls": v[1]} for k, v in acc.items()}}


def fit_exponent(ns, ts) -> float:
    import numpy as np
    x = np.log(np.asarray(ns, float))
    y = np.log(np.asarray(ts, float))
    return float(np.polyfit(x, y, 1)[0])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and shorter loops")
    ap.add_argument("--json", help="also write the figures to this file")
    ap.add_argument("--cpu", type=int, default=None, help="CPU to pin to (default: last allowed)")
    ap.add_argument("--closed-loop", metavar="SCENARIO", nargs="?", const=SCENARIO, default=None,
                    help="also break down a headless closed-loop run (default scenario: towed_trim.yaml)")
    ap.add_argument("--only-closed-loop", action="store_true", help="skip the plant figures")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override for the plant figures (repeatable)")
    ap.add_argument("--ns", default=None, help="comma-separated n of the plant figures (default 5,10,20,50,100,200)")
    args = ap.parse_args()
    cpu = args.cpu if args.cpu is not None else sorted(os.sched_getaffinity(0))[-1]
    os.sched_setaffinity(0, {cpu})
    repeats = 3 if args.quick else 7
    print(f"bench_plant: pinned to CPU {cpu}; minimum of {repeats} repeats; scenario {os.path.relpath(SCENARIO, ROOT)}")

    if args.closed_loop or args.only_closed_loop:
        cl = closed_loop(args.closed_loop or SCENARIO, 2 if args.quick else 3)
        print(f"\nheadless closed loop: {cl['scenario']}, {cl['sim_s']:.1f} s simulated, {cl['ticks']} ticks, "
              f"{cl['messages']} bag messages")
        print(f"  CPU {cl['cpu_s']:.3f} s -> {cl['rtf_cpu']:.1f}x real time (runner's own figure: {cl['rtf_reported']:.1f}x)")
        print(f"  breakdown (instrumented run, CPU {cl['instrumented_cpu_s']:.3f} s):")
        tot = cl["instrumented_cpu_s"]
        parts = sorted(cl["parts"].items(), key=lambda kv: -kv[1]["cpu_s"])
        for k, v in parts:
            print(f"    {v['cpu_s']:7.3f} s {v['cpu_s'] / tot:6.1%}  {v['cpu_s'] / v['calls'] * 1e6:8.1f} us/call "
                  f"x {v['calls']:6d}  {k}")
        rest = tot - sum(v["cpu_s"] for _k, v in parts)
        print(f"    {rest:7.3f} s {rest / tot:6.1%}  (runner loop, summary, everything else)")
        if args.only_closed_loop:
            return 0

    st = startup(cpu, 3 if args.quick else 5)
    print("\nstart-up (fresh interpreter, CPU s of the child process)")
    print(f"  python -c pass                              {st['python_bare_s']:6.2f}")
    print(f"  import numpy, numba, scipy.optimize         {st['python_numpy_numba_scipy_s']:6.2f}")
    print(f"  warm cache: total                           {st['warm_total_s']:6.2f}   (goal < 5 s)")
    print(f"    import tow_sim plant/trim/config          {st['warm_import_s']:6.2f}")
    print(f"    numba cache load + trim + first step      {st['warm_cache_load_and_first_step_s']:6.2f}")
    print(f"  cold cache (compile): total                 {st['cold_total_s']:6.2f}")
    print(f"    import                                    {st['cold_import_s']:6.2f}")
    print(f"    numba compile + trim + first step         {st['cold_compile_and_first_step_s']:6.2f}")

    rows = []
    ns = tuple(int(v) for v in args.ns.split(",")) if args.ns else NS
    for n in ns:
        rows.append(plant_figures(n, repeats, args.quick, args.overrides))
    print(f"\nheadless plant, towed_trim.yaml (RK4, 2 ms, projection on){' --set ' + ' '.join(args.overrides) if args.overrides else ''}")
    print("     n  deriv_us  project_us  rk4_step_us  RTF(1 call)  call/10ms_us  RTF(100 Hz)  outputs_us  RTF(100 Hz+outputs)")
    for r in rows:
        print(f"  {r['n']:4d}  {r['deriv_us']:8.2f}  {r['project_us']:10.2f}  {r['rk4_step_us']:11.2f}  "
              f"{r['rtf_rk4_2ms']:11.1f}  {r['step_call_per_10ms_us']:12.1f}  {r['rtf_100hz_calls']:11.1f}  "
              f"{r['outputs_us']:10.1f}  {r['rtf_100hz_calls_with_outputs']:19.1f}")
    sel = [r for r in rows if 10 <= r["n"] <= 200]
    e_deriv = fit_exponent([r["n"] for r in sel], [r["deriv_us"] for r in sel])
    e_step = fit_exponent([r["n"] for r in sel], [r["rk4_step_us"] for r in sel])
    big = [r for r in rows if r["n"] >= 50]
    e_big = fit_exponent([r["n"] for r in big], [r["rk4_step_us"] for r in big])
    r10 = next(r for r in rows if r["n"] == 10)
    print(f"\n  cost exponent over n = 10..200: derivative {e_deriv:.2f}, RK4 step {e_step:.2f} (goal <= 1.1); "
          f"RK4 step over n = 50..200: {e_big:.2f}")
    print(f"  n = 10, RK4 at 2 ms: {r10['rtf_rk4_2ms']:.0f}x real time in one call, "
          f"{r10['rtf_100hz_calls']:.0f}x called at 100 Hz (goal >= 50x): "
          f"{'met' if min(r10['rtf_rk4_2ms'], r10['rtf_100hz_calls']) >= 50 else 'NOT met'}")
    print(f"  warm start-up {st['warm_total_s']:.2f} s (goal < 5 s): {'met' if st['warm_total_s'] < 5 else 'NOT met'}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"cpu": cpu, "startup": st, "rows": rows, "exponent_deriv": e_deriv,
                       "exponent_rk4_step": e_step, "exponent_rk4_step_50_200": e_big}, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
