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

import copy
import math
import sys

import numpy as np

from tow_msgs_py import fastcdr_decode as D
from tow_msgs_py import topics as TP
from tow_runtime.node import TowNode
from tow_runtime.process import die_by_fault, fail, log
from tow_runtime.timing import Every, tick_index

from ..core.atmosphere import G0
from ..core.faults import SENSOR_TOPIC_KEYS
from ..core.sensors import Sensors
from ..core.tug import Tug
from .common import load_cfg, n_ticks, network_cfg, plant_time, sensor_cdr, truth_from_messages

_NAN3 = (math.nan, math.nan, math.nan)
_UNSENSED_REEL = {"length_m": math.nan, "rate_mps": math.nan}
_UNSENSED_SURF = {"defl": _NAN3}


class SensorsNode(TowNode):
    ROLE = "sensors"
    #: a scheduled node.sensors kill (docs/faults.md): its tick (-1 = none) and fault id
    PARAMS = {"kill_at_tick": -1, "kill_fault_id": ""}

    def configure(self) -> None:
        rt = self.rt
        self.cfg = cfg = load_cfg(rt)
        net = network_cfg(cfg)
        if cfg.sensors is None:
            fail("the scenario has no sensors section: nothing for the sensors node to do")
        self.rate = cfg.sim.control_rate_hz
        self.last = n_ticks(cfg)
        self.sensors = Sensors(cfg.sensors, self.rate, cfg.seed, faults=cfg.faults)
        self.topic_key = dict(zip(TP.SENSOR_TOPICS, SENSOR_TOPIC_KEYS))
        self.tug = Tug(cfg.tug, G0)
        self.attach = cfg.vehicle.attach_point_body_m
        self.every_diag = Every(net.diagnostics_rate_hz, self.rate)
        self.next_k = 0
        self.buf: dict = {}
        self.dropped = 0
        self.kill_at = int(rt.p["kill_at_tick"])
        for t in TP.published_by("sensors"):
            rt.publisher(t)
        # the four truth topics the sensor models read (attitude, rates, acceleration, tension at
        # P, the cable direction at the vehicle); the reel state and surface positions are not sensed
        self.parsers = {TP.TARGET_ODOM: D.parse_odometry, TP.TARGET_ACCEL: D.parse_accel,
                        TP.CABLE_TENSION: D.parse_wrench, TP.CABLE_POINTS: D.parse_cable_points}
        assert tuple(self.parsers) == TP.SENSED_TRUTH_TOPICS
        for t in self.parsers:
            rt.subscription(t, self.on_truth(t), raw=True)

    def warm_up(self) -> None:
        """The tug core's numba kernels load from the cache on their first call (~0.3 s): now, not
        at tick 0 (tug.state is a pure function of t).  The sensor models' first calls (lazy
        imports, numba cache loads: ~70 ms) on a copy with a made-up truth: the real models (and
        their noise sequence, which must start at tick 0) are untouched."""
        self.tug.state(plant_time(self.cfg, 0))
        z = np.zeros(3)
        try:
            truth = truth_from_messages(
                0.0, self.tug.state(0.0), {"quat_ned_frd": np.array([1.0, 0.0, 0.0, 0.0]), "pos_ned": z,
                                           "vel_ned": np.array([30.0, 0.0, 0.0]), "omega_frd": z},
                {"acc_ned": z, "omega_dot_frd": z}, {"force": np.array([100.0, 0.0, 50.0])},
                {"node_pos_ned": np.array([[0.0, 0.0, 0.0], [-10.0, 0.0, -10.0]]),
                 "p_pos_ned": np.array([-20.0, 0.0, -20.0])}, {"length_m": 30.0, "rate_mps": 0.0},
                {"defl": z}, self.attach, G0)
            sensor_cdr(copy.deepcopy(self.sensors).sample(truth), 0)
        except Exception as exc:  # noqa: BLE001 - only a warm-up
            log(f"sensors: warm-up skipped ({type(exc).__name__}: {exc})")

    def on_truth(self, topic):
        parse = self.parsers[topic]
        n_topics = len(self.parsers)

        def cb(msg):
            d = parse(msg)
            t_ns = d["t_ns"]
            k = tick_index(t_ns, self.rate)
            if k < self.next_k or k >= self.last:
                return
            buf = self.buf
            slot = buf.setdefault(t_ns, {})
            slot[topic] = d
            if len(slot) == n_topics:
                for old in [s for s in buf if s < t_ns]:
                    del buf[old]
                    self.dropped += 1
                del buf[t_ns]
                self.on_tick(k, t_ns, slot)
        return cb

    def on_tick(self, k: int, t_ns: int, slot: dict) -> None:
        rt = self.rt
        if rt.trace is not None:
            rt.trace.mark("in", k)
        rt.sim_ns = t_ns
        if 0 <= self.kill_at <= k:       # the scheduled kill: before tick k's samples
            die_by_fault(rt.p["kill_fault_id"], k, k / self.rate, rt.sent)
        t = plant_time(self.cfg, k)
        truth = truth_from_messages(t, self.tug.state(t), slot[TP.TARGET_ODOM], slot[TP.TARGET_ACCEL],
                                    slot[TP.CABLE_TENSION], slot[TP.CABLE_POINTS],
                                    _UNSENSED_REEL, _UNSENSED_SURF, self.attach, G0)
        meas = self.sensors.sample(truth)
        missing = meas.missing          # dropout faults: the topic is not published this tick
        for topic, data in sensor_cdr(meas, t_ns):
            if not missing or self.topic_key[topic] not in missing:
                rt.publish(topic, data)
        if rt.trace is not None:
            rt.trace.mark("out", k)
        if self.every_diag(k):
            rt.diag("OK", "running", {"tick": k, "dropped_ticks": self.dropped})
        self.next_k = k + 1
        if self.next_k >= self.last:
            self.finished = True

    def summary(self, ran: bool) -> dict:
        if not ran:
            return {}
        return {"ticks": self.next_k, "dropped_ticks": self.dropped, "interrupted": not self.finished}


main = SensorsNode.main


if __name__ == "__main__":
    sys.exit(main())
