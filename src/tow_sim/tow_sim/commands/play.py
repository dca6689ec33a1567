"""tow-sil play BAG [--rate R] [--topics T ...] [--start S] [--delay S] [--wait-subscribers N]:
republish a recorded run.

Messages are published as recorded (CDR bytes, no re-serialisation) in log-time order, each at
the wall time ``wall_0 + (log_time - t_0) / R`` (t_0 = bag start + S), with the contract QoS of
its topic (other topics: ``lockstep``).  /clock carries the recorded simulation time: the bag's
own /clock messages when it has them (and /clock is not filtered out), otherwise a /clock
message is synthesised before every new log time.  So a ``use_sim_time`` viewer (rviz2,
Foxglove, ``ros2 topic echo``) sees the run at R x real time.  DDS stays on loopback
(``tow_msgs_py.dds.ros_env``) unless ``--network``; the domain is ``--domain-id``, else
ROS_DOMAIN_ID from the environment, else a free one (printed).
"""
from __future__ import annotations

import os
import sys
import time

NAME = "play"
HELP = "republish a recorded bag with /clock at the recorded times, paced at --rate x real time"


def add_arguments(p):
    p.add_argument("bag", help="MCAP file written by tow-sil (run.mcap)")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    p.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                   help="only these topics (/clock is always published)")
    p.add_argument("--start", type=float, default=0.0, metavar="S",
                   help="skip the first S seconds of the bag")
    p.add_argument("--delay", type=float, default=1.0, metavar="S",
                   help="wall time given to DDS discovery before the first message (s)")
    p.add_argument("--wait-subscribers", type=int, default=0, metavar="N",
                   help="before the delay, wait (up to 60 s) until every played topic has N "
                        "matched subscribers")
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID")
    p.add_argument("--network", action="store_true", help="allow DDS traffic off loopback")
    p.add_argument("--quiet", action="store_true")


def _messages(path: str, topics):
    """(topic, type, log_time, bytes) in log-time order (indexed read of a finalised bag, else a
    stream read of a cut-short one, sorted)."""
    from tow_msgs_py.bag import read_raw
    try:
        from mcap.reader import make_reader
        with open(path, "rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            if summary is None or not summary.chunk_indexes:
                raise ValueError("no index")
            out = []
            for schema, channel, msg in reader.iter_messages(topics=topics, log_time_order=True):
                out.append((channel.topic, schema.name if schema else "", msg.log_time, msg.data))
            return out
    except Exception:  # noqa: BLE001 - unfinalised file: stream read
        rows = [(t, ty, lt, d) for t, ty, lt, _pt, d in read_raw(path, topics)]
        rows.sort(key=lambda r: r[2])
        return rows


def run(args) -> int:
    if not os.path.isfile(args.bag):
        print(f"tow-sil: play: no such bag: {args.bag}", file=sys.stderr)
        return 2
    from tow_msgs_py.bag import BagError, check_bag, truncated_warning
    try:
        finalised = check_bag(args.bag)
    except BagError as exc:
        print(f"tow-sil: play: {exc}", file=sys.stderr)
        return 2
    import math
    if not (math.isfinite(args.rate) and args.rate > 0):
        print(f"tow-sil: play: --rate must be a positive number (got {args.rate})", file=sys.stderr)
        return 2
    if not (math.isfinite(args.start) and args.start >= 0):
        print(f"tow-sil: play: --start must be >= 0 (got {args.start})", file=sys.stderr)
        return 2
    from tow_msgs_py import dds
    lease = None
    if args.domain_id is not None:
        domain = int(args.domain_id)
    elif os.environ.get("ROS_DOMAIN_ID"):
        domain = int(os.environ["ROS_DOMAIN_ID"])
    else:
        lease = dds.allocate_domain_id()
        domain = lease.domain_id
    os.environ.update(dds.ros_env(domain, network=args.network))
    for k in ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE"):
        if args.network:
            os.environ.pop(k, None)

    from tow_msgs_py import qos as Q
    from tow_msgs_py import topics as TP
    from tow_msgs_py.convert import clock_msg
    from tow_msgs_py.topics import msg_class

    want = None if args.topics is None else sorted(set(args.topics) | {TP.CLOCK})
    rows = _messages(args.bag, want)
    if not finalised:
        span = (rows[-1][2] - rows[0][2]) / 1e9 if rows else None
        print(f"tow-sil: play: {truncated_warning(args.bag, len(rows), span)}", file=sys.stderr)
    if not rows:
        print(f"tow-sil: play: no messages to play in {args.bag}"
              + (f" (topics {', '.join(want)})" if want else ""), file=sys.stderr)
        return 2
    t_bag0 = rows[0][2]
    t0 = t_bag0 + int(round(args.start * 1e9))
    rows = [r for r in rows if r[2] >= t0]
    has_clock = any(r[0] == TP.CLOCK for r in rows)

    import rclpy
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node("tow_play", start_parameter_services=False, enable_rosout=False)
    pubs = {}
    for topic, tstr, _lt, _d in rows:
        if topic in pubs:
            continue
        try:
            prof = TP.topic(topic).qos
        except KeyError:
            prof = "lockstep"
        pubs[topic] = node.create_publisher(msg_class(tstr), topic, Q.profile(prof))
    if TP.CLOCK not in pubs:
        pubs[TP.CLOCK] = node.create_publisher(msg_class(TP.topic(TP.CLOCK).type), TP.CLOCK,
                                               Q.profile("clock"))
    if not args.quiet:
        span = (rows[-1][2] - t0) / 1e9
        print(f"tow-sil: play {args.bag}: {len(rows)} messages, {span:.3f} s at {args.rate:g}x "
              f"on ROS_DOMAIN_ID={domain}", file=sys.stderr)
    stop = {"flag": False}
    import signal

    def on_sig(*_a):
        stop["flag"] = True
    old = {s: signal.signal(s, on_sig) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        if args.wait_subscribers > 0:
            end = time.monotonic() + 60.0
            while time.monotonic() < end and not stop["flag"] and any(
                    p.get_subscription_count() < args.wait_subscribers for p in pubs.values()):
                time.sleep(0.02)
        time.sleep(max(0.0, args.delay))
        wall0 = time.perf_counter()
        last_clock = None
        rate = float(args.rate)
        n = 0
        for topic, _tstr, lt, data in rows:
            if stop["flag"]:
                break
            target = wall0 + (lt - t0) / 1e9 / rate
            while True:
                d = target - time.perf_counter()
                if d <= 0:
                    break
                time.sleep(min(d, 0.05) if d > 0.002 else 0.0)
            if not has_clock and lt != last_clock:
                pubs[TP.CLOCK].publish(serialize_message(clock_msg(lt)))
                last_clock = lt
            pubs[topic].publish(bytes(data))
            n += 1
        # let reliable readers get the tail
        from rclpy.duration import Duration
        for p in pubs.values():
            try:
                p.wait_for_all_acked(Duration(seconds=1))
            except Exception:  # noqa: BLE001
                pass
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        node.destroy_node()
        rclpy.try_shutdown()
        if lease is not None:
            lease.release()
    if not args.quiet:
        print(f"tow-sil: play: {n} messages published", file=sys.stderr)
    return 130 if stop["flag"] else 0
