"""Deprecated location: the QoS profiles live in :mod:`rob1a_interfaces.ros.qos`."""

from rob1a_interfaces.ros.qos import CLOCK, COMMAND, LOCKSTEP, SENSOR, STATUS  # noqa: F401
