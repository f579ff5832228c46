"""``rob1a-filters``: the filter node. Raw sensor topics in, filtered twins out.

Thin on purpose: it converts messages and parameters; the filtering, the gating of
"no detection" readings and the lockstep bookkeeping live in the pure-Python core.

Subscribes ``sonar/<name>`` (sensor_msgs/Range) for each name of ``sonars``, ``heading``
(sensor_msgs/Imu) and, in lockstep, ``lockstep/tick``; publishes ``filtered/sonar/<name>``,
``filtered/heading`` (same stamps and frames as the raw messages) and, in lockstep,
``filters/tick``. See docs/filters.md.

The per-tick messages are read and written as serialized bytes
(:mod:`rob1a_interfaces.ros.serialized`): a filtered message is the raw one with its
``range`` (or orientation) rewritten, and rclpy's field-by-field Python conversion, which
costs more than the delivery, is skipped. The topics and types are the ordinary ones.
"""

from __future__ import annotations

import functools
import math
import sys
from typing import Any

from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from sensor_msgs.msg import Imu, Range
from std_msgs.msg import Header

from rob1a_filters.angles import compass_from_yaw, quaternion_from_yaw, yaw_from_compass, yaw_from_quaternion
from rob1a_filters.chain_spec import STAGE_SYNTAX, ChainSpec, parse_chain_spec
from rob1a_filters.errors import FilterConfigError
from rob1a_filters.sensor_filters import SensorFilter, validate_sensor_names
from rob1a_filters.tick_outbox import StampDeduplicator, TickOutbox
from rob1a_interfaces import topics
from rob1a_interfaces.ros import qos
from rob1a_interfaces.ros.entry import run_node
from rob1a_interfaces.ros.serialized import MessageLayout, decode_header, encode_header, header_stamp_ns
from rob1a_interfaces.ros.sim_clock import take_clock_raw
from rob1a_interfaces.lockstep import ProtocolError, TickBarrier, format_manifest, parse_manifest

__all__ = ["FilterNode", "main", "DEFAULTS"]

NODE_NAME = "filters"
SPIN_SLICE_SEC = 0.25
DEFAULTS: dict[str, Any] = {
    "sonars": ["front", "back", "left", "right"],
    "sonar_chain": ["median:3", "iir:0.6"],
    "heading_chain": ["iir:0.6"],
    "sonar_reset_gap": 1,
    "lockstep": True,
}
_SYNTAX = ", ".join(STAGE_SYNTAX.values())


