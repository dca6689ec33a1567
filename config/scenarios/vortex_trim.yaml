name: vortex_trim
description: >
  Equilibrium and stationkeeping in the tug's wake (nonuniform flowfield, Sec. IV 1a): 20 m of
  cable, the vehicle trimmed at Phi_T = 90 deg, Theta_T = 35 deg, i.e. out to the left of the
  tow point, about 2 m from the left wing-tip vortex where the wake induces about 4 m/s (a
  vehicle closer to the core, e.g. Phi_T = 100, Theta_T = 45 deg, is not stable on fixed trim). The trim tables are made in the same wake (tow-sil trim-table on this file).
atmosphere: {temperature_offset_K: 0.0}   # ISA standard day at the tug's altitude (docs/physics.md "Air")
tug: {include: ../tugs/generic_tug.yaml, initial_altitude_m: 0.0}   # the paper's sea level (Table 1), for the tug and the air
flow: {model: wake, wind_ned_mps: [0.0, 0.0, 0.0], wake_core_radius_m: 0.5}   # ASSUMPTION core radius ~3 % of span
cable: {include: ../cables/paper.yaml, length_m: 20.0, n_segments: 8}
# beyond the paper: the wake sampled at 9 stations across the wing span (docs/physics.md 'Wake across
# the span'), so the vortex's upwash gradient rolls the vehicle (trim aileron -1.29 deg here, 0 at the c.g.)
vehicle: {include: ../vehicles/table1.yaml, wake_strip_points: 9,
          wing_span_m: 0.6}   # ASSUMPTION tip-to-tip span of the aileron wing pair: Table 1 gives none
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
  # The Theta_T (tension) loop is on, P + I as shipped (K_T = 4e-4 rad/N, K_T_i = 1.5e-4 rad/(N s)).
  # KNOWN LIMITATION: near the vortex the PID azimuth extension destabilises Theta_T (measured:
  # Theta_T -> 27-30 deg in 12 s; docs/autopilot.md); the paper's proportional azimuth law alone is used.
  stationkeeping: {K_PhiT_i_rad_per_rad_s: 0.0, K_PhiT_d_rad_per_radps: 0.0}
  mission:
    - {t_s: 0.0, mode: stationkeep, phi_t_deg: 90.0, theta_t_deg: 35.0}
record: {cable_rate_hz: 20.0}

# Pass/fail criteria (docs/verdict.md): stationkeeping in the tug's wake holds the (90, 35) deg trim
# through the 0.05 rad/s yaw kick (measured: Phi_T 89.92-90.03 deg, Theta_T 34.70-35.13 deg in 12 s).
expect:
  - {id: phi_t_near_90, signal: phi_t_sensed_deg, within: [88.0, 92.0]}
  - {id: theta_t_near_35, signal: theta_t_sensed_deg, within: [33.0, 37.0]}
