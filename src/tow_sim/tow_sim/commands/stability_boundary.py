"""tow-sil stability-boundary CONFIG --lengths L1 L2 ... --speeds VMIN VMAX [--jobs N] [--out DIR]

Sec. V / Fig. 13: for each tether length, the wind speed at which the tethered model's lateral
oscillation stops decaying, found (a) by simulating the nonlinear plant and fitting the growth
of the oscillation envelope and (b) from the eigenvalues of the plant linearized on its
constraint manifold (see ``tow_sim.stability``).  Writes ``DIR/stability_boundary.csv`` and
``DIR/fig13_stability_boundary.png``.
"""
from __future__ import annotations

import csv
import math
import os
import sys
import time

NAME = "stability-boundary"
HELP = "Sec. V lateral stability boundary (Fig. 13): critical wind speed vs tether length, by simulation and by eigenvalues"

CSV_NAME = "stability_boundary.csv"
PNG_NAME = "fig13_stability_boundary.png"
COLUMNS = ["length_m", "speed_sim_mps", "speed_eig_mps", "rel_diff", "frequency_hz", "frequency_sim_hz",
           "length_over_model_length", "status_sim", "status_eig", "evaluations_sim", "evaluations_eig", "message"]


def add_arguments(p):
    p.add_argument("config", help="scenario YAML (e.g. config/scenarios/stability_model.yaml)")
    p.add_argument("--lengths", type=float, nargs="+", required=True, metavar="L", help="tether lengths (m)")
    p.add_argument("--speeds", type=float, nargs=2, required=True, metavar=("VMIN", "VMAX"),
                   help="wind-speed search range (m/s)")
    p.add_argument("--jobs", type=int, default=0,
                   help="worker processes of the local Dask cluster (default: all cores; 1: in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the cases on an existing Dask cluster (tcp://HOST:PORT), as tow-sil campaign does")
    p.add_argument("--out", default="runs/stability_boundary", help="output directory")
    from ._out import add_overwrite
    add_overwrite(p)
    p.add_argument("--grid", type=int, default=8, help="bracketing grid points per length (geometric in speed)")
    p.add_argument("--rtol", type=float, default=1e-3, help="bisection stops when the bracket is below rtol x speed")
    p.add_argument("--settle", type=float, default=None, help="simulation: seconds before the envelope fit starts")
    p.add_argument("--window", type=float, default=None, help="simulation: fitted window (s)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scenario override")


def _bar(done, total, width=30):
    k = int(round(width * done / total))
    return "[" + "#" * k + "-" * (width - k) + f"] {done}/{total}"


def write_csv(path, rows, model_length):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for r in rows:
            msg = "; ".join(m for m in (r.sim.message and f"sim: {r.sim.message}", r.eig.message and f"eig: {r.eig.message}") if m)
            w.writerow([f"{r.length_m:.6g}", f"{r.sim.speed_mps:.6f}", f"{r.eig.speed_mps:.6f}", f"{r.rel_diff:.3e}",
                        f"{r.eig.frequency_hz:.6f}", f"{r.sim.frequency_hz:.6f}", f"{r.length_m / model_length:.4g}",
                        r.sim.status, r.eig.status, r.sim.evaluations, r.eig.evaluations, msg])


