name: case2_retrieval
description: >
  Case 2 of Sec. IV, SCAS on: trim at 100 m/s on 50 m of cable (vehicle below/behind P), a
  0.1 rad/s yaw-rate perturbation just before retrieval, retrieval 50 m -> 0.6 m in 8 s with the
  Sec. IV profile (cosine ramp-up 0-2 s, constant to 7 s, cosine ramp-down ending at 8 s; peak
  7.6 m/s, NOTES.md), then 7 s more at 0.6 m. The SCAS off variant: case2_retrieval_scas_off.yaml
  or --set controls.mode=trim (surfaces held at the trim deflections).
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
  start_s: 0.5              # the perturbation is put in just before retrieval begins
  rate_max_mps: -7.6        # 6.5 * 7.6 = 49.4 m reeled in (NOTES.md)
  ramp_s: 2.0
  ramp_down_start_s: 7.0
  end_s: 8.0
sim: {duration_s: 15.5, plant_dt_s: 0.002, integrator: rk4, control_rate_hz: 100.0}
trim: {by: cable_angles, phi_t_deg: 0.0, theta_t_deg: 45.0}   # ASSUMPTION: trim point below/behind P
controls: {mode: autopilot}
perturbation: {body_rates_radps: [0.0, 0.0, 0.1], at_s: 0.4}
sensors: {include: ../sensors_nominal.yaml}
autopilot:
  include: ../autopilot_paper.yaml
  roll: {compensator: unity}          # Sec. IV: "we took G_c1(s) = 1"
  mission:
    # SCAS on: roll, pitch and yaw SCAS holding phi = 0, N_z = -g (1 g, the steady state on the
    # cable), N_y = 0, about the trim deflections. The stationkeeping autopilot is not used:
    # its 50 m trim tables do not hold on the shortening cable (see docs/autopilot.md).
    - {t_s: 0.0, mode: scas, nz_cmd_mps2: -9.80665}
record: {cable_rate_hz: 50.0}

# Pass/fail criteria (docs/verdict.md): with the SCAS on, the yaw rate decays after the reel stops
# (the 0.1 rad/s perturbation below 0.05 rad/s); the reel profile as in case2_retrieval_scas_off.
expect:
  - {id: starts_at_50m, signal: reel_length_m, to_s: 0.5, within: [49.999999, 50.000001]}
  - {id: at_0.6m_after_8s, signal: reel_length_m, from_s: 8.5, within: [0.599999, 0.600001]}
  - {id: yaw_rate_decays, signal: r_deg_s, from_s: 12.5, within: [-2.8648, 2.8648], note: "Case 2, SCAS on: the yaw oscillation decays (0.05 rad/s)"}
