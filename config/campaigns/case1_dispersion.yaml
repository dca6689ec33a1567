# Case 1 (Sec. IV, the 45 deg lateral maneuver) over a dispersed vehicle, sensors and wind.
# Run: tow-sil campaign config/campaigns/case1_dispersion.yaml --out runs/case1_dispersion
# Every tolerance below is an ASSUMPTION (the paper gives none): one standard deviation of what a
# wind-tunnel-derived derivative set, a weighed and swung model, and the Sec. III sensors could
# plausibly be off by. docs/campaigns.md lists them.
name: case1_dispersion
description: >
  Case 1 over 100 dispersed vehicles: mass, inertias, every aerodynamic derivative of Table 1 and
  the pitch/yaw-symmetric ones dispersed independently, rate-gyro and accelerometer biases and
  noise, vertical-gyro offset (the paper's 1 deg maximum), tension and cable-angle sensor noise,
  a steady wind. Ideal sensors and still air in the base scenario; a run's seed drives the noise.
base: ../scenarios/case1_lateral_maneuver.yaml
runs: 100
seed: 1
dispersions:
  # mass and inertias: weighed / swung model (ASSUMPTION: 2 %, 5 % one sigma)
  vehicle.mass_kg: {dist: normal, sd_rel: 0.02}
  vehicle.inertia_kg_m2[0]: {dist: normal, sd_rel: 0.05}
  vehicle.inertia_kg_m2[1]: {dist: normal, sd_rel: 0.05}
  vehicle.inertia_kg_m2[2]: {dist: normal, sd_rel: 0.05}
  # static derivatives and control power: 10 % one sigma, damping derivatives 20 % (ASSUMPTION;
  # a sign change is 5-10 sigma away)
  vehicle.CL_alpha: {dist: normal, sd_rel: 0.10}
  vehicle.Cm_alpha: {dist: normal, sd_rel: 0.10}
  vehicle.Cm_q: {dist: normal, sd_rel: 0.20}
  vehicle.CL_de: {dist: normal, sd_rel: 0.10}
  vehicle.Cm_de: {dist: normal, sd_rel: 0.10}
  vehicle.Cl_p: {dist: normal, sd_rel: 0.20}
  vehicle.Cl_da: {dist: normal, sd_rel: 0.10}
  vehicle.CY_beta: {dist: normal, sd_rel: 0.10}
  vehicle.Cn_beta: {dist: normal, sd_rel: 0.10}
  vehicle.Cn_r: {dist: normal, sd_rel: 0.20}
  vehicle.CY_dr: {dist: normal, sd_rel: 0.10}
  vehicle.Cn_dr: {dist: normal, sd_rel: 0.10}
  # sensors (ASSUMPTION: tactical-grade rate gyro and accelerometer; the paper's 1 deg VG offset)
  sensors.rate_gyro.bias_radps[0]: {dist: normal, mean: 0.0, sd: 0.0017}     # 0.1 deg/s
  sensors.rate_gyro.bias_radps[1]: {dist: normal, mean: 0.0, sd: 0.0017}
  sensors.rate_gyro.bias_radps[2]: {dist: normal, mean: 0.0, sd: 0.0017}
  sensors.rate_gyro.noise_std_radps: {dist: uniform, low: 0.0, high: 0.002}
  sensors.accelerometer.bias_mps2[1]: {dist: normal, mean: 0.0, sd: 0.05}
  sensors.accelerometer.bias_mps2[2]: {dist: normal, mean: 0.0, sd: 0.05}
  sensors.accelerometer.noise_std_mps2: {dist: uniform, low: 0.0, high: 0.1}
  sensors.vertical_gyro.offset_rad: {dist: uniform, low: -0.01745, high: 0.01745}
  sensors.tension.noise_std_N: {dist: uniform, low: 0.0, high: 5.0}
  sensors.cable_angle.noise_std_rad: {dist: uniform, low: 0.0, high: 0.005}
  # steady wind (ASSUMPTION: 2 m/s horizontal, 0.5 m/s vertical one sigma, at most 3 sigma)
  flow.wind_ned_mps[0]: {dist: truncnormal, mean: 0.0, sd: 2.0, low: -6.0, high: 6.0}
  flow.wind_ned_mps[1]: {dist: truncnormal, mean: 0.0, sd: 2.0, low: -6.0, high: 6.0}
  flow.wind_ned_mps[2]: {dist: truncnormal, mean: 0.0, sd: 0.5, low: -1.5, high: 1.5}
# criteria: the scenario's own expect: (Case 1 of Sec. IV: Phi_T 45 +- 5 deg from 12 s, truth and
# sensed; the vehicle stays on the 50 m sphere), plus the cable load
expect:
  - {id: tension_below_1kN, signal: tension_tug_N, max: 1000.0, note: "ASSUMPTION: a load limit for the dispersed runs"}
metrics: [phi_t_within_s, phi_t_entry_s, phi_t_overshoot_deg, phi_t_final_error_deg, final_theta_t_deg,
          peak_tension_tug_N, max_cmd_aileron_deg, max_cmd_elevator_deg, max_cmd_rudder_deg]
keep_bags: failed
timeout_s: 120
