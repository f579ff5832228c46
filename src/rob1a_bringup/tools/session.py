"""One command's ROS session: its own context and a hidden node, discovery waits, bounded spins.

Like ros2cli's direct node: the node's name starts with ``_`` (hidden from ``node list``),
it offers no parameter services and does not log to ``/rosout``. The session honours
``ROS_DOMAIN_ID`` and defaults to localhost-only discovery, as the rest of rob1a does.
"""

from __future__ import annotations

import os
import time
from typing import Callable

from rob1a_bringup.tools.errors import ToolError

__all__ = ["DISCOVERY_TIME", "RosSession", "expand_topic", "hidden"]

MAX_DOMAIN_ID = 232
"""The highest ROS_DOMAIN_ID whose DDS ports exist (the ROS 2 docs' limit)."""

DISCOVERY_TIME = 3.5
"""Seconds a node may take to appear: DDS participants announce themselves every 3 s, and a
new one may have to wait for the next announcement (ros2cli hides this with its daemon)."""


def hidden(name: str) -> bool:
    """True for hidden names (a token starts with ``_``), as ros2cli hides them."""
    return any(token.startswith("_") for token in name.split("/") if token)


def expand_topic(name: str) -> str:
    """``sonar/front`` -> ``/sonar/front`` (a node in the root namespace); ToolError if invalid."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name

    try:
        full = expand_topic_name(name, "rob1a", "/")
        validate_full_topic_name(full)
    except (InvalidTopicNameException, ValueError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else "invalid"
        raise ToolError(f"invalid topic name {name!r}: {reason}") from None
    return full


class RosSession:
    """A context, a hidden node and a single-threaded executor for one command.

    Use as a context manager; everything is destroyed and shut down on the way out."""

    def __init__(self, command: str) -> None:
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node

        domain = os.environ.get("ROS_DOMAIN_ID", "").strip()
        if domain and not (domain.isdigit() and int(domain) <= MAX_DOMAIN_ID):
            # Fast DDS would end the process for an id above 232, without a word from Python.
            raise ToolError(f"ROS_DOMAIN_ID must be an integer in [0, {MAX_DOMAIN_ID}], got {domain!r}")
        self.context = Context()
        try:
            rclpy.init(args=[], context=self.context)
        except Exception as exc:  # e.g. a ROS_DOMAIN_ID rcl refuses
            raise ToolError(f"cannot start ROS: {str(exc).splitlines()[0]}") from None
        self.node = Node(f"_rob1a_{command}_{os.getpid()}", context=self.context,
                         start_parameter_services=False, enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def __enter__(self) -> "RosSession":
        return self

    def __exit__(self, *exc: object) -> None:
        import rclpy

        self.executor.shutdown(timeout_sec=0.5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def ok(self) -> bool:
        """False once the context was shut down."""
        return self.context.ok()

    def spin_for(self, seconds: float) -> None:
        """Handle callbacks for ``seconds`` wall seconds."""
        deadline = time.monotonic() + seconds
        while self.ok() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.05, max(deadline - time.monotonic(), 0.0)))

    def spin_until(self, condition: Callable[[], bool], timeout: float | None) -> bool:
        """Handle callbacks until ``condition()`` holds (True) or ``timeout`` seconds pass (False)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.ok():
            if condition():
                return True
            if deadline is not None and time.monotonic() >= deadline:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return condition()

    def _graph(self) -> tuple[tuple, tuple]:
        names = tuple(sorted(self.node.get_node_names_and_namespaces()))
        topics = tuple(sorted((n, tuple(t)) for n, t in self.node.get_topic_names_and_types()))
        return names, topics

    def discover(self, found: Callable[[], bool] | None = None, *, at_most: float = DISCOVERY_TIME,
                 settle: float = 1.0) -> bool:
        """Wait for discovery. With ``found``: until it holds (True) or ``at_most`` seconds
        passed (False). Without: until other nodes are in the graph and it has not changed for
        ``settle`` seconds, or ``at_most`` seconds passed."""
        start = time.monotonic()
        own = self.node.get_fully_qualified_name()
        last, changed = self._graph(), start
        while self.ok():
            if found is not None and found():
                return True
            now = time.monotonic()
            graph = self._graph()
            if graph != last:
                last, changed = graph, now
            if now - start >= at_most:
                break
            if found is None and now - changed >= settle and any(n != own for n in self.node_names(True)):
                break
            self.executor.spin_once(timeout_sec=0.05)
        return found is not None and found()

    def node_names(self, include_hidden: bool = False) -> list[str]:
        """Full names (``/ns/name``) of the nodes in the graph, sorted."""
        names = {(ns.rstrip("/") + "/" + name) for name, ns in self.node.get_node_names_and_namespaces()}
        return sorted(n for n in names if include_hidden or not hidden(n))

    def topic_types(self, include_hidden: bool = False) -> dict[str, list[str]]:
        """Topic name -> its types, for every topic in the graph."""
        return {name: list(types) for name, types in sorted(self.node.get_topic_names_and_types())
                if include_hidden or not hidden(name)}
