# The free vehicle (no cable) in steady level flight at 100 m/s, sea level: the condition the
# SCAS of Sec. III was synthesised for. Included by the Fig. 5 and Fig. 7 scenarios.
name: free_flight_base
description: Free vehicle, level flight, SCAS only.
atmosphere: {temperature_offset_K: 0.0}   # ISA standard day at the tug's altitude (docs/physics.md "Air")
tug: {include: ../tugs/generic_tug.yaml, initial_altitude_m: 0.0}   # the paper's sea level (Table 1), for the tug and the air; sets the airspeed (100 m/s) and start point
flow: {model: uniform, wind_ned_mps: [0.0, 0.0, 0.0]}
cable: {include: ../cables/paper.yaml, attached: false, n_segments: 1, length_m: 1.0}
vehicle: {include: ../vehicles/table1.yaml, thrust_N: 79.38}   # ASSUMPTION thrust = CD0 q S: level flight at constant speed
actuator: {include: ../actuator_paper.yaml}
reel: {profile: hold, min_length_m: 0.5, max_length_m: 2.0}
sim: {duration_s: 6.0, plant_dt_s: 0.002, integrator: rk4, control_rate_hz: 100.0}
trim: {by: free_flight}
controls: {mode: autopilot}
sensors: {include: ../sensors_nominal.yaml}
autopilot:
  include: ../autopilot_paper.yaml
  trim_table: null          # no cable: the trim is the free-flight trim the runner passes in
  mission:
    - {t_s: 0.0, mode: scas, nz_cmd_mps2: -9.80665}   # 1 g: the free-flight trim has theta = 0 (thrust cancels the axial force), N_z = -g
