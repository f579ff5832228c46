"""SpinSlices: a run loop gets control back on time, however busy the executor is."""

from __future__ import annotations

import time

from rclpy.clock import Clock, ClockType
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from std_msgs.msg import Header

from rob1a_interfaces.ros import qos
from rob1a_interfaces.ros.spinning import SpinSlices


def _busy_chain(ros_context):
    """Two nodes passing one message back and forth for ever: an executor that never idles
    (as in a fast lockstep run)."""
    a = Node("slice_ping", context=ros_context)
    b = Node("slice_pong", context=ros_context)
    ping = a.create_publisher(Header, "slice/ping", qos.LOCKSTEP)
    pong = b.create_publisher(Header, "slice/pong", qos.LOCKSTEP)
    passes = [0]

    def on_pong(data: bytes) -> None:
        passes[0] += 1
        ping.publish(data)

    b.create_subscription(Header, "slice/ping", pong.publish, qos.LOCKSTEP, raw=True)
    a.create_subscription(Header, "slice/pong", on_pong, qos.LOCKSTEP, raw=True)
    executor = EventsExecutor(context=ros_context)
    executor.add_node(a)
    executor.add_node(b)
    deadline = time.monotonic() + 10
    while (a.count_subscribers("slice/ping") == 0 or b.count_subscribers("slice/pong") == 0) \
            and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    ping.publish(Header())
    return executor, a, passes


def test_a_slice_of_a_busy_executor_ends_after_its_period(ros_context):
    executor, node, passes = _busy_chain(ros_context)
    slices = SpinSlices(executor, node, 0.01)
    # A guard of the test's own: were the slices' end left to the executor's timeout, a
    # slice would never end (the test would hang); this ends it after 2 s, and fails it.
    node.create_timer(2.0, slices.wake, clock=Clock(clock_type=ClockType.STEADY_TIME))
    try:
        lengths = []
        for _ in range(10):
            start = time.monotonic()
            slices.spin()
            lengths.append(time.monotonic() - start)
        # The executor had work at every moment (the chain went on), and still each slice
        # came back after about its period: Ctrl-C and the run's limits are looked at.
        assert passes[0] > 50
        # (bounds halfway to what the faults give: a slice left to run would take the guard's
        # 2 s; a loaded machine may hold a 10 ms slice far longer than its period)
        assert max(lengths) < 1.0, lengths
        assert sorted(lengths)[5] > 0.004, lengths   # slices, not one callback each
    finally:
        executor.shutdown()


def test_wake_ends_the_slice_at_once(ros_context):
    executor, node, passes = _busy_chain(ros_context)
    slices = SpinSlices(executor, node, 5.0)
    woken_at = []

    def wake_soon() -> None:
        if passes[0] >= 20 and not woken_at:
            woken_at.append(passes[0])
            slices.wake()

    node.create_subscription(Header, "slice/ping", lambda _: wake_soon(), qos.LOCKSTEP, raw=True)
    try:
        start = time.monotonic()
        slices.spin()
        # halfway to the slice's 5 s period, which a wake that did not end it would take
        assert time.monotonic() - start < 2.5 and woken_at and woken_at[0] >= 20
        slices.wake()                      # woken between slices: the next one returns at once
        start = time.monotonic()
        slices.spin()
        assert time.monotonic() - start < 2.5
    finally:
        executor.shutdown()
