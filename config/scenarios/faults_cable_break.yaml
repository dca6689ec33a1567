# Case 1 with the cable parting at the tow point P at t = 4 s, 2 s into the lateral maneuver
# (the SKA is taking the vehicle from Phi_T = 0 to 45 deg): the vehicle flies on free with its
# 50 m of cable trailing (a free chain), no force on the tug; the SCAS/SKA keeps running on the
# sensors it has (the load cell at the tug reads ~0). What it does: docs/faults.md.
include: case1_lateral_maneuver.yaml
name: faults_cable_break
description: Case 1; the cable breaks at P at 4 s (during the maneuver), the vehicle flies on with its cable trailing.
faults:
  - {id: cable_break, target: cable, kind: break, start_s: 4.0}
