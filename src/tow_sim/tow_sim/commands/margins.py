"""tow-sil margins CONFIG [--json] [--plots DIR]: SCAS loop margins vs the paper (Tables 2, 3).

Loops: roll (Fig. 4), pitch and yaw inner and outer loops (Fig. 6 reconstruction, see
docs/autopilot.md).  Plant: ``tow_sim.core.linearize.free_vehicle_tfs`` if present, else the
paper's Eqs. (13), (18a,b).  The autopilot section of the scenario (defaults if absent) gives
gains, the compensator option, the actuator model and the control rate (ZOH delay T/2).
"""
from __future__ import annotations

import json
import math
import os

NAME = "margins"
HELP = "gain/phase margins and crossovers of the roll, pitch and yaw SCAS loops vs the paper"


def add_arguments(p):
    p.add_argument("config", help="scenario YAML (autopilot section optional)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--plots", metavar="DIR", default=None, help="write Bode and step-response PNGs to DIR")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key")
    p.add_argument("--plant", choices=["auto", "paper", "linearized"], default="auto",
                   help="plant transfer functions: linearized model if available (auto), or the paper's")
    from ._out import add_overwrite
    add_overwrite(p)


def add_parser(subparsers):
    p = subparsers.add_parser(NAME, help=HELP, description=HELP)
    add_arguments(p)
    p.set_defaults(_run=run)
    return p


def _plant(cfg, which: str):
    from tow_autopilot.core.design import paper_plant
    if which in ("auto", "linearized"):
        try:
            from tow_sim.core.linearize import free_vehicle_tfs
        except ImportError:
            if which == "linearized":
                raise RuntimeError("tow_sim.core.linearize not available") from None
        else:
            return free_vehicle_tfs(cfg), "linearized plant model (tow_sim.core.linearize.free_vehicle_tfs)"
    return paper_plant(), "paper Eqs. (13), (18a,b); N_z from Table 1"


def compute(cfg, which: str = "auto") -> dict:
    from tow_autopilot.core import design
    from tow_autopilot.core.config import AutopilotConfig

    ap = cfg.autopilot if cfg.autopilot is not None else AutopilotConfig()
    tfs, source = _plant(cfg, which)
    m = design.all_margins(ap, tfs)
    return {"plant": source, "rate_hz": ap.rate_hz, "zoh_delay": ap.design.include_zoh_delay,
            "roll_compensator": ap.roll.compensator, "loops": m}


def _plots(cfg, which: str, outdir: str) -> list[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    import control as ct
    from tow_autopilot.core import design
    from tow_autopilot.core.config import AutopilotConfig

    ap = cfg.autopilot if cfg.autopilot is not None else AutopilotConfig()
    tfs, _ = _plant(cfg, which)
    loops = design.all_loops(ap, tfs)
    os.makedirs(outdir, exist_ok=True)
    files = []
    w = np.logspace(-2, 3, 2000)
    for name, L in loops.items():
        if name.startswith("_"):
            continue
        fr = ct.frequency_response(L, w)
        H = np.asarray(fr.complex).squeeze() if hasattr(fr, "complex") else np.asarray(fr.fresp).squeeze()
        mg = design.margins(L)
        fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
        a1.semilogx(w, 20 * np.log10(np.abs(H)))
        a1.axhline(0, color="k", lw=0.5)
        a1.set_ylabel("|L| (dB)")
        a1.set_title(f"{name}: GM {mg['gm_db']:.1f} dB, PM {mg['pm_deg']:.1f} deg "
                     f"(paper {design.PAPER_MARGINS[name][0]:.0f} dB / {design.PAPER_MARGINS[name][1]:.0f} deg)")
        a2.semilogx(w, np.unwrap(np.angle(H)) * 180 / math.pi)
        a2.axhline(-180, color="k", lw=0.5)
        a2.set_ylabel("phase (deg)")
        a2.set_xlabel("rad/s")
        f = os.path.join(outdir, f"bode_{name}.png")
        fig.savefig(f, dpi=100)
        plt.close(fig)
        files.append(f)
    for name, T in loops["_closed"].items():
        sm = design.step_metrics(T, 10.0, 5001)
        fig, ax = plt.subplots(figsize=(7, 4))
        ax.plot(sm["t"], sm["y"])
        ax.set_title(f"{name}: unit step of the command (rise {sm['rise_s']:.2f} s, 2% settling {sm['settling_2pct_s']:.2f} s)")
        ax.set_xlabel("t (s)")
        f = os.path.join(outdir, f"step_{name}.png")
        fig.savefig(f, dpi=100)
        plt.close(fig)
        files.append(f)
    return files


def run(args) -> int:
    from tow_sim.core.config import load_scenario

    cfg = load_scenario(args.config, args.set)
    if args.plots:
        import glob

        from ._out import out_dir
        held = tuple(sorted(os.path.basename(f) for pat in ("bode_*.png", "step_*.png")
                            for f in glob.glob(os.path.join(args.plots, pat))))
        out_dir(args.plots, bool(getattr(args, "overwrite", False)), held, "set of margin plots",
                option="--plots")
    res = compute(cfg, args.plant)
    if args.plots:
        res["plots"] = _plots(cfg, args.plant, args.plots)
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"plant: {res['plant']}")
    print(f"autopilot rate {res['rate_hz']:g} Hz, ZOH delay T/2 in the loops: {res['zoh_delay']}, roll G_c1: {res['roll_compensator']}")
    print(f"{'loop':12s} {'GM dB':>7s} {'paper':>6s} {'PM deg':>7s} {'paper':>6s} {'w_pc rad/s':>11s} {'w_gc rad/s':>11s}")
    for k, m in res["loops"].items():
        print(f"{k:12s} {m['gm_db']:7.2f} {m['paper_gm_db']:6.0f} {m['pm_deg']:7.2f} {m['paper_pm_deg']:6.0f} "
              f"{m['w_phase_crossover_radps']:11.3f} {m['w_gain_crossover_radps']:11.3f}")
    for f in res.get("plots", []):
        print(f"wrote {f}")
    return 0
