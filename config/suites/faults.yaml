# Case 1 under single sensor faults (issue 12's faults: entries, docs in tow_sim.core.faults): the
# autopilot must still meet Case 1's criteria (the scenario's expect:) and answer every tick with
# a valid command. Measured headless (tow-sil test config/suites/faults.yaml --mode headless):
# Phi_T after 12 s within 42.99-46.82 deg in all four (nominal 43.00-46.09).
# Not shipped as cases: a stuck rudder (from 3 s the vehicle swings round P, Phi_T -211 .. -414 deg
# after 12 s: no lateral control), and an aileron at half effectiveness (no visible effect: the
# roll SCAS uses ~1e-5 rad of aileron in Case 1).
name: faults
description: Case 1 with a vertical-gyro roll bias, a cable-angle dropout, NaN rate-gyro readings, tension-sensor noise.
expect:                     # every case
  - {id: no_failsafe, signal: failsafe_ticks, equals: 0}
  - {id: no_rejected_commands, signal: rejected_commands, equals: 0, note: "no NaN or malformed command although an input was NaN/missing"}
  - {id: no_missed_deadlines, signal: missed_deadlines, equals: 0}
cases:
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
