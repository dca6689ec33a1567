# Case 2 with the SCAS off: the same run with the surfaces held at the trim deflections.
include: case2_retrieval.yaml
name: case2_retrieval_scas_off
description: Case 2 of Sec. IV with the SCAS off (surfaces held at the trim deflections); see case2_retrieval.yaml.
controls: {mode: trim}

# Pass/fail criteria (docs/verdict.md): the reel profile of Case 2 (50 m -> 0.6 m in 8 s from 0.5 s).
# The growing pitch rate and the yaw beat are comparisons between windows: tests/test_paper_cases.py.
expect:
  - {id: starts_at_50m, signal: reel_length_m, to_s: 0.5, within: [49.999999, 50.000001]}
  - {id: at_0.6m_after_8s, signal: reel_length_m, from_s: 8.5, within: [0.599999, 0.600001], note: "Case 2: 50 m -> 0.6 m in 8 s"}
  - {id: takes_the_full_8s, signal: reel_length_m, from_s: 8.35, to_s: 8.4, min: 0.6001}
