"""tow-sil report BAG [BAG ...] --out DIR [--stability CSV] [--kinds roll,nz_step,...]"""
from __future__ import annotations

import os
import sys

NAME = "report"
HELP = "write PNG figures (the paper's Figs. 5, 7, 9-13 where they apply) and index.html with metrics"


def add_arguments(p):
    p.add_argument("bags", nargs="*", metavar="BAG",
                   help="run.mcap files or run directories (summary.json next to the bag is read)")
    p.add_argument("--out", required=True, help="output directory (PNG figures, index.html, report.json)")
    p.add_argument("--stability", metavar="CSV", default=None,
                   help="stability-boundary CSV (length_m,speed_sim_mps,speed_eig_mps[,...]) -> Fig. 13")
    p.add_argument("--kinds", default=None,
                   help="comma-separated analyses forced for every bag instead of detecting them: "
                        "roll, nz_step, maneuver, retrieval")
    p.add_argument("--snapshots", type=int, default=6, help="cable-shape snapshots per figure (default 6)")
    p.add_argument("--quiet", action="store_true")
    from ._out import add_overwrite
    add_overwrite(p)


def run(args) -> int:
    if not args.bags and not args.stability:
        print("tow-sil report: give at least one BAG or --stability CSV", file=sys.stderr)
        return 2
    if args.snapshots < 1:
        print("tow-sil report: --snapshots must be >= 1", file=sys.stderr)
        return 2
    from tow_msgs_py.bag import BagError, check_bag, stream_extent, truncated_warning

    from tow_sim.analysis.run import find_bag

    from ._out import REPORT_FILES, out_dir
    truncated = []
    for b in args.bags:
        try:
            path = find_bag(b)
            if not check_bag(path):
                truncated.append(path)
        except (BagError, FileNotFoundError) as exc:
            print(f"tow-sil report: {exc}", file=sys.stderr)
            return 2
    out_dir(args.out, bool(getattr(args, "overwrite", False)), REPORT_FILES, "report")
    for path in truncated:       # read up to the last complete chunk, said once per bag
        n, span = stream_extent(path)
        if n == 0:
            print(f"tow-sil report: {path}: cut short before its first complete chunk: no message "
                  f"to read", file=sys.stderr)
            return 2
        print(f"tow-sil report: {truncated_warning(path, n, span)}", file=sys.stderr)
    os.environ.setdefault("MPLBACKEND", "Agg")
    from tow_sim.analysis.report import build_report

    kinds = [k.strip() for k in args.kinds.split(",") if k.strip()] if args.kinds else None
    try:
        man = build_report(args.bags, args.out, stability_csv=args.stability, kinds=kinds,
                           snapshots=args.snapshots)
    except ValueError as exc:
        print(f"tow-sil report: {exc}", file=sys.stderr)
        return 2
    if not args.quiet:
        for r in man["runs"]:
            print(f"{r['label']}: {', '.join(r['kinds']) or 'no paper figure'}")
        print(f"{len(man['figures'])} figures -> {os.path.join(os.path.abspath(args.out), 'index.html')}")
    return 0
