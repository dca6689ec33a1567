#!/usr/bin/env python3
"""Deployment figures of docs/autopilot.md ("Slack-cable deployment", known limitations).  Prints,
asserts nothing.

    python bench/bench_deployment.py [--part variants|segments|flutter|all]

variants  deployment_slack.yaml with the SKA engaged at 9.7, 9.8, ..., 10.4 s, with and without
          the flutter limits: Theta_T range and max |Phi_T| over t >= 35 s, peak tug force after
          10 s, settled = inside 45 +- 2 deg and |Phi_T| < 1 deg (what
          tests/test_paper_cases.py::test_slack_deployment_flutter_limits_over_engagement_times
          asserts); also at 1.25 m deployment segments
segments  deployment.yaml (bilateral) run 45 s with 5 / 2.5 / 1.25 m deployment segments:
          Theta_T range and max |Phi_T| over t >= 35 s (the SKA tuning is tied to 5 m segments);
          with --n40-trim-table T.json (made by `tow-sil trim-table config/scenarios/towed_trim.yaml
          --set cable.n_segments=40 --phi-t -15 0 15 --theta-t 40 45 50 --out T.json`) also the
          1.25 m run with that table
flutter   deployment_slack.yaml with the SCAS alone: the largest and the mean speed of the inner
          cable masses relative to P per time window, for 2 ms / 0.5 ms steps, 5 m / 2.5 m segments,
          and the bilateral cable
About 40 s of CPU in all.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from tow_sim.closedloop import ClosedLoop               # noqa: E402
from tow_sim.core.config import load_scenario           # noqa: E402

SCEN = os.path.join(ROOT, "config", "scenarios")
OFF = ["autopilot.stationkeeping.tension_error_limit_below_N=0",
       "autopilot.stationkeeping.tension_error_limit_above_N=0",
       "autopilot.stationkeeping.derivative_limit_rad=0"]
SCAS_ONLY = ["autopilot.mission=[{t_s: 0.0, mode: scas, nz_cmd_mps2: -9.80665}]"]


def mission(t_sk: float) -> str:
    return (f"autopilot.mission=[{{t_s: 0.0, mode: scas, nz_cmd_mps2: -9.80665}}, "
            f"{{t_s: {t_sk}, mode: stationkeep, phi_t_deg: 0.0, theta_t_deg: 45.0}}]")


def run(name: str, sets: list, every=None):
    """Closed loop to the end; returns (Theta_T min, max and max |Phi_T| over t >= 35 s in deg,
    peak tug force after 10 s in N, per-tick samples of ``every(loop, out)``)."""
    loop = ClosedLoop(load_scenario(os.path.join(SCEN, name), sets), None)
    th, ph, peak, rows = [], [], 0.0, []
    while True:
        out = loop.observe()
        if loop.t >= 35.0:
            th.append(math.degrees(out.cable_theta_t))
            ph.append(abs(math.degrees(out.cable_phi_t)))
        if loop.t >= 10.0:
            peak = max(peak, float(np.linalg.norm(out.force_on_tug_ned)))
        if every is not None and loop.k % 50 == 0:
            rows.append(every(loop, out))
        if loop.done():
            break
        cmd, _st = loop.control(loop.sense(out))
        loop.advance(cmd)
    return (min(th) if th else math.nan, max(th) if th else math.nan, max(ph) if ph else math.nan,
            peak, rows)


def variants(extra=()):
    for label, off in (("limits on", []), ("limits off", OFF)):
        n = 0
        for ts in (9.7, 9.8, 9.9, 10.0, 10.1, 10.2, 10.3, 10.4):
            lo, hi, ph, pk, _ = run("deployment_slack.yaml", [mission(ts), *off, *extra])
            ok = abs(lo - 45) < 2 and abs(hi - 45) < 2 and ph < 1
            n += ok
            print(f"  {label:10s} t_SK {ts:4.1f} s: Theta_T {lo:6.2f}..{hi:6.2f} deg, max|Phi_T| "
                  f"{ph:6.2f} deg, peak {pk:7.0f} N, settled {ok}", flush=True)
        print(f"  {label}: {n} of 8 settled")


def segments(n40_table=None):
    runs = [(f"{seg:4.2f} m segments", [f"cable.deploy_segment_length_m={seg}"]) for seg in (5.0, 2.5, 1.25)]
    if n40_table:
        runs.append(("1.25 m + n = 40 trim table", ["cable.deploy_segment_length_m=1.25",
                                                      f"autopilot.trim_table={os.path.abspath(n40_table)}"]))
    for label, sets in runs:
        lo, hi, ph, pk, _ = run("deployment.yaml", ["sim.duration_s=45", *sets])
        print(f"  {label}: Theta_T {lo:6.2f}..{hi:6.2f} deg, max|Phi_T| {ph:6.2f} deg, "
              f"peak after 10 s {pk:6.0f} N", flush=True)


def flutter():
    def inner_speed(loop, out):
        vr = out.node_vel_ned[1:] - out.tug.p_vel_ned
        return loop.t, float(np.max(np.linalg.norm(vr, axis=1))) if len(vr) else 0.0
    for label, sets in (("unilateral, 2 ms", []), ("unilateral, 0.5 ms", ["sim.plant_dt_s=0.0005"]),
                        ("unilateral, 2.5 m segments", ["cable.deploy_segment_length_m=2.5"]),
                        ("bilateral", ["cable.tension_model=bilateral"])):
        *_x, rows = run("deployment_slack.yaml", ["sim.duration_s=40", *SCAS_ONLY, *sets], inner_speed)
        r = np.array(rows)
        cells = []
        for lo, hi in ((10, 15), (15, 20), (20, 30), (30, 40)):
            m = (r[:, 0] >= lo) & (r[:, 0] < hi)
            cells.append(f"{lo}-{hi} s max {r[m, 1].max():5.2f} mean {r[m, 1].mean():5.2f}")
        print(f"  {label:27s} inner masses vs P (m/s): " + "; ".join(cells), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--part", choices=("variants", "segments", "flutter", "all"), default="all")
    ap.add_argument("--n40-trim-table", help="a trim table made at n = 40 (see the module doc)")
    a = ap.parse_args()
    if a.part in ("variants", "all"):
        print("deployment_slack.yaml, SKA engagement time, 5 m segments:")
        variants()
        print("deployment_slack.yaml, SKA engagement time, 1.25 m segments:")
        variants(["cable.deploy_segment_length_m=1.25"])
    if a.part in ("segments", "all"):
        print("deployment.yaml (bilateral), 45 s, deployment segment length:")
        segments(a.n40_trim_table)
    if a.part in ("flutter", "all"):
        print("deployment_slack.yaml, SCAS alone, cable flutter:")
        flutter()


if __name__ == "__main__":
    main()
