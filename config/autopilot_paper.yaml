# The paper's autopilot (Sec. III, Tables 2 and 3). Values not in the paper are ASSUMPTIONS
# labelled in tow_autopilot/core/config.py and docs/autopilot.md.
rate_hz: 100.0
discretization: tustin
trim_speed_mps: 100.0
trim_table: trim_tables/paper_vehicle_50m.json
roll: {compensator: lag_lead}
pitch: {K1: 3.5, K2_radps: 0.2857, K3: 35.0, K_acc: -0.1}
yaw: {K1: 3.5, K2_radps: 0.2857, K3: 35.0, K_acc: 0.1}
washout_tau_s: 1.0        # ASSUMPTION
# command limits = the paper actuator's position limits (config/actuator_paper.yaml): the aileron's
# 2.554 deg gives D = 27.3 N m (Sec. III); elevator and rudder keep the 0.35 rad default (ASSUMPTION)
limits: {aileron_max_rad: 0.04458}
phase_in_s: 2.0           # ASSUMPTION
stationkeeping:
  K_PhiT_rad_per_rad: 0.15        # ASSUMPTION (paper gives no value): tuned on Case 1
  K_T_rad_per_N: 4.0e-4           # ASSUMPTION (paper gives no value): with the integral below; 2e-4 before it
  azimuth_source: measured
  # ASSUMPTION, an extension of the paper's proportional law (docs/autopilot.md): integral
  # action for a steady side load (tug turn) and filtered derivative damping of the cable mode.
  K_PhiT_i_rad_per_rad_s: 0.3
  K_PhiT_d_rad_per_radps: 0.3
  derivative_filter_s: 0.2
  integral_limit_rad: 0.25
  # ASSUMPTION, an extension of the paper's proportional tension law (docs/autopilot.md): integral
  # action on e_T = T* - T. The P law alone left T = 390 N vs T* = 246 N after deployment
  # (Theta_T 59.3 deg vs 45): the washed-out pitch SCAS holds a steady -3 deg elevator offset that
  # K_T e_T had to carry. Integrates only after the phase-in (g = 1); reset with the azimuth one.
  K_T_i_rad_per_N_s: 1.5e-4       # integral time K_T / K_T_i = 2.7 s
  tension_integral_limit_rad: 0.2  # 0.1 before issue 16: the unilateral n = 20 deployment sat at the clamp (Theta_T 47.5 deg)
  # The flutter limits of the SKA (tension_error_limit_below_N / _above_N, derivative_limit_rad;
  # docs/autopilot.md, "Slack-cable deployment") stay off here (0 = no limit): they change Case 1
  # (Phi_T peak 50.1 -> 54.0 deg). config/scenarios/deployment_slack.yaml turns them on.
initial_mode: scas
