# Case 1 with the cable parting at the tow point P at t = 4 s, 2 s into the lateral maneuver
# (the SKA is taking the vehicle from Phi_T = 0 to 45 deg): the vehicle flies on free with its
# 50 m of cable trailing (a free chain), no force on the tug; the SCAS/SKA keeps running on the
# sensors it has (the load cell at the tug reads ~0). What it does: docs/faults.md.
include: case1_lateral_maneuver.yaml
name: faults_cable_break
description: Case 1; the cable breaks at P at 4 s (during the maneuver), the vehicle flies on with its cable trailing.
faults:
  - {id: cable_break, target: cable, kind: break, start_s: 4.0}

# Pass/fail criteria (docs/verdict.md; they replace Case 1's, which the break ends): what holds.
expect:
  - {id: starts_behind_p, signal: phi_t_deg, to_s: 2.0, within: [-0.5, 0.5], note: "fault-free before 4 s"}
  - {id: tug_pulls_before, signal: tension_tug_N, to_s: 3.99, within: [200.0, 400.0]}
  - {id: no_tug_tension_after_break, signal: tension_tug_N, from_s: 4.0, max: 0.0}
  - {id: cable_trails_whole, signal: reel_length_m, from_s: 4.0, within: [49.999999, 50.000001], note: "the trailing cable's length"}
  - {id: flies_free, signal: vehicle_distance_p_m, from_s: 8.0, min: 100.0, note: "off the 50 m cable sphere of P"}
