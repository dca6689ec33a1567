"""Build a report directory from bags: PNG figures, ``index.html``, ``report.json``.

:func:`build_report` is what ``tow-sil report`` calls.  It decides per bag which figures apply
(:func:`tow_sim.analysis.run.classify`, or ``kinds`` given by the caller), always draws the
tension/reel, control-deflection, flight-state and (if recorded) autopilot-mode figures, draws
the paper's figures with their numbers in title and file name, and writes the metrics table.
"""
from __future__ import annotations

import datetime as _dt
import html
import json
import math
import os
import re

import numpy as np

from . import plots as P
from .run import KINDS, Run, classify, load_run
from .runmetrics import PAPER_REF, run_metrics

__all__ = ["build_report", "render_runs", "slug"]


def slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(s)).strip("_") or "run"


def _unique_labels(runs: list[Run]) -> None:
    seen: dict[str, int] = {}
    base = [slug(r.scenario) for r in runs]
    dup = {b for b in base if base.count(b) > 1}
    for r, b in zip(runs, base):
        lab = b
        if b in dup:
            parent = slug(os.path.basename(os.path.dirname(os.path.abspath(r.bag))))
            lab = f"{b}-{parent}" if parent and parent != b else b
        n = seen.get(lab, 0)
        seen[lab] = n + 1
        r.label = lab if n == 0 else f"{lab}-{n + 1}"


def render_runs(runs: list[Run], out_dir: str, kinds: dict | None = None, stability: dict | None = None,
                stability_source: str = "", snapshots: int = 6) -> dict:
    """Draw every figure for already loaded runs; returns the manifest (also report.json)."""
    os.makedirs(out_dir, exist_ok=True)
    kinds = kinds or {}
    run_kinds = {r.label: set(kinds.get(r.label, classify(r))) for r in runs}
    figs: list[dict] = []

    def put(f):
        if f is not None:
            figs.append(P.save(f, out_dir))
            f.fig.clear()

    roll = [r for r in runs if "roll" in run_kinds[r.label]]
    retr = [r for r in runs if "retrieval" in run_kinds[r.label]]
    put(P.fig05_roll(roll) if roll else None)
    for r in runs:
        if "nz_step" in run_kinds[r.label]:
            put(P.fig07_nz(r))
    for r in runs:
        if "maneuver" in run_kinds[r.label]:
            put(P.fig09_cable(r, snapshots))
            put(P.fig10_phi_t(r))
    put(P.fig11_rates(retr) if retr else None)
    for r in retr:
        put(P.fig12_cable(r, max(snapshots, 8)))
    if stability is not None:
        put(P.fig13_stability(stability, stability_source))
    for r in runs:
        put(P.fig_tension_reel(r))
        put(P.fig_surfaces(r))
        put(P.fig_mode(r))
        put(P.fig_flight_state(r))

    runs_out = []
    for r in runs:
        ms = run_metrics(r, run_kinds[r.label])
        runs_out.append({"label": r.label, "bag": os.path.abspath(r.bag), "scenario": r.scenario,
                         "kinds": sorted(run_kinds[r.label]),
                         "topics": {k: v for k, v in sorted(r.counts.items())},
                         "summary_found": r.summary is not None,
                         "faults": list((r.summary or {}).get("faults") or []),
                         "metrics": [{"key": m.key, "label": m.label, "value": _jsonable(m.value),
                                      "text": m.text(), "unit": m.unit, "note": m.note,
                                      "paper": PAPER_REF.get(m.key)} for m in ms]})
    manifest = {"generated": _dt.datetime.now().isoformat(timespec="seconds"),
                "runs": runs_out, "figures": figs,
                "stability_csv": stability_source or None}
    with open(os.path.join(out_dir, "report.json"), "w", encoding="utf-8") as fh:
        json.dump(manifest, fh, indent=2)
    with open(os.path.join(out_dir, "index.html"), "w", encoding="utf-8") as fh:
        fh.write(_html(manifest))
    return manifest


def build_report(bags: list[str], out_dir: str, stability_csv: str | None = None,
                 kinds: list[str] | None = None, snapshots: int = 6) -> dict:
    """Load ``bags`` (files or run directories), draw, write ``out_dir``; returns the manifest.
    ``kinds``: force these analyses (subset of KINDS) for every bag instead of classifying."""
    if kinds:
        bad = [k for k in kinds if k not in KINDS]
        if bad:
            raise ValueError(f"unknown kinds {bad} (choose from {list(KINDS)})")
    runs = [load_run(b) for b in bags]
    _unique_labels(runs)
    forced = {r.label: set(kinds) for r in runs} if kinds else None
    table = None
    if stability_csv:
        table = P.read_stability_csv(stability_csv)
    return render_runs(runs, out_dir, forced, table, os.path.abspath(stability_csv) if stability_csv else "",
                       snapshots)


def _jsonable(v):
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return None if not math.isfinite(float(v)) else float(v)
    return v


