"""Foreign ROS traffic in a run's domain: a node that is not one of the run's own and
publishes on a topic the run uses, or a second node under one of the run's own names.

Either makes the run void: what it recorded may mix two runs. Read from the ROS graph
(:meth:`rclpy.node.Node.get_publishers_info_by_topic` and friends) of any node of the run.
"""

from __future__ import annotations

from collections import Counter
from typing import Iterable

from rclpy.node import Node

__all__ = ["IGNORED_TOPICS", "find_foreign_traffic"]

IGNORED_TOPICS = frozenset({"/rosout", "/parameter_events"})
"""Topics every node publishes on: not the run's."""


UNKNOWN = "_NODE_NAME_UNKNOWN_"
"""rmw's name for an endpoint whose node is not discovered yet (a moment of start-up)."""


def _full_name(namespace: str, name: str) -> str:
    return f"{namespace.rstrip('/')}/{name}"


def find_foreign_traffic(node: Node, own_nodes: Iterable[str], domain_id: int) -> str | None:
    """One line naming the first foreign publisher or doubled node name, or None."""
    own = {name if name.startswith("/") else f"/{name}" for name in own_nodes}
    counts = Counter(_full_name(ns, name) for name, ns in node.get_node_names_and_namespaces())
    for name in sorted(own):
        if counts[name] > 1:
            return (f"foreign ROS traffic on domain {domain_id}: {counts[name]} nodes are named {name} "
                    f"(another run's?); the run is void")
    for topic, _ in node.get_topic_names_and_types():
        if topic in IGNORED_TOPICS:
            continue
        publishers = {_full_name(i.node_namespace, i.node_name) for i in node.get_publishers_info_by_topic(topic)
                      if i.node_name != UNKNOWN}
        foreign = sorted(publishers - own)
        if not foreign:
            continue
        users = publishers | {_full_name(i.node_namespace, i.node_name)
                              for i in node.get_subscriptions_info_by_topic(topic)}
        if users & own:
            return f"foreign ROS traffic on domain {domain_id}: node {foreign[0]} publishes {topic}; the run is void"
    return None
