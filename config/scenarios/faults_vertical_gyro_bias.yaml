# Fig. 5b's vertical-gyro offset as a fault: from t = 2 s the roll channel of the vertical gyro
# reads 0.1 deg high. That is the paper's 1 deg offset n at the unadjusted gain K_VG seen
# after K'_VG = 10 K_VG (Eq. 17: phi_ss = -n / K'_VG), i.e. roll_sensor_offset.yaml's
# sensors.vertical_gyro.offset_rad = 0.0174533, switched on at 2 s instead of present from 0.
include: free_flight_base.yaml
name: faults_vertical_gyro_bias
description: Free vehicle, roll SCAS (lag-lead); vertical gyro roll bias of 0.1 deg from t = 2 s (Fig. 5b as a fault).
sim: {duration_s: 20.0}
faults:
  - {id: vg_roll_offset, target: sensors.vertical_gyro, kind: bias, axis: phi, value: 0.00174533, start_s: 2.0}

# Pass/fail criteria (docs/verdict.md): Eq. (17), -n / K'_VG = -0.1000 deg, +-5 % (docs/faults.md).
expect:
  - {id: eq17_steady_state, signal: roll_deg, from_s: 15.0, to_s: 20.0, within: [-0.105, -0.095], note: "Fig. 5b as a fault"}
  - {id: fault_free_before_2s, signal: roll_deg, to_s: 2.0, within: [-1.0e-9, 1.0e-9]}
