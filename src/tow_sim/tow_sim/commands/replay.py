"""tow-sil replay BAG [--autopilot internal|external --fc-cmd CMD] [--tol RAD] --out DIR"""
from __future__ import annotations

import os
import sys

NAME = "replay"
HELP = ("open-loop replay regression: feed the bag's sensor topics tick by tick in lockstep to our "
        "autopilot or an external flight computer, compare its commands with the recorded ones; "
        "exit 1 beyond --tol")


def add_arguments(p):
    p.add_argument("bag", metavar="BAG", help="run.mcap or a run directory with the sensor topics and the recorded commands")
    p.add_argument("--autopilot", choices=["internal", "external"], default="internal",
                   help="internal: tow_autopilot_node with the run's scenario; external: --fc-cmd")
    p.add_argument("--fc-cmd", default=None, metavar="CMD", help="flight-computer command for --autopilot external")
    p.add_argument("--tol", type=float, default=0.0, metavar="RAD",
                   help="largest |new - recorded| deflection accepted per surface (rad; default 0: bit for bit)")
    p.add_argument("--scenario", default=None, metavar="FILE",
                   help="internal: the scenario (default: summary.json's scenario_file with its overrides)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="with --scenario: overrides")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="wait per tick for the command (default 10 s, or the scenario's network.lockstep_timeout_s if longer)")
    p.add_argument("--out", required=True, help="output directory (replay.mcap, replay.json, replay.png, logs/)")
    p.add_argument("--quiet", action="store_true")


def run(args) -> int:
    import math
    from tow_sim.analysis.run import find_bag
    from tow_sim.replay import ReplayInputError, format_table, replay

    from ._out import check_fc_options
    check_fc_options(args, "replay")
    if not (math.isfinite(args.tol) and args.tol >= 0):
        print(f"tow-sil replay: --tol must be a finite number >= 0 (got {args.tol})", file=sys.stderr)
        return 2
    if args.set and not args.scenario:
        print("tow-sil replay: --set needs --scenario", file=sys.stderr)
        return 2
    bag = find_bag(args.bag)
    if not args.quiet:
        print("open loop: the recorded sensor data drive the flight computer; the plant is not re-simulated")

    def progress(i, n):
        if not args.quiet and sys.stderr.isatty():
            print(f"\rreplay: tick {i}/{n}", end="", file=sys.stderr, flush=True)
    try:
        res = replay(bag, args.out, autopilot=args.autopilot, fc_cmd=args.fc_cmd, tol_rad=args.tol,
                     scenario=args.scenario, overrides=args.set if args.scenario else None,
                     lockstep_timeout_s=args.timeout, progress=progress)
    except ReplayInputError as exc:
        print(f"tow-sil replay: {exc}", file=sys.stderr)
        return 2
    if not args.quiet and sys.stderr.isatty():
        print("", file=sys.stderr)
    print(format_table(res))
    line = (f"replay {'OK' if res['ok'] else 'FAILED'}: {res['compared']} of {res['ticks']} ticks compared, "
            f"{res['missing_answers']} unanswered, tol {args.tol:g} rad ({res['loop_wall_s']:.1f} s) -> "
            f"{os.path.join(os.path.abspath(args.out), 'replay.json')}")
    print(line)
    if not res["ok"]:
        why = [n for n, s in res["surfaces"].items() if s["n_beyond_tol"]]
        msg = []
        if why:
            msg.append("beyond the tolerance: " + ", ".join(
                f"{n} from t = {res['surfaces'][n]['first_time_beyond_tol_s']:.3f} s "
                f"(max {res['surfaces'][n]['max_abs_diff_rad']:.3g} rad)" for n in why))
        if res["missing_answers"]:
            msg.append(f"{res['missing_answers']} ticks without an answer (first at t = {res['first_missing_s']:.3f} s)")
        print(f"tow-sil replay: {'; '.join(msg)}", file=sys.stderr)
        return 1
    return 0
