"""tow-sil campaign FILE --out DIR [--workers N] [--scheduler ADDRESS] [--resume] [--limit K]"""
from __future__ import annotations

import os
import sys

NAME = "campaign"
HELP = ("Monte Carlo dispersions and parameter sweeps of headless runs on Dask: results.parquet/.csv, "
        "campaign.html, a reproduction command per run (docs/campaigns.md)")


def add_arguments(p):
    p.add_argument("file", help="campaign YAML (config/campaigns/...)")
    p.add_argument("--out", required=True, help="output directory (results.parquet, results.csv, campaign.html, runs/)")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes of the local Dask cluster (default: the cores); 0: in this process, no Dask")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask cluster (tcp://HOST:PORT) instead of a local one")
    p.add_argument("--resume", action="store_true", help="run only the rows missing from DIR")
    p.add_argument("--limit", type=int, default=None, metavar="K", help="run at most K of the missing rows")
    p.add_argument("--no-report", action="store_true", help="do not write campaign.html")
    p.add_argument("--quiet", action="store_true", help="no progress output")


def run(args) -> int:
    from tow_sim.campaign.engine import CampaignError, run_campaign
    from tow_sim.campaign.spec import load_campaign

    if args.workers is not None and args.workers < 0:
        print("tow-sil campaign: --workers must be >= 0", file=sys.stderr)
        return 2
    if args.limit is not None and args.limit < 1:
        print("tow-sil campaign: --limit must be >= 1", file=sys.stderr)
        return 2
    if args.scheduler and args.workers is not None:
        print("tow-sil campaign: --workers sets up a local cluster; it does not go with --scheduler", file=sys.stderr)
        return 2
    camp = load_campaign(args.file)
    try:
        s = run_campaign(camp, args.out, workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                         limit=args.limit, progress=not args.quiet)
    except CampaignError as exc:
        print(f"tow-sil campaign: {exc}", file=sys.stderr)
        return 2
    c = s["counts"]
    bad = s["rows"] - c.get("pass", 0)
    if not args.no_report and s["rows"]:
        from tow_sim.campaign.report import write_report

        write_report(args.out)
    print(f"{camp.name}: {s['rows']}/{s['runs']} rows ({s['ran_now']} run now, {s['wall_s']:.1f} s): "
          + ", ".join(f"{k} {v}" for k, v in c.items() if v)
          + f" -> {os.path.join(args.out, 'results.parquet')}")
    if s["interrupted"]:
        why = "" if s["interrupted"] == "interrupted" else f" ({s['interrupted']})"
        print(f"tow-sil campaign: interrupted{why} with {s['missing']} rows missing; --resume completes them",
              file=sys.stderr)
        return 130 if s["interrupted"] == "interrupted" else 1
    if s["missing"]:
        print(f"tow-sil campaign: {s['missing']} of {s['runs']} rows not run yet (--limit); --resume runs them",
              file=sys.stderr)
    if bad:
        print(f"tow-sil campaign: {bad} of {s['rows']} runs did not pass", file=sys.stderr)
        return 1
    return 0
