"""The sim's markers as ``visualization_msgs/MarkerArray`` on ``markers/world`` and ``markers/robot``.

The descriptions come from :mod:`rob1a_sim.markers`; this module converts them and
publishes. The world array is latched (``qos.STATE``: a viewer started later gets it) and
published again only when a drawn mark changes, which changes colours only: it too is
serialized once, its colours and stamps written in at each publication. The robot array goes out every
``rate``-th of a sim second; its layout never changes, so it is serialized once and only
its numbers (stamps, pose, colours, cone points) are written into the bytes at each
publication (:class:`~rob1a_interfaces.ros.serialized.MessageTemplate`), as the sim's
other per-tick messages are.
"""

from __future__ import annotations

from typing import Any, Sequence

from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from rob1a_interfaces import topics
from rob1a_interfaces.heading import yaw_to_quaternion
from rob1a_interfaces.ros import local_delivery, qos
from rob1a_interfaces.ros.serialized import MessageTemplate
from rob1a_sim.engine import NS_PER_S, Simulation, TickReadings
from rob1a_sim.markers import (BODY, ECHO, HEADING, MARK_COLOURED, NO_ECHO, MarkerSpec, RobotMarkers, drawn_marks,
                               world_markers)

__all__ = ["FRAME", "RobotArrayTemplate", "SimMarkers", "WorldArrayTemplate", "marker_array", "marker_message"]

FRAME = "map"

_PER_MARKER = ("header.stamp.sec", "header.stamp.nanosec", "pose.position.x", "pose.position.y",
               "pose.orientation.z", "pose.orientation.w", "color.r", "color.g", "color.b", "color.a")


def marker_message(spec: MarkerSpec, stamp_ns: int) -> Marker:
    """The ``visualization_msgs/Marker`` of a description, stamped ``stamp_ns``, frame ``map``."""
    m = Marker(ns=spec.ns, id=spec.id, type=spec.type, action=spec.action, text=spec.text)
    m.header.frame_id = FRAME
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp_ns, NS_PER_S)
    m.pose.position.x, m.pose.position.y, m.pose.position.z = float(spec.x), float(spec.y), float(spec.z)
    _, _, m.pose.orientation.z, m.pose.orientation.w = yaw_to_quaternion(spec.yaw)
    m.scale.x, m.scale.y, m.scale.z = (float(v) for v in spec.scale)
    m.color.r, m.color.g, m.color.b, m.color.a = (float(v) for v in spec.color)
    if spec.points:
        m.points = [Point(x=float(x), y=float(y)) for x, y in spec.points]
    return m


def marker_array(specs: Sequence[MarkerSpec], stamp_ns: int) -> MarkerArray:
    """A ``visualization_msgs/MarkerArray`` of the descriptions, in order."""
    return MarkerArray(markers=[marker_message(s, stamp_ns) for s in specs])


class RobotArrayTemplate:
    """The robot's MarkerArray (:meth:`RobotMarkers.markers <rob1a_sim.markers.RobotMarkers.markers>`)
    serialized once; :meth:`encode` writes a pose and the cones into a copy of its bytes."""

    def __init__(self, robot: RobotMarkers, stamp_ns: int = 0) -> None:
        specs = robot.markers(0.0, 0.0, 0.0, {})
        self.layout = _layout(specs)
        fields: list[str] = []
        for i, spec in enumerate(specs):
            fields += [f"markers[{i}].{f}" for f in _PER_MARKER]
            if spec.ns == "sonars":  # the footprint and the arrow keep their shape; a cone does not
                fields += [f"markers[{i}].points[{j}].{c}" for j in range(len(spec.points)) for c in "xy"]
        self._template = MessageTemplate(marker_array(specs, stamp_ns), fields)

    def encode(self, x: float, y: float, yaw: float, cones: Sequence[tuple[bool, tuple[float, ...]]],
               stamp_ns: int) -> bytes:
        """The serialized MarkerArray of the robot at (x, y, yaw) with these ``cones``
        (:meth:`RobotMarkers.cones <rob1a_sim.markers.RobotMarkers.cones>`), stamped ``stamp_ns``."""
        sec, nanosec = divmod(stamp_ns, NS_PER_S)
        _, _, qz, qw = yaw_to_quaternion(yaw)
        pose = (sec, nanosec, x, y, qz, qw)
        values = [*pose, *BODY, *pose, *HEADING]
        for detected, flat in cones:
            values += pose
            values += ECHO if detected else NO_ECHO
            values += flat
        return self._template.encode(values)


