"""Real-time deadlines with and without memory locking (issue 10), printed; no asserts.

  python bench/bench_realtime.py [--duration 20] [--repeat 7]

Realtime Case 1 runs, the two variants interleaved (network.realtime_memlock true / false), each a
fresh network: missed deadlines, the plant's p99 / max jitter and the locked memory per run, and
the mean missed per variant.  The machine may be shared: compare the two columns of one run.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CASE1 = REPO / "config" / "scenarios" / "case1_lateral_maneuver.yaml"


def one(out: Path, duration: float, memlock: bool) -> dict:
    cmd = [sys.executable, "-m", "tow_sim.cli", "run", str(CASE1), "--mode", "realtime", "--out", str(out),
           "--quiet", "--set", f"sim.duration_s={duration}", "--set", f"network.realtime_memlock={str(memlock).lower()}"]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=str(REPO))
    if not (out / "summary.json").exists():
        raise SystemExit(f"run failed ({r.returncode}): {r.stderr[-400:]}")
    s = json.loads((out / "summary.json").read_text())
    t = s.get("timing") or {}
    # per process (with network.composition bench, plant, tug and sensors share one)
    locked = {s["nodes"][r]["process"]: (v.get("locked_kib") or 0) / 1024.0
              for r, v in (s.get("scheduling") or {}).items()}
    return {"missed": s["missed_deadlines"], "p99": t.get("jitter_ms_p99"), "max": t.get("jitter_ms_max"),
            "locked": ", ".join(f"{p} {m:.0f}" for p, m in sorted(locked.items()))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    res = {True: [], False: []}
    print(f"realtime Case 1, {a.duration:g} s per run ({int(a.duration * 100)} deadlines), load "
          f"{os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory() as d:
        for i in range(a.repeat):
            for memlock in (False, True):
                r = one(Path(d) / f"{i}_{memlock}", a.duration, memlock)
                res[memlock].append(r)
                print(f"  run {i} memlock {'on ' if memlock else 'off'}: missed {r['missed']:4d}, jitter p99 "
                      f"{r['p99']:.3f} ms, max {r['max']:.2f} ms, locked MiB: {r['locked']}", flush=True)
    for memlock in (False, True):
        m = [r["missed"] for r in res[memlock]]
        print(f"memlock {'on ' if memlock else 'off'}: missed per run {m}, mean {sum(m) / len(m):.1f}")
    print(f"load after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
