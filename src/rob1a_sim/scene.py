"""Scenes: walls, start pose, waypoints, noise settings and the robot they are made for, from
config/scenes/*.yaml."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from rob1a_interfaces.config import Fields, load_yaml_mapping, resolve_config
from rob1a_interfaces.robot import SonarNoiseSpec, read_sonar_noise

__all__ = ["NoiseOverrides", "Scene", "StartPose", "Wall", "Waypoint", "load_scene", "parse_scene"]


@dataclass(frozen=True)
class Wall:
    """A straight wall piece from ``a`` to ``b`` (centre line) with a thickness, metres."""

    a: tuple[float, float]
    b: tuple[float, float]
    thickness: float

    def corners(self) -> tuple[tuple[float, float], ...]:
        """The wall's rectangle, extended by half the thickness at both ends so that the
        pieces of a polyline close their corners; counter-clockwise."""
        (ax, ay), (bx, by) = self.a, self.b
        length = math.hypot(bx - ax, by - ay)
        ux, uy = (bx - ax) / length, (by - ay) / length
        h = self.thickness / 2.0
        nx, ny = -uy * h, ux * h
        ax, ay, bx, by = ax - ux * h, ay - uy * h, bx + ux * h, by + uy * h
        return ((ax - nx, ay - ny), (bx - nx, by - ny), (bx + nx, by + ny), (ax + nx, ay + ny))


@dataclass(frozen=True)
class StartPose:
    """Where the robot starts: position (m) and compass heading (deg, 0 = North, 90 = East)."""

    x: float
    y: float
    heading: float


@dataclass(frozen=True)
class Waypoint:
    """A marked waypoint: full mark inside the green disk, none outside the red circle."""

    x: float
    y: float
    green_radius: float
    red_radius: float
    name: str = ""
    kind: str = "pass"  # "pass": best approach counts; "stop": marked where the robot ends


@dataclass(frozen=True)
class NoiseOverrides:
    """Scene-level noise settings that replace the robot's defaults (None = keep)."""

    sonar: SonarNoiseSpec | None = None
    compass_sigma_deg: float | None = None
    compass_bias_max_deg: float | None = None
    battery_min: float | None = None
    battery_max: float | None = None


LABS = ("wall_follow", "maze", "mapping")
"""The P3-DX labs a scene can be made for (``lab:``): report 003's wall follower (a loop
closed within 7 cm), report 002's maze (its exit reached) and report 001's mapping room;
each lab forbids wall contacts. Their rules are applied in rob1a_bringup.run.lab_rules."""


@dataclass(frozen=True)
class Scene:
    """A world the robot drives in."""

    name: str
    file: str
    walls: tuple[Wall, ...]
    start: StartPose
    waypoints: tuple[Waypoint, ...] = ()
    noise: NoiseOverrides = field(default_factory=NoiseOverrides)
    description: str = ""
    challenge: str = ""   # basic, qualify1, qualify2, lite, advanced
    points: float = 0.0   # the challenge's points (Q1 2, Q2 2, lite 8, advanced 6)
    robot: str | None = None  # the robot the scene is made for (a name or a path); None = rob1a
    lab: str | None = None    # the P3-DX lab whose rules judge a program's run here (LABS); None: no lab


def load_scene(name_or_path: str | Path) -> Scene:
    """Load a scene by name (``basic``) or path; raises ConfigError naming file, key and value."""
    path = resolve_config("scenes", name_or_path)
    return parse_scene(load_yaml_mapping(path, "scene file"), path)


