"""Speed layer ``local_delivery``: subscribers in the publisher's context get its messages from
an in-process queue, from the executor, in publication order; DDS still gets every one."""

from __future__ import annotations

import contextlib

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rclpy.subscription import Subscription
from sensor_msgs.msg import JointState, Range
from std_msgs.msg import Header, String

from rob1a_interfaces import speed_layers
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.ros.entry import events_executor
from ros_helpers import spin_until


def _range(stamp_s: int) -> bytes:
    msg = Range()
    msg.header.stamp.sec = stamp_s
    msg.header.frame_id = "front"
    msg.range = float(stamp_s)
    return serialize_message(msg)


@contextlib.contextmanager
def _elsewhere(ros_context):
    """A second rclpy context on the test's domain: to DDS, another process."""
    other = Context()
    rclpy.init(context=other, domain_id=ros_context.get_domain_id())
    try:
        yield other
    finally:
        rclpy.try_shutdown(context=other)


def _pair(context):
    local_delivery.install(context)
    a, b = Node("ld_pub", context=context), Node("ld_sub", context=context)
    executor = events_executor(context=context)
    executor.add_node(a)
    executor.add_node(b)
    return a, b, executor


def test_a_local_callback_runs_from_the_executor_never_inside_a_publish(ros_context):
    a, b, executor = _pair(ros_context)
    try:
        sonar = local_delivery.create_publisher(a, Range, "ld/sonar", qos.SENSOR)
        echo = local_delivery.create_publisher(b, Header, "ld/echo", qos.LOCKSTEP)
        publishing = [False]
        running = [0]
        seen: list[tuple[str, bytes, bool, int]] = []

        def on_sonar(data: bytes) -> None:
            running[0] += 1
            seen.append(("sonar", data, publishing[0], running[0]))
            publishing[0] = True
            echo.publish(Header(frame_id=str(len(seen))))  # a callback that publishes: no nested call
            publishing[0] = False
            running[0] -= 1

        def on_echo(msg: Header) -> None:
            seen.append(("echo", msg.frame_id.encode(), publishing[0], running[0]))

        sub = local_delivery.create_subscription(b, Range, "ld/sonar", on_sonar, qos.SENSOR, raw=True)
        local_delivery.create_subscription(a, Header, "ld/echo", on_echo, qos.LOCKSTEP)
        assert not isinstance(sub, Subscription) and sub.topic_name == "/ld/sonar"
        sent = [_range(i) for i in range(5)]
        publishing[0] = True
        for data in sent:
            sonar.publish(data)
        publishing[0] = False
        assert seen == []  # nothing delivered by the publishes themselves
        assert spin_until(executor, lambda: len(seen) == 10)
        assert [data for kind, data, _, _ in seen if kind == "sonar"] == sent  # same bytes, in order
        assert sorted(data for kind, data, _, _ in seen if kind == "echo") == [b"1", b"2", b"3", b"4", b"5"]
        assert not any(inside for _, _, inside, _ in seen)
        assert all(depth in (0, 1) for _, _, _, depth in seen)
    finally:
        local_delivery.uninstall(ros_context)


def test_a_typed_local_subscription_gets_a_message_of_its_own(ros_context):
    a, b, executor = _pair(ros_context)
    try:
        pub = local_delivery.create_publisher(a, JointState, "ld/ticks", qos.SENSOR)
        got: list[JointState] = []
        local_delivery.create_subscription(b, JointState, "ld/ticks", got.append, qos.SENSOR)
        pub.publish(serialize_message(JointState(name=["left_wheel"], position=[3.5])))
        assert spin_until(executor, lambda: len(got) == 1)
        assert got[0].name == ["left_wheel"] and list(got[0].position) == [3.5]
    finally:
        local_delivery.uninstall(ros_context)


