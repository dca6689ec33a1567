# Case 1 with the tension load cell silent for 4 s while the SKA stationkeeps at Phi_T = 45 deg
# (from t = 8 s; the maneuver ended at 6 s): /tow/sensors/tension is not published, the
# autopilot holds the last tension it received.
include: case1_lateral_maneuver.yaml
name: faults_tension_dropout
description: Case 1; tension sensor dropout 8-12 s during stationkeeping at Phi_T = 45 deg.
faults:
  - {id: tension_dropout, target: sensors.tension, kind: dropout, start_s: 8.0, end_s: 12.0}
