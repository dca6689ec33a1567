name: tug_turn
description: >
  Tug maneuver: straight and level at 100 m/s, then a 3 s transition into a level coordinated
  turn to the right at 2 deg/s (bank ~19.6 deg); the vehicle stationkeeps at Phi_T = 0,
  Theta_T = 45 deg on 50 m of cable. The cable angles are in the tug-fixed axes (docs/interfaces.md
  section 3): in the turn Phi_T = 0 is the tug's banked plane of symmetry, about 12 m out of the
  turn from the vertical below P (a cable straight down would read Phi_T = -19.6 deg).
atmosphere: {temperature_offset_K: 0.0}   # ISA standard day at the tug's altitude (docs/physics.md "Air")
tug:
  include: ../tugs/generic_tug.yaml
  initial_altitude_m: 0.0            # the paper's sea level (Table 1), for the tug and the air
  maneuvers:
    - {t_start_s: 2.0, kind: turn, turn_rate_dps: 2.0, transition_s: 3.0}
flow: {model: uniform, wind_ned_mps: [0.0, 0.0, 0.0]}
cable: {include: ../cables/paper.yaml}
vehicle: {include: ../vehicles/table1.yaml}
actuator: {include: ../actuator_paper.yaml}
reel: {profile: hold, min_length_m: 0.5, max_length_m: 200.0}
sim: {duration_s: 30.0, plant_dt_s: 0.002, integrator: rk4, control_rate_hz: 100.0}
trim: {by: cable_angles, phi_t_deg: 0.0, theta_t_deg: 45.0}
controls: {mode: autopilot}
sensors: {include: ../sensors_nominal.yaml}
autopilot:
  include: ../autopilot_paper.yaml
  roll: {compensator: unity}
  mission:
    - {t_s: 0.0, mode: stationkeep, phi_t_deg: 0.0, theta_t_deg: 45.0}
record: {cable_rate_hz: 20.0}

# Pass/fail criteria (docs/verdict.md): the 2 deg/s turn pushes the vehicle outwards, the SKA brings it back.
expect:
  - {id: phi_t_held_after_15s, signal: phi_t_sensed_deg, from_s: 15.0, within: [-5.0, 5.0]}