def test_a_late_subscriber_in_another_context_still_gets_the_messages(ros_context):
    a, b, executor = _pair(ros_context)
    with _elsewhere(ros_context) as other:
        try:
            pub = local_delivery.create_publisher(a, Range, "ld/late", qos.SENSOR)
            local_got: list[bytes] = []
            local_delivery.create_subscription(b, Range, "ld/late", local_got.append, qos.SENSOR, raw=True)
            for i in range(3):
                pub.publish(_range(i))
            assert spin_until(executor, lambda: len(local_got) == 3)
            # The local subscription has no DDS reader (docs/lockstep.md): nobody matched yet.
            assert pub.get_subscription_count() == 0
            outside = Node("ld_outside", context=other)
            far_got: list[bytes] = []
            outside.create_subscription(Range, "ld/late", far_got.append, qos.SENSOR, raw=True)
            far = events_executor(context=other)
            far.add_node(outside)
            assert spin_until(executor, lambda: pub.get_subscription_count() == 1)
            for i in range(3, 6):
                pub.publish(_range(i))
            assert spin_until(far, lambda: len(far_got) == 3)
            assert spin_until(executor, lambda: len(local_got) == 6)
            assert far_got == local_got[3:] == [_range(i) for i in range(3, 6)]
        finally:
            local_delivery.uninstall(ros_context)


def test_switched_off_or_best_effort_the_subscription_is_a_dds_one(ros_context):
    speed_layers.DISABLED.add(local_delivery.LAYER)
    try:
        local_delivery.install(ros_context)
        node = Node("ld_off", context=ros_context)
        local_delivery.create_publisher(node, Range, "ld/off", qos.SENSOR)
        sub = local_delivery.create_subscription(node, Range, "ld/off", lambda data: None, qos.SENSOR, raw=True)
        assert isinstance(sub, Subscription)
    finally:
        speed_layers.DISABLED.discard(local_delivery.LAYER)
        local_delivery.uninstall(ros_context)
    local_delivery.install(ros_context, closed=True)
    try:
        node = Node("ld_best_effort", context=ros_context)
        local_delivery.create_publisher(node, String, "ld/result", qos.STATE)
        sub = local_delivery.create_subscription(node, String, "ld/result", lambda msg: None, qos.RESULT_BEST_EFFORT)
        assert isinstance(sub, Subscription)  # a queue delivers every message: only reliable ones are local
    finally:
        local_delivery.uninstall(ros_context)


def test_a_latched_subscriber_gets_what_its_publisher_keeps_then_the_new_ones_and_dds_keeps_it_too(ros_context):
    a, b, executor = _pair(ros_context)
    with _elsewhere(ros_context) as other:
        try:
            pub = local_delivery.create_publisher(a, String, "ld/state", qos.STATE)   # depth 1: the latest
            for text in ("turn", "move"):
                pub.publish(String(data=text))
            got: list[str] = []
            sub = local_delivery.create_subscription(b, String, "ld/state", lambda m: got.append(m.data), qos.STATUS)
            volatile: list[str] = []
            local_delivery.create_subscription(b, String, "ld/state", lambda m: volatile.append(m.data),
                                               qos.RESULT_RELIABLE)
            assert not isinstance(sub, Subscription) and got == []   # queued, from the executor
            assert spin_until(executor, lambda: got == ["move"])     # only what a depth-1 writer keeps
            pub.publish(String(data="stop"))
            assert spin_until(executor, lambda: got == ["move", "stop"])
            assert volatile == ["stop"]                              # a volatile reader gets no history
            # Latched messages also go to DDS each time: a reader that comes later, elsewhere,
            # gets the state now from DDS's own history.
            outside = Node("ld_outside_state", context=other)
            far: list[str] = []
            outside.create_subscription(String, "ld/state", lambda m: far.append(m.data), qos.STATUS)
            far_executor = events_executor(context=other)
            far_executor.add_node(outside)
            assert spin_until(far_executor, lambda: far == ["stop"])
        finally:
            local_delivery.uninstall(ros_context)


