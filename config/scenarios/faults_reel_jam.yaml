# The deployment (0.6 m -> 50 m, 7.6 m/s peak pay-out) with the reel jamming for 1 s at t = 4 s,
# during the constant-rate pay-out (L = 17.6 m): the cable is stopped at the tow point while the
# vehicle moves away from it at the pay-out speed. The profile resumes 1 s late.
include: deployment.yaml
name: faults_reel_jam
description: deployment.yaml with the reel jammed 4-5 s (during the 7.6 m/s pay-out); bilateral cable.
faults:
  - {id: reel_jam, target: reel, kind: jam, start_s: 4.0, end_s: 5.0}
# Pass/fail criteria (docs/verdict.md; replace deployment's): after the jam the cable goes slack
# and whips; its last segment's angles (the sensed Phi_T, Theta_T) flip through 180 deg while the
# vehicle stays behind P, near its level (docs/faults.md), then the vehicle swings sideways (up to
# 18 m) and the SKA recovers the station: Phi_T within 1 deg (measured -0.50 .. 0.85) from 25 s,
# Theta_T within 2 deg from 24 s.
expect:
  - {id: ends_at_50m, signal: reel_length_m, final: [49.999999, 50.000001]}
  # wrapped: while slack, the last segment's azimuth flips through +-180 deg and the unwrapped
  # reading ends a whole turn away (-360.5..-359.2 deg) with the vehicle on station
  - {id: phi_t_recovered, signal: phi_t_sensed_wrapped_deg, from_s: 25.0, within: [-1.5, 1.5]}
  - {id: theta_t_45_from_24s, signal: theta_t_sensed_deg, from_s: 24.0, within: [43.0, 47.0]}
