"""tow-sil test SUITE.yaml [--mode M] [--autopilot internal|external --fc-cmd CMD] [--jobs N] [--junit FILE] [--out DIR]"""
from __future__ import annotations

import json
import os
import sys
import time

NAME = "test"
HELP = ("run a test suite (cases = scenario + overrides + faults + criteria): progress, result table, "
        "JUnit XML, DIR/index.html; exit 0 all pass, 1 a case failed, 2 bad input or a case not judged")


def add_arguments(p):
    p.add_argument("suite", metavar="SUITE.yaml", help="suite file (config/suites/...)")
    p.add_argument("--mode", choices=["headless", "lockstep", "realtime"], default="lockstep",
                   help="how every case runs (default lockstep, the SIL network)")
    p.add_argument("--autopilot", choices=["internal", "external"], default="internal",
                   help="external: start --fc-cmd for every case on the case's ROS domain, in place of our autopilot")
    p.add_argument("--fc-cmd", default=None, metavar="CMD",
                   help="flight-computer command (a shell command line) for --autopilot external, "
                        "started per case with the run's ROS environment and ended after it")
    p.add_argument("--jobs", type=int, default=1, help="cases run at once (each on its own ROS domain)")
    p.add_argument("--junit", default=None, metavar="FILE", help="JUnit XML file (default DIR/junit.xml)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default runs/<suite>-<UTC time>); one run directory per case")
    from ._out import add_overwrite
    add_overwrite(p)
    # the old spelling (before every writer command took --overwrite): kept, deprecated
    p.add_argument("--force", action="store_true", dest="force_deprecated", help="deprecated spelling of --overwrite")
    p.add_argument("--no-report", action="store_true", help="do not draw each case's report (faster)")
    p.add_argument("--case", action="append", default=[], metavar="NAME",
                   help="run only these cases (repeatable)")
    p.add_argument("--timeout", type=float, default=None, metavar="S", help="wall-clock limit per case (s)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")


def run(args) -> int:
    from tow_sim.suite import load_suite, prepare_out_dir, run_suite, write_index, write_junit

    from ._out import check_fc_options
    check_fc_options(args, "test")
    if args.autopilot == "external" and args.mode == "headless":
        print("tow-sil test: --autopilot external needs --mode lockstep or realtime (a headless run has no "
              "network for a flight computer)", file=sys.stderr)
        return 2
    if args.jobs < 1:
        print(f"tow-sil test: --jobs must be >= 1 (got {args.jobs})", file=sys.stderr)
        return 2
    suite, cases = load_suite(args.suite)
    if args.case:
        unknown = [c for c in args.case if c not in {x.name for x in cases}]
        if unknown:
            print(f"tow-sil test: {args.suite}: no case {unknown[0]!r} (cases: {', '.join(c.name for c in cases)})",
                  file=sys.stderr)
            return 2
        cases = [c for c in cases if c.name in args.case]
    stamp = time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime())
    out = args.out or os.path.join("runs", f"{suite.name}-{stamp.replace(':', '')}")
    try:
        if args.force_deprecated:
            print("tow-sil test: warning: --force is deprecated, use --overwrite", file=sys.stderr)
        prepare_out_dir(out, cases, bool(args.overwrite or args.force_deprecated))
    except FileExistsError as exc:
        print(f"tow-sil test: {exc}", file=sys.stderr)
        return 2
    junit = args.junit or os.path.join(out, "junit.xml")
    if not args.quiet:
        print(f"suite {suite.name}: {len(cases)} cases, mode {args.mode}, autopilot {args.autopilot}"
              f"{' (' + args.fc_cmd + ')' if args.fc_cmd else ''}, jobs {args.jobs} -> {out}", flush=True)

    def progress(i, n, r):
        if not args.quiet:
            print(f"[{i}/{n}] {r.name}: {r.status.upper()} ({r.wall_s:.1f} s) {r.message}", flush=True)

    t0 = time.perf_counter()
    results = run_suite(suite, cases, out, mode=args.mode, jobs=args.jobs, autopilot=args.autopilot,
                        fc_cmd=args.fc_cmd, report=not args.no_report, progress=progress,
                        timeout_s=args.timeout)
    total = time.perf_counter() - t0
    os.makedirs(os.path.dirname(os.path.abspath(junit)), exist_ok=True)
    write_junit(junit, suite, results, total, stamp)
    meta = {"mode": args.mode, "autopilot": args.autopilot, "fc_cmd": args.fc_cmd, "jobs": args.jobs,
            "timestamp": stamp, "junit": os.path.abspath(junit)}
    write_index(os.path.join(out, "index.html"), suite, results, total, meta)
    with open(os.path.join(out, "suite.json"), "w", encoding="utf-8") as fh:
        json.dump({"suite": suite.name, "file": os.path.abspath(args.suite), **meta, "wall_time_s": total,
                   "cases": [{"name": r.name, "status": r.status, "message": r.message, "run_dir": r.run_dir,
                              "wall_s": r.wall_s, "exit_code": r.exit_code, "fc": r.fc,
                              "verdict": r.verdict} for r in results]}, fh, indent=2)
    w = max(len(r.name) for r in results)
    print(f"\n{'case'.ljust(w)}  result  criteria  wall [s]  why")
    for r in results:
        p_, n = r.counts()
        print(f"{r.name.ljust(w)}  {r.status.upper():6}  {f'{p_}/{n}':8}  {r.wall_s:8.1f}  {r.message}")
    counts = {s: sum(r.status == s for r in results) for s in ("pass", "fail", "error")}
    print(f"{counts['pass']} passed, {counts['fail']} failed, {counts['error']} errors in {total:.1f} s "
          f"-> {os.path.join(out, 'index.html')}, {junit}")
    if counts["error"]:
        return 2
    return 1 if counts["fail"] else 0
