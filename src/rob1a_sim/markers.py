"""What a ROS viewer (Foxglove, RViz) draws of a run, as plain marker descriptions. Pure: no rclpy.

Two sets, both in frame ``map`` (the true pose: no transform tree is needed):

- the **world** (:func:`world_markers`): a clear-all first, then the walls (one cube each),
  each waypoint's green disk (coloured by its current mark), its red circle (dashed for
  the finish, a ``stop`` waypoint) and its label, and the start (an arrow) with the
  finish's label. Marks are drawn in steps of :data:`MARK_STEP`, so the world changes at
  most ``1 / MARK_STEP`` times per waypoint while the robot closes in
  (:func:`drawn_marks`), and only in colours: its layout is that of the scene;
- the **robot** (:class:`RobotMarkers`): its footprint, its heading and one cone per
  sonar whose length is the reading, greyed at the sonar's range when nothing is detected.
  Every robot marker sits at the robot's pose with its points in the robot frame, so the
  layout never changes (the ROS side writes the numbers into one serialized template).

Namespaces and ids are stable: a viewer replaces a marker by its (ns, id). The shape
numbers are those of ``visualization_msgs/Marker``.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Mapping, NamedTuple, Sequence

from rob1a_interfaces.heading import compass_to_yaw
from rob1a_interfaces.robot import RobotSpec
from rob1a_sim.scene import Scene, Waypoint

__all__ = [
    "ARROW", "BODY", "CUBE", "CYLINDER", "DELETEALL", "ECHO", "HEADING", "LINE_LIST", "LINE_STRIP",
    "MARK_COLOURED", "MARK_STEP", "MarkerSpec", "NO_ECHO", "Rgba", "RobotMarkers", "TEXT", "TRIANGLE_LIST",
    "drawn_marks", "is_finish", "mark_color", "world_markers",
]

# visualization_msgs/Marker's types and actions.
ARROW, CUBE, CYLINDER, LINE_STRIP, LINE_LIST, TEXT, TRIANGLE_LIST = 0, 1, 3, 4, 5, 9, 11
ADD, DELETEALL = 0, 3

MARK_STEP = 0.05
"""The world is drawn with each mark rounded to this step (and republished when one changes)."""

MARK_COLOURED = ("waypoints/area", "waypoints/green")
"""The namespaces of the world whose colours follow the marks (nothing else in it changes)."""

WALL_HEIGHT = 0.25   # m: low walls, so the robot stays visible from above at an angle
CIRCLE_SEGMENTS = 36
CONE_SEGMENTS = 2    # triangles per cone: vertices at the cone's two edges and on its axis
LIFT = 0.01          # m above the floor: drawn over the floor grid, the disks under the cones


class Rgba(NamedTuple):
    """A colour, each channel in [0, 1]."""

    r: float
    g: float
    b: float
    a: float = 1.0


WALL = Rgba(0.29, 0.31, 0.38)
RED_CIRCLE = Rgba(0.83, 0.2, 0.2)
START = Rgba(0.42, 0.45, 0.52)
LABEL = Rgba(0.11, 0.14, 0.19)
BODY = Rgba(0.15, 0.4, 0.85)
HEADING = Rgba(0.1, 0.25, 0.65)
ECHO = Rgba(1.0, 0.55, 0.1, 0.45)
NO_ECHO = Rgba(0.6, 0.63, 0.68, 0.15)


class MarkerSpec(NamedTuple):
    """One marker: namespace and id (its identity), shape, pose in ``map`` (x, y, z, yaw),
    scale, colour, points (x, y) in the marker's own frame, text; ``action`` ADD or DELETEALL.
    A named tuple: quick to build, as the world is described anew at each change of a mark."""

    ns: str
    id: int
    type: int
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    color: Rgba = Rgba(1.0, 1.0, 1.0)
    points: tuple[tuple[float, float], ...] = ()
    text: str = ""
    action: int = ADD


def mark_color(mark: float) -> Rgba:
    """Red at mark 0 to green at mark 1 (as ``rob1a view`` colours a waypoint)."""
    t = min(1.0, max(0.0, mark))
    return Rgba((220 - 180 * t) / 255, (60 + 130 * t) / 255, (60 - 10 * t) / 255)


def drawn_marks(marks: Sequence[float]) -> tuple[int, ...]:
    """The marks as drawn: whole steps of :data:`MARK_STEP` (a change here redraws the world)."""
    return tuple(int(round(m / MARK_STEP)) for m in marks)


def is_finish(waypoint: Waypoint) -> bool:
    """The finish: a ``stop`` waypoint (marked where the robot ends), or the maze's exit."""
    return waypoint.kind == "stop" or waypoint.name in ("finish", "exit")


