"""Benchmark of the ROS 2 SIL node network (prints figures; asserts nothing).

  1. lockstep real-time factor of the closed-loop Case 1 scenario (nodes plant, tug, sensors,
     autopilot, recorder), with the plant's busy/wait split, in both network.composition values
     side by side in one run: processes (5 node processes) and bench (tug, plant, sensors and
     recorder in one process, the autopilot in its own), and the CPU per tick of each process;
  2. network start-up: launcher start -> every node matched (and the whole run's overhead);
  3. real-time mode (Case 1, 5 nodes) at 100 Hz over 60 s: step jitter p50/p99/max (plant publication time minus
     the ideal wall time of the tick), missed command deadlines, plant overruns.
  4. with --breakdown: one more lockstep run per composition with TOW_SIL_NODE_PROFILE=1, and
     per node its own CPU per tick (summary.json node_cpu_s: in the composed process its
     callbacks, the plant the rest) split into publish (per message), subscription callbacks
     (decode + compute, per message), executor wait/take/dispatch (per wake-up), and its
     process's other (DDS) threads;
  5. with --trace: a traced lockstep run per composition (TOW_SIL_TRACE=1): the median / p90
     of each step of the tick's chain (plant -> sensors -> autopilot -> plant);
  6. with --cprofile: a lockstep run with every node process under cProfile from 'go'.
Goals (issue 4): lockstep >= 10x real time; real-time p99 < 2 ms with no missed deadline.

    python bench/bench_network.py [--lockstep-s 10] [--realtime-s 60 | 0] [--executor waitset]
                                  [--repeat N] [--breakdown] [--trace] [--cprofile] [--json FILE]
The machine's load average is printed with the figures: other processes on the same cores
change every number here.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CASE1 = REPO / "config" / "scenarios" / "case1_lateral_maneuver.yaml"


def run(scenario, mode, out, duration, executor, extra=(), env=None):
    cmd = [sys.executable, "-m", "tow_sim.cli", "run", str(scenario), "--mode", mode, "--out",
           str(out), "--quiet", "--set", f"sim.duration_s={duration}",
           "--set", f"network.executor={executor}", *extra]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=str(REPO),
                       env=None if env is None else {**os.environ, **env})
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        print(r.stderr, file=sys.stderr)
        raise SystemExit(f"run failed: {' '.join(cmd)}")
    with open(Path(out) / "summary.json") as fh:
        s = json.load(fh)
    s["_process_wall_s"] = wall
    return s


def breakdown(node: dict, n: int, process_cb_s: float, drives: bool = True) -> dict:
    """ms (or us) per tick of one node's TOW_SIL_NODE_PROFILE accounting (main-thread CPU).
    ``node_ms``: the node's own share of its process's main thread (summary.json node_cpu_s;
    composed: its callbacks, the plant the rest); ``dds_threads_ms``: its process's other
    threads (shared by the nodes of a composed process).  ``process_cb_s``: the callbacks of
    every node of its process (the executor of the node that spins serves them all);
    ``drives``: the node runs its process's loop (alone, or the plant of a composed process;
    the other nodes of a composed process only spin after the plant's end)."""
    p = node["profile"]
    pub_out = p["pub_s"] - p["pub_in_cb_s"]
    node_s = node["node_cpu_s"]
    executor = p["spin_s"] - process_cb_s if p["spin_n"] and drives else 0.0
    return {"cpu_ms": 1e3 * node["cpu_run_s"] / n, "node_ms": 1e3 * node_s / n,
            "publish_ms": 1e3 * p["pub_s"] / n,
            "pub_per_tick": p["pub_n"] / n, "us_per_publish": 1e6 * p["pub_s"] / max(p["pub_n"], 1),
            "callbacks_ms": 1e3 * (p["cb_s"] - p["pub_in_cb_s"]) / n, "msgs_per_tick": p["cb_n"] / n,
            "us_per_callback": 1e6 * (p["cb_s"] - p["pub_in_cb_s"]) / max(p["cb_n"], 1),
            "executor_ms": 1e3 * executor / n,
            "wakeups_per_tick": p["spin_active_n"] / n,
            "other_ms": 1e3 * (node_s - pub_out - p["cb_s"] - executor) / n,
            "dds_threads_ms": 1e3 * node["threads_cpu_s"] / n}


