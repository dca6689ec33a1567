"""tow-sil run SCENARIO --mode headless|lockstep|realtime --out DIR [--set k=v ...] [--seed N]"""
from __future__ import annotations

import json
import sys

NAME = "run"
HELP = "run a scenario headless (cores only) or as the ROS 2 SIL node network"


def add_arguments(p):
    p.add_argument("scenario", help="scenario YAML (config/scenarios/...)")
    p.add_argument("--mode", choices=["headless", "lockstep", "realtime"], default="lockstep",
                   help="headless: cores in one process; lockstep (default) / realtime: node network over DDS")
    p.add_argument("--out", required=True, help="output directory (run.mcap, summary.json, logs)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config value (dotted key), validated like the file")
    p.add_argument("--fault", action="append", default=[], metavar="K=V,K=V,...",
                   help="add one entry to the scenario's faults list, e.g. "
                        "id=vg,target=sensors.vertical_gyro,kind=bias,axis=phi,value=0.0175,start_s=2 "
                        "(repeatable; docs/faults.md)")
    p.add_argument("--seed", type=int, default=None, help="seed of all random numbers (default: scenario seed)")
    p.add_argument("--autopilot", choices=["internal", "external"], default="internal",
                   help="network modes: run our autopilot node, or leave the slot to an external flight computer")
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: a free one)")
    p.add_argument("--network", action="store_true", help="allow DDS traffic off loopback (default: loopback only)")
    p.add_argument("--strict", action="store_true",
                   help="exit 1 when a criterion of the scenario's expect: fails (default: the verdict "
                        "is printed and stored in summary.json, the exit code says only whether the run completed)")
    p.add_argument("--quiet", action="store_true")
    from ._out import add_overwrite
    add_overwrite(p)


def run(args) -> int:
    from tow_sim.core.config import load_scenario

    from ._out import RUN_FILES, UsageError, out_dir

    if args.seed is not None and args.seed < 0:
        raise UsageError(f"--seed must be >= 0 (got {args.seed})")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise UsageError(f"--domain-id must be 0..232 (got {args.domain_id})")
    cfg = load_scenario(args.scenario, args.set, args.fault)
    # before any simulation: an output that holds a run, or cannot be written, is refused
    out_dir(args.out, bool(getattr(args, "overwrite", False)), RUN_FILES, "run")
    if args.mode == "headless":
        from tow_runtime.config import ConfigError
        from tow_sim.core.faults import SIL_ONLY_GROUPS, group_of
        for i, f in enumerate(cfg.faults):
            if group_of(f.target) in SIL_ONLY_GROUPS:
                raise ConfigError(args.scenario, f"faults[{i}].target",
                                  f"fault {f.id!r}: {f.target} faults act on the SIL node network "
                                  f"only (--mode lockstep|realtime), a headless run has no links or nodes")
        from tow_sim.headless import run_headless
        s = run_headless(cfg, args.out, seed=args.seed, progress=not args.quiet, scenario_path=args.scenario,
                         overrides=args.set)
    else:
        try:
            from tow_sim.launch import run_network
        except ImportError as exc:
            print(f"tow-sil: the SIL network is not available in this build ({exc})", file=sys.stderr)
            return 2
        s = run_network(cfg, args)
    # the --fault entries of this run (the scenario file's faults are in the file): what
    # tow-sil replay needs to rebuild the run's autopilot parameters (sensor dropout windows)
    s["fault_options"] = list(args.fault or [])
    v = store_verdict(cfg, s, args.out, args.set)
    if not args.quiet:
        print(json.dumps({k: s[k] for k in ("scenario", "mode", "ok", "sim_time_s", "wall_time_s",
                                            "real_time_factor", "bag") if k in s}))
        if v is not None and v.results:
            print(v.table())
    if v is not None and (v.results or v.run_error):
        print(v.summary_line())
    if not s.get("ok", False):
        print(f"tow-sil: run failed: {s.get('error')}", file=sys.stderr)
        return 1
    if args.strict and v is not None and v.status not in ("pass", "none"):
        print(f"tow-sil: --strict: verdict {v.status}", file=sys.stderr)
        return 1
    return 0


def store_verdict(cfg, s: dict, out_dir: str, overrides=None):
    """Evaluate the scenario's criteria on the run's bag (its standard topics, as tow-sil check
    does) and store the verdict in DIR/summary.json (key ``verdict``).  Returns the Verdict, or
    None when there is no bag to judge (the summary then says why)."""
    import os
    from tow_sim.core.config import duration_overridden
    from tow_sim.verdict import verdict_of_bag

    bag = s.get("bag")
    path = os.path.join(out_dir, "summary.json")
    v = None
    try:
        if bag and os.path.isfile(bag):
            v = verdict_of_bag(bag, cfg.expect, t_end=cfg.sim.duration_s, label=cfg.name,
                               skip_beyond=duration_overridden(overrides))
            s["verdict"] = v.to_json()
        else:
            s["verdict"] = {"status": "error", "run_error": f"no bag to judge ({bag})", "criteria": []}
    except Exception as exc:  # noqa: BLE001 - a bag that cannot be read gives no verdict, said so
        s["verdict"] = {"status": "error", "run_error": f"{type(exc).__name__}: {exc}", "criteria": []}
    if os.path.isfile(path):
        tmp = path + ".part"
        with open(tmp, "w") as fh:
            json.dump(s, fh, indent=2)
        os.replace(tmp, path)
    return v
