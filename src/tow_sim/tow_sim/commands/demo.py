"""tow-sil demo --out DIR: the main job.  Case 1 (lateral maneuver out of the vertical plane)
in the lockstep SIL node network, recorded to DIR/case1/run.mcap, then the report in DIR/report.
Falls back to what this build has (headless runner, the trim scenario) and says so."""
from __future__ import annotations

import argparse
import importlib.util
import os
import sys

NAME = "demo"
HELP = "run the demo: Case 1 in the SIL network, bag and report"

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))))


def add_arguments(p):
    p.add_argument("--out", default="runs/demo", help="output directory")
    p.add_argument("--mode", choices=["lockstep", "headless"], default="lockstep")
    from ._out import add_overwrite
    add_overwrite(p)


def run(args) -> int:
    from tow_sim.commands import run as run_cmd

    scen = os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml")
    if not os.path.exists(scen):
        scen = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")
        print(f"demo: Case 1 scenario not in this build; running {os.path.basename(scen)}", file=sys.stderr)
    mode = args.mode
    if mode == "lockstep" and importlib.util.find_spec("tow_sim.launch") is None:
        print("demo: SIL network not in this build; running headless", file=sys.stderr)
        mode = "headless"
    run_dir = os.path.join(args.out, os.path.splitext(os.path.basename(scen))[0])
    # the run's options from `tow-sil run`'s own parser (its defaults written once, there)
    rp = argparse.ArgumentParser()
    run_cmd.add_arguments(rp)
    ns = rp.parse_args([scen, "--mode", mode, "--out", run_dir])
    ns.overwrite = bool(getattr(args, "overwrite", False))
    rc = run_cmd.run(ns)
    if rc != 0:
        return rc
    if importlib.util.find_spec("tow_sim.commands.report") is not None:
        from tow_sim.commands import report
        p = argparse.ArgumentParser()
        report.add_arguments(p)
        rargs = p.parse_args([os.path.join(run_dir, "run.mcap"), "--out", os.path.join(args.out, "report")]
                             + (["--overwrite"] if getattr(args, "overwrite", False) else []))
        rc = report.run(rargs)
        if rc == 0:
            print(f"demo: report at {os.path.join(args.out, 'report', 'index.html')}")
    print(f"demo: bag at {os.path.join(run_dir, 'run.mcap')}")
    return rc