def lockstep_figures(s: dict) -> dict:
    t = s.get("timing") or {}
    ticks = round(s["sim_time_s"] * s["control_rate_hz"])
    # CPU per tick of each process (the nodes of a composed process report the same process)
    by_proc = {}
    for n, v in s["nodes"].items():
        by_proc.setdefault(v.get("process", n), v)
    return {
        "scenario": s["scenario"], "nodes": sorted(s["nodes"]), "sim_time_s": s["sim_time_s"],
        "composition": s.get("composition", "processes"),
        "real_time_factor": s["real_time_factor"], "loop_wall_s": s["loop_wall_time_s"],
        "ms_per_tick": 1e3 * s["loop_wall_time_s"] / ticks,
        "plant_busy_ms_per_tick": 1e3 * t.get("plant_busy_s", float("nan")) / ticks,
        "plant_wait_ms_per_tick": 1e3 * t.get("lockstep_wait_s", float("nan")) / ticks,
        "startup_s": s["startup_time_s"], "process_wall_s": s["_process_wall_s"],
        "messages": sum((s["messages"] or {}).values()), "ok": s["ok"],
        "cpu_ms_per_tick": {p: 1e3 * (v.get("cpu_run_s") or 0.0) / ticks for p, v in by_proc.items()},
        # each node's own main-thread share, and each process's other (DDS) threads
        "node_cpu_ms_per_tick": {r: 1e3 * (v.get("node_cpu_s") or 0.0) / ticks
                                 for r, v in s["nodes"].items()},
        "threads_cpu_ms_per_tick": {p: 1e3 * (v.get("threads_cpu_s") or 0.0) / ticks
                                    for p, v in by_proc.items()},
        "cpu_startup_s": {p: (v.get("cpu_s") or 0.0) - (v.get("cpu_run_s") or 0.0)
                          for p, v in by_proc.items()}}


def _cprofile_top(prof_dir: Path, n: int = 12) -> dict:
    """Per process, the functions with the most own (wall) time of its cProfile since 'go'."""
    import pstats
    out = {}
    for f in sorted(prof_dir.glob("*.prof")):
        st = pstats.Stats(str(f))
        rows = sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:n]
        total = sum(v[2] for v in st.stats.values())
        out[f.stem.rsplit("-", 1)[0]] = {"total_s": total, "top": [
            {"function": f"{Path(k[0]).name}:{k[1]}({k[2]})", "calls": v[1], "own_s": v[2],
             "cum_s": v[3]} for k, v in rows]}
    return out


#: the tick's chain (TOW_SIL_TRACE=1 events, tow_runtime.timing.TickTrace): (segment, from
#: (node, event), to (node, event)); "next" = the plant's truth_out of tick k+1
CHAIN = (("plant publishes -> sensors have the 4 truth messages", ("tow_plant", "truth_out"), ("tow_sensors", "in")),
         ("sensors: truth, models, 4 encodes + publishes", ("tow_sensors", "in"), ("tow_sensors", "out")),
         ("hop to the autopilot + its 4 takes/decodes", ("tow_sensors", "out"), ("tow_autopilot", "in")),
         ("autopilot: core + command publish", ("tow_autopilot", "in"), ("tow_autopilot", "out")),
         ("hop back: plant takes the command", ("tow_autopilot", "out"), ("tow_plant", "cmd_in")),
         ("plant: command -> advance (rest of its drain, checks)", ("tow_plant", "cmd_in"), ("tow_plant", "advance")),
         ("plant: advance + observe + encode + 7 publishes", ("tow_plant", "advance"), ("tow_plant", "next")))


