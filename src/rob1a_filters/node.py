"""``rob1a-filters``: the filter node. Raw sensor topics in, filtered twins out.

Thin on purpose: it converts messages and parameters; the filtering, the gating of
"no detection" readings and the lockstep bookkeeping live in the pure-Python core
(:mod:`rob1a_filters`, :class:`rob1a_interfaces.lockstep.LockstepRelay`).

Subscribes ``sonar/<name>`` (sensor_msgs/Range) for each name of ``sonars``, ``heading``
(sensor_msgs/Imu) and, in lockstep, ``lockstep/tick``; publishes ``filtered/sonar/<name>``,
``filtered/heading`` (same stamps and frames as the raw messages) and, in lockstep,
``filters/tick``. See docs/filters.md.

The per-tick messages are read and written as serialized bytes
(:mod:`rob1a_interfaces.ros.serialized`): a filtered message is the raw one with its
``range`` (or orientation) rewritten. The topics and types are the ordinary ones.
"""

from __future__ import annotations

import functools
import math
import sys
from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from sensor_msgs.msg import Imu, Range

from rob1a_filters.angles import compass_from_yaw, quaternion_from_yaw, yaw_from_compass, yaw_from_quaternion
from rob1a_filters.chain_spec import STAGE_SYNTAX, ChainSpec, parse_chain_spec
from rob1a_filters.errors import FilterConfigError
from rob1a_filters.sensor_filters import SensorFilter, validate_sensor_names
from rob1a_interfaces import topics
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.ros.entry import run_node
from rob1a_interfaces.ros.lockstep import RelayEndpoint
from rob1a_interfaces.ros.node_log import NodeLog
from rob1a_interfaces.ros.params import ParamSpec, declare_parameters, one_word
from rob1a_interfaces.ros.serialized import MessageLayout, header_stamp_ns

__all__ = ["FilterNode", "PARAMETERS", "main"]

_SYNTAX = ", ".join(STAGE_SYNTAX.values())


def _reason(check: Any, value: Any) -> str | None:
    try:
        check(list(value))
    except FilterConfigError as exc:
        return str(exc)
    return None


PARAMETERS = (
    ParamSpec("sonars", ["front", "back", "left", "right"], "Sonar names to filter: sonar/<name> -> "
              "filtered/sonar/<name>", read_only=True, validator=functools.partial(_reason, validate_sensor_names)),
    ParamSpec("sonar_chain", ["median:3", "iir:0.6"], f"Filter chain of each sonar, stages applied in order: "
              f"{_SYNTAX}", validator=functools.partial(_reason, parse_chain_spec)),
    ParamSpec("heading_chain", ["iir:0.6"], f"Filter chain of the compass heading (angle mode): {_SYNTAX}",
              validator=functools.partial(_reason, functools.partial(parse_chain_spec, angular=True))),
    ParamSpec("sonar_reset_gap", 1, "Consecutive no-detection readings after which a sonar's chain restarts "
              "when a detection returns (1 = after any gap)", minimum=1, maximum=1_000_000),
    ParamSpec("lockstep", True, "Take part in the lockstep protocol: hold outputs until the sim's tick "
              "completes, then publish filters/tick", read_only=True),
    ParamSpec("run_id", "", "The run to relay (one word); empty: the first run heard", read_only=True,
              validator=lambda v: v and one_word(v)),
)


