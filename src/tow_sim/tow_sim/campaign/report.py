"""DIR/campaign.html from DIR/results.parquet (``tow-sil campaign-report DIR``; also written at the end
of ``tow-sil campaign``).

Contents: status counts; pass rate per criterion (and for 'ran to the end' and 'all criteria')
with its 95 % Wilson score interval; statistics and histograms of every metric; every metric
against every dispersed or swept parameter (scatter, failed runs marked); a sensitivity ranking
by Spearman rank correlation; for a sweep, pass rate and metric means per grid point; the worst
runs with their error, reproduction command and (bag kept) a link to their ``tow-sil report``.
"""
from __future__ import annotations

import datetime as _dt
import html
import json
import math
import os

import numpy as np

from .engine import META_JSON, RESULTS_PARQUET

__all__ = ["wilson_interval", "write_report", "spearman"]

Z95 = 1.959963984540054
FIG_DIR = "campaign_fig"
#: non-pass statuses, worst first
SEVERITY = {"crash": 0, "timeout": 1, "error": 2, "fail": 3, "pass": 4}
NON_DATA = {"index", "grid", "replicate", "seed", "status", "pass", "error", "sim_time_s", "wall_time_s",
            "run_wall_s", "eval_s", "worker", "rss_MB", "bag", "command"}


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial proportion k/n ((nan, nan) for n = 0)."""
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    den = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, c - h), min(1.0, c + h)


def spearman(x, y) -> tuple[float, int]:
    """(Spearman rank correlation, n) over the pairs where both are finite (nan if n < 3 or constant)."""
    from scipy.stats import rankdata

    x = np.asarray(x, float)
    y = np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    n = int(ok.sum())
    if n < 3:
        return math.nan, n
    rx, ry = rankdata(x[ok]), rankdata(y[ok])
    if np.std(rx) == 0 or np.std(ry) == 0:
        return math.nan, n
    return float(np.corrcoef(rx, ry)[0, 1]), n


def _load(out_dir):
    import pyarrow.parquet as pq

    p = os.path.join(out_dir, RESULTS_PARQUET)
    if not os.path.exists(p):
        raise FileNotFoundError(f"{p}: no campaign results there (run tow-sil campaign first)")
    rows = pq.read_table(p).to_pylist()
    meta = {}
    mp = os.path.join(out_dir, META_JSON)
    if os.path.exists(mp):
        with open(mp, encoding="utf-8") as fh:
            meta = json.load(fh)
    return rows, meta


def _is_num(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _col(rows, k):
    return np.array([float(r[k]) if _is_num(r.get(k)) else math.nan for r in rows])


def fmt_value(v, prec=4):
    if v is None:
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        return f"{v:.{prec}g}"
    return str(v)


def _grid(plt, k: int):
    """A figure of ``k`` panels, three per row."""
    nc = min(3, k)
    nr = int(math.ceil(k / nc))
    return plt.subplots(nr, nc, figsize=(4.2 * nc, 3.0 * nr), squeeze=False)


def _close_grid(fig, axs, k: int) -> None:
    """Blank the panels past the ``k`` used ones and lay the figure out."""
    for ax in list(axs.flat)[k:]:
        ax.axis("off")
    fig.tight_layout()


def write_report(out_dir: str, run_reports: int = 5) -> str:
    """Write DIR/campaign.html (figures in DIR/campaign_fig/); returns its path.  ``run_reports``: how
    many of the worst runs with a kept bag get a ``tow-sil report`` under DIR/runs/NNNNNN/report/."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, meta = _load(out_dir)
    rows.sort(key=lambda r: r["index"])
    fdir = os.path.join(out_dir, FIG_DIR)
    os.makedirs(fdir, exist_ok=True)
    for f in os.listdir(fdir):
        if f.endswith(".png"):
            os.remove(os.path.join(fdir, f))
    n = len(rows)
    params = [p for p in meta.get("parameters", []) if any(p in r for r in rows)]
    if not params:
        params = [k for k in (rows[0] if rows else {}) if "." in k and not k.startswith("expect.")]
    crit_pass = sorted({k for r in rows for k in r if k.startswith("expect.") and k.endswith(".pass")})
    crit_val = {k[:-5] for k in crit_pass}
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    # the metrics and each criterion's margin (signed distance to its bound, > 0 inside)
    metrics = [k for k in keys if k not in NON_DATA and k not in params
               and (not k.startswith("expect.") or k.endswith(".margin")) and any(_is_num(r.get(k)) for r in rows)]
    num_params = [p for p in params if any(_is_num(r.get(p)) for r in rows)]
    fail = np.array([r.get("status") != "pass" for r in rows])
    figs = []

    def save(fig, name, caption):
        path = os.path.join(fdir, name)
        fig.savefig(path, dpi=100)
        plt.close(fig)
        figs.append((f"{FIG_DIR}/{name}", caption))

    # ---- pass rates
    rates = []
    done = sum(1 for r in rows if r.get("status") in ("pass", "fail"))
    rates.append(("ran to the end (no error, timeout or crash)", done, n))
    for k in crit_pass:
        vals = [r.get(k) for r in rows if r.get(k) is not None]
        rates.append((k[len("expect."):-len(".pass")], sum(bool(v) for v in vals), len(vals)))
    rates.append(("all criteria (status pass)", sum(1 for r in rows if r.get("status") == "pass"), n))

    # ---- histograms
    if metrics:
        fig, axs = _grid(plt, len(metrics))
        for ax, m in zip(axs.flat, metrics):
            x = _col(rows, m)
            x = x[np.isfinite(x)]
            if x.size:
                ax.hist(x, bins=min(30, max(5, int(math.sqrt(x.size)) + 1)), color="tab:blue", alpha=0.8)
            ax.set_title(f"{m} (n = {x.size})", fontsize=9)
            ax.tick_params(labelsize=8)
        _close_grid(fig, axs, len(metrics))
        save(fig, "histograms.png", "Histograms of the metrics (finite values).")

    # ---- scatter: each metric against each numeric parameter
    for m in metrics:
        if not num_params:
            break
        y = _col(rows, m)
        fig, axs = _grid(plt, len(num_params))
        for ax, p in zip(axs.flat, num_params):
            x = _col(rows, p)
            ok = np.isfinite(x) & np.isfinite(y)
            ax.plot(x[ok & ~fail], y[ok & ~fail], "o", ms=3, color="tab:blue", alpha=0.7, label="pass")
            if np.any(ok & fail):
                ax.plot(x[ok & fail], y[ok & fail], "x", ms=5, color="tab:red", label="not pass")
            ax.set_xlabel(p, fontsize=8)
            ax.set_ylabel(m, fontsize=8)
            ax.tick_params(labelsize=7)
        _close_grid(fig, axs, len(num_params))
        save(fig, f"scatter_{_slug(m)}.png", f"{m} against each dispersed or swept parameter (x: not pass).")

    # ---- sensitivity ranking
    sens = []
    for m in metrics:
        y = _col(rows, m)
        for p in num_params:
            rho, nn = spearman(_col(rows, p), y)
            if math.isfinite(rho):
                sens.append((abs(rho), rho, m, p, nn))
    sens.sort(key=lambda s: -s[0])

    # ---- sweep
    sweep = [p for p in meta.get("sweep", []) if p in params]
    grid_rows = []
    if sweep:
        groups = {}
        for r in rows:
            groups.setdefault(r.get("grid"), []).append(r)
        for g in sorted(groups, key=lambda v: (v is None, v)):
            rs = groups[g]
            kp = sum(1 for r in rs if r.get("status") == "pass")
            lo, hi = wilson_interval(kp, len(rs))
            means = {m: float(np.nanmean(_col(rs, m))) if np.any(np.isfinite(_col(rs, m))) else math.nan
                     for m in metrics}
            grid_rows.append((g, {p: rs[0].get(p) for p in sweep}, kp, len(rs), lo, hi, means))
        if len(sweep) == 1 and all(_is_num(gr[1][sweep[0]]) for gr in grid_rows):
            p = sweep[0]
            x = np.array([gr[1][p] for gr in grid_rows], float)
            fig, ax = plt.subplots(figsize=(6.0, 3.6))
            rate = np.array([gr[2] / gr[3] for gr in grid_rows])
            lo = np.array([gr[4] for gr in grid_rows])
            hi = np.array([gr[5] for gr in grid_rows])
            ax.errorbar(x, rate, yerr=[rate - lo, hi - rate], fmt="o-", capsize=3)
            ax.set_xlabel(p)
            ax.set_ylabel("pass rate (95 % Wilson)")
            ax.set_ylim(-0.05, 1.05)
            ax.grid(alpha=0.3)
            fig.tight_layout()
            save(fig, "sweep_pass_rate.png", f"Pass rate against {p}.")
        if len(sweep) >= 2:
            p, q = sweep[0], sweep[1]
            xs = sorted({gr[1][p] for gr in grid_rows}, key=str)
            ys = sorted({gr[1][q] for gr in grid_rows}, key=str)
            if all(_is_num(v) for v in xs + ys):
                xs, ys = sorted(xs), sorted(ys)
            for what, val in [("pass rate", lambda gr: gr[2] / gr[3])] + \
                    [(m, (lambda mm: lambda gr: gr[6][mm])(m)) for m in metrics[:4]]:
                Zs = np.full((len(ys), len(xs)), math.nan)
                cnt = np.zeros_like(Zs)
                for gr in grid_rows:
                    i, j = ys.index(gr[1][q]), xs.index(gr[1][p])
                    v = val(gr)
                    Zs[i, j] = v if cnt[i, j] == 0 else np.nanmean([Zs[i, j], v])
                    cnt[i, j] += 1
                fig, ax = plt.subplots(figsize=(6.4, 4.4))
                im = ax.imshow(np.ma.masked_invalid(Zs), origin="lower", aspect="auto", cmap="viridis")
                ax.set_xticks(range(len(xs)), [fmt_value(v) for v in xs], fontsize=8)
                ax.set_yticks(range(len(ys)), [fmt_value(v) for v in ys], fontsize=8)
                ax.set_xlabel(p)
                ax.set_ylabel(q)
                for i in range(len(ys)):
                    for j in range(len(xs)):
                        if np.isfinite(Zs[i, j]):
                            ax.text(j, i, fmt_value(float(Zs[i, j]), 3), ha="center", va="center", fontsize=7, color="w")
                fig.colorbar(im, ax=ax, label=what)
                ax.set_title(f"{what} over the sweep" + (" (mean over the other keys)" if len(sweep) > 2 else ""),
                             fontsize=9)
                fig.tight_layout()
                save(fig, f"sweep_{_slug(what)}.png", f"{what} over the sweep grid ({p} x {q}).")

    # ---- worst runs
    def worst_key(r):
        nfail = sum(1 for k in crit_pass if r.get(k) is False)
        return (SEVERITY.get(r.get("status"), 2), -nfail, r["index"])

    worst = sorted([r for r in rows if r.get("status") != "pass"], key=worst_key)[:20]
    reports = {}
    for r in worst:
        if len(reports) >= run_reports:
            break
        bag = r.get("bag")
        if bag and os.path.exists(bag):
            rd = os.path.join(os.path.dirname(bag), "report")
            try:
                from tow_sim.analysis.report import build_report

                if not os.path.exists(os.path.join(rd, "index.html")):
                    build_report([bag], rd)
                reports[r["index"]] = os.path.relpath(os.path.join(rd, "index.html"), out_dir)
            except Exception as exc:  # noqa: BLE001 - the table says so
                reports[r["index"]] = f"report failed: {type(exc).__name__}: {exc}"

    page = _html(meta, rows, rates, metrics, sens, grid_rows, sweep, worst, reports, figs, crit_pass, crit_val)
    path = os.path.join(out_dir, "campaign.html")
    with open(path + ".part", "w", encoding="utf-8") as fh:
        fh.write(page)
    os.replace(path + ".part", path)
    return path


