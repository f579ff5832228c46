"""Robots are data: one schema for the simulator and the controllers.

A robot file (``robots/<name>.yaml``) gives the body, the wheels, the battery range, the
sonars and the compass. The simulator uses all of it; a controller uses the wheel
geometry, the sonar mounts and whether there is a compass, through the same
:class:`RobotSpec`. Errors name the file, the key and the value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from typing import Any, Mapping

from rob1a_interfaces.config import Fields, load_yaml_mapping, resolve_config

__all__ = [
    "DIRECTIONS",
    "BodySpec",
    "CompassSpec",
    "RobotSpec",
    "SonarNoiseSpec",
    "SonarSpec",
    "WheelSpec",
    "load_robot",
    "parse_robot",
    "read_sonar_noise",
]

DIRECTIONS: Mapping[str, float] = {"front": 0.0, "left": 90.0, "back": 180.0, "right": -90.0}
"""Direction words and their angle in the robot frame (degrees, counter-clockwise, REP 103)."""

_GROUP_TOLERANCE_DEG = 15.0
"""A sonar belongs to a direction group when its axis is this close to the direction."""


@dataclass(frozen=True)
class BodySpec:
    """Rectangular footprint in the robot frame (x forward), centred at ``offset_x``."""

    length: float
    width: float
    mass: float
    offset_x: float = 0.0


@dataclass(frozen=True)
class WheelSpec:
    """Two driven wheels: radius, track, speed limit (rad/s) and encoder resolution."""

    radius: float
    track: float
    max_speed: float
    command_unit: str
    ticks_per_rev: int

    @property
    def max_linear_speed(self) -> float:
        """Top speed in m/s at full battery."""
        return self.max_speed * self.radius


@dataclass(frozen=True)
class SonarNoiseSpec:
    """Noise of one sonar: Gaussian sigma and bias (m), outlier and dropout probabilities."""

    sigma: float = 0.0
    bias: float = 0.0
    spike_prob: float = 0.0
    dropout_prob: float = 0.0


@dataclass(frozen=True)
class SonarSpec:
    """One sonar: mounting pose in the robot frame, cone, range limits and refresh period."""

    name: str
    x: float
    y: float
    angle: float  # rad, robot frame, counter-clockwise from forward
    fov: float
    rays: int
    min_range: float
    max_range: float
    period: float
    noise: SonarNoiseSpec

    @property
    def angle_deg(self) -> float:
        """The axis direction in degrees, counter-clockwise from forward."""
        return math.degrees(self.angle)


@dataclass(frozen=True)
class CompassSpec:
    """Compass refresh period, Gaussian noise and the range of the per-run bias (degrees)."""

    period: float
    sigma_deg: float
    bias_max_deg: float


@dataclass(frozen=True)
class RobotSpec:
    """Everything the simulator needs to know about one robot model."""

    name: str
    file: str
    body: BodySpec
    wheels: WheelSpec
    battery_min: float
    battery_max: float
    sonars: tuple[SonarSpec, ...]
    compass: CompassSpec | None

    def sonar(self, name: str) -> SonarSpec:
        """The sonar called ``name``."""
        for spec in self.sonars:
            if spec.name == name:
                return spec
        raise KeyError(name)

    @property
    def sonar_names(self) -> tuple[str, ...]:
        """Names of all sonars, in file order."""
        return tuple(s.name for s in self.sonars)

    @property
    def source(self) -> str:
        """The file the robot was read from (as ``file``)."""
        return self.file

    @property
    def has_compass(self) -> bool:
        """True when the robot has a compass."""
        return self.compass is not None

    @property
    def sonar_min_range(self) -> float:
        """The smallest minimum range of the sonars (0 without sonars)."""
        return min((s.min_range for s in self.sonars), default=0.0)

    @property
    def sonar_max_range(self) -> float:
        """The largest maximum range of the sonars (0 without sonars)."""
        return max((s.max_range for s in self.sonars), default=0.0)

    def direction_group(self, direction: str) -> tuple[str, ...]:
        """Sonars looking ``front``, ``back``, ``left`` or ``right`` (axis within 15 degrees).

        Rob1A has one sonar per direction; the P3-DX has two (e.g. front = s3, s4 at
        +-10 degrees, left = s0, s15 at +90 degrees).
        """
        target = DIRECTIONS[direction]
        return tuple(s.name for s in self.sonars if abs(_angle_diff(s.angle_deg, target)) <= _GROUP_TOLERANCE_DEG)

    def side_sonars(self, side: str) -> tuple[str, ...]:
        """Front-half sonars of one side: axis in (0, 90] degrees for ``left``, [-90, 0) for
        ``right``, mounted at or ahead of the axle (x >= 0).

        These see the wall beside the robot and the wall coming ahead on that side
        (Rob1A: ``left``; P3-DX left: s0, s1, s2, s3).
        """
        sign = 1.0 if side == "left" else -1.0
        return tuple(s.name for s in self.sonars
                     if 0.0 < sign * _angle_diff(s.angle_deg, 0.0) <= 90.0 + 1e-9 and s.x >= -1e-9)


def _angle_diff(a: float, b: float) -> float:
    """a - b wrapped to [-180, 180)."""
    return (a - b + 180.0) % 360.0 - 180.0


def load_robot(name_or_path: str | Path) -> RobotSpec:
    """Load a robot by name (``rob1a``, ``p3dx``) or path; raises ConfigError on bad content."""
    path = resolve_config("robots", name_or_path)
    return parse_robot(load_yaml_mapping(path, "robot file"), path)


def parse_robot(data: Any, file: str | Path = "<robot>") -> RobotSpec:
    """Build a RobotSpec from the parsed YAML mapping of a robot file."""
    path = file
    top = Fields(data, path)
    name = top.text("name")
    top.raw("reference_point", None)

    b = top.sub("body")
    body = BodySpec(
        length=b.number("length", minimum=0, exclusive_minimum=True),
        width=b.number("width", minimum=0, exclusive_minimum=True),
        mass=b.number("mass", minimum=0, exclusive_minimum=True),
        offset_x=b.number("offset_x", 0.0),
    )
    b.finish()

    w = top.sub("wheels")
    wheels = WheelSpec(
        radius=w.number("radius", minimum=0, exclusive_minimum=True),
        track=w.number("track", minimum=0, exclusive_minimum=True),
        max_speed=w.number("max_speed", minimum=0, exclusive_minimum=True),
        command_unit=w.text("command_unit", "rad/s", choices=("percent", "rad/s")),
        ticks_per_rev=w.integer("ticks_per_rev", minimum=1),
    )
    w.finish()

    bat = top.sub("battery", required=False)
    battery_min, battery_max = 1.0, 1.0
    if bat is not None:
        battery_min = bat.number("min", 1.0, minimum=0, maximum=1.0, exclusive_minimum=True)
        battery_max = bat.number("max", 1.0, minimum=0, maximum=1.0, exclusive_minimum=True)
        bat.finish()
        if battery_min > battery_max:
            raise bat.error("min", f"must be <= battery.max ({battery_max}), got {battery_min}")

    defaults = top.sub("sonar_defaults", required=False)
    default_values = _sonar_defaults(defaults)
    sonars = []
    seen = set()
    for i, item in enumerate(top.items("sonars", [])):
        s = Fields(item, path, f"sonars[{i}]")
        spec = _sonar(s, default_values)
        if spec.name in seen:
            raise s.error("name", f"duplicate sonar name {spec.name!r}")
        seen.add(spec.name)
        sonars.append(spec)

    c = top.sub("compass", required=False)
    compass = None
    if c is not None:
        compass = CompassSpec(
            period=c.number("period", minimum=0, exclusive_minimum=True),
            sigma_deg=c.number("sigma_deg", 0.0, minimum=0),
            bias_max_deg=c.number("bias_max_deg", 0.0, minimum=0, maximum=180),
        )
        c.finish()
    top.finish()
    return RobotSpec(
        name=name,
        file=str(path),
        body=body,
        wheels=wheels,
        battery_min=battery_min,
        battery_max=battery_max,
        sonars=tuple(sonars),
        compass=compass,
    )


def _sonar_defaults(d: Fields | None) -> dict:
    values = {"fov": 0.3, "rays": 5, "min_range": 0.02, "max_range": 1.5, "period": 0.1, "noise": SonarNoiseSpec()}
    if d is None:
        return values
    values["fov"] = d.number("fov", values["fov"], minimum=0)
    values["rays"] = d.integer("rays", values["rays"], minimum=1)
    values["min_range"] = d.number("min_range", values["min_range"], minimum=0)
    values["max_range"] = d.number("max_range", values["max_range"], minimum=0, exclusive_minimum=True)
    values["period"] = d.number("period", values["period"], minimum=0, exclusive_minimum=True)
    n = d.sub("noise", required=False)
    if n is not None:
        values["noise"] = read_sonar_noise(n, SonarNoiseSpec())
    d.finish()
    return values


def read_sonar_noise(n: Fields, base: SonarNoiseSpec) -> SonarNoiseSpec:
    """Read a sonar ``noise:`` mapping on top of ``base`` (used by robots and scenes)."""
    spec = SonarNoiseSpec(
        sigma=n.number("sigma", base.sigma, minimum=0),
        bias=n.number("bias", base.bias),
        spike_prob=n.number("spike_prob", base.spike_prob, minimum=0, maximum=1),
        dropout_prob=n.number("dropout_prob", base.dropout_prob, minimum=0, maximum=1),
    )
    n.finish()
    return spec


def _sonar(s: Fields, defaults: dict) -> SonarSpec:
    name = s.text("name")
    if not name.replace("_", "").isalnum():
        raise s.error("name", f"must be letters, digits and '_' (it becomes a topic name), got {name!r}")
    noise = defaults["noise"]
    n = s.sub("noise", required=False)
    if n is not None:
        noise = read_sonar_noise(n, noise)
    spec = SonarSpec(
        name=name,
        x=s.number("x"),
        y=s.number("y"),
        angle=math.radians(s.number("angle")),
        fov=s.number("fov", defaults["fov"], minimum=0),
        rays=s.integer("rays", defaults["rays"], minimum=1),
        min_range=s.number("min_range", defaults["min_range"], minimum=0),
        max_range=s.number("max_range", defaults["max_range"], minimum=0, exclusive_minimum=True),
        period=s.number("period", defaults["period"], minimum=0, exclusive_minimum=True),
        noise=noise,
    )
    if spec.min_range >= spec.max_range:
        raise s.error("min_range", f"must be below max_range ({spec.max_range}), got {spec.min_range}")
    s.finish()
    return spec
