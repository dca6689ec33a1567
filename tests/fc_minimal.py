"""A minimal outside flight computer for the tow-sil bench, written from docs/interfaces.md only.

Imports rclpy and ROS message packages, nothing of tow-sil.  It follows §6: subscribe to the
four sensor topics (QoS RELIABLE, KEEP_LAST 100, VOLATILE), wait until it holds all four with the
same stamp t_k, compute, publish one /tow/autopilot/surface_cmd (JointState: names aileron,
elevator, rudder; position = deflections in rad) with that stamp.  The control law is a rate
damper (delta = -gain * body rate, with the §1.2 FLU -> FRD sign change of q and r and the §4
sign convention of the surfaces) around a fixed offset.  It also listens to
/tow/autopilot/command (TRANSIENT_LOCAL) and prints what it gets.

Usage:  python fc_minimal.py [--gain K] [--offset A E R] [--stale-after N] [--bad-commands]
                             [--idle-exit S]
  --stale-after N   answer ticks 0..N-1, then go silent (a stale flight computer)
  --bad-commands    at ticks 10, 20, 30 send a malformed command (wrong names, wrong lengths,
                    NaN) as the tick's one answer; at ticks 40, 50 first a command with a past,
                    a future stamp, then the good one; at tick 60 a deflection of 5 rad (beyond
                    any actuator limit) instead of the good one
  --nan-every N     every N-th command (ticks N-1, 2N-1, ...) has a NaN deflection (prints
                    "FC NAN <count>" at the end)
  --duplicate-at K  at tick K send the command twice (a protocol violation: exactly one per tick)
  --exit-after N    answer ticks 0..N-1, then leave (node destroyed: its writer disappears)
  --late S          sleep S seconds before each answer (a flight computer slower than the tick
                    period: in real time every answer arrives after its deadline)
  --idle-exit S     exit S seconds after the last sensor message (default 5; 120 s if none
                    ever arrives)
Prints "FC READY" when its subscriptions and its publisher are matched, "FC DONE <ticks>" at
the end.  The environment (ROS_DOMAIN_ID, DDS profile) is the bench's (docs §7).
"""
import argparse
import json
import math
import signal
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

SENSORS = {"/tow/sensors/imu": Imu, "/tow/sensors/vertical_gyro": Imu,
           "/tow/sensors/tension": WrenchStamped, "/tow/sensors/cable_angle": Vector3Stamped}