def _slug(s):
    import re

    return re.sub(r"[^A-Za-z0-9_.-]+", "_", s).strip("_")


_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:24px auto;max-width:1280px;color:#222;padding:0 16px}
h1{font-size:1.5em;margin-bottom:0}h2{margin-top:1.8em;border-bottom:1px solid #ccc;padding-bottom:4px}
.sub{color:#666;margin-top:4px}
table{border-collapse:collapse;font-size:0.88em;margin:8px 0}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right;vertical-align:top}
th{background:#f2f4f7}td.l,th.l{text-align:left}
tr:nth-child(even) td{background:#fafbfc}
td.bad{color:#b00}td.good{color:#060}
figure{margin:18px 0;padding:10px;border:1px solid #e3e3e3;border-radius:6px;background:#fff}
figure img{max-width:100%;height:auto}figcaption{color:#444;font-size:0.9em;margin-top:6px}
code{background:#f3f3f3;padding:1px 4px;border-radius:3px;font-size:0.85em;word-break:break-all}
"""


def _html(meta, rows, rates, metrics, sens, grid_rows, sweep, worst, reports, figs, crit_pass, crit_val):
    e = html.escape
    n = len(rows)
    counts = {}
    for r in rows:
        counts[r.get("status")] = counts.get(r.get("status"), 0) + 1
    out = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
           f"<title>campaign {e(str(meta.get('name', '')))}</title><style>{_CSS}</style></head><body>",
           f"<h1>Campaign {e(str(meta.get('name', '')))}</h1>",
           f"<p class='sub'>{n} of {meta.get('runs', n)} runs - {meta.get('grid_points', 1)} grid point(s) x "
           f"{meta.get('replicates', '?')} replicate(s), seed {meta.get('seed', '?')} - file "
           f"<code>{e(str(meta.get('file', '')))}</code>, base <code>{e(str(meta.get('base', '')))}</code> - "
           f"generated {_dt.datetime.now().isoformat(timespec='seconds')}</p>",
           "<p>" + ", ".join(f"<b>{e(str(k))}</b> {v}" for k, v in sorted(counts.items(), key=lambda kv:
                                                                        SEVERITY.get(kv[0], 9))) + "</p>"]
    if meta.get("dispersions") or meta.get("sweep"):
        out.append("<h2>Parameters</h2><table><tr><th class='l'>key</th><th class='l'>varied as</th></tr>")
        for k in meta.get("sweep", []):
            uniq = {json.dumps(r.get(k)): r.get(k) for r in rows}
            vals = sorted(uniq, key=lambda j: (not _is_num(uniq[j]), uniq[j] if _is_num(uniq[j]) else j))
            out.append(f"<tr><td class='l'><code>{e(k)}</code></td><td class='l'>sweep {e(', '.join(vals))}</td></tr>")
        for k, d in (meta.get("dispersions") or {}).items():
            out.append(f"<tr><td class='l'><code>{e(k)}</code></td><td class='l'>{e(d)}</td></tr>")
        out.append("</table>")
    out.append("<h2 id='pass'>Pass rates</h2><table><tr><th class='l'>criterion</th><th>passed</th><th>runs</th>"
               "<th>rate</th><th>95 % Wilson interval</th></tr>")
    for name, k, nn in rates:
        lo, hi = wilson_interval(k, nn)
        rate = k / nn if nn else math.nan
        out.append(f"<tr><td class='l'>{e(name)}</td><td>{k}</td><td>{nn}</td><td>{fmt_value(rate, 3)}</td>"
                   f"<td>[{fmt_value(lo, 3)}, {fmt_value(hi, 3)}]</td></tr>")
    out.append("</table>")
    if not crit_pass:
        out.append("<p class='sub'>No criteria (<code>expect:</code>) in this campaign: 'pass' means the run "
                   "ran to the end.</p>")
    if metrics:
        out.append("<h2 id='metrics'>Metrics</h2><table><tr><th class='l'>metric</th><th>n</th><th>mean</th>"
                   "<th>sd</th><th>min</th><th>5 %</th><th>median</th><th>95 %</th><th>max</th></tr>")
        for m in metrics:
            x = _col(rows, m)
            x = x[np.isfinite(x)]
            if x.size:
                q = np.percentile(x, [5, 50, 95])
                cells = [x.mean(), x.std(ddof=1) if x.size > 1 else math.nan, x.min(), q[0], q[1], q[2], x.max()]
            else:
                cells = [math.nan] * 7
            out.append(f"<tr><td class='l'>{e(m)}</td><td>{x.size}</td>" +
                       "".join(f"<td>{fmt_value(float(c))}</td>" for c in cells) + "</tr>")
        out.append("</table>")
    if sens:
        out.append("<h2 id='sensitivity'>Sensitivity ranking</h2><p class='sub'>Spearman rank correlation of "
                   "each metric with each parameter, by |rho| (finite pairs only).</p><table><tr><th>rank</th>"
                   "<th class='l'>metric</th><th class='l'>parameter</th><th>rho</th><th>n</th></tr>")
        for j, (_a, rho, m, p, nn) in enumerate(sens[:40]):
            out.append(f"<tr><td>{j + 1}</td><td class='l'>{e(m)}</td><td class='l'><code>{e(p)}</code></td>"
                       f"<td>{rho:+.3f}</td><td>{nn}</td></tr>")
        out.append("</table>")
    if grid_rows:
        out.append("<h2 id='sweep'>Sweep</h2><table><tr><th>grid</th>" +
                   "".join(f"<th class='l'>{e(p)}</th>" for p in sweep) +
                   "<th>pass</th><th>runs</th><th>95 % Wilson</th>" +
                   "".join(f"<th>mean {e(m)}</th>" for m in metrics) + "</tr>")
        for g, vals, kp, nn, lo, hi, means in grid_rows:
            out.append(f"<tr><td>{g}</td>" + "".join(f"<td class='l'>{e(fmt_value(vals[p]))}</td>" for p in sweep) +
                       f"<td>{kp}</td><td>{nn}</td><td>[{fmt_value(lo, 3)}, {fmt_value(hi, 3)}]</td>" +
                       "".join(f"<td>{fmt_value(means[m])}</td>" for m in metrics) + "</tr>")
        out.append("</table>")
    out.append("<h2 id='worst'>Worst runs</h2>")
    if not worst:
        out.append("<p>Every run passed.</p>")
    else:
        out.append("<p class='sub'>Not-pass runs, crashes first, then timeouts, errors, failed criteria; "
                   "each command reproduces its run bit for bit.</p><table><tr><th>index</th><th class='l'>status</th>"
                   "<th class='l'>failed criteria / error</th><th class='l'>reproduce</th><th class='l'>report</th></tr>")
        for r in worst:
            failed = [k[len("expect."):-len(".pass")] for k in crit_pass if r.get(k) is False]
            why = "; ".join(x for x in (", ".join(failed), r.get("error") or "") if x)
            rep = reports.get(r["index"], "")
            link = (f"<a href='{e(rep, quote=True)}'>report</a>" if rep.endswith(".html")
                    else e(rep) if rep else ("bag not kept" if not r.get("bag") else ""))
            out.append(f"<tr><td>{r['index']}</td><td class='l bad'>{e(str(r.get('status')))}</td>"
                       f"<td class='l'>{e(why)}</td><td class='l'><code>{e(r.get('command') or '')}</code></td>"
                       f"<td class='l'>{link}</td></tr>")
        out.append("</table>")
    if figs:
        out.append("<h2 id='figures'>Figures</h2>")
        for src, cap in figs:
            out.append(f"<figure><img src='{e(src, quote=True)}' alt='{e(cap, quote=True)}'>"
                       f"<figcaption>{e(cap)}</figcaption></figure>")
    out.append("<p class='sub'>Columns and definitions: docs/campaigns.md; results in "
               "<code>results.parquet</code> and <code>results.csv</code>.</p></body></html>\n")
    return "\n".join(out)
