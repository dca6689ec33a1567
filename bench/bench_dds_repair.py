"""Reliable repair of samples the shared-memory transport dropped: the shipped profile's 50 ms
writer heartbeat against Fast DDS's default 3 s (docs/network.md "Recorder", (3)).

Each run is the trim scenario in lockstep, composition processes, 30 s simulated, the recorder's
SHM port cut to --queue messages (test hook TOW_SIL_FAULT_SHM_PORT_QUEUE), the recorder
SIGSTOPped for 2 s once the plant has made progress (the stall of
tests/test_network_faults.py).  Variants interleaved; two runs at a time (--parallel) so the
machine is busy as in CI.  Prints per run: exit code, what the recorder missed, its waits.

    python bench/bench_dds_repair.py [--runs 4] [--queue 64] [--parallel 2]   # ~2-4 min
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests"))

from test_network_support import TRIM, node_pids, start_tow_sil, summary, wait_for_file_text  # noqa: E402

VARIANTS = {"shipped (50 ms heartbeat)": {}, "Fast DDS default (3 s heartbeat)": {"TOW_SIL_FAULT_DEFAULT_HEARTBEAT": "1"}}


def one(out: Path, queue: int, extra_env: dict) -> dict:
    env = dict(os.environ, TOW_SIL_FAULT_SHM_PORT_QUEUE=str(queue), **extra_env)
    proc = start_tow_sil("run", TRIM, "--mode", "lockstep", "--out", out, "--quiet",
                         "--set", "sim.duration_s=30", "--set", "network.composition=processes", env=env)
    info = node_pids(out, timeout=120)
    wait_for_file_text(out / "logs" / "plant.log", '"event": "progress"', 120, proc)
    rec = info["nodes"]["recorder"]
    os.kill(rec, signal.SIGSTOP)
    time.sleep(2.0)                  # the stall (the stimulus, not a synchronisation)
    os.kill(rec, signal.SIGCONT)
    _o, err = proc.communicate(timeout=300)
    s = summary(out)
    return {"rc": proc.returncode, "missing": s.get("error") if not s.get("recorder_complete") else None,
            "waits": s["timing"].get("recorder_waits"), "wait_s": s["timing"].get("recorder_wait_s")}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=4, help="runs per variant")
    ap.add_argument("--queue", type=int, default=64, help="the recorder's SHM port queue (messages)")
    ap.add_argument("--parallel", type=int, default=2)
    a = ap.parse_args()
    print(f"DDS repair after a 2 s recorder stall, SHM port queue {a.queue}, {a.runs} runs per variant, "
          f"{a.parallel} at a time, load {os.getloadavg()[0]:.1f}", flush=True)
    jobs = [(name, k) for k in range(a.runs) for name in VARIANTS]
    res: dict = {name: [] for name in VARIANTS}
    with tempfile.TemporaryDirectory() as tmp:
        lock = threading.Lock()

        def worker():
            while True:
                with lock:
                    if not jobs:
                        return
                    name, k = jobs.pop(0)
                r = one(Path(tmp) / f"{'old' if VARIANTS[name] else 'new'}-{k}", a.queue, VARIANTS[name])
                with lock:
                    res[name].append(r)
                    print(f"  {name:34s} run {k}: rc {r['rc']}, recorder waits {r['waits']} "
                          f"({r['wait_s']:.1f} s), {r['missing'] or 'complete'}", flush=True)
        ths = [threading.Thread(target=worker) for _ in range(max(1, a.parallel))]
        for t in ths:
            t.start()
        for t in ths:
            t.join()
    for name, rs in res.items():
        bad = sum(1 for r in rs if r["missing"] or r["rc"] != 0)
        print(f"{name:34s}: {bad} of {len(rs)} runs lost messages or failed; longest recorder wait "
              f"{max(r['wait_s'] for r in rs):.1f} s")
    print(f"load after: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
