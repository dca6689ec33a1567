# Case 1 over a grid of cable lengths and tug speeds: how the autopilot tuned and trim-tabled at
# 50 m / 100 m/s does away from its design point. One run per grid point (ideal sensors, still air).
# Run: tow-sil campaign config/campaigns/cable_length_speed_sweep.yaml --out runs/cable_length_speed_sweep
name: cable_length_speed_sweep
description: >
  Case 1 (the 45 deg lateral maneuver, 20 s) on cables of 20 to 100 m behind a tug at 80 to 120 m/s:
  5 x 5 grid, the shipped autopilot (SKA gains and trim table of 50 m / 100 m/s) unchanged.
base: ../scenarios/case1_lateral_maneuver.yaml
runs: 1
seed: 1
# the scenario's criteria without on_the_cable_sphere (written for its 50 m cable): Case 1's
# Phi_T criteria of Sec. IV; the verdict then says where on the grid the maneuver still works
set:
  expect:
    - {id: starts_behind_p, signal: phi_t_deg, to_s: 2.0, within: [-0.5, 0.5]}
    - {id: phi_t_45_by_12s, signal: phi_t_deg, from_s: 12.0, within: [40.0, 50.0]}
    - {id: phi_t_sensed_45_by_12s, signal: phi_t_sensed_deg, from_s: 12.0, within: [40.0, 50.0]}
sweep:
  cable.length_m: [20.0, 35.0, 50.0, 75.0, 100.0]
  tug.speed_mps: [80.0, 90.0, 100.0, 110.0, 120.0]
metrics: [phi_t_within_s, phi_t_entry_s, phi_t_overshoot_deg, phi_t_final_error_deg, final_theta_t_deg,
          peak_tension_tug_N, max_cmd_aileron_deg, max_cmd_elevator_deg, max_cmd_rudder_deg]
keep_bags: failed
timeout_s: 120
