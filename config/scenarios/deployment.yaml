name: deployment
description: >
  Deployment, the reverse of Case 2: from 0.6 m to 50 m with the Sec. IV ramp profile
  (peak +7.6 m/s, 8 s), SCAS on during the deployment, then stationkeeping at the trim point
  below/behind P (Phi_T = 0, Theta_T = 45 deg) on the full cable.
atmosphere: {temperature_offset_K: 0.0}   # ISA standard day at the tug's altitude (docs/physics.md "Air")
tug: {include: ../tugs/generic_tug.yaml, initial_altitude_m: 0.0}   # the paper's sea level (Table 1), for the tug and the air
flow: {model: uniform, wind_ned_mps: [0.0, 0.0, 0.0]}
cable: {include: ../cables/paper.yaml, length_m: 0.6, n_segments: 1, deploy_segment_length_m: 5.0}
vehicle: {include: ../vehicles/table1.yaml}
actuator: {include: ../actuator_paper.yaml}
reel:
  profile: ramp
  min_length_m: 0.5
  max_length_m: 60.0
  start_s: 1.0
  rate_max_mps: 7.6         # 6.5 * 7.6 = 49.4 m paid out: 0.6 m -> 50 m in 8 s
  ramp_s: 2.0
  ramp_down_start_s: 7.0
  end_s: 8.0
sim: {duration_s: 30.0, plant_dt_s: 0.002, integrator: rk4, control_rate_hz: 100.0}   # 30 s (was 24): 6 s of stationkeeping past the t = 24 s settling goal are checked
trim: {by: cable_angles, phi_t_deg: 0.0, theta_t_deg: 45.0}
controls: {mode: autopilot}
sensors: {include: ../sensors_nominal.yaml}
autopilot:
  include: ../autopilot_paper.yaml
  roll: {compensator: unity}
  mission:
    - {t_s: 0.0, mode: scas, nz_cmd_mps2: -9.80665}            # SCAS only while the cable pays out
    - {t_s: 10.0, mode: stationkeep, phi_t_deg: 0.0, theta_t_deg: 45.0}
perturbation: {body_rates_radps: [0.0, 0.0, 0.1], at_s: 0.5}   # a lateral disturbance, so that stationkeeping has work to do
record: {cable_rate_hz: 20.0}

# Pass/fail criteria (docs/verdict.md): pay-out 0.6 -> 50 m, stationkept at Theta_T = 45 deg within
# 2 deg from 24 s with the tension at the trim table's T* (246.2 N, +-5 %), Phi_T held.
expect:
  - {id: starts_at_0.6m, signal: reel_length_m, to_s: 0.1, within: [0.599999, 0.600001]}
  - {id: ends_at_50m, signal: reel_length_m, final: [49.999999, 50.000001]}
  - {id: phi_t_stationkept, signal: phi_t_sensed_deg, from_s: 10.0, within: [-1.0, 1.0]}
  - {id: theta_t_45_from_24s, signal: theta_t_sensed_deg, from_s: 24.0, within: [43.0, 47.0], note: "SKA: Theta_T within 2 deg of 45 from 24 s"}
  - {id: tension_at_t_star, signal: tension_sensed_N, from_s: 24.0, within: [305.4, 337.5], note: "T* +- 5 % of the trim table (321.5 N at Phi_T = 0, Theta_T = 45 deg in the tug-fixed axes; the paper's drag lumping)"}