def plot(path, rows, vmin, vmax, model_length, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    L = np.array([r.length_m for r in rows])
    ve = np.array([r.eig.speed_mps for r in rows])
    vs = np.array([r.sim.speed_mps for r in rows])
    order = np.argsort(L)
    L, ve, vs = L[order], ve[order], vs[order]
    fig, ax = plt.subplots(figsize=(7.0, 5.0))
    ok = np.isfinite(ve)
    if ok.sum() >= 2:
        ax.fill_betweenx(L[ok], ve[ok], vmax, color="tab:red", alpha=0.12, lw=0)
        y_lab = L[ok].min() + 0.2 * (L[ok].max() - L[ok].min())
        ax.text(vmax - 0.03 * (vmax - vmin), y_lab, "laterally unstable", ha="right", va="center", color="tab:red")
        ax.text(0.03, 0.96, "stable", transform=ax.transAxes, va="top", color="tab:green")
    ax.plot(ve[ok], L[ok], "-", color="k", lw=1.6, label="eigenvalues of the linearized plant")
    oks = np.isfinite(vs)
    ax.plot(vs[oks], L[oks], "o", mfc="none", mec="tab:blue", ms=8, mew=1.5,
            label="simulation: zero growth of the lateral oscillation")
    for r in rows:
        if not math.isfinite(r.eig.speed_mps):
            ax.annotate(r.eig.status.replace("_", " "), (vmax, r.length_m), xytext=(-4, 0),
                        textcoords="offset points", ha="right", va="center", fontsize=8, color="0.4")
    ax.set_xlim(vmin, vmax)
    ax.set_ylim(0.0, 1.1 * L.max())
    ax.set_xlabel("wind speed  V  (m/s)")
    ax.set_ylabel("tether length  L  (m)")
    sec = ax.secondary_yaxis("right", functions=(lambda y: y / model_length, lambda y: y * model_length))
    sec.set_ylabel("L / model length")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, 0.9), fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def run(args) -> int:
    from tow_sim.core.config import load_scenario
    from tow_sim.stability import SimSettings, StabilityError, check_scenario, stability_boundary

    if args.speeds[0] <= 1.0 or args.speeds[1] <= args.speeds[0]:
        print("tow-sil: --speeds needs 1 < VMIN < VMAX", file=sys.stderr)
        return 2
    if any(L <= 0 for L in args.lengths):
        print("tow-sil: --lengths must be positive", file=sys.stderr)
        return 2
    cfg = load_scenario(args.config, args.set)
    from ._out import out_dir
    out_dir(args.out, bool(getattr(args, "overwrite", False)), (CSV_NAME, PNG_NAME),
            "stability boundary")
    try:
        check_scenario(cfg)
    except StabilityError as exc:
        print(f"tow-sil: {args.config}: {exc}", file=sys.stderr)
        return 2
    # workers are spawned: they inherit the environment, so they share this numba cache
    os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(sys.prefix, "numba_cache"))
    jobs = args.jobs if args.jobs > 0 else (os.cpu_count() or 1)
    sim = SimSettings()
    kw = {}
    if args.settle is not None:
        kw["settle_s"] = args.settle
    if args.window is not None:
        kw["window_s"] = args.window
    if kw:
        import dataclasses
        sim = dataclasses.replace(sim, **kw)
    t0 = time.monotonic()

    def progress(done, total, task, cs):
        v = f"{cs.speed_mps:.3f} m/s" if math.isfinite(cs.speed_mps) else cs.status
        sys.stderr.write(f"\r{_bar(done, total)}  L = {task.length_m:g} m {task.method}: {v:<22s}")
        if done == total:
            where = f"the Dask cluster at {args.scheduler}" if args.scheduler else f"{min(jobs, total)} process(es)"
            sys.stderr.write(f"\n{total} cases in {time.monotonic() - t0:.1f} s on {where}\n")
        sys.stderr.flush()

    from tow_sim.campaign.engine import CampaignError

    try:
        rows = stability_boundary(args.config, args.lengths, args.speeds[0], args.speeds[1], overrides=args.set,
                                  jobs=jobs, n_grid=args.grid, rtol=args.rtol, sim=sim, progress=progress,
                                  scheduler=args.scheduler)
    except CampaignError as exc:
        print(f"tow-sil: {exc}", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    model_length = cfg.vehicle.length_m
    write_csv(os.path.join(args.out, CSV_NAME), rows, model_length)
    plot(os.path.join(args.out, PNG_NAME), rows, args.speeds[0], args.speeds[1], model_length,
         f"Lateral stability boundary of the tethered model ({cfg.name}, n = {cfg.cable.n_segments})")
    print(f"{'L (m)':>7s} {'L/l':>5s} {'V_sim (m/s)':>12s} {'V_eig (m/s)':>12s} {'rel diff':>9s} {'f (Hz)':>7s}  status")
    for r in rows:
        print(f"{r.length_m:7.3f} {r.length_m / model_length:5.2f} {r.sim.speed_mps:12.3f} {r.eig.speed_mps:12.3f} "
              f"{r.rel_diff:9.2e} {r.eig.frequency_hz:7.3f}  {r.sim.status}/{r.eig.status}")
    print(f"wrote {os.path.join(args.out, CSV_NAME)} and {os.path.join(args.out, PNG_NAME)}")
    bad = [r for r in rows if r.sim.status == "error" or r.eig.status == "error"]
    for r in bad:
        print(f"tow-sil: L = {r.length_m:g} m: {r.sim.message or ''} {r.eig.message or ''}", file=sys.stderr)
    return 1 if bad else 0
