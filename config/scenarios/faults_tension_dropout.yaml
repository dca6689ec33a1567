# Case 1 with the tension load cell silent for 4 s while the SKA stationkeeps at Phi_T = 45 deg
# (from t = 8 s; the maneuver ended at 6 s): /tow/sensors/tension is not published, the
# autopilot holds the last tension it received.
include: case1_lateral_maneuver.yaml
name: faults_tension_dropout
description: Case 1; tension sensor dropout 8-12 s during stationkeeping at Phi_T = 45 deg.
faults:
  - {id: tension_dropout, target: sensors.tension, kind: dropout, start_s: 8.0, end_s: 12.0}
# Pass/fail criteria: Case 1's (included) hold through the dropout (Phi_T within 0.57 deg of the
# fault-free run, docs/faults.md); Theta_T is back near 45 deg after it:
expect:
  - {id: starts_behind_p, signal: phi_t_deg, to_s: 2.0, within: [-0.5, 0.5]}
  - {id: phi_t_45_by_12s, signal: phi_t_deg, from_s: 12.0, within: [40.0, 50.0]}
  - {id: on_the_cable_sphere, signal: vehicle_distance_p_m, max: 50.0000001}
  - {id: theta_t_back_after_dropout, signal: theta_t_sensed_deg, from_s: 17.0, within: [43.0, 47.0]}
