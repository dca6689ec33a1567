"""The run summary's shared parts, written once (pure: no rclpy).

The headless runner (tow_sim.headless), the plant node (its ``done``: ``physics``) and the
launcher (tow_sim.launch, summary.json of a network run) all build the physics part of a run's
summary with :func:`physics_summary`, and the command counts with :func:`command_summary`:
the same keys with the same meaning in every mode.

  physics_summary   sim_time_s, setup_time_s, control_rate_hz, plant_dt_s, integrator,
                    n_masses_final, reel_length_final_m, events, max_projection_residual, the
                    cable statistics of tow_sim.runstats, final_phi_t_deg, final_theta_t_deg,
                    final_vehicle_pos_ned_m, trim (+ faults / fault_warnings when scheduled)
  command_summary   missed_deadlines, rejected_commands, rejected_by_reason, clamped_commands,
                    late_commands, lockstep_timeouts, lockstep_timeouts_faulted,
                    flight_computer_silent, failsafe_ticks, held_command_ticks (a
                    headless run: no network, all zero)
"""
from __future__ import annotations

import math

#: the keys of :func:`physics_summary` that summary.json carries in every mode (the launcher
#: copies them from the plant's ``done``)
PHYSICS_KEYS = ("control_rate_hz", "plant_dt_s", "integrator", "n_masses_final",
                "reel_length_final_m", "events", "max_projection_residual", "peak_tension_tug_N",
                "alpha_range_deg", "beta_range_deg", "final_phi_t_deg", "final_theta_t_deg",
                "final_vehicle_pos_ned_m", "trim", "setup_time_s", "tension_model",
                "min_segment_tension_N", "compression_ticks", "slack_ticks", "max_slack_segments",
                "snap_steps", "max_snap_impulse_Ns", "lcp_not_converged")


def physics_summary(loop, stats, cfg, out, setup_s: float) -> dict:
    """The physics of a finished (or stopped) run: ``loop`` the ClosedLoop, ``stats`` its
    tow_sim.runstats.RunStats, ``out`` the final PlantOutputs."""
    plant = loop.plant
    d = {
        "sim_time_s": loop.t, "setup_time_s": setup_s,
        "control_rate_hz": cfg.sim.control_rate_hz, "plant_dt_s": cfg.sim.plant_dt_s,
        "integrator": cfg.sim.integrator,
        "n_masses_final": plant.n, "reel_length_final_m": out.reel_length,
        "events": [{"t": e.t, "kind": e.kind, "n_after": e.n_after,
                    "momentum_change_Ns": e.momentum_change_Ns} for e in plant.events],
        "max_projection_residual": plant.max_projection_residual,
        # cable statistics (tow_sim.runstats): a negative tension means the bilateral (paper's)
        # cable carries compression, a real cable would go slack -- counted; unilateral:
        # tensions >= 0, slack segments and snaps counted
        **stats.summary(cfg.cable.tension_model),
        "final_phi_t_deg": math.degrees(out.cable_phi_t),
        "final_theta_t_deg": math.degrees(out.cable_theta_t),
        "final_vehicle_pos_ned_m": [float(x) for x in out.veh_pos_ned],
        "trim": loop.trim.to_json(),
    }
    if loop.faults is not None:
        d["faults"], d["fault_warnings"] = loop.faults.summary()
    return d


def command_summary(counts: dict | None) -> dict:
    """summary.json's command keys from the plant's counts (tow_sim.plantloop.CommandGate.counts);
    ``None`` (a headless run: nothing can time out, be missed or rejected): zeros."""
    c = counts or {}
    return {
        "missed_deadlines": int(c.get("missing", 0)),
        "rejected_commands": int(c.get("rejected_total", 0)),
        "rejected_by_reason": {k: int(v) for k, v in (c.get("rejected") or {}).items()},
        "clamped_commands": int(c.get("out_of_range", 0)),
        "late_commands": int(c.get("late", 0)),
        "lockstep_timeouts": int(c.get("lockstep_timeouts", 0)),
        # of which explained by a scheduled fault on the command path (link drop/delay, a
        # node.autopilot kill): those do not fail the run; any other timeout does
        "lockstep_timeouts_faulted": int(c.get("lockstep_timeouts_faulted", 0)),
        "flight_computer_silent": c.get("silent"),
        "failsafe_ticks": int(c.get("failsafe_ticks", 0)),
        "held_command_ticks": int(c.get("held_ticks", 0)),
    }
