"""``rob1a topic list|info|echo|hz|pub``: ``ros2 topic`` for pip users, same output shapes.

Thin: the graph and the messages come from rclpy, the YAML from
:mod:`rob1a_bringup.tools.message_yaml`, the rate statistics from
:mod:`rob1a_bringup.tools.rate`. Each command returns its exit code; what the user
got wrong raises ToolError or MessageYamlError (one line, exit 2, printed by the caller).
"""

from __future__ import annotations

import sys
import time
from typing import TYPE_CHECKING, Any, TextIO

from rob1a_bringup.tools.errors import ToolError
from rob1a_bringup.tools.message_yaml import (
    DEFAULT_TRUNCATE_LENGTH, MessageYamlError, field_value, message_from_yaml, message_type, message_type_name,
    value_to_yaml,
)
from rob1a_bringup.tools.rate import DEFAULT_WINDOW, RateWindow
from rob1a_bringup.tools.session import DISCOVERY_TIME, RosSession, expand_topic

if TYPE_CHECKING:
    from rclpy.qos import QoSProfile

__all__ = ["topic_echo", "topic_hz", "topic_info", "topic_list", "topic_pub"]

RELIABILITY = ("system_default", "reliable", "best_effort")
DURABILITY = ("system_default", "volatile", "transient_local")


def _out(text: str, stream: TextIO | None = None) -> None:
    out = stream if stream is not None else sys.stdout
    if out is not None:  # no standard output (a detached process): nothing to say
        out.write(text)
        out.flush()


def _note(prog: str, text: str) -> None:
    print(f"{prog}: {text}", file=sys.stderr, flush=True)


def topic_list(*, show_types: bool = False, include_hidden: bool = False) -> int:
    """``rob1a topic list [-t]``: one topic a line, ``name [type]`` with ``-t``."""
    with RosSession("topic") as s:
        s.discover()
        for name, types in s.topic_types(include_hidden).items():
            _out(f"{name} [{', '.join(types)}]\n" if show_types else f"{name}\n")
    return 0


def topic_info(topic: str) -> int:
    """``rob1a topic info TOPIC``: its type and how many publish and subscribe."""
    full = expand_topic(topic)
    with RosSession("topic") as s:
        s.discover(lambda: full in s.topic_types(True))
        types = s.topic_types(True).get(full)
        if types is None:
            raise ToolError(f"unknown topic {full} (none in the graph; `rob1a topic list` shows them)")
        _out(f"Type: {', '.join(types)}\n"
             f"Publisher count: {s.node.count_publishers(full)}\n"
             f"Subscription count: {s.node.count_subscribers(full)}\n")
    return 0


def _wait_for_publisher(prog: str, s: RosSession, full: str, timeout: float | None) -> type | None:
    """The message class of ``full`` once a publisher is in the graph (None on timeout)."""
    start = time.monotonic()

    def published() -> bool:
        return s.node.count_publishers(full) > 0 and full in s.topic_types(True)

    if not s.discover(published, at_most=DISCOVERY_TIME if timeout is None else min(timeout, DISCOVERY_TIME)):
        left = None if timeout is None else timeout - (time.monotonic() - start)
        if left is not None and left <= 0:
            return None
        _note(prog, f"waiting for a publisher on {full} (Ctrl-C to stop)")
        if not s.spin_until(published, left):
            return None
    types = s.topic_types(True)[full]
    if len(types) > 1:
        raise ToolError(f"topic {full} has more than one type ({', '.join(types)}): cannot choose")
    try:
        return message_type(types[0])
    except MessageYamlError as exc:
        raise ToolError(f"topic {full}: {exc}") from None


