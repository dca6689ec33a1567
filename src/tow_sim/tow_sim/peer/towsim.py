"""The peer problem translated to tow_sim: scenario overrides, the plant, a run.

The end mass is the vehicle with every aerodynamic coefficient zero and the cable attached at
its c.g.: it is then a point mass (its rotation is torque free and does not couple).  The tow
point P is the tug c.g. (``tug.tow_point_body_m = 0``), so the tug's attitude never enters;
its path is the tug's maneuver table built from :meth:`TowPointMotion.transitions`
(vertical: ``climb`` maneuvers, lateral: ``turn``/``level`` maneuvers).  The initial state is
tow_sim's discrete equilibrium (``trim_by_angles``).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..core.config import load_scenario
from ..core.plant import Plant
from ..core.trim import trim_by_angles
from .problem import TowProblem

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))))
BASE_SCENARIO = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")

_ZERO_AERO = ["CD0", "CL_alpha", "CL_de", "CY_beta", "CY_dr", "Cm_alpha", "Cm_q", "Cm_de", "Cn_beta",
              "Cn_r", "Cn_dr", "Cl_p", "Cl_da", "Cl_beta", "induced_drag_k"]


def fmt_value(x: float) -> str:
    return repr(float(x))


def _control_rate(dt: float) -> float:
    """A control rate the schema accepts (<= 2 kHz, an integer number of plant steps); unused here."""
    return 1.0 / (dt * max(1, math.ceil(1.0 / (dt * 2000.0) - 1e-9)))


def maneuvers(problem: TowProblem) -> list[dict]:
    m = problem.motion
    out = []
    for ts, T, b in m.transitions():
        if m.plane == "vertical":
            d = {"t_start_s": ts, "transition_s": T, "kind": "climb" if b != 0.0 else "level",
                 "climb_angle_deg": math.degrees(b)}
        elif b != 0.0:
            d = {"t_start_s": ts, "transition_s": T, "kind": "turn", "turn_rate_dps": math.degrees(b)}
        else:
            d = {"t_start_s": ts, "transition_s": T, "kind": "level"}
        out.append(d)
    return out


def overrides(problem: TowProblem, n: int, dt: float, integrator: str = "rk4",
              project: bool = True, drag_lumping: str = "midpoint") -> list[str]:
    """Scenario overrides of the peer problem.  ``drag_lumping`` is tow_sim's discretisation of
    Eq. (10) (``cable.drag_lumping``); the peer tests and the crumpled-cable study keep
    ``midpoint`` (their figures were measured with it), bench_moordyn --lumpings compares all three."""
    p = problem
    man = "[" + ", ".join("{" + ", ".join(f"{k}: {v if isinstance(v, str) else fmt_value(v)}" for k, v in d.items()) + "}"
                          for d in maneuvers(p)) + "]"
    ov = [
        f"atmosphere.altitude_m={fmt_value(p.altitude_m)}", "atmosphere.temperature_offset_K=0.0",
        f"tug.speed_mps={fmt_value(p.motion.speed_mps)}", f"tug.initial_altitude_m={fmt_value(p.altitude_m)}",
        "tug.tow_point_body_m=[0.0, 0.0, 0.0]", f"tug.maneuvers={man}",
        "flow.model=uniform", "flow.wind_ned_mps=[0.0, 0.0, 0.0]",
        f"cable.length_m={fmt_value(p.length_m)}", f"cable.n_segments={int(n)}",
        f"cable.diameter_m={fmt_value(p.diameter_m)}", f"cable.mass_per_length_kg_per_m={fmt_value(p.mass_per_length_kg_m)}",
        "cable.drag_model=constant", f"cable.crossflow_cd={fmt_value(p.normal_cd)}",
        f"cable.tangential_picf={fmt_value(p.tangential_picf)}", f"cable.aerodynamics={'true' if p.cable_drag else 'false'}",
        f"cable.drag_lumping={drag_lumping}",
        f"vehicle.mass_kg={fmt_value(p.end_mass_kg)}", "vehicle.aero_model=linear",
        "vehicle.attach_point_body_m=[0.0, 0.0, 0.0]",
        "reel.profile=hold", f"reel.min_length_m={fmt_value(0.5 * p.length_m)}", f"reel.max_length_m={fmt_value(2.0 * p.length_m)}",
        f"sim.duration_s={fmt_value(p.duration_s)}", f"sim.plant_dt_s={fmt_value(dt)}", f"sim.integrator={integrator}",
        f"sim.control_rate_hz={fmt_value(_control_rate(dt))}", f"sim.project_constraints={'true' if project else 'false'}",
        "trim.by=angles", "trim.alpha_deg=0.0", "trim.beta_deg=0.0", "controls.mode=fixed",
    ]
    ov += [f"vehicle.{k}=0.0" for k in _ZERO_AERO]
    return ov


def build(problem: TowProblem, n: int, dt: float, integrator: str = "rk4", project: bool = True,
          drag_lumping: str = "midpoint"):
    """(cfg, plant) at tow_sim's discrete equilibrium for the initial straight tow."""
    cfg = load_scenario(BASE_SCENARIO, overrides(problem, n, dt, integrator, project, drag_lumping))
    plant = Plant(cfg, g=problem.gravity_mps2)
    if abs(plant.rho - problem.air_density) > 1e-12:
        raise RuntimeError("tow_sim air density differs from the problem's")
    trim_by_angles(plant, 0.0, 0.0)
    return cfg, plant


@dataclass
class Trajectory:
    t: np.ndarray            # (k,)
    rel: np.ndarray          # (k, 3) end mass relative to P, NED
    nodes0: np.ndarray       # (n+1, 3) initial nodes relative to P, from the end mass to P (NED)
    P: np.ndarray            # (k, 3) P, NED
    wall_s: float = 0.0      # wall time of the stepping only
    steps: int = 0
    cpu_s: float = 0.0       # process CPU time of the stepping only


def run(problem: TowProblem, n: int, dt: float, sample_dt: float = 0.01, t_end: float | None = None,
        integrator: str = "rk4", project: bool = True, drag_lumping: str = "midpoint") -> Trajectory:
    import time
    _cfg, plant = build(problem, n, dt, integrator, project, drag_lumping)
    t_end = problem.duration_s if t_end is None else t_end
    per = int(round(sample_dt / dt))
    if abs(per * dt - sample_dt) > 1e-9 * sample_dt or per < 1:
        raise ValueError(f"sample_dt {sample_dt} must be a multiple of dt {dt}")
    ns = int(round(t_end / sample_dt))

    def P_of(t):
        return plant.tug.raw(t)[18:21]

    P0 = P_of(0.0)
    nodes0 = np.vstack([plant.X - P0, np.zeros((1, 3))])
    ts = np.empty(ns + 1)
    rel = np.empty((ns + 1, 3))
    Ps = np.empty((ns + 1, 3))
    ts[0], rel[0], Ps[0] = 0.0, plant.X[0] - P0, P0
    wall = cpu = 0.0
    for k in range(1, ns + 1):
        w0, c0 = time.perf_counter(), time.process_time()
        plant.step(per)
        wall += time.perf_counter() - w0
        cpu += time.process_time() - c0
        P = P_of(plant.t)
        ts[k] = plant.t
        rel[k] = plant.X[0] - P
        Ps[k] = P
    return Trajectory(ts, rel, nodes0, Ps, wall, ns * per, cpu)