class FilterNode(Node):
    """Filters each sonar with its own chain and the compass with an angle chain.

    Keyword arguments go to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``,
    ``namespace``...). A bad parameter raises :class:`FilterConfigError` naming it.
    """

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        take_clock_raw(self)  # /clock comes every tick in lockstep
        self._started = False
        self._rejection: str | None = None
        self._staged: dict[str, Any] = {}
        self._sonar_spec: ChainSpec | None = None
        self._heading_spec: ChainSpec | None = None
        self._reset_gap = int(DEFAULTS["sonar_reset_gap"])
        # Callbacks first, so the initial values (overrides, params file) go through them.
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        try:
            names = self._declare(
                "sonars", "sonar names to filter: sonar/<name> -> filtered/sonar/<name> (read only)",
                read_only=True,
            )
            self._declare("sonar_chain", f"filter chain of each sonar, stages applied in order: {_SYNTAX}")
            self._declare("heading_chain", f"filter chain of the compass heading (angle mode): {_SYNTAX}")
            self._declare(
                "sonar_reset_gap",
                "consecutive no-detection readings after which a sonar's chain restarts when a "
                "detection returns (1 = after any gap)",
                integer_range=[IntegerRange(from_value=1, to_value=1_000_000, step=1)],
            )
            self._lockstep = bool(self._declare(
                "lockstep", "take part in the lockstep protocol: hold outputs until the sim's tick "
                "completes, then publish filters/tick (read only)", read_only=True,
            ))
        except FilterConfigError:
            self.destroy_node()
            raise
        self._sonar_names = list(names)

        self._dedupe = StampDeduplicator()
        self._outbox: TickOutbox[tuple[Publisher, bytes]] = TickOutbox()
        self._range_layout = MessageLayout(Range, ["range"])
        self._orientation_layout = MessageLayout(Imu, ["orientation.x", "orientation.y", "orientation.z",
                                                       "orientation.w"])
        self._unknown_orientation_layout = MessageLayout(Imu, ["orientation_covariance[0]"])
        self._sonar_raw: dict[str, str] = {}
        self._sonar_pub: dict[str, Publisher] = {}
        self._sonar_out: dict[str, str] = {}
        self._sonar_filters: dict[str, SensorFilter] = {}
        self._raw_subscriptions = []
        for name in self._sonar_names:
            sub = self.create_subscription(
                Range, topics.sonar(name), functools.partial(self._on_sonar, name), qos.SENSOR, raw=True
            )
            self._sonar_raw[name] = sub.topic_name
            self._sonar_pub[name] = self.create_publisher(Range, topics.filtered(topics.sonar(name)), qos.SENSOR)
            self._sonar_out[name] = self._sonar_pub[name].topic_name
            self._raw_subscriptions.append(sub)
        heading_sub = self.create_subscription(Imu, topics.HEADING, self._on_heading, qos.SENSOR, raw=True)
        self._heading_raw = heading_sub.topic_name
        self._heading_pub = self.create_publisher(Imu, topics.filtered(topics.HEADING), qos.SENSOR)
        self._heading_out = self._heading_pub.topic_name
        self._raw_subscriptions.append(heading_sub)
        self._rebuild_sonar_filters()
        self._rebuild_heading_filter()

        self._barrier: TickBarrier | None = None
        self._tick_stamps: dict[int, int] = {}  # stamp -> tick index
        self._last_tick: bytes | None = None
        if self._lockstep:
            tick_sub = self.create_subscription(Header, topics.LOCKSTEP_TICK, self._on_tick, qos.LOCKSTEP,
                                                raw=True)
            self._tick_source = tick_sub.topic_name
            self._tick_pub = self.create_publisher(Header, topics.FILTERS_TICK, qos.LOCKSTEP)
            self._barrier = TickBarrier(
                sources=[self._tick_source], inputs=[*self._sonar_raw.values(), self._heading_raw]
            )
        self._started = True
        self.get_logger().info(
            f"filtering sonars {self._sonar_names} with {self._sonar_spec}, heading with "
            f"{self._heading_spec}; lockstep {'on' if self._lockstep else 'off'}"
        )

    # ------------------------------------------------------------------ parameters

    def _declare(self, name: str, description: str, **descriptor: Any) -> Any:
        self._rejection = None
        try:
            value = self.declare_parameter(
                name, DEFAULTS[name], ParameterDescriptor(description=description, **descriptor)
            ).value
        except InvalidParameterValueException as exc:
            reason = str(exc).removesuffix(f": {name}").partition("Reason: ")[2] or str(exc)
            raise FilterConfigError(self._rejection or f"parameter {name}: {reason}") from None
        except InvalidParameterTypeException as exc:
            text = str(exc).removesuffix(f": {name}")
            raise FilterConfigError(
                f"parameter {name}: wrong type, default is {DEFAULTS[name]!r} ({text})"
            ) from None
        return [] if value is None and isinstance(DEFAULTS[name], list) else value

    def _validate_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        staged: dict[str, Any] = {}
        for parameter in parameters:
            value = parameter.value
            if value is None:  # `-p name:=[]` arrives untyped
                value = []
            try:
                if parameter.name == "sonar_chain":
                    staged[parameter.name] = parse_chain_spec(list(value))
                elif parameter.name == "heading_chain":
                    staged[parameter.name] = parse_chain_spec(list(value), angular=True)
                elif parameter.name == "sonars":
                    staged[parameter.name] = validate_sensor_names(list(value))
                elif parameter.name == "sonar_reset_gap":
                    staged[parameter.name] = int(value)
            except FilterConfigError as exc:
                self._rejection = f"parameter {parameter.name}: {exc}"
                return SetParametersResult(successful=False, reason=self._rejection)
        self._staged = staged
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters: list[Parameter]) -> None:
        staged, self._staged = self._staged, {}
        if "sonar_chain" in staged:
            self._sonar_spec = staged["sonar_chain"]
        if "heading_chain" in staged:
            self._heading_spec = staged["heading_chain"]
        if "sonar_reset_gap" in staged:
            self._reset_gap = staged["sonar_reset_gap"]
        if not self._started:
            return
        if {"sonar_chain", "sonar_reset_gap"} & staged.keys():
            self._rebuild_sonar_filters()
            self.get_logger().info(f"sonar chains rebuilt: {self._sonar_spec}, reset gap {self._reset_gap}")
        if "heading_chain" in staged:
            self._rebuild_heading_filter()
            self.get_logger().info(f"heading chain rebuilt: {self._heading_spec}")

    def _rebuild_sonar_filters(self) -> None:
        assert self._sonar_spec is not None
        self._sonar_filters = {
            name: SensorFilter.for_range(self._sonar_spec, reset_after=self._reset_gap)
            for name in self._sonar_names
        }

    def _rebuild_heading_filter(self) -> None:
        assert self._heading_spec is not None
        self._heading_filter = SensorFilter.for_heading(self._heading_spec)

    # ------------------------------------------------------------------ data

    def _on_sonar(self, name: str, data: bytes) -> None:
        stamp = header_stamp_ns(data)
        raw_topic = self._sonar_raw[name]
        if not self._dedupe.is_new(raw_topic, stamp):
            return
        sensor_filter = self._sonar_filters[name]
        layout = self._range_layout.template_for(data)
        (reading,) = layout.decode(data)
        out = layout.patch(data, (float(sensor_filter.update(reading)),))  # the raw message, range filtered
        if sensor_filter.bias_pending:
            self._report_bias(raw_topic, sensor_filter, "m")
        self._emit(raw_topic, self._sonar_pub[name], self._sonar_out[name], out, stamp)

    def _on_heading(self, data: bytes) -> None:
        stamp = header_stamp_ns(data)
        if not self._dedupe.is_new(self._heading_raw, stamp):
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
        self._emit(self._heading_raw, self._heading_pub, self._heading_out, out, stamp)

    def _report_bias(self, topic: str, sensor_filter: SensorFilter, unit: str) -> None:
        for stage in sensor_filter.new_bias_estimates():
            if stage.correcting:
                self.get_logger().info(
                    f"{topic}: bias {stage.bias:+.4g} {unit} over {stage.samples} readings "
                    f"(mean {stage.mean:.4g}, reference {stage.reference:.4g}); correcting"
                )
            else:
                self.get_logger().info(f"{topic}: mean {stage.mean:.4g} {unit} over {stage.samples} readings")

    def _emit(self, raw_topic: str, publisher: Publisher, out_topic: str, out: bytes, stamp: int) -> None:
        if self._barrier is None:
            publisher.publish(out)
            return
        announced = self._barrier.add_message(raw_topic, stamp)
        if self._barrier.is_stale(stamp):  # not announced for a tick that already completed
            publisher.publish(out)
            return
        self._outbox.put(stamp, out_topic, (publisher, out))
        if self._outbox.overflows:
            self.get_logger().warning(
                "lockstep is on but no lockstep/tick completes: is the simulator in lockstep? "
                "(start this node with -p lockstep:=false otherwise)",
                throttle_duration_sec=10.0,
            )
        if announced:  # the tick came first: this message may complete it
            self._complete_ticks()

    # ------------------------------------------------------------------ lockstep

    def _on_tick(self, data: bytes) -> None:
        assert self._barrier is not None
        stamp, frame_id = decode_header(data)
        try:
            manifest = parse_manifest(frame_id)
        except ProtocolError as exc:
            self.get_logger().warning(f"ignoring malformed {self._tick_source}: {exc}", throttle_duration_sec=5.0)
            return
        if self._barrier.is_stale(stamp):
            if stamp == self._outbox.last_stamp and self._last_tick is not None:
                self._republish_last()
            return
        self._tick_stamps[stamp] = manifest.index
        if self._barrier.add_tick(self._tick_source, stamp, manifest.topics):
            self._complete_ticks()

    def _complete_ticks(self) -> None:
        assert self._barrier is not None
        while (stamp := self._barrier.pop_complete()) is not None:
            index = self._tick_stamps.pop(stamp)
            for old in [s for s in self._tick_stamps if s < stamp]:
                del self._tick_stamps[old]
            outputs = self._outbox.complete(stamp)
            for _, (publisher, out) in outputs:
                publisher.publish(out)
            self._last_tick = encode_header(stamp, format_manifest(index, [t for t, _ in outputs]))
            self._tick_pub.publish(self._last_tick)

    def _republish_last(self) -> None:
        for _, (publisher, out) in self._outbox.last_outputs:
            publisher.publish(out)
        self._tick_pub.publish(self._last_tick)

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
    return run_node("rob1a-filters", FilterNode, args)


if __name__ == "__main__":
    sys.exit(main())
