"""Outside bytes over DDS (loopback, this test's domain): a flight computer that publishes its
surface command as XCDR2 or big-endian CDR reaches a raw subscription unchanged and is decoded by
tow_msgs_py.external; a publisher of another type on the topic is named by type_mismatches.
The hand-built bytes come from tests/test_external_decode.py."""
import time

import pytest
import rclpy
from rclpy.node import Node
from std_msgs.msg import String

from test_external_decode import CDR_BE, NAMES, POS, T_NS, XCDR2_LE, joint_state
from tow_msgs_py import external as E
from tow_msgs_py import qos as Q
from tow_msgs_py import topics as TP


@pytest.fixture
def ctx():
    c = rclpy.Context()
    rclpy.init(context=c)
    yield c
    c.try_shutdown()


def _spin_until(nodes, cond, timeout_s=20.0):
    ex = rclpy.executors.SingleThreadedExecutor(context=nodes[0].context)
    for n in nodes:
        ex.add_node(n)
    end = time.monotonic() + timeout_s
    while not cond() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    ex.shutdown()
    return cond()


def test_xcdr2_and_big_endian_commands_over_dds(ctx):
    row = TP.topic(TP.SURFACE_CMD)
    fc = Node("outside_fc", context=ctx, enable_rosout=False, start_parameter_services=False)
    plant = Node("plant_side", context=ctx, enable_rosout=False, start_parameter_services=False)
    got = []
    plant.create_subscription(row.msg_class, TP.SURFACE_CMD, got.append, Q.profile(row.qos), raw=True)
    pub = fc.create_publisher(row.msg_class, TP.SURFACE_CMD, Q.profile(row.qos))
    assert _spin_until([fc, plant], lambda: pub.get_subscription_count() >= 1)
    sent = [joint_state(XCDR2_LE, False, 4, T_NS, NAMES, POS),
            joint_state(CDR_BE, True, 8, T_NS + 10_000_000, NAMES, POS)]
    for data in sent:
        pub.publish(data)                        # serialized bytes, sent as they are
    assert _spin_until([fc, plant], lambda: len(got) == len(sent))
    assert [bytes(g) for g in got] == sent
    for i, g in enumerate(got):
        d = E.parse_surface_cmd(g)
        assert d["t_ns"] == T_NS + 10_000_000 * i
        assert d["defl_cmd"].tolist() == [0.01, -0.02, 0.03]
    # a publisher of another type on the contract topic: never matched, named from the graph
    # (another participant: one participant cannot hold one topic name with two types)
    assert E.type_mismatches(plant, TP.SURFACE_CMD) == []
    c2 = rclpy.Context()
    rclpy.init(context=c2)
    try:
        wrong = Node("wrong_fc", context=c2, enable_rosout=False, start_parameter_services=False)
        wrong.create_publisher(String, TP.SURFACE_CMD, 10)
        assert _spin_until([plant], lambda: "wrong_fc" in str(E.type_mismatches(plant, TP.SURFACE_CMD)))
        (why,) = E.type_mismatches(plant, TP.SURFACE_CMD)
        assert why == ("/wrong_fc publishes std_msgs/msg/String (the contract type is "
                       "sensor_msgs/msg/JointState)")
        wrong.destroy_node()
    finally:
        c2.try_shutdown()
    fc.destroy_node()
    plant.destroy_node()


def test_subscription_wait_set_takes_every_message_in_order(ctx):
    """tow_msgs_py.internals.SubscriptionWaitSet (the 'waitset' executor's rclpy internals)."""
    from tow_msgs_py.fastcdr import clock_cdr
    from tow_msgs_py.internals import SubscriptionWaitSet
    row = TP.topic(TP.CLOCK)
    node = Node("ws_check", context=ctx, enable_rosout=False, start_parameter_services=False)
    got = []
    node.create_subscription(row.msg_class, TP.CLOCK, lambda m: got.append(bytes(m)),
                             Q.profile(row.qos), raw=True)
    pub = node.create_publisher(row.msg_class, TP.CLOCK, Q.profile(row.qos))
    ws = SubscriptionWaitSet(node)
    end = time.monotonic() + 20.0
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        ws.drain(50_000_000)
    sent = [clock_cdr(10_000_000 * k) for k in range(5)]
    for data in sent:
        pub.publish(data)
    while len(got) < len(sent) and time.monotonic() < end:
        ws.drain(50_000_000)
    assert got == sent
    node.destroy_node()


def test_passive_time_source_reader_follows_the_clock_without_a_wake_up(ctx):
    """The wait set's passive subscriptions: rclpy's TimeSource /clock reader (use_sim_time) is
    not waited on (a /clock alone does not end the wait: a drain returns 0), is taken with the
    drain of a waited-on /clock reader, and its raw-bytes callback (internals) sets the node's
    ROS clock as rclpy's own clock_callback does; and a node's waited-on readers are drained in
    creation order, the passive ones after them."""
    from rclpy.parameter import Parameter
    from tow_msgs_py.fastcdr import clock_cdr
    from tow_msgs_py.internals import SubscriptionWaitSet
    row = TP.topic(TP.CLOCK)
    node = Node("ws_clock", context=ctx, enable_rosout=False, start_parameter_services=False,
                parameter_overrides=[Parameter("use_sim_time", value=True)])
    (ts_sub,) = [s for s in node.subscriptions if s.topic_name == TP.CLOCK]
    pub = node.create_publisher(row.msg_class, TP.CLOCK, Q.profile(row.qos))
    imu = TP.topic(TP.SENSOR_IMU)
    node.create_subscription(imu.msg_class, TP.SENSOR_IMU, lambda m: None, Q.profile(imu.qos), raw=True)
    alone = SubscriptionWaitSet(node, passive=[ts_sub])       # waits on the IMU reader only
    end = time.monotonic() + 20.0
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.02)
    pub.publish(clock_cdr(1_230_000_000))
    time.sleep(0.2)
    t0 = time.monotonic()
    assert alone.drain(100_000_000) == 0           # the /clock is no wake-up: the wait times out
    assert time.monotonic() - t0 >= 0.09 and node.get_clock().now().nanoseconds == 0
    got = []
    mine = node.create_subscription(row.msg_class, TP.CLOCK, lambda m: got.append(bytes(m)),
                                    Q.profile(row.qos), raw=True)
    ws = SubscriptionWaitSet(node, passive=[ts_sub])
    while mine.get_publisher_count() < 1 and time.monotonic() < end:
        ws.drain(20_000_000)
    pub.publish(clock_cdr(4_560_000_001))
    while not got and time.monotonic() < end:
        ws.drain(50_000_000)
    assert got == [clock_cdr(4_560_000_001)]
    assert node.get_clock().now().nanoseconds == 4_560_000_001     # the passive one, taken too
    node.destroy_node()
