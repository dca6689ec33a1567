# Case 1 with the aileron stuck at +0.5 deg from 1 s into the 45 deg maneuver (t = 3 s) to the end
# (it runs there at the actuator's rate and stays). Stuck where it is instead (no position_rad)
# changes nothing in Case 1: the roll SCAS holds the aileron at 0.000 deg (docs/faults.md).
include: case1_lateral_maneuver.yaml
name: faults_aileron_stuck
description: Case 1; the aileron sticks at +0.5 deg at t = 3 s (during the maneuver) and stays there.
faults:
  - {id: aileron_stuck, target: actuators.aileron, kind: stuck, position_rad: 0.0087, start_s: 3.0}

# Pass/fail criteria (docs/verdict.md; they replace Case 1's, which this fault defeats: the stuck
# aileron spins the vehicle from ~5 s, docs/faults.md): what still holds.
expect:
  - {id: starts_behind_p, signal: phi_t_deg, to_s: 2.0, within: [-0.5, 0.5], note: "fault-free before 3 s"}
  - {id: on_the_cable_sphere, signal: vehicle_distance_p_m, max: 50.0000001}
