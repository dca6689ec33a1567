"""Per-message cost of the contract codecs: tow_msgs_py.fastcdr (encode) and fastcdr_decode
(parse), against rclpy (convert builder + serialize_message; deserialize_message + convert parser).

One realistic message per fixed-layout contract type (Case 1 sizes: 20 cable masses, the
autopilot's status).  Prints microseconds per message (best of --repeat, each the mean of
--number calls, CPU time of the process; the machine may be loaded: compare figures of one run, not across runs).

    python bench/bench_codecs.py [--number 2000] [--repeat 5] [--no-rclpy]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import timeit

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def cases():
    """[(name, topic, fast encoder, rclpy builder, args, kwargs, fast parser, convert parser)]."""
    from tow_msgs_py import convert as C
    from tow_msgs_py import fastcdr as X
    from tow_msgs_py import fastcdr_decode as D
    from tow_msgs_py import topics as TP
    rng = np.random.default_rng(7)
    t = 12_340_000_000
    v3 = lambda: rng.normal(size=3) * 50  # noqa: E731
    q = rng.normal(size=4)
    nodes = rng.normal(size=(20, 3)) * 50
    status = {"mode": "ma", "phi_t_cmd": 0.785, "theta_t_cmd": 0.2, "scas_roll": True,
              "p": 0.01, "q": -0.02, "r": 0.003, "aileron": 0.01, "elevator": -0.03,
              "rudder": 0.0, "nz": 1.02, "tension_N": 512.3}
    samples = [(t + 2_000_000 * i, v3(), v3(), v3()) for i in range(11)]
    return [
        ("clock", TP.CLOCK, X.clock_cdr, C.clock_msg, (t,), {}, D.parse_clock, C.parse_clock),
        ("odometry", TP.TARGET_ODOM, X.odometry_cdr, C.odometry_msg, (t, v3(), v3(), q, v3()), {},
         D.parse_odometry, C.parse_odometry),
        ("accel", TP.TARGET_ACCEL, X.accel_cdr, C.accel_msg, (t, v3(), v3()), {}, D.parse_accel,
         C.parse_accel),
        ("wrench", TP.CABLE_TENSION, X.wrench_cdr, C.wrench_msg, (t, v3()), {}, D.parse_wrench,
         C.parse_wrench),
        ("cable_points(20)", TP.CABLE_POINTS, X.cable_points_cdr, C.cable_points_msg,
         (t, v3(), nodes, q), {}, D.parse_cable_points, C.parse_cable_points),
        ("reel_state", TP.REEL_STATE, X.reel_state_cdr, C.reel_state_msg, (t, 50.0, -1.2), {},
         D.parse_reel_state, C.parse_reel_state),
        ("surfaces", TP.TARGET_SURFACES, X.surfaces_cdr, C.surfaces_msg, (t, v3()), {},
         D.parse_surfaces, C.parse_surfaces),
        ("surface_cmd", TP.SURFACE_CMD, X.surface_cmd_cdr, C.surface_cmd_msg, (t, v3() / 100), {},
         D.parse_surface_cmd, C.parse_surface_cmd),
        ("imu", TP.SENSOR_IMU, X.imu_cdr, C.imu_msg, (t, v3(), v3()), {},
         lambda b: D.parse_imu(b, covariances=False), C.parse_imu),
        ("vertical_gyro", TP.SENSOR_VERTICAL_GYRO, X.vertical_gyro_cdr, C.vertical_gyro_msg,
         (t, 0.1, -0.05), {}, D.parse_vertical_gyro, C.parse_vertical_gyro),
        ("cable_angle", TP.SENSOR_CABLE_ANGLE, X.cable_angle_cdr, C.cable_angle_msg,
         (t, 0.3, 0.7), {}, D.parse_cable_angle, C.parse_cable_angle),
        ("tow_point_traj(11)", TP.TUG_TRAJECTORY, X.tow_point_trajectory_cdr,
         C.tow_point_trajectory_msg, (t, samples), {}, D.parse_tow_point_trajectory,
         C.parse_tow_point_trajectory),
        ("status(12 values)", TP.AUTOPILOT_STATUS, X.status_cdr, None, (t, status), {},
         D.parse_diagnostic_array, C.parse_diagnostic_array),
    ]


def best(fn, number: int, repeat: int) -> float:
    # CPU time of this process (the machine is shared: wall time would count the others)
    return min(timeit.repeat(fn, number=number, repeat=repeat, timer=time.process_time)) / number * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--number", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-rclpy", action="store_true", help="only the fast codecs")
    a = ap.parse_args(argv)
    if not a.no_rclpy:
        from rclpy.serialization import deserialize_message, serialize_message

        from tow_msgs_py import topics as TP
        from tow_sim import wire
    print(f"{'message':20s} {'enc fast':>9s} {'dec fast':>9s}" +
          ("" if a.no_rclpy else f" {'enc rclpy':>10s} {'dec rclpy':>10s}") + "   (us per message)")
    tot = [0.0, 0.0]
    for name, topic, enc, build, args, kw, parse, cparse in cases():
        data = enc(*args, **kw)
        e = best(lambda: enc(*args, **kw), a.number, a.repeat)
        d = best(lambda: parse(data), a.number, a.repeat)
        tot[0] += e
        tot[1] += d
        line = f"{name:20s} {e:9.2f} {d:9.2f}"
        if not a.no_rclpy:
            cls = TP.topic(topic).msg_class
            if build is None:
                def build(t_ns, items):
                    return wire.status_message(items, t_ns)[1]
            er = best(lambda: serialize_message(build(*args, **kw)), a.number // 4, a.repeat)
            dr = best(lambda: cparse(deserialize_message(data, cls)), a.number // 4, a.repeat)
            line += f" {er:10.2f} {dr:10.2f}"
        print(line)
    print(f"{'sum':20s} {tot[0]:9.2f} {tot[1]:9.2f}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, HERE)
    sys.exit(main())