class FilterNode(Node):
    """Filters each sonar with its own chain and the compass with an angle chain.

    Keyword arguments go to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``,
    ``namespace``...). A bad parameter raises :class:`ParameterError` naming it; a chain
    changed at run time (``ros2 param set`` style) rebuilds the chains.
    """

    def __init__(self, node_name: str = "filters", **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self._log = NodeLog(self.get_logger())
        p = declare_parameters(self, PARAMETERS)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._sonar_spec: ChainSpec = parse_chain_spec(list(p["sonar_chain"]))
        self._heading_spec: ChainSpec = parse_chain_spec(list(p["heading_chain"]), angular=True)
        self._reset_gap: int = p["sonar_reset_gap"]
        self._sonar_names = list(p["sonars"])
        self._range_layout = MessageLayout(Range, ["range"])
        self._orientation_layout = MessageLayout(Imu, ["orientation.x", "orientation.y", "orientation.z",
                                                       "orientation.w"])
        self._unknown_orientation_layout = MessageLayout(Imu, ["orientation_covariance[0]"])
        self._sonar_raw: dict[str, str] = {}
        self._sonar_pub: dict[str, Publisher] = {}
        raw_topics = [topics.sonar(n) for n in self._sonar_names] + [topics.HEADING]
        self.relay = RelayEndpoint(self, raw_topics, run_id=p["run_id"]) if p["lockstep"] else None
        for name in self._sonar_names:
            sub = local_delivery.create_subscription(self, Range, topics.sonar(name),
                                                     functools.partial(self._on_sonar, name), qos.SENSOR, raw=True)
            self._sonar_raw[name] = sub.topic_name
            self._sonar_pub[name] = local_delivery.create_publisher(self, Range, topics.filtered(topics.sonar(name)),
                                                                    qos.SENSOR)
        heading_sub = local_delivery.create_subscription(self, Imu, topics.HEADING, self._on_heading, qos.SENSOR,
                                                         raw=True)
        self._heading_raw = heading_sub.topic_name
        self._heading_pub = local_delivery.create_publisher(self, Imu, topics.filtered(topics.HEADING), qos.SENSOR)
        self._rebuild_sonar_filters()
        self._heading_filter = SensorFilter.for_heading(self._heading_spec)
        self.get_logger().info(
            f"filtering sonars {self._sonar_names} with {self._sonar_spec}, heading with "
            f"{self._heading_spec}; lockstep {'on' if self.relay else 'off'}")

    # ------------------------------------------------------------------ parameters

    def _apply_parameters(self, parameters: list[Parameter]) -> None:
        """Runtime changes (already validated by the declared specs): rebuild the chains."""
        names: dict[str, Any] = {param.name: param.value for param in parameters}
        if "sonar_chain" in names:
            self._sonar_spec = parse_chain_spec(list(names["sonar_chain"]))
        if "sonar_reset_gap" in names:
            self._reset_gap = int(names["sonar_reset_gap"])
        if {"sonar_chain", "sonar_reset_gap"} & names.keys():
            self._rebuild_sonar_filters()
            self._log.info(f"sonar chains rebuilt: {self._sonar_spec}, reset gap {self._reset_gap}")
        if "heading_chain" in names:
            self._heading_spec = parse_chain_spec(list(names["heading_chain"]), angular=True)
            self._heading_filter = SensorFilter.for_heading(self._heading_spec)
            self._log.info(f"heading chain rebuilt: {self._heading_spec}")

    def _rebuild_sonar_filters(self) -> None:
        self._sonar_filters = {name: SensorFilter.for_range(self._sonar_spec, reset_after=self._reset_gap)
                               for name in self._sonar_names}
        # What a sonar's message needs, in one lookup: a P3-DX tick brings 16 of them, and
        # per-message Python is what a 16-sonar tick pays 16 times (issue 26).
        self._sonar_slots = {name: (self._sonar_raw[name], self._sonar_pub[name], f,
                                    bool(f.chain.bias_estimators)) for name, f in self._sonar_filters.items()}

    # ------------------------------------------------------------------ data

    def _on_sonar(self, name: str, data: bytes) -> None:
        raw_topic, publisher, sensor_filter, has_bias = self._sonar_slots[name]
        stamp = header_stamp_ns(data)
        relay = self.relay
        if relay is not None and not relay.core.is_new(raw_topic, stamp):
            return  # a re-sent tick's data: filtered once already
        layout = self._range_layout.template_for(data)
        (reading,) = layout.decode(data)
        out = layout.patch(data, (float(sensor_filter.update(reading)),))  # the raw message, range filtered
        if has_bias and sensor_filter.bias_pending:
            self._report_bias(raw_topic, sensor_filter, "m")
        if relay is None:
            publisher.publish(out)
        else:
            relay.output(raw_topic, stamp, publisher, out)

    def _on_heading(self, data: bytes) -> None:
        stamp = header_stamp_ns(data)
        if self.relay is not None and not self.relay.core.is_new(self._heading_raw, stamp):
            return
        layout = self._orientation_layout.template_for(data)
        compass = compass_from_yaw(yaw_from_quaternion(*layout.decode(data)))
        value = self._heading_filter.update(compass)
        if math.isfinite(value):
            out = layout.patch(data, quaternion_from_yaw(yaw_from_compass(value)))
        else:  # no usable heading: mark the orientation unknown (REP 145)
            out = self._unknown_orientation_layout.template_for(data).patch(data, (-1.0,))
        if self._heading_filter.bias_pending:
            self._report_bias(self._heading_raw, self._heading_filter, "deg")
        self._emit(self._heading_raw, self._heading_pub, out, stamp)

    def _emit(self, raw_topic: str, publisher: Publisher, out: bytes, stamp: int) -> None:
        if self.relay is None:
            publisher.publish(out)
        else:
            self.relay.output(raw_topic, stamp, publisher, out)

    def _report_bias(self, topic: str, sensor_filter: SensorFilter, unit: str) -> None:
        for stage in sensor_filter.new_bias_estimates():
            if stage.correcting:
                self._log.info(
                    f"{topic}: bias {stage.bias:+.4g} {unit} over {stage.samples} readings "
                    f"(mean {stage.mean:.4g}, reference {stage.reference:.4g}); correcting")
            else:
                self._log.info(f"{topic}: mean {stage.mean:.4g} {unit} over {stage.samples} readings")

    # ------------------------------------------------------------------ introspection

    @property
    def sonar_filters(self) -> dict[str, SensorFilter]:
        """The current filter of each sonar (one instance each)."""
        return dict(self._sonar_filters)

    @property
    def heading_filter(self) -> SensorFilter:
        """The current compass filter."""
        return self._heading_filter


def main(args: list[str] | None = None) -> int:
    """``rob1a-filters``: run the filter node until Ctrl-C; a bad parameter exits 2 with one line."""
    return run_node("rob1a-filters", FilterNode, args, parameters=PARAMETERS,
                    description="The rob1a filter node: raw sonar and compass topics in, filtered twins out.")


if __name__ == "__main__":
    sys.exit(main())