# ----------------------------------------------------------------------------- HTML
_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:24px auto;max-width:1280px;color:#222;padding:0 16px}
h1{font-size:1.5em;margin-bottom:0}h2{margin-top:1.8em;border-bottom:1px solid #ccc;padding-bottom:4px}
.sub{color:#666;margin-top:4px}
table{border-collapse:collapse;font-size:0.9em;margin:8px 0}
th,td{border:1px solid #ccc;padding:4px 8px;text-align:right}
th{background:#f2f4f7}td.l,th.l{text-align:left}
tr:nth-child(even) td{background:#fafbfc}
td[title]{cursor:help}
figure{margin:18px 0;padding:10px;border:1px solid #e3e3e3;border-radius:6px;background:#fff}
figure img{max-width:100%;height:auto}figcaption{color:#444;font-size:0.9em;margin-top:6px}
code{background:#f3f3f3;padding:1px 4px;border-radius:3px}
nav a{margin-right:12px}
"""


def _html(man: dict) -> str:
    e = html.escape
    runs = man["runs"]
    out = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
           "<title>tow-sil report</title>", f"<style>{_CSS}</style></head><body>",
           "<h1>tow-sil report</h1>",
           f"<p class='sub'>Cochran et al. 1992 towed flight vehicle SIL bench - generated {e(man['generated'])}"
           f" - {len(runs)} run(s), {len(man['figures'])} figure(s)</p>"]
    # metrics table: rows = metrics (first-seen order), columns = runs
    order: list[tuple[str, str, str]] = []
    for r in runs:
        for m in r["metrics"]:
            if m["key"] not in [o[0] for o in order]:
                order.append((m["key"], m["label"], m["unit"]))
    out.append("<h2 id='metrics'>Metrics</h2><table><tr><th class='l'>metric</th><th class='l'>unit</th>"
               "<th class='l'>paper</th>")
    out += [f"<th>{e(r['label'])}</th>" for r in runs]
    out.append("</tr>")
    for key, label, unit in order:
        out.append(f"<tr><td class='l'>{e(label)}</td><td class='l'>{e(unit)}</td>"
                   f"<td class='l'>{e(PAPER_REF.get(key, ''))}</td>")
        for r in runs:
            m = next((m for m in r["metrics"] if m["key"] == key), None)
            if m is None:
                out.append("<td></td>")
            else:
                tip = f" title='{e(m['note'], quote=True)}'" if m["note"] else ""
                out.append(f"<td{tip}>{e(m['text'])}</td>")
        out.append("</tr>")
    out.append("</table><p class='sub'>Hover a value for how it was obtained; definitions in "
               "<code>docs/report.md</code>.</p>")
    out.append("<h2>Runs</h2><table><tr><th class='l'>run</th><th class='l'>bag</th>"
               "<th class='l'>analyses</th><th class='l'>topics (messages)</th></tr>")
    for r in runs:
        tops = ", ".join(f"{k} ({v})" for k, v in r["topics"].items())
        out.append(f"<tr><td class='l'>{e(r['label'])}</td><td class='l'><code>{e(r['bag'])}</code>"
                   f"{'' if r['summary_found'] else ' (no summary.json)'}</td>"
                   f"<td class='l'>{e(', '.join(r['kinds']) or '-')}</td><td class='l' style='font-size:0.8em'>"
                   f"{e(tops)}</td></tr>")
    out.append("</table>")
    faulted = [r for r in runs if r.get("faults")]
    if faulted:
        out.append("<h2 id='faults'>Faults</h2><p class='sub'>The scenario's fault schedule as the run "
                   "applied it (summary.json); each window is shaded on the time plots.</p>"
                   "<table><tr><th class='l'>run</th><th class='l'>id</th><th class='l'>target</th>"
                   "<th class='l'>kind</th><th class='l'>parameters</th><th>active from (s)</th>"
                   "<th>to (s)</th></tr>")
        for r in faulted:
            for f in r["faults"]:
                par = ", ".join(f"{k}={v}" for k, v in (f.get("parameters") or {}).items())
                a, b = f.get("activated_s"), f.get("ended_s")
                out.append(f"<tr><td class='l'>{e(r['label'])}</td><td class='l'>{e(str(f.get('id')))}</td>"
                           f"<td class='l'>{e(str(f.get('target')))}</td><td class='l'>{e(str(f.get('kind')))}</td>"
                           f"<td class='l'>{e(par)}</td><td>{'never' if a is None else f'{a:g}'}</td>"
                           f"<td>{'-' if a is None else ('end' if b is None else f'{b:g}')}</td></tr>")
        out.append("</table>")
    paper = [f for f in man["figures"] if f["paper_fig"]]
    other = [f for f in man["figures"] if not f["paper_fig"]]
    if paper:
        out.append("<h2>Figures of the paper</h2>")
        out += [_fig_html(f) for f in paper]
    if other:
        out.append("<h2>Every run: tension, reel, deflections, mode, flight state</h2>")
        out += [_fig_html(f) for f in other]
    out.append("</body></html>\n")
    return "\n".join(out)


def _plain(text: str) -> str:
    """Figure titles without mathtext: '$\\Phi_T$' -> 'Φ_T'."""
    for a, b in (("\\Phi", "Φ"), ("\\Theta", "Θ"), ("\\delta", "δ"), ("\\alpha", "α"),
                 ("\\beta", "β"), ("$", ""), ("{", ""), ("}", "")):
        text = text.replace(a, b)
    return text


def _fig_html(f: dict) -> str:
    e = lambda x: html.escape(_plain(x), quote=True)  # noqa: E731
    return (f"<figure id='{e(f['file'])}'><img src='{e(f['file'])}' alt='{e(f['title'])}' "
            f"width='{f['size_px'][0]}'><figcaption><b>{e(f['title'])}</b>. {e(f['caption'])} "
            f"<code>{e(f['file'])}</code></figcaption></figure>")
