# Stationkeeping at Case 1's start point (Phi_T = 0, Theta_T = 45 deg); the elevator runs hard
# over to +20 deg (nose up) at t = 5 s for 0.1 s, then the actuator recovers. (0.3 s and longer:
# the vehicle loops over the tow point and the SKA does not regain the station; docs/faults.md.)
include: case1_lateral_maneuver.yaml
name: faults_elevator_hardover
description: SKA at Phi_T = 0, Theta_T = 45 deg; elevator hardover +1 (to the +0.349 rad limit) for 0.1 s from t = 5 s.
sim: {duration_s: 15.0}
autopilot:
  mission:
    - {t_s: 0.0, mode: stationkeep, phi_t_deg: 0.0, theta_t_deg: 45.0}
faults:
  - {id: elevator_hardover, target: actuators.elevator, kind: hardover, direction: 1, start_s: 5.0, end_s: 5.1}

# Pass/fail criteria (docs/verdict.md; replace Case 1's): the SKA recovers the station after the
# 0.1 s hardover (back inside 45 +- 2 deg for good from 11.85 s, peak tension 347 N: docs/faults.md).
expect:
  - {id: theta_t_recovered, signal: theta_t_sensed_deg, from_s: 12.5, within: [43.0, 47.0]}
  - {id: tension_bounded, signal: tension_tug_N, max: 600.0}
  - {id: on_the_cable_sphere, signal: vehicle_distance_p_m, max: 50.0000001}
