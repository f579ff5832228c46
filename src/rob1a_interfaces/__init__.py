"""The contract the rob1a nodes meet on, and what every package shares.

This package plays the role of a ROS interface package. It holds no node and no
algorithm: topic names (:mod:`~rob1a_interfaces.topics`), the lockstep protocol's pure
roles (:mod:`~rob1a_interfaces.lockstep`), the configuration layer
(:mod:`~rob1a_interfaces.config`), the one robot schema (:mod:`~rob1a_interfaces.robot`),
the compass/yaw conversion (:mod:`~rob1a_interfaces.heading`) and the error base
(:class:`~rob1a_interfaces.errors.Rob1aError`), so that the simulator, filter, control and
recording packages never import each other's internals. The rclpy side (QoS, parameters,
node ``main()``, the lockstep adapters, :class:`~rob1a_interfaces.ros.controller.LockstepController`
for your own nodes) is in :mod:`rob1a_interfaces.ros`.
"""

from rob1a_interfaces import topics
from rob1a_interfaces.config import ConfigError, ConfigNotFound, Fields, load_yaml_mapping, resolve_config
from rob1a_interfaces.errors import Rob1aError
from rob1a_interfaces.lockstep import (
    LockstepAck,
    LockstepParticipant,
    LockstepRelay,
    LockstepServer,
    ProtocolError,
    RunIdentity,
    TickBarrier,
    TickEvent,
    TickManifest,
    format_ack,
    format_manifest,
    new_run_id,
    parse_ack,
    parse_manifest,
)
from rob1a_interfaces.robot import RobotSpec, SonarSpec, load_robot, parse_robot

__all__ = [
    "ConfigError",
    "ConfigNotFound",
    "Fields",
    "LockstepAck",
    "LockstepParticipant",
    "LockstepRelay",
    "LockstepServer",
    "ProtocolError",
    "Rob1aError",
    "RobotSpec",
    "RunIdentity",
    "SonarSpec",
    "TickBarrier",
    "TickEvent",
    "TickManifest",
    "format_ack",
    "format_manifest",
    "load_robot",
    "load_yaml_mapping",
    "new_run_id",
    "parse_ack",
    "parse_manifest",
    "parse_robot",
    "resolve_config",
    "topics",
]
