name: deployment_slack
description: >
  Deployment (as deployment.yaml: 0.6 m -> 50 m with the Sec. IV ramp profile, peak +7.6 m/s,
  8 s, SCAS during the pay-out, stationkeeping at Phi_T = 0, Theta_T = 45 deg from t = 10 s) with
  the slack-capable cable (cable.tension_model: unilateral): a real cable cannot push, and this
  pay-out outruns the vehicle's drag, so the cable goes slack and arrives crumpled; the chain then
  fluttered with the midpoint drag lumping at these 5 m segments (an artefact of that lumping at
  coarse n; docs/physics.md "Flutter of a crumpled cable"); with the paper's lumping the paper's SKA
  settles without the flutter limits, which this scenario therefore no longer sets (they stay
  available, docs/autopilot.md "Slack-cable deployment"). 45 s.
atmosphere: {temperature_offset_K: 0.0}   # ISA standard day at the tug's altitude (docs/physics.md "Air")
tug: {include: ../tugs/generic_tug.yaml, initial_altitude_m: 0.0}   # the paper's sea level (Table 1), for the tug and the air
flow: {model: uniform, wind_ned_mps: [0.0, 0.0, 0.0]}
cable: {include: ../cables/paper.yaml, length_m: 0.6, n_segments: 1, deploy_segment_length_m: 5.0, tension_model: unilateral}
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
sim: {duration_s: 45.0, plant_dt_s: 0.002, integrator: rk4, control_rate_hz: 100.0}   # the slack-cable arrival settles by ~27 s in the nominal run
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

# Pass/fail criteria (docs/verdict.md): the slack pay-out's tension stays bounded. Settling is not
# a criterion of this one run (a slack arrival is sensitive to the last bits); tests/test_paper_cases.py
# asserts it over eight engagement times (peak < 1.5 kN, Theta_T within 2 deg of 45 after 35 s).
expect:
  - {id: ends_at_50m, signal: reel_length_m, final: [49.999999, 50.000001]}
  - {id: tension_bounded, signal: tension_sensed_N, from_s: 10.0, max: 5000.0}
