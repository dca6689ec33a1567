name: case2_retrieval_slow
description: >
  Case 2 (case2_retrieval.yaml) with the same Sec. IV reel profile stretched in time by 4: peak
  1.9 m/s instead of 7.6, cosine ramp-up 0-8 s, constant to 28 s, cosine ramp-down ending at
  32 s (1.9 * 26 = 49.4 m reeled in, 50 m -> 0.6 m), then 7 s more at 0.6 m. Not in the paper:
  a variant that shows what drives the end of Case 2 (docs/physics.md "End of retrieval
  (Case 2)"). At 7.6 m/s the vehicle, trimmed 11.9 m below P and slow to climb, is pulled
  forward under P and loops over it (peak tension 18 kN); at 1.9 m/s it arrives near the 0.6 m
  equilibrium of the held deflections (Theta_T 61.2 deg) and swings by about +-5 deg about it.
atmosphere: {temperature_offset_K: 0.0}   # ISA standard day at the tug's altitude (docs/physics.md "Air")
tug: {include: ../tugs/generic_tug.yaml, initial_altitude_m: 0.0}   # the paper's sea level (Table 1), for the tug and the air
flow: {model: uniform, wind_ned_mps: [0.0, 0.0, 0.0]}
cable: {include: ../cables/paper.yaml}
vehicle: {include: ../vehicles/table1.yaml}
actuator: {include: ../actuator_paper.yaml}
reel:
  profile: ramp
  min_length_m: 0.5
  max_length_m: 60.0
  start_s: 0.5
  rate_max_mps: -1.9        # a quarter of Case 2's 7.6 m/s; 26 * 1.9 = 49.4 m reeled in
  ramp_s: 8.0
  ramp_down_start_s: 28.0
  end_s: 32.0
sim: {duration_s: 39.5, plant_dt_s: 0.002, integrator: rk4, control_rate_hz: 100.0}
trim: {by: cable_angles, phi_t_deg: 0.0, theta_t_deg: 45.0}   # ASSUMPTION: trim point below/behind P (as Case 2)
controls: {mode: autopilot}
perturbation: {body_rates_radps: [0.0, 0.0, 0.1], at_s: 0.4}
sensors: {include: ../sensors_nominal.yaml}
autopilot:
  include: ../autopilot_paper.yaml
  roll: {compensator: unity}
  mission:
    - {t_s: 0.0, mode: scas, nz_cmd_mps2: -9.80665}
record: {cable_rate_hz: 50.0}
