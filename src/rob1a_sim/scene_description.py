"""The scene and the robot's geometry as plain JSON-able data, for viewers (``sim/scene``).

The simulator publishes this once, latched, so a viewer started at any time can draw the
walls, the waypoints, the start pose, the robot's body and its sonar cones without
reading the config files. Pure: no rclpy.
"""

from __future__ import annotations

import math
from typing import Any

from rob1a_interfaces.heading import compass_to_yaw
from rob1a_interfaces.robot import RobotSpec
from rob1a_sim.scene import Scene

__all__ = ["SCENE_DESCRIPTION_VERSION", "describe_scene"]

SCENE_DESCRIPTION_VERSION = 1
"""Bumped when a key changes meaning; viewers may check it."""


def describe_scene(scene: Scene, robot: RobotSpec) -> dict[str, Any]:
    """Walls (polygons, map frame), waypoints, start pose, body footprint and sonar mounts.

    Lengths in metres, angles in radians (REP 103: yaw counter-clockwise from +x); the
    start also keeps its compass heading in degrees as written in the scene file.
    """
    start_yaw = compass_to_yaw(scene.start.heading)
    body = robot.body
    half_l, half_w = body.length / 2.0, body.width / 2.0
    footprint = [[body.offset_x - half_l, -half_w], [body.offset_x + half_l, -half_w],
                 [body.offset_x + half_l, half_w], [body.offset_x - half_l, half_w]]
    return {
        "version": SCENE_DESCRIPTION_VERSION,
        "scene": {"name": scene.name, "file": str(scene.file), "description": scene.description,
                  "challenge": scene.challenge, "points": scene.points},
        "walls": [[[_r(x), _r(y)] for x, y in wall.corners()] for wall in scene.walls],
        "waypoints": [{"name": wp.name, "x": wp.x, "y": wp.y, "green_radius": wp.green_radius,
                       "red_radius": wp.red_radius, "kind": wp.kind} for wp in scene.waypoints],
        "start": {"x": scene.start.x, "y": scene.start.y, "yaw": _r(start_yaw),
                  "heading_deg": scene.start.heading},
        "robot": {
            "name": robot.name,
            "footprint": [[_r(x), _r(y)] for x, y in footprint],
            "wheel_track": robot.wheels.track,
            "wheel_radius": robot.wheels.radius,
            "sonars": [{"name": s.name, "x": s.x, "y": s.y, "angle": _r(s.angle), "fov": s.fov,
                        "min_range": s.min_range, "max_range": s.max_range} for s in robot.sonars],
        },
    }


def _r(value: float) -> float:
    """Rounded to 0.1 mm / 0.1 mrad: the JSON stays short, the drawing exact enough."""
    rounded = round(value, 6)
    return 0.0 if rounded == 0 or not math.isfinite(rounded) else rounded
