# Fig. 5a: roll response of the free vehicle with the roll SCAS (Table 2, lag-lead G_c1) to a
# 1 N m external rolling moment. Steady state by Eq. (16): phi_ss = D / (K'_ACT K_c2 K'_VG).
include: free_flight_base.yaml
name: roll_disturbance
description: Fig. 5a - 1 N m external roll torque from t = 1 s, roll SCAS with the lag-lead compensator.
disturbance: {roll_moment_Nm: 1.0, start_s: 1.0}
sim: {duration_s: 20.0}

# Pass/fail criteria (docs/verdict.md; tests/test_paper_cases.py and config/suites/paper.yaml
# evaluate them). Eq. (16) with this plant's aileron effectiveness at 100 m/s gives 0.18714 deg;
# band +-5 % (tests/test_paper_cases.py checks the band against Eq. (16) at the run's speed).
expect:
  - {id: eq16_steady_state, signal: roll_deg, from_s: 19.3, to_s: 19.7, within: [0.17778, 0.19650], note: "Fig. 5a: phi_ss = Eq. (16) within 5 %"}
  - {id: small_transient, signal: roll_deg, within: [-2.0, 2.0]}
