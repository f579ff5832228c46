"""Is the robot's start free? A pure check of a scene's start pose against its walls.

The robot's footprint (its body rectangle at the start pose) must not overlap any wall
rectangle: a robot that starts inside a wall is pushed out by the physics at the first
step, which makes the run meaningless. Two convex polygons overlap unless one of their
edge normals separates them (the separating axis theorem).
"""

from __future__ import annotations

import math
from typing import Sequence

from rob1a_interfaces.errors import Rob1aError
from rob1a_interfaces.heading import compass_to_yaw
from rob1a_interfaces.robot import RobotSpec
from rob1a_sim.scene import Scene

__all__ = ["StartBlockedError", "check_start_clear", "robot_footprint"]

Point = tuple[float, float]
_TOUCH = 1e-9
"""Overlap depth (m) below which shapes only touch: a start flush against a wall is allowed."""


class StartBlockedError(Rob1aError):
    """The scene's start pose puts the robot inside a wall."""


def robot_footprint(robot: RobotSpec, x: float, y: float, heading_deg: float) -> tuple[Point, ...]:
    """The corners of the robot's body rectangle at a pose (compass heading), world frame."""
    body = robot.body
    yaw = compass_to_yaw(heading_deg)
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy, ox = body.length / 2.0, body.width / 2.0, body.offset_x
    local = ((ox - hx, -hy), (ox + hx, -hy), (ox + hx, hy), (ox - hx, hy))
    return tuple((x + c * px - s * py, y + s * px + c * py) for px, py in local)


def check_start_clear(scene: Scene, robot: RobotSpec) -> None:
    """Raise StartBlockedError naming the start and the first wall the robot overlaps there."""
    start = scene.start
    footprint = robot_footprint(robot, start.x, start.y, start.heading)
    for index, wall in enumerate(scene.walls):
        if _overlap(footprint, wall.corners()):
            raise StartBlockedError(
                f"scene {scene.file}: robot {robot.name!r} starts inside a wall: start (x {start.x:g}, "
                f"y {start.y:g}, heading {start.heading:g}) overlaps walls[{index}] from {_pt(wall.a)} "
                f"to {_pt(wall.b)} (thickness {wall.thickness:g} m)")


def _overlap(a: Sequence[Point], b: Sequence[Point]) -> bool:
    for poly in (a, b):
        for i, (px, py) in enumerate(poly):
            qx, qy = poly[(i + 1) % len(poly)]
            nx, ny = py - qy, qx - px
            norm = math.hypot(nx, ny)
            if norm == 0.0:
                continue
            nx, ny = nx / norm, ny / norm
            pa = [nx * vx + ny * vy for vx, vy in a]
            pb = [nx * vx + ny * vy for vx, vy in b]
            if min(max(pa), max(pb)) - max(min(pa), min(pb)) <= _TOUCH:
                return False
    return True


def _pt(p: Point) -> str:
    return f"({p[0]:g}, {p[1]:g})"
