# The paper's results (README "What it reproduces"): one case per shipped scenario. The numbers
# live in each scenario's expect: section; this suite adds the run's health counters (a flight
# computer that misses ticks or sends bad commands fails here even if the physics looks right).
#   tow-sil test config/suites/paper.yaml --mode headless --jobs 2
#   tow-sil test config/suites/paper.yaml --autopilot external --fc-cmd "python my_fc.py" --junit results.xml
name: paper
description: Cochran et al. (1992) results on the shipped scenarios - Fig. 5, Fig. 7, Case 1, Case 2 SCAS on and off, deployment, tug turn, vortex trim.
expect:                     # every case
  - {id: no_failsafe, signal: failsafe_ticks, equals: 0}
  - {id: no_rejected_commands, signal: rejected_commands, equals: 0}
  - {id: no_missed_deadlines, signal: missed_deadlines, equals: 0}
cases:
  - {name: fig5a_roll_disturbance, scenario: ../scenarios/roll_disturbance.yaml}
  - {name: fig5b_roll_sensor_offset, scenario: ../scenarios/roll_sensor_offset.yaml}
  - {name: fig7_nz_step, scenario: ../scenarios/pitch_accel_step.yaml}
  - {name: case1_lateral_maneuver, scenario: ../scenarios/case1_lateral_maneuver.yaml}
  - {name: case2_retrieval_scas_on, scenario: ../scenarios/case2_retrieval.yaml}
  - {name: case2_retrieval_scas_off, scenario: ../scenarios/case2_retrieval_scas_off.yaml}
  - {name: deployment, scenario: ../scenarios/deployment.yaml}
  - {name: tug_turn, scenario: ../scenarios/tug_turn.yaml}
  - {name: vortex_trim, scenario: ../scenarios/vortex_trim.yaml}
  - name: vortex_trim_hold
    scenario: ../scenarios/vortex_trim.yaml
    description: controls held at the wake trim, 0.05 rad/s yaw perturbation - stays near the trim (the paper's c.g. wake; with the wake across the span the fixed-control vehicle rolls over, Phi_T 26 deg in 8 s, docs/autopilot.md)
    set: {controls.mode: trim, sim.duration_s: 8.0, vehicle.wake_strip_points: 1}
    expect:
      - {id: phi_t_near_trim, signal: phi_t_sensed_deg, within: [85.0, 95.0]}