def world_markers(scene: Scene, marks: Sequence[float] = ()) -> list[MarkerSpec]:
    """Clear-all, walls, waypoints coloured by ``marks`` (one per waypoint; none: 0), start, finish."""
    out = [MarkerSpec("", 0, CUBE, action=DELETEALL)]
    for i, wall in enumerate(scene.walls):
        (ax, ay), (bx, by) = wall.a, wall.b
        length = math.hypot(bx - ax, by - ay) + wall.thickness  # the corners close, as in the sim
        out.append(MarkerSpec("walls", i, CUBE, (ax + bx) / 2, (ay + by) / 2, WALL_HEIGHT / 2,
                              math.atan2(by - ay, bx - ax), (length, wall.thickness, WALL_HEIGHT), WALL))
    drawn = drawn_marks(marks)
    for i, wp in enumerate(scene.waypoints):
        mark = drawn[i] * MARK_STEP if i < len(drawn) else 0.0
        out.extend(_waypoint(i, wp, mark))
    s = scene.start
    yaw = compass_to_yaw(s.heading)
    out.append(MarkerSpec("start", 0, ARROW, s.x, s.y, LIFT, yaw, (0.3, 0.05, 0.05), START))
    out.append(MarkerSpec("start", 1, TEXT, s.x, s.y, 0.3, scale=(0.0, 0.0, 0.15), color=LABEL, text="start"))
    for i, wp in enumerate(w for w in scene.waypoints if is_finish(w)):
        out.append(MarkerSpec("finish", i, TEXT, wp.x, wp.y, 0.45, scale=(0.0, 0.0, 0.15), color=LABEL,
                              text="finish"))
    return out


def _waypoint(i: int, wp: Waypoint, mark: float) -> list[MarkerSpec]:
    """The green disk (the mark's colour, more opaque as it grows), the red circle, the label."""
    color = mark_color(mark)
    disk = MarkerSpec("waypoints/green", i, CYLINDER, wp.x, wp.y, LIFT, scale=(2 * wp.green_radius,
                      2 * wp.green_radius, 0.005), color=color._replace(a=0.35 + 0.6 * mark))
    area = MarkerSpec("waypoints/area", i, CYLINDER, wp.x, wp.y, LIFT / 2, scale=(2 * wp.red_radius,
                      2 * wp.red_radius, 0.002), color=color._replace(a=0.18))
    ring = _circle(wp.red_radius)
    if is_finish(wp):  # dashed, as the view draws the finish: every other segment
        circle = MarkerSpec("waypoints/red", i, LINE_LIST, wp.x, wp.y, LIFT, scale=(0.02, 0.0, 0.0),
                            color=RED_CIRCLE, points=ring[:-1])
    else:
        circle = MarkerSpec("waypoints/red", i, LINE_STRIP, wp.x, wp.y, LIFT, scale=(0.02, 0.0, 0.0),
                            color=RED_CIRCLE, points=ring)
    # The name only: the mark is the disk's colour (and sim/marks' numbers), so a new mark
    # changes numbers only and the world's serialized layout stays the same.
    label = MarkerSpec("waypoints/labels", i, TEXT, wp.x, wp.y + wp.red_radius, 0.2, scale=(0.0, 0.0, 0.12),
                       color=LABEL, text=wp.name)
    return [area, disk, circle, label]


