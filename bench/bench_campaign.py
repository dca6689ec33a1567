"""Campaign engine figures (issue 14), printed; no asserts.

  python bench/bench_campaign.py [--runs 100] [--duration 20] [--memory-runs 500] [--quick]

1. per-run overhead inside a warm worker: a row's wall time minus its run's (simulation and
   recording), split into the engine's own part (config load, temporary directory, row) and the
   evaluation of the run's metrics from its bag; and the Dask round trip per task (1 worker).
2. throughput of an N-run Case 1 campaign on a LocalCluster of 2 workers against the same runs
   one after another in this process (both warm), in one run of this bench: speed-up vs the 2x
   of two cores (the issue asks >= 0.8 x 2).
3. memory (RSS) of one worker over M runs.
4. start-up of one ``tow-sil run`` of a 0.1 s Case 1 (warm caches: ``python -m tow_sim.warmup``
   first), headless and lockstep: wall and CPU, best and median of 5.
The machine may be shared: CPU times and ratios measured in one run are the comparable figures.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics as st
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "src", "tow_sim"))
CASE1 = os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml")


def campaign(tmp, name, runs, duration, seed=1, disperse=True):
    text = f"""name: {name}
base: {CASE1}
set: {{sim.duration_s: {duration}}}
runs: {runs}
seed: {seed}
"""
    if disperse:
        text += """dispersions:
  vehicle.mass_kg: {dist: normal, sd_rel: 0.02}
  vehicle.Cm_alpha: {dist: normal, sd_rel: 0.1}
  flow.wind_ned_mps[1]: {dist: truncnormal, mean: 0.0, sd: 2.0, low: -6.0, high: 6.0}
  sensors.rate_gyro.noise_std_radps: {dist: uniform, low: 0.0, high: 0.002}
"""
    text += "metrics: [phi_t_within_s, peak_tension_tug_N, final_phi_t_deg]\nkeep_bags: none\ntimeout_s: 600\n"
    p = os.path.join(tmp, f"{name}.yaml")
    with open(p, "w") as fh:
        fh.write(text)
    from tow_sim.campaign.spec import load_campaign

    return load_campaign(p)


def dask_rows(camp, out, workers, batch_max=None):
    """(rows, seconds) of the campaign's runs on a warm LocalCluster (start and warm-up not timed).
    ``batch_max``: the engine's largest batch of runs per task (1: one task per run)."""
    from tow_sim.campaign import engine as E

    os.makedirs(out, exist_ok=True)
    with E.cluster(workers) as client:
        client.run(lambda: None)                   # every worker up and warmed (plugin setup done)
        c0 = client.run(_cpu)
        j = E._Journal(out)
        pr = E.Progress(len(camp), camp.name, enabled=False)
        t0 = time.perf_counter()
        p0 = time.process_time()
        rows = E._run_dask(client, camp, out, list(range(len(camp))), E.run_one, pr, j, 10.0,
                           E.BATCH_MAX if batch_max is None else batch_max)
        dt = time.perf_counter() - t0
        dask_rows.client_cpu = time.process_time() - p0   # this process: client loop + the LocalCluster's scheduler
        c1 = client.run(_cpu)
        j.close()
    dask_rows.cpu = sum(c1[w] - c0[w] for w in c1 if w in c0)     # the workers' CPU over the runs only
    return rows, dt


def _cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def serial_rows(camp, out):
    from tow_sim.campaign import engine as E
    from tow_sim.warmup import warm

    warm()
    os.makedirs(out, exist_ok=True)
    t0 = time.perf_counter()
    c0 = time.process_time()
    rows = E.run_serial(camp, out, range(len(camp)))
    serial_rows.cpu = time.process_time() - c0
    return rows, time.perf_counter() - t0