class WorldArrayTemplate:
    """The world's MarkerArray serialized once; a change of marks changes the waypoints'
    disk colours only (:func:`~rob1a_sim.markers.world_markers`): :meth:`encode` writes
    those and the stamps into its bytes."""

    def __init__(self, specs: Sequence[MarkerSpec], stamp_ns: int = 0) -> None:
        self.layout = _layout(specs)
        # Only the colours that follow the marks are fields: fewer fields, a quicker start.
        self._coloured = tuple(spec.ns in MARK_COLOURED for spec in specs)
        fields: list[str] = []
        for i, coloured in enumerate(self._coloured):
            fields += [f"markers[{i}].header.stamp.sec", f"markers[{i}].header.stamp.nanosec"]
            if coloured:
                fields += [f"markers[{i}].color.{c}" for c in "rgba"]
        self._template = MessageTemplate(marker_array(specs, stamp_ns), fields)

    def encode(self, specs: Sequence[MarkerSpec], stamp_ns: int) -> bytes:
        """The serialized MarkerArray of ``specs`` (of this template's layout), stamped ``stamp_ns``."""
        sec, nanosec = divmod(stamp_ns, NS_PER_S)
        values: list[float] = []
        for spec, coloured in zip(specs, self._coloured):
            values += (sec, nanosec, *spec.color) if coloured else (sec, nanosec)
        return self._template.encode(values)


def _layout(specs: Sequence[MarkerSpec]) -> tuple:
    return tuple((s.ns, s.id, s.type, len(s.points), s.text) for s in specs)


class SimMarkers:
    """The sim's two marker publishers, fed at each tick by the sim node. The robot's
    array goes out with the tick's data and is named in its manifest (a recorder then
    records it from the first tick on, as the sensors); the latched world goes out alone."""

    def __init__(self, node: Any, sim: Simulation, *, rate: float) -> None:
        self.sim = sim
        self.world_pub = local_delivery.create_publisher(node, MarkerArray, topics.MARKERS_WORLD, qos.STATE)
        # A per-tick topic as the sensors: in-process to the recorder as they are (speed_layers'
        # local_delivery), so it is logged at the same sim time in every layout.
        self.robot_pub = local_delivery.create_publisher(node, MarkerArray, topics.MARKERS_ROBOT, qos.SENSOR)
        self.manifest_text = " " + self.robot_pub.topic_name
        # Every n-th tick, n from the rate in sim time (at least every tick).
        self.every = max(1, round(1.0 / (rate * sim.tick_period)))
        self._robot = RobotMarkers(sim.robot)
        self._template = RobotArrayTemplate(self._robot)
        self._drawn: tuple[int, ...] | None = None
        self._marks: list[float] | None = None
        self._world: WorldArrayTemplate | None = None

    def tick(self, r: TickReadings) -> tuple[Any, bytes] | None:
        """At the marker rate: publishes the world when a drawn mark changed, and returns the
        robot's (publisher, bytes) for the sim to publish with the tick's other messages."""
        if r.tick % self.every:
            return None
        self.check_marks(r.time_ns)
        pose = r.pose
        cones = self._robot.cones(r.sonar_ranges)
        return self.robot_pub, self._template.encode(pose.x, pose.y, pose.yaw, cones, r.time_ns)

    def check_marks(self, stamp_ns: int | None = None) -> None:
        """Publish the world (latched) at first and whenever a waypoint's drawn mark changed."""
        marks = self.sim.marks.marks
        if marks == self._marks:  # most ticks: no mark moved (one list comparison)
            return
        self._marks = list(marks)
        drawn = drawn_marks(marks)
        if drawn == self._drawn:
            return
        self._drawn = drawn
        stamp = self.sim.time_ns if stamp_ns is None else stamp_ns
        specs = world_markers(self.sim.scene, marks)
        if self._world is None or self._world.layout != _layout(specs):
            self._world = WorldArrayTemplate(specs, stamp)
        self.world_pub.publish(self._world.encode(specs, stamp))
