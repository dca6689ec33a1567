# Sec. V: a small model on a tether in a wind tunnel (Fig. 13), for `tow-sil stability-boundary`.
#
# "Wind speed" = the tow point P moving at tug.speed_mps through still air: the Galilean
# equivalent of a model tethered to a fixed point in a tunnel of that speed (uniform flow, no
# tunnel walls, no wake).  stability-boundary overrides tug.speed_mps and cable.length_m per
# case; the values below are one example case.  The model has no control surfaces: its
# equilibrium is the passive one (pitch attitude from the balance of the aerodynamic and the
# tether moments, tow_sim.stability.passive_equilibrium): `trim: {by: passive}`, which
# `tow-sil trim` and `tow-sil run` use too.  See docs/stability.md.
name: stability_model
description: Tethered wind-tunnel model of Sec. V, surfaces fixed at zero, tether held (n = 5).
atmosphere: {temperature_offset_K: 0.0}   # ASSUMPTION a sea-level tunnel, ISA standard day (the air is at the tug's altitude)
tug:
  include: ../tugs/generic_tug.yaml  # tug mass/span only feed the wake model, unused (uniform flow)
  speed_mps: 15.0                    # example case; set per case by stability-boundary
  initial_altitude_m: 0.0            # sea level: sets the air (docs/physics.md "Air"); the flow is uniform
  tow_point_body_m: [0.0, 0.0, 0.0]  # the tunnel's fixed tether point; in steady straight flight only P matters
  angle_of_attack_deg: 0.0           # irrelevant for a fixed tow point
flow: {model: uniform, wind_ned_mps: [0.0, 0.0, 0.0]}
cable: {include: ../cables/tether.yaml}
vehicle: {include: ../vehicles/tethered_model.yaml}
actuator: {include: ../actuator_paper.yaml}   # not driven: the surfaces stay at zero
reel: {profile: hold, min_length_m: 0.1, max_length_m: 20.0}
# RK4 needs |lambda| dt < 2.8: the stiffest mode is the tether's string mode, ~960 rad/s at
# L = 0.6 m and 45 m/s (|lambda| dt = 1.9); shorter tethers or higher speeds need a smaller step.
sim: {duration_s: 60.0, plant_dt_s: 0.002, integrator: rk4, control_rate_hz: 100.0}
trim: {by: passive}
controls: {mode: fixed, fixed_rad: [0.0, 0.0, 0.0]}
