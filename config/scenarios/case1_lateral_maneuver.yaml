name: case1_lateral_maneuver
description: >
  Case 1 of Sec. IV: the vehicle is moved from its trim to the rear of and beneath the tow point
  (Phi_T = 0) to the position 45 deg clockwise as seen from behind the tug (Phi_T = 45 deg):
  4 s maneuver (MA, Eq. 21), 2 s settling, 4 s stationkeeping (SKA), then 8 s more.
  Sec. IV runs: pitch and yaw SCAS of Sec. III, roll SCAS with G_c1 = 1, linear aerodynamics.
atmosphere: {temperature_offset_K: 0.0}   # ISA standard day at the tug's altitude (docs/physics.md "Air")
tug: {include: ../tugs/generic_tug.yaml, initial_altitude_m: 0.0}   # the paper's sea level (Table 1), for the tug and the air
flow: {model: uniform, wind_ned_mps: [0.0, 0.0, 0.0]}
cable: {include: ../cables/paper.yaml}
vehicle: {include: ../vehicles/table1.yaml}
actuator: {include: ../actuator_paper.yaml}
reel: {profile: hold, min_length_m: 0.5, max_length_m: 200.0}
sim: {duration_s: 20.0, plant_dt_s: 0.002, integrator: rk4, control_rate_hz: 100.0}
trim: {by: cable_angles, phi_t_deg: 0.0, theta_t_deg: 45.0}   # ASSUMPTION: Theta_T of the start point (not given)
controls: {mode: autopilot}
sensors: {include: ../sensors_nominal.yaml}
autopilot:
  include: ../autopilot_paper.yaml
  roll: {compensator: unity}          # Sec. IV: "we took G_c1(s) = 1"
  mission:
    - {t_s: 0.0, mode: stationkeep, phi_t_deg: 0.0, theta_t_deg: 45.0}
    - {t_s: 2.0, mode: maneuver, phi_t_deg: 45.0, theta_t_deg: 45.0, maneuver_time_s: 4.0, delay_s: 0.0}
record: {cable_rate_hz: 20.0}
# Pass/fail criteria (docs/verdict.md): the paper's result "Phi_T to 45 deg +- 5 deg in ~12 s";
# tests/test_paper_cases.py and config/suites/paper.yaml evaluate these, nothing repeats them.
expect:
  - {id: starts_behind_p, signal: phi_t_deg, to_s: 2.0, within: [-0.5, 0.5], note: "trim below/behind P (Phi_T = 0) until the maneuver"}
  - {id: phi_t_45_by_12s, signal: phi_t_deg, from_s: 12.0, within: [40.0, 50.0], note: "Sec. IV Case 1: Phi_T to 45 +- 5 deg in about 12 s"}
  - {id: phi_t_sensed_45_by_12s, signal: phi_t_sensed_deg, from_s: 12.0, within: [40.0, 50.0]}
  - {id: on_the_cable_sphere, signal: vehicle_distance_p_m, max: 50.0000001, note: "the vehicle never leaves the 50 m cable's reach around P"}
