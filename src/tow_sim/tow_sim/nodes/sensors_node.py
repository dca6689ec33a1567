"""tow_sensors_node: the sensor models on the plant's truth.

Per tick k it waits for the four truth topics it senses stamped t_k (/tow/target/odom, accel,
/tow/cable/tension, /tow/cable/points; not the reel state and surfaces, which no sensor reads),
rebuilds the truth (``common.truth_from_messages``; tug state from the analytic tug core at the
plant's t_k), calls the SAME sensor core as the headless runner (``Sensors.sample``, seeded from
the scenario seed, one call per tick in tick order) and publishes /tow/sensors/{imu,
vertical_gyro, tension, cable_angle} stamped t_k (the messages of ``tow_sim.wire.sensor_messages``, encoded by tow_msgs_py.fastcdr).
The truth topics are raw (serialized) subscriptions decoded by ``tow_msgs_py.fastcdr_decode``
(the values of the convert parsers on rclpy messages, bit for bit, without building messages).
Ticks 0 .. N-1 are sensed (the final state at t_N is not, as in the headless runner).

Run alone:  tow_sensors_node --ros-args --params-file DIR/params/sensors.yaml
"""
from __future__ import annotations

import math
import sys
from types import SimpleNamespace

from .common import (Every, Runtime, fail, load_cfg, n_ticks, network_cfg, plant_time, run_main,
                     sensor_cdr, tick_index, truth_from_messages)


def _warm_up(sensors, tug, cfg, attach, g, sensor_cdr) -> None:
    """First calls (lazy imports, numba cache loads: ~70 ms) made on a copy of the sensor models
    with a made-up truth, before 'go': the real models (and their noise sequence) are untouched."""
    import copy

    import numpy as np
    z = np.zeros(3)
    try:
        truth = truth_from_messages(
            0.0, tug.state(0.0), {"quat_ned_frd": np.array([1.0, 0.0, 0.0, 0.0]), "pos_ned": z,
                                  "vel_ned": np.array([30.0, 0.0, 0.0]), "omega_frd": z},
            {"acc_ned": z, "omega_dot_frd": z}, {"force": np.array([100.0, 0.0, 50.0])},
            {"node_pos_ned": np.array([[0.0, 0.0, 0.0], [-10.0, 0.0, -10.0]]),
             "p_pos_ned": np.array([-20.0, 0.0, -20.0])}, {"length_m": 30.0, "rate_mps": 0.0},
            {"defl": z}, attach, g)
        sensor_cdr(copy.deepcopy(sensors).sample(truth), 0)
    except Exception as exc:  # noqa: BLE001 - only a warm-up
        from .common import log
        log(f"sensors: warm-up skipped ({type(exc).__name__}: {exc})")


def main(argv=None) -> int:
    return run_main(lambda: _main(argv))


def _main(argv) -> int:
    rt = Runtime("sensors", argv)
    from tow_msgs_py import fastcdr_decode as D
    from tow_msgs_py import topics as TP

    from ..core.atmosphere import G0
    from ..core.tug import Tug

    cfg = load_cfg(rt)
    net = network_cfg(cfg)
    if cfg.sensors is None:
        fail("the scenario has no sensors section: nothing for the sensors node to do")
    from ..core.sensors import Sensors
    rate = cfg.sim.control_rate_hz
    last = n_ticks(cfg)
    sensors = Sensors(cfg.sensors, rate, cfg.seed, faults=cfg.faults)
    from ..core.faults import SENSOR_TOPIC_KEYS
    topic_key = dict(zip(TP.SENSOR_TOPICS, SENSOR_TOPIC_KEYS))
    tug = Tug(cfg.tug, G0)
    attach = cfg.vehicle.attach_point_body_m
    every_diag = Every(net.diagnostics_rate_hz, rate)
    for t in TP.published_by("sensors"):
        rt.publisher(t)
    # the four truth topics the sensor models read (attitude, rates, acceleration, tension at P,
    # the cable direction at the vehicle); the reel state and surface positions are not sensed
    parsers = {TP.TARGET_ODOM: D.parse_odometry, TP.TARGET_ACCEL: D.parse_accel,
               TP.CABLE_TENSION: D.parse_wrench, TP.CABLE_POINTS: D.parse_cable_points}
    assert tuple(parsers) == TP.SENSED_TRUTH_TOPICS
    nan3 = (math.nan, math.nan, math.nan)
    unsensed_reel = {"length_m": math.nan, "rate_mps": math.nan}
    unsensed_surf = {"defl": nan3}
    st = SimpleNamespace(next_k=0, buf={}, done=False, dropped=0)

    def process(k: int, t_ns: int, slot: dict) -> None:
        rt.sim_ns = t_ns
        t = plant_time(cfg, k)
        truth = truth_from_messages(t, tug.state(t), slot[TP.TARGET_ODOM], slot[TP.TARGET_ACCEL],
                                    slot[TP.CABLE_TENSION], slot[TP.CABLE_POINTS],
                                    unsensed_reel, unsensed_surf, attach, G0)
        meas = sensors.sample(truth)
        missing = meas.missing          # dropout faults: the topic is not published this tick
        for topic, data in sensor_cdr(meas, t_ns):
            if not missing or topic_key[topic] not in missing:
                rt.publish(topic, data)
        if every_diag(k):
            rt.diag("OK", "running", {"tick": k, "dropped_ticks": st.dropped})
        st.next_k = k + 1
        if st.next_k >= last:
            st.done = True

    def on_truth(topic):
        parse = parsers[topic]

        def cb(msg):
            d = parse(msg)
            t_ns = d["t_ns"]
            k = tick_index(t_ns, rate)
            if k < st.next_k or k >= last:
                return
            slot = st.buf.setdefault(t_ns, {})
            slot[topic] = d
            if len(slot) == len(parsers):
                for old in [s for s in st.buf if s < t_ns]:
                    del st.buf[old]
                    st.dropped += 1
                del st.buf[t_ns]
                process(k, t_ns, slot)
        return cb

    for t in parsers:
        rt.subscription(t, on_truth(t), raw=True)
    # the tug core's numba kernels load from the cache on their first call (~0.3 s): now, in
    # the start-up, not at tick 0 (tug.state is a pure function of t; the sensor models are
    # not called: their noise sequence must start at tick 0)
    tug.state(plant_time(cfg, 0))
    _warm_up(sensors, tug, cfg, attach, G0, sensor_cdr)
    rt.start()
    if not rt.wait_ready():
        return rt.finish(0, interrupted=True)
    rt.spin_until(lambda: st.done, None)
    return rt.finish(0, ticks=st.next_k, dropped_ticks=st.dropped, interrupted=not st.done)


if __name__ == "__main__":
    sys.exit(main())