def ms(x):
    return f"{1e3 * x:7.1f} ms"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--memory-runs", type=int, default=500)
    ap.add_argument("--quick", action="store_true", help="10 runs of 5 s, 60 memory runs")
    ap.add_argument("--only", default="1234", help="sections to run, e.g. 3 or 124 (default all)")
    ap.add_argument("--batched-only", action="store_true",
                    help="2.: only the shipped batches (not also one Dask task per run)")
    a = ap.parse_args()
    if a.quick:
        a.runs, a.duration, a.memory_runs = 10, 5.0, 60
    os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(sys.prefix, "numba_cache"))
    tmp = tempfile.mkdtemp(prefix="bench-campaign-")
    print(f"bench_campaign: Case 1, {a.runs} runs of {a.duration:g} s; memory over {a.memory_runs} runs; "
          f"cores {os.cpu_count()}, load {os.getloadavg()[0]:.1f}")

    # 1. overhead in a warm worker (serial, this process) and the Dask round trip (1 worker)
    if "1" in a.only:
        overhead(tmp)
    if "2" in a.only:
        throughput(tmp, a)
    if "3" in a.only:
        memory(tmp, a)
    if "4" in a.only:
        startup(tmp)
    return 0


def overhead(tmp):
    c = campaign(tmp, "overhead", 20, 2.0)
    rows, _ = serial_rows(c, os.path.join(tmp, "o_serial"))
    eng = [r["wall_time_s"] - r["run_wall_s"] - r["eval_s"] for r in rows[2:]]
    ev = [r["eval_s"] for r in rows[2:]]
    run = [r["run_wall_s"] for r in rows[2:]]
    print("\n1. per-run overhead in a warm worker (20 Case 1 runs of 2 s, the first two left out)")
    print(f"   run (simulation + recording) median {ms(st.median(run))}")
    print(f"   engine (config load, temp dir, row)   median {ms(st.median(eng))}  max {ms(max(eng))}")
    print(f"   metrics (load_run of the kept messages + run_metrics) median {ms(st.median(ev))}  "
          f"= {st.median(ev) / 2.0 * 1e3:.0f} ms per simulated second")
    # the same run's metrics both ways, CPU time (the rows above: wall, the memory path)
    from tow_sim.campaign.runner import evaluate
    from tow_sim.core.config import load_scenario
    from tow_sim.headless import run_headless
    sets = ["sim.duration_s=2.0"]
    cfg = load_scenario(CASE1, sets)
    d = os.path.join(tmp, "o_eval")
    mem: dict = {}
    run_headless(cfg, d, progress=False, scenario_path=CASE1, overrides=sets, recorded=mem)
    cb = cm = 1e9
    for _ in range(5):
        c0 = time.process_time()
        evaluate(d, None, cfg, sets)
        c1 = time.process_time()
        evaluate(d, None, cfg, sets, mem["run"])
        c2 = time.process_time()
        cb, cm = min(cb, c1 - c0), min(cm, c2 - c1)
    print(f"   metrics of one 2 s run, CPU: from the bag {ms(cb)}, from the run's kept messages (the rows) {ms(cm)}")
    rows_d, dt = dask_rows(c, os.path.join(tmp, "o_dask"), 1)
    per = dt / len(rows_d) - st.mean(r["wall_time_s"] for r in rows_d)
    print(f"   Dask round trip per task (1 worker, submit -> result in the client) {ms(per)}")



def throughput(tmp, a):
    c = campaign(tmp, "throughput", a.runs, a.duration)
    rs, ts = serial_rows(c, os.path.join(tmp, "t_serial"))
    one = st.median(r["wall_time_s"] for r in rs)
    ref = {r["index"]: r for r in rs}

    def same(rows):
        return len(rows) == len(ref) and all(
            r["status"] == ref[r["index"]]["status"]
            and r.get("peak_tension_tug_N") == ref[r["index"]].get("peak_tension_tug_N") for r in rows)

    print(f"\n2. throughput, {a.runs} Case 1 runs of {a.duration:g} s (one warm run: median {one:.2f} s)")
    print(f"   serial, one process: {ts:7.1f} s  ({a.runs / ts:.3f} runs/s), CPU {serial_rows.cpu:.1f} s")
    for label, bm in (("batches (shipped)", None), ("one task per run", 1))[: 1 if a.batched_only else 2]:
        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        rd, td = dask_rows(c, os.path.join(tmp, f"t_dask{bm}"), 2, bm)
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        life = cpu1.ru_utime - cpu0.ru_utime + cpu1.ru_stime - cpu0.ru_stime
        print(f"   LocalCluster 2 workers, {label}: {td:7.1f} s ({a.runs / td:.3f} runs/s); CPU: workers "
              f"{dask_rows.cpu:.1f} s while the runs ran (serial {serial_rows.cpu:.1f} s), client + scheduler "
              f"{dask_rows.client_cpu:.1f} s, worker and nanny processes over their life {life:.1f} s "
              f"(start, imports, numba warm-up)")
        print(f"      speed-up {ts / td:.2f} x (issue: >= 1.6 x); vs 2 / one warm run: "
              f"{(a.runs / td) / (2.0 / one):.2f} (issue: >= 0.8); rows identical to serial: {same(rd)}")



