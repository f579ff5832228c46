"""The QoS the recorder subscribes with, and the offered QoS as rosbag2 stores it."""

from __future__ import annotations

from typing import Any, Sequence

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from rob1a_interfaces.ros import qos

__all__ = ["LATCHED_DEPTH", "RECORDER_DEPTH", "latched_depth", "qos_dict", "subscription_qos"]

RECORDER_DEPTH = 1000
"""History depth of the recorder's subscriptions: deeper than the stack's 50 so a recorder
that falls behind a burst (fast mode, busy executor) loses nothing."""


def qos_dict(profile: QoSProfile) -> dict[str, Any]:
    """An offered QoS profile as rosbag2 (metadata version 9) writes it."""
    def t(d) -> dict[str, int]:
        ns = d.nanoseconds
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}
    return {
        "history": profile.history.name.lower(),
        "depth": int(profile.depth),
        "reliability": profile.reliability.name.lower(),
        "durability": profile.durability.name.lower(),
        "deadline": t(profile.deadline),
        "lifespan": t(profile.lifespan),
        "liveliness": profile.liveliness.name.lower(),
        "liveliness_lease_duration": t(profile.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
    }


def subscription_qos(offered: Sequence[QoSProfile]) -> QoSProfile:
    """The stack's QoS (reliable, volatile) adapted to what the publishers offer."""
    latched = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    base = qos.STATUS if latched else qos.SENSOR
    best_effort = any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(base.depth, RECORDER_DEPTH),
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else base.reliability,
        durability=base.durability,
    )


LATCHED_DEPTH = 100
"""The history kept of a latched topic whose publishers' depth is not known: DDS discovery
does not carry a writer's history (rmw reports it UNKNOWN, depth 0). The stack's deepest
latched topic, ``sim/events``, keeps 100."""


def latched_depth(offered: Sequence[QoSProfile]) -> int:
    """How many of a topic's last messages a late subscriber gets: 0 unless every publisher
    is transient local (latched); then their depth where it is known, else LATCHED_DEPTH."""
    if not offered or any(p.durability != DurabilityPolicy.TRANSIENT_LOCAL for p in offered):
        return 0
    known = [int(p.depth) for p in offered if p.history == HistoryPolicy.KEEP_LAST and p.depth > 0]
    return max(known) if len(known) == len(offered) else LATCHED_DEPTH