def parse_scene(data: dict, file: str | Path = "<scene>") -> Scene:
    """Build a Scene from already-parsed YAML (generators use this too)."""
    top = Fields(data, file)
    name = top.text("name")
    description = top.raw("description", "")
    walls: list[Wall] = []
    for i, item in enumerate(top.items("walls")):
        walls.extend(_walls(Fields(item, file, f"walls[{i}]")))
    s = top.sub("start")
    start = StartPose(x=s.number("x"), y=s.number("y"), heading=s.number("heading", 0.0) % 360.0)
    s.finish()
    waypoints = []
    for i, item in enumerate(top.items("waypoints", [])):
        w = Fields(item, file, f"waypoints[{i}]")
        green = w.number("green_radius", minimum=0, exclusive_minimum=True)
        red = w.number("red_radius", minimum=0, exclusive_minimum=True)
        if red <= green:
            raise w.error("red_radius", f"must be larger than green_radius ({green}), got {red}")
        waypoints.append(Waypoint(x=w.number("x"), y=w.number("y"), green_radius=green, red_radius=red,
                                  name=str(w.raw("name", f"wp{i + 1}")),
                                  kind=w.text("kind", "pass", choices=("pass", "stop"))))
        w.finish()
    noise = _noise(top.sub("noise", required=False))
    challenge = top.text("challenge", "basic", choices=("basic", "qualify1", "qualify2", "lite", "advanced"))
    points = top.number("points", 0.0, minimum=0)
    robot = top.raw("robot", None)
    if robot is not None and (not isinstance(robot, str) or not robot.strip()):
        raise top.error("robot", f"must be a robot name or a path, got {robot!r}")
    lab = top.raw("lab", None)
    if lab is not None and lab not in LABS:
        raise top.error("lab", f"must be one of {', '.join(LABS)}, got {lab!r}")
    if lab == "maze" and not any(w.name == "exit" for w in waypoints):
        raise top.error("lab", "maze: the scene needs a waypoint named 'exit'")
    top.raw("generator", None)  # how a generated track was made (seed, parameters): information only
    top.finish()
    return Scene(name=name, file=str(file), walls=tuple(walls), start=start, waypoints=tuple(waypoints),
                 noise=noise, description=str(description), challenge=challenge, points=points,
                 robot=robot.strip() if robot is not None else None, lab=lab)


def _walls(w: Fields) -> list[Wall]:
    points_raw = w.items("points")
    if len(points_raw) < 2:
        raise w.error("points", f"needs at least 2 points, got {len(points_raw)}")
    points = [w.point(f"points[{j}]", p) for j, p in enumerate(points_raw)]
    closed = w.boolean("closed", False)
    thickness = w.number("thickness", 0.05, minimum=0, exclusive_minimum=True)
    w.finish()
    pairs = list(zip(points, points[1:]))
    if closed:
        if len(points) < 3:
            raise w.error("closed", "a closed wall needs at least 3 points")
        pairs.append((points[-1], points[0]))
    walls = []
    for j, (a, b) in enumerate(pairs):
        if math.hypot(b[0] - a[0], b[1] - a[1]) < 1e-9:
            raise w.error(f"points[{j}]", f"two consecutive points are the same: {list(a)}")
        walls.append(Wall(a=a, b=b, thickness=thickness))
    return walls


def _noise(n: Fields | None) -> NoiseOverrides:
    if n is None:
        return NoiseOverrides()
    sonar = None
    s = n.sub("sonar", required=False)
    if s is not None:
        sonar = read_sonar_noise(s, SonarNoiseSpec())
    sigma = bias_max = bmin = bmax = None
    c = n.sub("compass", required=False)
    if c is not None:
        sigma = c.number("sigma_deg", None, minimum=0) if c.has("sigma_deg") else None
        bias_max = c.number("bias_max_deg", None, minimum=0, maximum=180) if c.has("bias_max_deg") else None
        c.finish()
    b = n.sub("battery", required=False)
    if b is not None:
        bmin = b.number("min", minimum=0, maximum=1, exclusive_minimum=True)
        bmax = b.number("max", minimum=0, maximum=1, exclusive_minimum=True)
        if bmin > bmax:
            raise b.error("min", f"must be <= max ({bmax}), got {bmin}")
        b.finish()
    n.finish()
    return NoiseOverrides(sonar=sonar, compass_sigma_deg=sigma, compass_bias_max_deg=bias_max,
                          battery_min=bmin, battery_max=bmax)