def memory(tmp, a):
    c = campaign(tmp, "memory", a.memory_runs, 0.5)
    rm, tm = dask_rows(c, os.path.join(tmp, "m_dask"), 1)
    rm.sort(key=lambda r: r["index"])
    rss = [r["rss_MB"] for r in rm]
    marks = sorted({0, 9, 99, len(rss) // 2, len(rss) - 1} & set(range(len(rss))))
    print(f"\n3. memory of one worker over {len(rss)} runs of 0.5 s ({tm:.0f} s)")
    print("   RSS after run " + ", ".join(f"{k + 1}: {rss[k]:.1f} MB" for k in marks))
    if len(rss) >= 20:
        import numpy as np

        k0 = len(rss) // 5
        slope = np.polyfit(np.arange(k0, len(rss)), np.array(rss[k0:]), 1)[0]
        print(f"   slope after run {k0}: {100 * slope:+.2f} MB per 100 runs")



def startup(tmp, n=5):
    """Wall and CPU (this process's children) of ``tow-sil run`` of a 0.1 s Case 1, best and median
    of n, headless and lockstep interleaved; and which modules a headless run imports."""
    print(f"\n4. start-up of `tow-sil run` (a 0.1 s Case 1 run, warm caches), best / median of {n}, "
          f"load {os.getloadavg()[0]:.1f}")
    res: dict = {}
    for k in range(n):
        for mode in ("headless", "lockstep"):
            out = os.path.join(tmp, f"startup-{mode}-{k}")
            c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "tow_sim.cli", "run", CASE1, "--mode", mode, "--out", out,
                            "--set", "sim.duration_s=0.1", "--quiet"], check=True, stdout=subprocess.DEVNULL)
            w = time.perf_counter() - t0
            c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            res.setdefault(mode, []).append((w, c1.ru_utime - c0.ru_utime + c1.ru_stime - c0.ru_stime))
    for mode, v in res.items():
        ws, cs = sorted(x[0] for x in v), sorted(x[1] for x in v)
        print(f"   {mode:9s} wall {ws[0]:5.2f} / {ws[len(ws) // 2]:5.2f} s   CPU {cs[0]:5.2f} / {cs[len(cs) // 2]:5.2f} s"
              + ("  (every process: launcher, bench, autopilot)" if mode == "lockstep" else ""))
    # what the real headless run imports (python -X importtime lists every module it loads)
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "tow_sim.cli", "run", CASE1, "--mode", "headless",
                        "--out", os.path.join(tmp, "startup-imports"), "--set", "sim.duration_s=0.1", "--quiet"],
                       capture_output=True, text=True)
    got = {ln.split("|")[-1].strip(): int(ln.split("|")[1]) for ln in r.stderr.splitlines()
           if ln.startswith("import time:") and ln.split("|")[1].strip().isdigit()}
    watch = ("numba", "scipy.linalg", "scipy.signal", "rclpy", "coverage", "yaml")
    print("   a headless run imports (cumulative import time, us): "
          + ", ".join(f"{m} {got[m]}" if m in got else f"{m} -" for m in watch)
          + "  (coverage ~5 us: blocked, not loaded)")
    print(f"   OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', '(unset: tow-sil sets 1)')}, "
          f"PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '(unset)')} "
          f"(then the warm-up's byte-compiled sources are what the processes read)")


if __name__ == "__main__":
    sys.exit(main())