NAMES = ["aileron", "elevator", "rudder"]
LOCKSTEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def stamp_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--gain", type=float, default=0.02)
    ap.add_argument("--offset", type=float, nargs=3, default=[0.0, 0.0, 0.0])
    ap.add_argument("--stale-after", type=int, default=None)
    ap.add_argument("--bad-commands", action="store_true")
    ap.add_argument("--idle-exit", type=float, default=5.0)
    ap.add_argument("--nan-every", type=int, default=0)
    ap.add_argument("--exit-after", type=int, default=None)
    ap.add_argument("--duplicate-at", type=int, default=None)
    ap.add_argument("--late", type=float, default=0.0,
                    help="sleep this long (s) before every answer (a slow flight computer)")
    ap.add_argument("--first-delay", type=float, default=0.0,
                    help="sleep this long (s) before answering tick 0 (a slow start-up)")
    args = ap.parse_args()

    rclpy.init()
    node = Node("fc_minimal")
    pub = node.create_publisher(JointState, "/tow/autopilot/surface_cmd", LOCKSTEP)
    pending = {}          # stamp ns -> {topic: msg}
    state = {"ticks": 0, "last_rx": None, "stop": False, "stamp_step": None, "prev": None,
             "nan": 0}

    def send(stamp, names, positions):
        m = JointState()
        m.header.stamp = stamp
        m.name = list(names)
        m.position = [float(x) for x in positions]
        pub.publish(m)

    def shifted(stamp, d_ns):
        from builtin_interfaces.msg import Time
        t = stamp_ns(stamp) + d_ns
        return Time(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)

    def answer(t, msgs):
        k = state["ticks"]
        if args.stale_after is not None and k >= args.stale_after:
            return
        if k == 0 and args.first_delay > 0:
            time.sleep(args.first_delay)
        if args.late > 0:
            time.sleep(args.late)
        imu = msgs["/tow/sensors/imu"]
        stamp = imu.header.stamp
        # FLU body rates -> the surfaces' FRD convention: p_frd = x, q_frd = -y, r_frd = -z
        p, q, r = imu.angular_velocity.x, -imu.angular_velocity.y, -imu.angular_velocity.z
        g = args.gain
        cmd = [args.offset[0] - g * p, args.offset[1] - g * q, args.offset[2] - g * r]
        step = state["stamp_step"] or 10_000_000
        if args.bad_commands:
            if k in (10, 20, 30):       # a malformed answer is the tick's one command (§6)
                if k == 10:
                    send(stamp, ["aileron", "elevator", "rudderX"], cmd)
                elif k == 20:
                    send(stamp, NAMES, cmd[:2])
                else:
                    send(stamp, NAMES, [math.nan, 0.0, 0.0])
                state["ticks"] += 1
                return
            if k == 40:
                send(shifted(stamp, -step), NAMES, cmd)
            elif k == 50:
                send(shifted(stamp, step), NAMES, cmd)
            elif k == 60:
                cmd = [5.0, cmd[1], cmd[2]]
        if args.nan_every > 0 and k % args.nan_every == args.nan_every - 1:
            cmd = [cmd[0], math.nan, cmd[2]]
            state["nan"] += 1
        send(stamp, NAMES, cmd)
        if k == args.duplicate_at:
            send(stamp, NAMES, [c + 0.01 for c in cmd])
        state["ticks"] += 1
        if args.exit_after is not None and state["ticks"] >= args.exit_after:
            state["stop"] = True

    def on_sensor(topic):
        def cb(msg):
            t = stamp_ns(msg.header.stamp)
            state["last_rx"] = time.monotonic()
            slot = pending.setdefault(t, {})
            slot[topic] = msg
            if len(slot) == len(SENSORS):
                for old in [s for s in pending if s <= t]:
                    done = pending.pop(old)
                    if old == t:
                        if state["prev"] is not None and state["stamp_step"] is None:
                            state["stamp_step"] = t - state["prev"]
                        state["prev"] = t
                        answer(t, done)
        return cb

    for topic, cls in SENSORS.items():
        node.create_subscription(cls, topic, on_sensor(topic), LOCKSTEP)

    def on_command(msg):
        try:
            d = json.loads(msg.data)
            print(f"FC COMMAND {d.get('mode')}", flush=True)
        except ValueError:
            print("FC COMMAND invalid (ignored)", flush=True)
    node.create_subscription(String, "/tow/autopilot/command", on_command, LATCHED)

    def on_sig(*_a):
        state["stop"] = True
    signal.signal(signal.SIGINT, on_sig)
    signal.signal(signal.SIGTERM, on_sig)

    ready = False
    t_start = time.monotonic()
    while not state["stop"]:
        rclpy.spin_once(node, timeout_sec=0.05)
        if not ready and pub.get_subscription_count() >= 1 and all(
                node.count_publishers(t) >= 1 for t in SENSORS):
            ready = True
            print("FC READY", flush=True)
        # idle: S seconds after the last sensor message (before the first one: 120 s)
        if state["last_rx"] is not None:
            if time.monotonic() - state["last_rx"] > args.idle_exit:
                break
        elif time.monotonic() - t_start > 120.0:
            break
    if args.nan_every > 0:
        print(f"FC NAN {state['nan']}", flush=True)
    print(f"FC DONE {state['ticks']}", flush=True)
    from rclpy.duration import Duration
    pub.wait_for_all_acked(Duration(seconds=2))     # the last command reaches the bench
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
