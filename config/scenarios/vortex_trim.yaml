name: vortex_trim
description: >
  Equilibrium and stationkeeping in the tug's wake (nonuniform flowfield, Sec. IV 1a): 20 m of
  cable, the vehicle trimmed at Phi_T = 90 deg, Theta_T = 35 deg, i.e. out to the left of the
  tow point, about 2 m from the left wing-tip vortex where the wake induces about 4 m/s (a
  vehicle closer to the core, e.g. Phi_T = 100, Theta_T = 45 deg, is not stable on fixed trim). The trim tables are made in the same wake (tow-sil trim-table on this file).
atmosphere: {altitude_m: 0.0}
tug: {include: ../tugs/generic_tug.yaml, initial_altitude_m: 1000.0}
flow: {model: wake, wind_ned_mps: [0.0, 0.0, 0.0], wake_core_radius_m: 0.5}   # ASSUMPTION core radius ~3 % of span
cable: {include: ../cables/paper.yaml, length_m: 20.0, n_segments: 8}
vehicle: {include: ../vehicles/table1.yaml}
actuator: {include: ../actuator_paper.yaml}
reel: {profile: hold, min_length_m: 0.5, max_length_m: 200.0}
sim: {duration_s: 12.0, plant_dt_s: 0.002, integrator: rk4, control_rate_hz: 100.0}
trim: {by: cable_angles, phi_t_deg: 90.0, theta_t_deg: 35.0}
controls: {mode: autopilot}
sensors: {include: ../sensors_nominal.yaml}
perturbation: {body_rates_radps: [0.0, 0.0, 0.05], at_s: 1.0}
autopilot:
  include: ../autopilot_paper.yaml
  roll: {compensator: unity}
  # made with: tow-sil trim-table config/scenarios/vortex_trim.yaml --out config/trim_tables/wake_20m.json --phi-t 75 90 105 --theta-t 25 35 45
  trim_table: ../trim_tables/wake_20m.json
  # KNOWN LIMITATION: near the vortex the PID azimuth extension destabilises Theta_T (measured:
  # Theta_T -> 27-30 deg in 12 s; docs/autopilot.md); the paper's proportional azimuth law alone is
  # used, with no tension loop (K_T = 0) and so no tension integral either.
  stationkeeping: {K_T_rad_per_N: 0.0, K_T_i_rad_per_N_s: 0.0, K_PhiT_i_rad_per_rad_s: 0.0, K_PhiT_d_rad_per_radps: 0.0}
  mission:
    - {t_s: 0.0, mode: stationkeep, phi_t_deg: 90.0, theta_t_deg: 35.0}
record: {cable_rate_hz: 20.0}

# Pass/fail criteria (docs/verdict.md): stationkeeping in the tug's wake holds Phi_T near the 90 deg
# trim (within 10 deg: the azimuth PID drifts there, docs/autopilot.md known limitations).
expect:
  - {id: phi_t_near_90, signal: phi_t_sensed_deg, within: [80.0, 100.0]}
