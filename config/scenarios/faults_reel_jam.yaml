# The deployment (0.6 m -> 50 m, 7.6 m/s peak pay-out) with the reel jamming for 1 s at t = 4 s,
# during the constant-rate pay-out (L = 17.6 m): the cable is stopped at the tow point while the
# vehicle moves away from it at the pay-out speed. The profile resumes 1 s late.
include: deployment.yaml
name: faults_reel_jam
description: deployment.yaml with the reel jammed 4-5 s (during the 7.6 m/s pay-out); bilateral cable.
faults:
  - {id: reel_jam, target: reel, kind: jam, start_s: 4.0, end_s: 5.0}
