# Fig. 7: normal (z-axis) acceleration response of the free vehicle to a step command of the
# pitch SCAS (Table 3): -1 m/s^2 more normal specific force (a pull-up) at t = 1 s.
include: free_flight_base.yaml
name: pitch_accel_step
description: Fig. 7 - step of -1 m/s^2 in the commanded normal acceleration N_z at t = 1 s, pitch SCAS.
sim: {duration_s: 12.0}
autopilot:
  mission:
    - {t_s: 0.0, mode: scas, nz_cmd_mps2: -9.80665}
    - {t_s: 1.0, mode: scas, nz_cmd_mps2: -10.80665}

# Pass/fail criteria (docs/verdict.md): the accelerometer follows the -1 m/s^2 step with zero
# steady-state error (Fig. 7); the linear design gives 0.88 s rise (test_autopilot_pitch_fig7.py),
# the free nonlinear vehicle in a sustained pull-up settles slower.
expect:
  - {id: zero_steady_state_error, signal: f_z_sensed_mps2, from_s: 10.0, to_s: 12.0, within: [-10.85665, -10.75665], note: "Fig. 7: within 5 % of the step of the command"}
  - {id: rise_time, signal: f_z_sensed_mps2, from_s: 1.0, rise_time_max_s: 1.5, step_from: -9.80665, step_to: -10.80665}
  - {id: overshoot, signal: f_z_sensed_mps2, from_s: 1.0, overshoot_max_pct: 25.0, step_from: -9.80665, step_to: -10.80665}
  - {id: settles_5pct, signal: f_z_sensed_mps2, settles: {target: -10.80665, tol: 0.05, by_s: 9.0}}
