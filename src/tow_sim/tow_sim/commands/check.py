"""tow-sil check BAG [--scenario FILE | --expect FILE] [--set k=v ...] [--out DIR] [--overwrite]"""
from __future__ import annotations

import json
import os
import sys

NAME = "check"
HELP = ("evaluate pass/fail criteria (a scenario's expect: section) on a recorded bag: table, "
        "verdict.json; exit 0 all pass, 1 a criterion failed, 2 bad input")


def add_arguments(p):
    p.add_argument("bag", metavar="BAG", help="run.mcap or a run directory (summary.json next to it is read)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--scenario", metavar="FILE", default=None,
                   help="take the criteria from this scenario's expect: (default: the scenario file "
                        "named in summary.json, with the run's --set overrides)")
    g.add_argument("--expect", metavar="FILE", default=None,
                   help="take the criteria from this file (a YAML mapping with an expect: list)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="with --scenario: override a scenario value (e.g. expect entries)")
    p.add_argument("--out", default=None, help="directory for verdict.json (default: the bag's directory)")
    from ._out import add_overwrite
    add_overwrite(p)
    p.add_argument("--quiet", action="store_true", help="print only the verdict line")


def criteria_for(args, summary: dict | None, bag: str):
    """(criteria, t_end, where they came from, skip criteria beyond t_end) for a bag: --expect,
    --scenario, or the scenario file of the run's summary.json (with the run's overrides)."""
    from tow_sim.core.config import load_scenario
    from tow_sim.verdict import load_expect_file

    from tow_sim.core.config import duration_overridden

    if args.expect:
        crit = load_expect_file(args.expect)
        return crit, _duration_of_summary_scenario(summary, bag), args.expect, False
    if args.scenario:
        cfg = load_scenario(args.scenario, args.set)
        return cfg.expect, cfg.sim.duration_s, args.scenario, duration_overridden(args.set)
    path = _summary_scenario(summary, bag)
    if path is None:
        raise _Usage("no criteria: give --scenario FILE or --expect FILE (the bag has no "
                     "summary.json naming a scenario file that exists)")
    ov = list((summary or {}).get("overrides") or [])
    cfg = load_scenario(path, ov)
    return cfg.expect, cfg.sim.duration_s, path, duration_overridden(ov)


class _Usage(Exception):
    pass


def _summary_scenario(summary, bag):
    p = (summary or {}).get("scenario_file")
    if not p or not isinstance(p, str):
        return None
    for c in ([p] if os.path.isabs(p) else [os.path.abspath(p),
                                            os.path.join(os.path.dirname(os.path.abspath(bag)), p)]):
        if os.path.isfile(c):
            return c
    return None


def _duration_of_summary_scenario(summary, bag):
    path = _summary_scenario(summary, bag)
    if path is None:
        return None
    try:
        from tow_sim.core.config import load_scenario
        return load_scenario(path, list((summary or {}).get("overrides") or [])).sim.duration_s
    except Exception:  # noqa: BLE001 - only a bound on the expected end; --expect carries the criteria
        return None


def run(args) -> int:
    from tow_sim.analysis.run import find_bag, load_run
    from tow_sim.verdict import topics_needed, verdict_of_run

    if args.set and not args.scenario:
        print("tow-sil check: --set needs --scenario", file=sys.stderr)
        return 2
    bag = find_bag(args.bag)
    # the verdict file is checked before any work, like every writer's output (commands/_out.py):
    # a verdict.json already there (an earlier check, perhaps with other criteria) is not
    # replaced silently; --overwrite replaces it
    from ._out import out_file
    out_dir = args.out or os.path.dirname(os.path.abspath(bag))
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as exc:
        print(f"tow-sil check: --out {out_dir}: cannot create the directory ({exc.strerror or exc})", file=sys.stderr)
        return 2
    # an existing verdict.json without --overwrite: UsageError, exit 2 through tow_sim.cli
    out_file(os.path.join(out_dir, "verdict.json"), bool(args.overwrite))
    summary = None
    sp = os.path.join(os.path.dirname(os.path.abspath(bag)), "summary.json")
    if os.path.isfile(sp):
        try:
            with open(sp, encoding="utf-8") as fh:
                summary = json.load(fh)
        except (OSError, ValueError) as exc:
            print(f"tow-sil check: {sp}: unreadable summary.json ({exc})", file=sys.stderr)
            return 2
    try:
        crit, t_end, origin, skip = criteria_for(args, summary, bag)
    except _Usage as exc:
        print(f"tow-sil check: {exc}", file=sys.stderr)
        return 2
    if not crit:
        print(f"tow-sil check: {origin}: no criteria (its expect: list is empty or absent)", file=sys.stderr)
        return 2
    run_ = load_run(bag, topics=topics_needed(crit))
    if run_.read_error:
        print(f"tow-sil check: {bag}: unreadable bag ({run_.read_error})", file=sys.stderr)
        return 2
    if run_.complete is False:
        print(f"tow-sil check: {bag}: truncated bag (no MCAP footer: {run_.truncated_error or 'cut short'}); "
              f"finalise it with tow_msgs_py.bag.recover() to check what it holds", file=sys.stderr)
        return 2
    if not sum(run_.counts.values()):
        print(f"tow-sil check: {bag}: the bag holds no messages", file=sys.stderr)
        return 2
    v = verdict_of_run(run_, crit, t_end=t_end, skip_beyond=skip)
    doc = {"bag": os.path.abspath(bag), "criteria_file": os.path.abspath(origin), "t_end_s": t_end,
           **v.to_json()}
    path = os.path.join(out_dir, "verdict.json")
    tmp = path + ".part"
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(doc, fh, indent=2)
    os.replace(tmp, path)
    if not args.quiet:
        print(f"{bag}: criteria of {origin}")
        print(v.table())
    print(v.summary_line() + f" -> {path}")
    if v.status == "error":
        r = v.errors()[0]
        print(f"tow-sil check: {bag}: criterion {r.id} ({r.signal}): {r.error}", file=sys.stderr)
        return 2
    return 0 if v.status == "pass" else 1
