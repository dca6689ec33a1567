# Fig. 5b: roll response to a 1 deg vertical-gyro offset n (Eq. 17: phi_ss = -n / K'_VG).
include: free_flight_base.yaml
name: roll_sensor_offset
description: Fig. 5b - 1 deg vertical gyro offset, roll SCAS with the lag-lead compensator.
sensors: {vertical_gyro: {offset_rad: 0.0174533}}
sim: {duration_s: 20.0}

# Pass/fail criteria (docs/verdict.md): Eq. (17) gives -0.100 deg for the 1 deg gyro offset; band +-5 %.
expect:
  - {id: eq17_steady_state, signal: roll_deg, from_s: 15.0, to_s: 19.9, within: [-0.105, -0.095], note: "Fig. 5b: phi_ss = Eq. (17) within 5 %"}
