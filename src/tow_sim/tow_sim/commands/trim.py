"""tow-sil trim CONFIG [--json] [--set k=v]: the equilibrium of the scenario's trim section."""
from __future__ import annotations

import json
import math

NAME = "trim"
HELP = "equilibrium (trim) of the towed system: deflections, alpha, beta, tensions, position, cable angles"


def add_arguments(p):
    p.add_argument("config", help="scenario YAML")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")


def run(args) -> int:
    from tow_sim.closedloop import build_plant
    from tow_sim.core.config import load_scenario

    cfg = load_scenario(args.config, args.set)
    _plant, res = build_plant(cfg)
    j = res.to_json()
    if args.json:
        print(json.dumps(j, indent=2))
        return 0
    d = j["deflections_rad"]
    pos = j["vehicle_position_rel_P_tug_axes_m"]
    print(f"trim of {cfg.name} at {cfg.tug.speed_mps:g} m/s, cable {cfg.cable.length_m:g} m, n = {j['n_masses']}")
    print(f"  alpha {j['alpha_deg']:8.4f} deg   beta {j['beta_deg']:8.4f} deg   roll {j['roll_deg']:.2f} deg")
    print(f"  deflections  aileron {math.degrees(d['aileron']):8.4f}  elevator {math.degrees(d['elevator']):8.4f}"
          f"  rudder {math.degrees(d['rudder']):8.4f} deg")
    print(f"  tension  at vehicle {j['tension_vehicle_N']:9.3f} N   at tug {j['tension_tug_N']:9.3f} N")
    print(f"  vehicle rel. P (tug-fixed axes x_A fwd, y_A right, z_A down): "
          f"({pos[0]:.3f}, {pos[1]:.3f}, {pos[2]:.3f}) m")
    print(f"  cable at vehicle: Phi_T {j['phi_t_deg']:8.4f} deg   Theta_T {j['theta_t_deg']:8.4f} deg")
    print(f"  dynamic residual {j['force_residual_N']:.3g} m/s^2")
    return 0
