# The shipped fault scenarios (config/scenarios/faults_*.yaml, docs/faults.md: each scenario's
# expect: says what still holds under its fault), then Case 1 under four single sensor faults:
# the autopilot must still meet Case 1's criteria and answer every tick with a valid command.
# Measured headless (tow-sil test config/suites/faults.yaml --mode headless): all pass; the four
# Case 1 variants: Phi_T after 12 s within 42.25-47.65 deg (nominal Case 1: 42.25-47.14).
# Not shipped as cases: a stuck rudder (from 3 s: Phi_T only reaches -0.01 .. 10.9 deg after 12 s,
# no lateral maneuver without the rudder), and an aileron at half effectiveness (Phi_T 42.25-47.14,
# as nominal: the roll SCAS needs little aileron in Case 1).
name: faults
description: The fault scenarios (vertical-gyro bias, stuck aileron, elevator hardover, tension dropout, reel jam, cable break) and Case 1 with a vertical-gyro roll bias, a cable-angle dropout, NaN rate-gyro readings, tension-sensor noise.
expect:                     # every case
  - {id: no_failsafe, signal: failsafe_ticks, equals: 0}
  - {id: no_rejected_commands, signal: rejected_commands, equals: 0, note: "no NaN or malformed command although an input was NaN/missing"}
  - {id: no_missed_deadlines, signal: missed_deadlines, equals: 0}
cases:
  - {name: faults_vertical_gyro_bias, scenario: ../scenarios/faults_vertical_gyro_bias.yaml}
  - {name: faults_aileron_stuck, scenario: ../scenarios/faults_aileron_stuck.yaml}
  - {name: faults_elevator_hardover, scenario: ../scenarios/faults_elevator_hardover.yaml}
  - {name: faults_tension_dropout, scenario: ../scenarios/faults_tension_dropout.yaml}
  - {name: faults_reel_jam, scenario: ../scenarios/faults_reel_jam.yaml}
  - {name: faults_cable_break, scenario: ../scenarios/faults_cable_break.yaml}
  - name: vg_roll_bias
    scenario: ../scenarios/case1_lateral_maneuver.yaml
    description: vertical gyro reads phi 1 deg too high from 1 s (Fig. 5b's offset, during Case 1)
    faults: [{id: vg, target: sensors.vertical_gyro, kind: bias, axis: phi, value: 0.0175, start_s: 1.0}]
  - name: cable_angle_dropout
    scenario: ../scenarios/case1_lateral_maneuver.yaml
    description: no cable-angle message for 0.5 s in the middle of the 4 s maneuver
    faults: [{id: ca, target: sensors.cable_angle, kind: dropout, start_s: 4.0, end_s: 4.5}]
  - name: gyro_nan
    scenario: ../scenarios/case1_lateral_maneuver.yaml
    description: the rate gyro reads NaN for 0.2 s during the maneuver
    faults: [{id: gn, target: sensors.imu.gyro, kind: nan, start_s: 5.0, end_s: 5.2}]
  - name: tension_noise
    scenario: ../scenarios/case1_lateral_maneuver.yaml
    description: 5 N white noise on each axis of the tension sensor
    faults: [{id: tn, target: sensors.tension, kind: noise, sigma: 5.0, start_s: 0.0}]
