name: towed_trim
description: Straight and level tow at 100 m/s, 50 m cable, vehicle trimmed at alpha = 1 deg, controls held at trim.
atmosphere: {temperature_offset_K: 0.0}   # ISA standard day at the tug's altitude (docs/physics.md "Air")
tug: {include: ../tugs/generic_tug.yaml, initial_altitude_m: 0.0}
flow: {model: uniform, wind_ned_mps: [0.0, 0.0, 0.0]}
cable: {include: ../cables/paper.yaml}
vehicle: {include: ../vehicles/table1.yaml}
actuator: {include: ../actuator_paper.yaml}
reel: {profile: hold, min_length_m: 0.5, max_length_m: 200.0}
sim: {duration_s: 10.0, plant_dt_s: 0.002, integrator: rk4, control_rate_hz: 100.0}
trim: {by: angles, alpha_deg: 1.0, beta_deg: 0.0}
controls: {mode: trim}
