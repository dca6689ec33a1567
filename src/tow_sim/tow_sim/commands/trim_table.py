"""tow-sil trim-table CONFIG --out FILE [--phi-t ...] [--theta-t ...] [--speeds ...]

Trim deflections of the towed vehicle over a grid of commanded positions (cable azimuth Phi_T
and elevation Theta_T at the vehicle, deg) and tug speeds, from the plant's equilibrium solver.
Writes the JSON file the maneuver autopilot reads (format in docs/autopilot.md):
  {"speeds_mps": [...], "phi_t_rad": [...], "theta_t_rad": [...],
   "fields": {"aileron_rad", "elevator_rad", "rudder_rad", "alpha_rad", "beta_rad",
              "tension_tug_N", "tension_vehicle_N"}: nested lists [speed][phi][theta], null where
   no trim exists, "meta": {...}}
Deflections are the *commanded* deflections (what the autopilot sends), i.e. the actual trim
deflection divided by the actuator's static gain K_ACT + epsilon.
"""
from __future__ import annotations

import json
import math
import sys
import time


NAME = "trim-table"
HELP = "trim deflection tables over a grid of Phi_T, Theta_T and speed for the maneuver autopilot"

FIELDS = ["aileron_rad", "elevator_rad", "rudder_rad", "alpha_rad", "beta_rad", "tension_tug_N", "tension_vehicle_N"]


def add_arguments(p):
    p.add_argument("config", help="scenario YAML (vehicle, cable, tug, flow)")
    p.add_argument("--out", required=True, help="output JSON file")
    p.add_argument("--phi-t", type=float, nargs="+", default=[-60, -45, -30, -15, 0, 15, 30, 45, 60],
                   help="cable azimuths Phi_T (deg)")
    p.add_argument("--theta-t", type=float, nargs="+", default=[30, 35, 40, 45, 50, 55, 60],
                   help="cable elevations Theta_T (deg)")
    p.add_argument("--speeds", type=float, nargs="+", default=None, help="tug speeds (m/s); default the scenario's")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    from ._out import add_overwrite
    add_overwrite(p)


def build_table(cfg_path, overrides, phis_deg, thetas_deg, speeds, progress=True) -> dict:
    from tow_sim.core.config import load_scenario
    from tow_sim.core.plant import Plant
    from tow_sim.core.trim import TrimError, trim_for_cable_angles

    base = load_scenario(cfg_path, overrides)
    speeds = speeds or [base.tug.speed_mps]
    out = {f: [[[None] * len(thetas_deg) for _ in phis_deg] for _ in speeds] for f in FIELDS}
    total = len(speeds) * len(phis_deg) * len(thetas_deg)
    done = 0
    t0 = time.time()
    for i, V in enumerate(speeds):
        cfg = load_scenario(cfg_path, list(overrides) + [f"tug.speed_mps={V}"])
        for j, ph in enumerate(phis_deg):
            guess = (0.0, 0.0)
            for k, th in enumerate(thetas_deg):
                plant = Plant(cfg)
                try:
                    r = trim_for_cable_angles(plant, math.radians(ph), math.radians(th), guess=guess)
                    guess = (r.alpha, r.beta)
                    vals = [*map(float, r.commands), r.alpha, r.beta, r.tension_tug_N, r.tension_vehicle_N]
                    for f, v in zip(FIELDS, vals):
                        out[f][i][j][k] = v
                except TrimError:
                    pass
                done += 1
                if progress and sys.stderr.isatty():
                    print(f"\rtrim-table {done}/{total}", end="", file=sys.stderr)
    if progress and sys.stderr.isatty():
        print("", file=sys.stderr)
    return {
        "speeds_mps": [float(v) for v in speeds],
        "phi_t_rad": [math.radians(v) for v in phis_deg],
        "theta_t_rad": [math.radians(v) for v in thetas_deg],
        "fields": out,
        "meta": {"scenario": base.name, "source": cfg_path, "overrides": list(overrides),
                 "generator": "tow-sil trim-table", "cable_length_m": base.cable.length_m,
                 "n_segments": base.cable.n_segments, "drag_lumping": base.cable.drag_lumping,
                 "tension_model": base.cable.tension_model, "flow": base.flow.model,
                 "deflections": "commanded (actuator static gain removed)", "wall_time_s": time.time() - t0},
    }


def run(args) -> int:
    from ._out import out_file
    out_file(args.out, bool(getattr(args, "overwrite", False)))
    table = build_table(args.config, args.set, args.phi_t, args.theta_t, args.speeds)
    with open(args.out, "w") as fh:
        json.dump(table, fh, indent=1)
    n_ok = sum(v is not None for a in table["fields"]["elevator_rad"] for b in a for v in b)
    total = len(table["speeds_mps"]) * len(table["phi_t_rad"]) * len(table["theta_t_rad"])
    print(f"wrote {args.out}: {n_ok}/{total} trim points")
    return 0