@lru_cache(maxsize=64)
def _circle(radius: float) -> tuple[tuple[float, float], ...]:
    """A closed circle around the origin: CIRCLE_SEGMENTS + 1 points, the last the first."""
    step = math.tau / CIRCLE_SEGMENTS
    return tuple((radius * math.cos(k * step), radius * math.sin(k * step)) for k in range(CIRCLE_SEGMENTS + 1))


class RobotMarkers:
    """The robot's markers for a pose and its sonar readings: footprint, heading, cones.

    Built once per robot (the cones' directions are fixed). A reading of +inf (nothing
    detected) or NaN draws the cone at the sonar's range, greyed; -inf (closer than the
    minimum range) at the minimum range. :meth:`cones` is what changes at the marker
    rate (a sonar's cone is computed again only when its reading changed);
    :meth:`markers` gives the whole set as descriptions.
    """

    def __init__(self, robot: RobotSpec) -> None:
        self.robot = robot
        body = robot.body
        x0, x1 = body.offset_x - body.length / 2, body.offset_x + body.length / 2
        w = body.width / 2
        self.footprint = ((x0, -w), (x1, -w), (x1, w), (x0, w), (x0, -w))
        self._arrow_scale = (0.8 * body.length, 0.03, 0.03)
        # Per sonar: its name, mount, the unit vectors of its fan's vertices, its range limits.
        self._sonars = []
        for s in robot.sonars:
            angles = [s.angle - s.fov / 2 + k * s.fov / CONE_SEGMENTS for k in range(CONE_SEGMENTS + 1)]
            self._sonars.append((s.name, s.x, s.y, tuple((math.cos(a), math.sin(a)) for a in angles),
                                 s.min_range, s.max_range))
        self._last: list[tuple[float, tuple[bool, tuple[float, ...]]] | None] = [None] * len(self._sonars)

    def cones(self, ranges: Mapping[str, float]) -> list[tuple[bool, tuple[float, ...]]]:
        """Per sonar, in the robot's order: (detected, its triangles' points as x0, y0, x1, y1, ...
        in the robot frame: the mount, then two rim points per triangle)."""
        out = []
        last = self._last
        for i, (name, mx, my, fan, lo, hi) in enumerate(self._sonars):
            reading = ranges.get(name, math.inf)
            seen = last[i]
            if seen is not None and seen[0] == reading:
                out.append(seen[1])
                continue
            length, detected = _length(reading, lo, hi)
            rim = [(mx + length * ux, my + length * uy) for ux, uy in fan]
            flat: list[float] = []
            for (ax, ay), (bx, by) in zip(rim, rim[1:]):
                flat += (mx, my, ax, ay, bx, by)
            cone = (detected, tuple(flat))
            last[i] = (reading, cone)
            out.append(cone)
        return out

    def markers(self, x: float, y: float, yaw: float, ranges: Mapping[str, float]) -> list[MarkerSpec]:
        """Footprint (ns ``robot``, id 0), heading (``robot``, 1), cones (``sonars``, one id per
        sonar, its name as text) at the robot's pose (x, y, yaw) in ``map``."""
        out = [MarkerSpec("robot", 0, LINE_STRIP, x, y, LIFT * 3, yaw, (0.02, 0.0, 0.0), BODY, self.footprint),
               MarkerSpec("robot", 1, ARROW, x, y, LIFT * 4, yaw, self._arrow_scale, HEADING)]
        for i, (detected, flat) in enumerate(self.cones(ranges)):
            points = tuple(zip(flat[0::2], flat[1::2]))
            out.append(MarkerSpec("sonars", i, TRIANGLE_LIST, x, y, LIFT * 2, yaw, color=ECHO if detected else NO_ECHO,
                                  points=points, text=self._sonars[i][0]))
        return out


def _length(reading: float, lo: float, hi: float) -> tuple[float, bool]:
    if math.isnan(reading) or reading == math.inf:
        return hi, False
    if reading == -math.inf:
        return lo, True
    return min(max(reading, lo), hi), True
