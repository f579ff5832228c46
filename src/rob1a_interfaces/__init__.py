"""The contract the rob1a nodes meet on: topic names, QoS choices and the lockstep protocol.

This package plays the role of a ROS interface package. It holds no node and no
algorithm, only what publishers and subscribers must agree on, so that the simulator,
filter and control packages never import each other's internals.
"""

from rob1a_interfaces.lockstep import (
    LockstepAck,
    TickBarrier,
    TickManifest,
    format_ack,
    format_manifest,
    parse_ack,
    parse_manifest,
)
from rob1a_interfaces import topics

__all__ = [
    "LockstepAck",
    "TickBarrier",
    "TickManifest",
    "format_ack",
    "format_manifest",
    "parse_ack",
    "parse_manifest",
    "topics",
]