def trace_table(run_dir: Path) -> dict:
    """Median / p90 (us) of each CHAIN segment over the ticks of a traced run, and of the tick
    period; the tug's work and whether it ended after the command came (on the critical path)."""
    import statistics
    T = {}
    for f in (run_dir / "trace").glob("*.json"):
        with open(f) as fh:
            T[f.stem] = {ev: dict(reversed(v)) for ev, v in json.load(fh).items()}  # first per tick
    T.setdefault("tow_plant", {})["next"] = {k - 1: ns for k, ns in T["tow_plant"]["truth_out"].items()}
    ks = [k for k in T["tow_plant"]["next"] if k >= 5 and all(
        k in T.get(a[0], {}).get(a[1], {}) and k in T.get(b[0], {}).get(b[1], {}) for _n, a, b in CHAIN)]

    def stats(v):
        v = sorted(v)
        return {"median_us": statistics.median(v), "p90_us": v[int(0.9 * (len(v) - 1))],
                "mean_us": statistics.fmean(v)}
    out = {"ticks": len(ks), "segments": {}}
    for name, a, b in CHAIN:
        out["segments"][name] = stats([(T[b[0]][b[1]][k] - T[a[0]][a[1]][k]) / 1e3 for k in ks])
    out["tick"] = stats([(T["tow_plant"]["next"][k] - T["tow_plant"]["truth_out"][k]) / 1e3 for k in ks])
    tug = T.get("tow_tug", {})
    if "in" in tug and "out" in tug:
        kt = [k for k in ks if k in tug["in"] and k in tug["out"]]
        out["tug_work"] = stats([(tug["out"][k] - tug["in"][k]) / 1e3 for k in kt])
        out["tug_after_command_share"] = sum(tug["out"][k] > T["tow_plant"]["cmd_in"][k] for k in kt) / max(len(kt), 1)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lockstep-s", type=float, default=10.0, help="simulated s of the lockstep run")
    ap.add_argument("--realtime-s", type=float, default=60.0,
                    help="simulated s of the realtime run (0: none)")
    ap.add_argument("--executor", default="waitset", choices=["waitset", "events", "single_threaded"])
    ap.add_argument("--compositions", default="processes,bench",
                    help="network.composition values of the lockstep runs, side by side")
    ap.add_argument("--repeat", type=int, default=1,
                    help="lockstep runs per composition, interleaved (a, b, a, b, ...); the best "
                         "real-time factor of each is reported, and every run's")
    ap.add_argument("--breakdown", action="store_true",
                    help="also a profiled lockstep run per composition: where each node's CPU per "
                         "tick goes (TOW_SIL_NODE_PROFILE=1)")
    ap.add_argument("--cprofile", action="store_true",
                    help="also a lockstep run (the first composition) with every node process under "
                         "cProfile from 'go' (TOW_SIL_CPROFILE); prints each process's top functions")
    ap.add_argument("--trace", action="store_true",
                    help="also a traced lockstep run per composition (TOW_SIL_TRACE=1): the median "
                         "time of each step of the tick's chain")
    ap.add_argument("--json", default=None, help="also write the figures to this JSON file")
    args = ap.parse_args()
    res = {"load_average_before": os.getloadavg(), "cpus": os.cpu_count(), "executor": args.executor}
    with tempfile.TemporaryDirectory(prefix="bench_network_") as tmp:
        # 1 + 2: lockstep closed loop, each composition (interleaved repeats)
        comps = [c for c in args.compositions.split(",") if c]
        runs: dict = {c: [] for c in comps}
        for i in range(max(1, args.repeat)):
            for c in comps:
                s = run(CASE1, "lockstep", Path(tmp) / f"lockstep_{c}_{i}", args.lockstep_s,
                        args.executor, extra=("--set", f"network.composition={c}"))
                runs[c].append(lockstep_figures(s))
        res["lockstep_by_composition"] = {
            c: {**max(rs, key=lambda L: L["real_time_factor"]),
                "all_real_time_factors": [L["real_time_factor"] for L in rs]}
            for c, rs in runs.items()}
        res["lockstep"] = res["lockstep_by_composition"][comps[0]]
        # headless reference of the same scenario (cores only, same bag content)
        h = run(CASE1, "headless", Path(tmp) / "headless", args.lockstep_s, args.executor)
        res["headless_real_time_factor"] = h["real_time_factor"]
        # 3: realtime
        if args.realtime_s > 0:
            r = run(CASE1, "realtime", Path(tmp) / "realtime", args.realtime_s, args.executor)
            rt = r.get("timing") or {}
            res["realtime"] = {
                "scenario": r["scenario"], "sim_time_s": r["sim_time_s"],
                "loop_wall_s": r["loop_wall_time_s"],
                "jitter_ms_p50": rt.get("jitter_ms_p50"), "jitter_ms_p99": rt.get("jitter_ms_p99"),
                "jitter_ms_max": rt.get("jitter_ms_max"), "plant_overruns": rt.get("overruns"),
                "missed_deadlines": r["missed_deadlines"], "late_commands": r["late_commands"],
                "recorder_complete": r["recorder_complete"], "ok": r["ok"],
                "scheduling": r.get("scheduling"), "notes": r.get("notes")}
        if args.breakdown:
            res["breakdown"] = {}
            for c in comps:
                b = run(CASE1, "lockstep", Path(tmp) / f"profiled_{c}", args.lockstep_s,
                        args.executor, extra=("--set", f"network.composition={c}"),
                        env={"TOW_SIL_NODE_PROFILE": "1"})
                n = round(b["sim_time_s"] * b["control_rate_hz"])
                cb = {}
                for v in b["nodes"].values():
                    if v.get("profile"):
                        cb[v["process"]] = cb.get(v["process"], 0.0) + v["profile"]["cb_s"]
                res["breakdown"][c] = {"real_time_factor": b["real_time_factor"], "ticks": n,
                                       "nodes": {r: {**breakdown(v, n, cb[v["process"]], drives=(
                                                         v["process"] == r or r == "plant")),
                                                     "process": v["process"]}
                                                 for r, v in b["nodes"].items() if v.get("profile")}}
        if args.trace:
            res["trace"] = {}
            for c in comps:
                d = Path(tmp) / f"traced_{c}"
                b = run(CASE1, "lockstep", d, args.lockstep_s, args.executor,
                        extra=("--set", f"network.composition={c}"), env={"TOW_SIL_TRACE": "1"})
                res["trace"][c] = {"real_time_factor": b["real_time_factor"], **trace_table(d)}
        if args.cprofile:
            pdir = Path(tmp) / "cprofile"
            b = run(CASE1, "lockstep", Path(tmp) / "cprofiled", args.lockstep_s, args.executor,
                    extra=("--set", f"network.composition={comps[0]}"),
                    env={"TOW_SIL_CPROFILE": str(pdir)})
            res["cprofile"] = {"composition": comps[0], "real_time_factor": b["real_time_factor"],
                               "ticks": round(b["sim_time_s"] * b["control_rate_hz"]),
                               "processes": _cprofile_top(pdir)}
    res["load_average_after"] = os.getloadavg()
    print(f"machine: {res['cpus']} CPUs, load average {res['load_average_before'][0]:.1f} before, "
          f"{res['load_average_after'][0]:.1f} after; executor {args.executor}")
    for c, L in res["lockstep_by_composition"].items():
        print(f"lockstep  {L['scenario']} ({len(L['nodes'])} nodes, {L['sim_time_s']:g} s), composition "
              f"{c:9s}: real-time factor {L['real_time_factor']:.2f}x  ({L['ms_per_tick']:.2f} ms/tick; "
              f"plant busy {L['plant_busy_ms_per_tick']:.2f}, waiting {L['plant_wait_ms_per_tick']:.2f})"
              f"   goal >= 10x")
        if len(L["all_real_time_factors"]) > 1:
            print("          every run: " + ", ".join(f"{x:.2f}x" for x in L["all_real_time_factors"])
                  + " (the best is shown)")
        cpu = L["cpu_ms_per_tick"]
        print("          CPU per tick after start-up, per process: " + ", ".join(
            f"{n} {v:.2f} ms" for n, v in sorted(cpu.items())) + f"; sum {sum(cpu.values()):.2f} ms "
            f"on {res['cpus']} CPUs")
        print("          ... per node (its own main-thread share): " + ", ".join(
            f"{n} {v:.2f}" for n, v in sorted(L["node_cpu_ms_per_tick"].items())) +
            " ms; other (DDS) threads per process: " + ", ".join(
            f"{n} {v:.2f}" for n, v in sorted(L["threads_cpu_ms_per_tick"].items())) + " ms")
        print("          CPU of each process's start-up: " + ", ".join(
            f"{n} {v:.2f} s" for n, v in sorted(L["cpu_startup_s"].items())))
    if len(res["lockstep_by_composition"]) == 2:
        a, b = res["lockstep_by_composition"].values()
        print(f"          ratio {comps[1]} / {comps[0]}: {b['real_time_factor'] / a['real_time_factor']:.2f}x "
              f"real-time factor, CPU per tick {sum(b['cpu_ms_per_tick'].values()):.2f} vs "
              f"{sum(a['cpu_ms_per_tick'].values()):.2f} ms")
    L = res["lockstep"]
    print(f"          headless run of the same scenario: {res['headless_real_time_factor']:.1f}x")
    print(f"start-up  all nodes matched {L['startup_s']:.2f} s after launch; whole lockstep run "
          f"{L['process_wall_s']:.1f} s of wall time for {L['sim_time_s']:g} s simulated")
    R = res.get("realtime")
    if R is not None:
        print(f"realtime  {R['scenario']} at 100 Hz over {R['sim_time_s']:g} s: jitter p50 "
              f"{R['jitter_ms_p50']:.3f} ms, p99 {R['jitter_ms_p99']:.3f} ms, max {R['jitter_ms_max']:.3f} ms; "
              f"missed deadlines {R['missed_deadlines']}, late commands {R['late_commands']}, plant "
              f"overruns {R['plant_overruns']}   goal p99 < 2 ms, none missed")
        sched = R.get("scheduling") or {}
        if sched:
            print("          scheduling: " + ", ".join(f"{r} {v.get('policy')} {v.get('priority')}"
                                                      for r, v in sorted(sched.items())))
        for note in R.get("notes") or []:
            print(f"          {note}")
    for c, B in (res.get("breakdown") or {}).items():
        print(f"breakdown {c} (profiled lockstep run, {B['real_time_factor']:.2f}x; the accounting "
              f"itself adds ~5-10%): per node, its own main-thread CPU per tick =")
        for r, d in sorted(B["nodes"].items()):
            print(f"  {r:9s} {d['node_ms']:.2f} ms (process {d['process']} {d['cpu_ms']:.2f}): publish "
                  f"{d['publish_ms']:.2f} ({d['pub_per_tick']:.1f} x {d['us_per_publish']:.0f} us), callbacks "
                  f"{d['callbacks_ms']:.2f} ({d['msgs_per_tick']:.1f} msgs x {d['us_per_callback']:.0f} us: "
                  f"decode + compute), wait/take/dispatch {d['executor_ms']:.2f} "
                  f"({d['wakeups_per_tick']:.1f} wake-ups), other main-thread {d['other_ms']:.2f}, "
                  f"process's DDS threads {d['dds_threads_ms']:.2f}")
    for c, tr in (res.get("trace") or {}).items():
        print(f"trace {c} (traced lockstep run, {tr['real_time_factor']:.2f}x, {tr['ticks']} ticks): "
              f"the tick's chain, median / p90 us")
        for name, v in tr["segments"].items():
            print(f"  {name:55s} {v['median_us']:7.0f} {v['p90_us']:7.0f}")
        v = tr["tick"]
        print(f"  {'tick (sum; mean ' + format(v['mean_us'], '.0f') + ')':55s} {v['median_us']:7.0f} {v['p90_us']:7.0f}")
        if "tug_work" in tr:
            print(f"  tug's work {tr['tug_work']['median_us']:.0f} us, off the chain; ended after the "
                  f"command in {100 * tr['tug_after_command_share']:.0f} % of the ticks")
    C = res.get("cprofile")
    if C is not None:
        print(f"cProfile ({C['composition']}, {C['real_time_factor']:.2f}x under the profiler; own "
              f"wall time per tick, us):")
        for proc, d in C["processes"].items():
            print(f"  {proc}: " + "; ".join(
                f"{t['function']} {1e6 * t['own_s'] / C['ticks']:.0f} ({t['calls'] / C['ticks']:.1f}/tick)"
                for t in d["top"]))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