def test_closed_a_subscription_before_any_publisher_is_local_open_or_published_elsewhere_it_is_dds(ros_context):
    with _elsewhere(ros_context) as other:
        try:
            local_delivery.install(ros_context, closed=True)
            a, b = Node("ld_sim", context=ros_context), Node("ld_control", context=ros_context)
            executor = events_executor(context=ros_context)
            executor.add_node(a)
            executor.add_node(b)
            got: list[bytes] = []
            early = local_delivery.create_subscription(a, Header, "ld/ack", got.append, qos.LOCKSTEP, raw=True)
            assert not isinstance(early, Subscription) and early.get_publisher_count() == 0
            ack = local_delivery.create_publisher(b, Header, "ld/ack", qos.LOCKSTEP)   # comes later, from here
            assert early.get_publisher_count() == 1
            sent = [serialize_message(Header(frame_id=str(i))) for i in range(3)]
            for data in sent:
                ack.publish(data)
            assert spin_until(executor, lambda: got == sent)
            recorder_ack = local_delivery.create_publisher(b, Header, "ld/ack", qos.LOCKSTEP, shared=True)
            assert isinstance(recorder_ack, local_delivery.LocalPublisher)   # closed: nobody else can ack
            # Something publishes the topic from elsewhere already: it must be heard, over DDS.
            outside = Node("ld_outside_pub", context=other)
            outside.create_publisher(Header, "ld/cmd", qos.LOCKSTEP)
            assert spin_until(executor, lambda: a.count_publishers("/ld/cmd") == 1)
            heard = local_delivery.create_subscription(a, Header, "ld/cmd", lambda data: None, qos.LOCKSTEP, raw=True)
            assert isinstance(heard, Subscription)
            local_delivery.uninstall(ros_context)
            # Not closed (a learner's node may publish from its own code): left to DDS.
            local_delivery.install(ros_context)
            open_sub = local_delivery.create_subscription(a, Header, "ld/ack2", lambda data: None, qos.LOCKSTEP, raw=True)
            assert isinstance(open_sub, Subscription)
            # A publisher of a topic a learner's node publishes too stays a DDS one there, so a
            # subscription made after it still hears them all.
            shared = local_delivery.create_publisher(b, Header, "ld/ack3", qos.LOCKSTEP, shared=True)
            assert not isinstance(shared, local_delivery.LocalPublisher)
            later = local_delivery.create_subscription(a, Header, "ld/ack3", lambda data: None, qos.LOCKSTEP, raw=True)
            assert isinstance(later, Subscription)
        finally:
            local_delivery.uninstall(ros_context)


def test_a_dds_reader_in_the_process_keeps_up_with_a_chain_of_local_deliveries(ros_context):
    # A tick that goes round in-process never waits for DDS: without the queue's bell a DDS
    # reader beside it (rclpy's own /clock reader, the live view) fell 20-49 turns behind and
    # lost messages; with it each message is taken by the turn after the one that sent it.
    local_delivery.install(ros_context, closed=True)
    try:
        a, b = Node("ld_chain_a", context=ros_context), Node("ld_chain_b", context=ros_context)
        executor = events_executor(context=ros_context)
        executor.add_node(a)
        executor.add_node(b)
        hop = local_delivery.create_publisher(a, Header, "ld/hop", qos.LOCKSTEP)
        clock = local_delivery.create_publisher(a, Header, "ld/clock", qos.LOCKSTEP)
        turns: list[int] = []
        heard: list[int] = []
        behind: list[int] = []

        def on_hop(msg: Header) -> None:   # each turn sends the next one, and a message to DDS
            n = msg.stamp.sec
            behind.append(n - (heard[-1] if heard else 0))
            turns.append(n)
            if n < 300:
                out = Header()
                out.stamp.sec = n + 1
                clock.publish(out)
                hop.publish(out)

        local_delivery.create_subscription(b, Header, "ld/hop", on_hop, qos.LOCKSTEP)
        dds = b.create_subscription(Header, "ld/clock", lambda m: heard.append(m.stamp.sec), qos.LOCKSTEP)
        assert spin_until(executor, lambda: clock.get_subscription_count() == 1 and dds.get_publisher_count() == 1)
        first = Header()
        first.stamp.sec = 1
        hop.publish(first)
        assert spin_until(executor, lambda: len(turns) == 300 and len(heard) == 299)
        assert heard == list(range(2, 301))   # none lost, in order
        assert max(behind) <= 2, max(behind)
    finally:
        local_delivery.uninstall(ros_context)
