# A flight computer's first try (under a minute in lockstep): does it speak the contract
# (docs/interfaces.md) - every tick answered in time, no rejected or clamped command - and keep
# the towed vehicle sane for a few seconds? Not a test of control quality (config/suites/paper.yaml).
#   tow-sil test config/suites/smoke.yaml --autopilot external --fc-cmd "python my_fc.py" --junit smoke.xml
name: smoke
description: Contract and sanity checks of a flight computer on two short runs (trim hold with a yaw kick, start of Case 1).
expect:                     # every case: the contract
    - {id: every_tick_answered, signal: failsafe_ticks, equals: 0, note: "a command for every tick within network.lockstep_timeout_s"}
    - {id: no_missed_deadlines, signal: missed_deadlines, equals: 0}
    - {id: no_rejected_commands, signal: rejected_commands, equals: 0, note: "names, lengths, finite values, stamps (interfaces.md 6.2)"}
    - {id: no_clamped_commands, signal: clamped_commands, equals: 0, note: "every deflection inside actuator.max_deflection_rad"}
cases:
  - name: trim_hold
    scenario: ../scenarios/case2_retrieval.yaml
    description: 5 s at the trim on the 50 m cable (reel held), with the 0.1 rad/s yaw-rate kick at 0.4 s
    set: {reel.profile: hold, sim.duration_s: 5.0}
    expect:
      - {id: roll_rate_bounded, signal: p_deg_s, within: [-30.0, 30.0]}
      - {id: pitch_rate_bounded, signal: q_deg_s, within: [-30.0, 30.0]}
      - {id: yaw_rate_bounded, signal: r_deg_s, within: [-30.0, 30.0]}
      - {id: stays_behind_p, signal: phi_t_sensed_deg, within: [-10.0, 10.0]}
  - name: case1_start
    scenario: ../scenarios/case1_lateral_maneuver.yaml
    description: the first 4 s of Case 1 (the maneuver command comes at 2 s); the scenario's later criteria are skipped
    set: {sim.duration_s: 4.0}
    expect:
      - {id: roll_bounded, signal: roll_deg, within: [-45.0, 45.0]}