def _qos(s: RosSession, full: str, reliability: str | None, durability: str | None,
         depth: int = 10) -> QoSProfile:
    """Subscription QoS like ros2's: what every publisher offers, unless given."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    offered = [info.qos_profile for info in s.node.get_publishers_info_by_topic(full)]
    if reliability is None:
        reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
        rel = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
    else:
        rel = {"system_default": ReliabilityPolicy.SYSTEM_DEFAULT, "reliable": ReliabilityPolicy.RELIABLE,
               "best_effort": ReliabilityPolicy.BEST_EFFORT}[reliability]
    if durability is None:
        latched = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
        dur = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
    else:
        dur = {"system_default": DurabilityPolicy.SYSTEM_DEFAULT, "volatile": DurabilityPolicy.VOLATILE,
               "transient_local": DurabilityPolicy.TRANSIENT_LOCAL}[durability]
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=rel, durability=dur)


def topic_echo(topic: str, *, once: bool = False, field: str | None = None, timeout: float | None = None,
               truncate_length: int | None = DEFAULT_TRUNCATE_LENGTH, reliability: str | None = None,
               durability: str | None = None) -> int:
    """``rob1a topic echo TOPIC``: each message as YAML followed by ``---``.

    Returns 0 (Ctrl-C, ``--once`` done), or 1 when ``timeout`` passed with no message."""
    prog = "rob1a topic echo"
    full = expand_topic(topic)
    with RosSession("topic") as s:
        cls = _wait_for_publisher(prog, s, full, timeout)
        if cls is None:  # timed out, or stopped while waiting
            if timeout is None:
                return 0
            _note(prog, f"no publisher on {full} within {timeout:g} s")
            return 1
        received = 0
        problem: list[Exception] = []

        def on_message(msg: Any) -> None:
            nonlocal received
            if problem or (once and received):
                return
            try:
                value = msg if field is None else field_value(msg, field)
            except MessageYamlError as exc:
                problem.append(exc)
                return
            received += 1
            _out(value_to_yaml(value, truncate_length) + "---\n")

        s.node.create_subscription(cls, full, on_message, _qos(s, full, reliability, durability))
        deadline = None if timeout is None else time.monotonic() + timeout
        s.spin_until(lambda: bool(problem) or (once and received > 0)
                     or (deadline is not None and time.monotonic() >= deadline), None)
        if problem:
            raise ToolError(str(problem[0]))
        if received == 0 and timeout is not None and s.ok():
            _note(prog, f"no message on {full} within {timeout:g} s")
            return 1
    return 0


def topic_hz(topic: str, *, window: int = DEFAULT_WINDOW, reliability: str | None = None,
             durability: str | None = None) -> int:
    """``rob1a topic hz TOPIC``: the receive rate (wall clock), printed once a second."""
    prog = "rob1a topic hz"
    full = expand_topic(topic)
    with RosSession("topic") as s:
        cls = _wait_for_publisher(prog, s, full, None)
        if cls is None:
            return 0
        rate = RateWindow(window)
        s.node.create_subscription(cls, full, lambda _data: rate.add(time.monotonic_ns()),
                                   _qos(s, full, reliability, durability), raw=True)
        printed_at = 0
        next_print = time.monotonic() + 1.0
        while s.ok():
            s.spin_for(max(next_print - time.monotonic(), 0.0))
            next_print += 1.0
            stats = rate.stats()
            if stats is None:
                continue
            if rate.count == printed_at:
                _out("no new messages\n")
                continue
            printed_at = rate.count
            _out(stats.text() + "\n")
    return 0


def topic_pub(topic: str, type_name: str, values: str, *, rate: float = 10.0, times: int | None = None,
              wait_matching: int | None = None, print_every: int = 1) -> int:
    """``rob1a topic pub TOPIC TYPE 'yaml'``: publish at ``rate`` Hz, ``times`` times or forever."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    prog = "rob1a topic pub"
    full = expand_topic(topic)
    cls = message_type(type_name)
    msg = message_from_yaml(cls, values)
    if rate <= 0 or not rate < float("inf"):
        raise ToolError(f"--rate must be a positive number of Hz, got {rate:g}")
    if times is not None and times < 1:
        raise ToolError(f"--times must be >= 1, got {times}")
    if wait_matching is None:
        wait_matching = 1 if times is not None else 0
    with RosSession("topic") as s:
        # Only to check the type; longer when the publisher waits for subscriptions anyway.
        s.discover(lambda: full in s.topic_types(True), at_most=DISCOVERY_TIME if wait_matching else 1.0)
        known = s.topic_types(True).get(full)
        if known and message_type_name(cls) not in known:
            raise ToolError(f"topic {full} has type {', '.join(known)}, not {message_type_name(cls)}")
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        pub = s.node.create_publisher(cls, full, qos)
        if wait_matching > 0 and pub.get_subscription_count() < wait_matching:
            _note(prog, f"waiting for {wait_matching} matching subscription(s) on {full}")
            s.spin_until(lambda: pub.get_subscription_count() >= wait_matching, None)
        _out("publisher: beginning loop\n")
        count = 0
        period = 1.0 / rate
        next_at = time.monotonic()
        while s.ok() and (times is None or count < times):
            pub.publish(msg)
            count += 1
            if print_every and count % print_every == 0:
                _out(f"publishing #{count}: {msg}\n\n")
            if times is not None and count >= times:
                break
            next_at += period
            s.spin_for(max(next_at - time.monotonic(), 0.0))
        s.spin_for(0.3)  # keep the publisher alive while reliable delivery completes
    return 0

