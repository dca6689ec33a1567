# Case 1 with the aileron stuck at +0.5 deg from 1 s into the 45 deg maneuver (t = 3 s) to the end
# (it runs there at the actuator's rate and stays). Stuck where it is instead (no position_rad)
# changes nothing in Case 1: the roll SCAS holds the aileron at 0.000 deg (docs/faults.md).
include: case1_lateral_maneuver.yaml
name: faults_aileron_stuck
description: Case 1; the aileron sticks at +0.5 deg at t = 3 s (during the maneuver) and stays there.
faults:
  - {id: aileron_stuck, target: actuators.aileron, kind: stuck, position_rad: 0.0087, start_s: 3.0}
