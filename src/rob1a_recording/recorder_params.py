"""The recorder's parameters: declared, described and checked (``rob1a-record --help`` lists them).

String-list parameters (``topics``, ``run_metadata``, ``wait_for_nodes``) have no default
and are declared statically typed: an empty list default would make rclpy type them as
byte arrays.
"""

from __future__ import annotations

import datetime as _dt
import re
from typing import Any, Sequence

from rclpy.node import Node
from rclpy.parameter import Parameter

from rob1a_interfaces.ros.params import ParameterError, ParamSpec, check_value, declare_given, one_word
from rob1a_recording.bag_writer import COMPRESSIONS

__all__ = ["LIST_PARAMETERS", "PARAMETERS", "declare_string_lists", "default_output"]


def _string_list(what: str):
    def check(value: Any) -> str | None:
        if value is None or (isinstance(value, list) and all(isinstance(v, str) for v in value)):
            return None
        return f"must be a list of {what}, got {value!r}"
    return check


def _node_names(value: Any) -> str | None:
    """ROS node names: a letter or underscore first, then letters, digits, underscores."""
    reason = _string_list("node names")(value)
    if reason:
        return reason
    bad = [v for v in value or [] if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", v)]
    return f"must be node names (letters, digits, _), got {bad[0]!r}" if bad else None


def _metadata_list(value: Any) -> str | None:
    reason = _string_list("key=value strings")(value)
    if reason:
        return reason
    for item in value or []:
        if "=" not in item or not item.split("=", 1)[0].strip():
            return f"entries must be key=value, got {item!r}"
    return None


PARAMETERS = (
    ParamSpec("output", "", "Bag folder to create (as ros2 bag record -o); empty: rob1a_<date>-<time> in the "
              "working folder", read_only=True),
    ParamSpec("all", True, "Record every topic, as ros2 bag record -a (false when topics are given)",
              read_only=True),
    ParamSpec("flush_period", 0.5, "Wall seconds between chunk flushes: a killed recorder loses at most this",
              read_only=True, minimum=0.01, maximum=1.0),
    ParamSpec("discovery_period", 0.25, "Wall seconds between looks for new topics", minimum=0.01,
              maximum=60.0, read_only=True),
    ParamSpec("compression", "zstd", "MCAP chunk compression", choices=tuple(COMPRESSIONS), read_only=True),
    ParamSpec("lockstep_participant", "", "Take part in the sim's lockstep under this name (add it to the "
              "sim's lockstep_participants): the run does not start before every topic is subscribed, so "
              "nothing is missed even across processes; empty: not a participant", read_only=True),
    ParamSpec("run_id", "", "The run to take part in as a lockstep participant (one word); empty: the "
              "first run heard", read_only=True, validator=lambda v: v and one_word(v)),
    ParamSpec("lockstep_start_only", True, "Acknowledge only the first tick (the sim lists the recorder in "
              "lockstep_start_participants); false: acknowledge every tick", read_only=True),
)

LIST_PARAMETERS = (
    ParamSpec("topics", [], "Topics to record; unset or empty: every topic", read_only=True,
              validator=_string_list("topic names")),
    ParamSpec("run_metadata", [], "key=value pairs stored in the bag (scene, robot, seed, scenario...)",
              read_only=True, validator=_metadata_list),
    ParamSpec("wait_for_nodes", [], "Lockstep: node names that must be in the graph, every topic they publish "
              "subscribed, before the first tick is acknowledged (nodes in other processes may be discovered "
              "late)", read_only=True, validator=_node_names),
)
"""String-list parameters without a default: declared statically typed (an empty list
default would make rclpy type them as byte arrays)."""


def declare_string_lists(node: Node, specs: Sequence[ParamSpec]) -> dict[str, list[str]]:
    """Declare string-array parameters that may stay unset; unset reads as []."""
    from rcl_interfaces.msg import ParameterType

    values = {}
    for spec in specs:
        given = declare_given(node, spec.name, None, lambda: "refused")
        if given is not None:
            _, reason = check_value(spec, given)
            if reason:
                raise ParameterError(f"parameter '{spec.name}': {reason}")
        descriptor = spec.descriptor()
        descriptor.type = ParameterType.PARAMETER_STRING_ARRAY
        if given:
            node.declare_parameter(spec.name, list(given), descriptor, ignore_override=True)
        else:  # unset (or an empty list, which rclpy cannot type): declared typed, without a value
            node.declare_parameter(spec.name, Parameter.Type.STRING_ARRAY, descriptor, ignore_override=True)
        param = node.get_parameter_or(spec.name)  # NOT_SET (value None) when not given
        values[spec.name] = list(param.value or [])
    return values


def default_output(now: _dt.datetime | None = None) -> str:
    """``rob1a_YYYY_MM_DD-HH_MM_SS``, as rosbag2 names an unnamed bag."""
    return (now or _dt.datetime.now()).strftime("rob1a_%Y_%m_%d-%H_%M_%S")
