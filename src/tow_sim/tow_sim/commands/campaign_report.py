"""tow-sil campaign-report DIR: (re)write DIR/campaign.html from DIR/results.parquet"""
from __future__ import annotations

NAME = "campaign-report"
HELP = "write DIR/campaign.html from a campaign's results: pass rates (Wilson 95 %), histograms, scatter, sensitivity, worst runs"


def add_arguments(p):
    p.add_argument("dir", help="a campaign's output directory (tow-sil campaign --out DIR)")
    p.add_argument("--run-reports", type=int, default=5, metavar="K",
                   help="tow-sil report for the K worst runs whose bag was kept (default 5)")


def run(args) -> int:
    from tow_sim.campaign.report import write_report

    print(write_report(args.dir, run_reports=max(0, args.run_reports)))
    return 0
