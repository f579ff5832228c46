"""Robot data the controller needs, read from the robot YAML files in ``config/robots/``.

Only what control uses is loaded (wheel geometry and limits, sonar mounts, whether a
compass exists); the simulator reads the same files for its own purposes. Errors name
the file, the key and the bad value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping


from rob1a_interfaces.config_files import ConfigNotFound, resolve_config

from rob1a_control.yaml_files import read_yaml_file
from rob1a_control.errors import RobotDataError

__all__ = [
    "DIRECTIONS",
    "RobotData",
    "SonarMount",
    "WheelData",
    "load_robot_data",
    "parse_robot_data",
    "resolve_robot_path",
]

DIRECTIONS: Mapping[str, float] = {"front": 0.0, "left": 90.0, "back": 180.0, "right": -90.0}
"""Direction words and their angle in the robot frame (degrees, counter-clockwise, REP 103)."""

_GROUP_TOLERANCE_DEG = 15.0
"""A sonar belongs to a direction group when its axis is this close to the direction."""

COMMAND_UNITS = ("percent", "rad/s")


@dataclass(frozen=True)
class WheelData:
    """Differential-drive wheel geometry and limits."""

    radius: float          # m
    track: float           # m between the wheel contact points
    max_speed: float       # rad/s of a wheel at 100 % command
    ticks_per_rev: int     # odometer ticks per wheel turn
    command_unit: str      # "percent" or "rad/s": how the real robot is commanded


@dataclass(frozen=True)
class SonarMount:
    """Where a sonar sits on the robot (REP 103 robot frame: x forward, y left)."""

    name: str
    x: float               # m
    y: float               # m
    angle_deg: float       # axis direction, degrees counter-clockwise from forward
    fov: float = 0.0       # full cone angle, radians


@dataclass(frozen=True)
class RobotData:
    """What the controller knows about a robot."""

    name: str
    wheels: WheelData
    sonars: tuple[SonarMount, ...]
    sonar_min_range: float
    sonar_max_range: float
    has_compass: bool
    source: str = "<memory>"

    @property
    def sonar_names(self) -> tuple[str, ...]:
        """Names of all sonars, in file order."""
        return tuple(s.name for s in self.sonars)

    def sonar(self, name: str) -> SonarMount:
        """The mount of sonar ``name``; KeyError if the robot has none of that name."""
        for mount in self.sonars:
            if mount.name == name:
                return mount
        raise KeyError(name)

    def direction_group(self, direction: str) -> tuple[str, ...]:
        """Sonars looking ``front``, ``back``, ``left`` or ``right`` (axis within 15 degrees).

        Rob1A has one sonar per direction; the P3-DX has two (e.g. front = s3, s4 at
        +-10 degrees, left = s0, s15 at +90 degrees).
        """
        target = DIRECTIONS[direction]
        return tuple(
            s.name for s in self.sonars if abs(_angle_diff(s.angle_deg, target)) <= _GROUP_TOLERANCE_DEG
        )

    def side_sonars(self, side: str) -> tuple[str, ...]:
        """Front-half sonars of one side: axis in (0, 90] degrees for ``left``, [-90, 0) for
        ``right``, mounted at or ahead of the axle (x >= 0).

        These see the wall beside the robot and the wall coming ahead on that side
        (Rob1A: ``left``; P3-DX left: s0, s1, s2, s3).
        """
        sign = 1.0 if side == "left" else -1.0
        return tuple(
            s.name for s in self.sonars
            if 0.0 < sign * _angle_diff(s.angle_deg, 0.0) <= 90.0 + 1e-9 and s.x >= -1e-9
        )


def _angle_diff(a: float, b: float) -> float:
    """a - b wrapped to [-180, 180)."""
    return (a - b + 180.0) % 360.0 - 180.0


def resolve_robot_path(name_or_path: str | Path) -> Path:
    """A robot file from a path, or from a bare name such as ``rob1a``.

    Bare names are looked up in ``$ROB1A_CONFIG/robots/`` and the repository's
    ``config/robots/`` (see :mod:`rob1a_interfaces.config_files`).
    """
    try:
        return resolve_config("robots", str(name_or_path).strip())
    except ConfigNotFound as exc:
        raise RobotDataError("robot", "", str(exc)) from None


def load_robot_data(path: str | Path) -> RobotData:
    """Load a robot YAML file; raises :class:`RobotDataError` naming file, key and value."""
    return parse_robot_data(read_yaml_file(path, "robot file", RobotDataError), source=str(path))


def parse_robot_data(data: Any, *, source: str = "<memory>") -> RobotData:
    """Build :class:`RobotData` from the parsed YAML mapping of a robot file."""
    if not isinstance(data, Mapping):
        raise RobotDataError(source, "", f"a robot file must be a mapping, got {type(data).__name__}")

    def section(key: str) -> Mapping[str, Any]:
        value = data.get(key)
        if not isinstance(value, Mapping):
            raise RobotDataError(source, key, f"missing or not a mapping (got {value!r})")
        return value

    def number(table: Mapping[str, Any], key: str, prefix: str, *, positive: bool = True) -> float:
        full = f"{prefix}.{key}"
        if key not in table:
            raise RobotDataError(source, full, "missing")
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise RobotDataError(source, full, f"must be a finite number, got {value!r}")
        if positive and value <= 0:
            raise RobotDataError(source, full, f"must be > 0, got {value!r}")
        return float(value)

    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise RobotDataError(source, "name", f"must be a non-empty string, got {name!r}")

    wheels_table = section("wheels")
    ticks = wheels_table.get("ticks_per_rev")
    if isinstance(ticks, bool) or not isinstance(ticks, int) or ticks <= 0:
        raise RobotDataError(source, "wheels.ticks_per_rev", f"must be a positive integer, got {ticks!r}")
    unit = wheels_table.get("command_unit", "rad/s")
    if unit not in COMMAND_UNITS:
        raise RobotDataError(source, "wheels.command_unit", f"must be one of {list(COMMAND_UNITS)}, got {unit!r}")
    wheels = WheelData(
        radius=number(wheels_table, "radius", "wheels"),
        track=number(wheels_table, "track", "wheels"),
        max_speed=number(wheels_table, "max_speed", "wheels"),
        ticks_per_rev=ticks,
        command_unit=unit,
    )

    defaults = data.get("sonar_defaults", {}) or {}
    if not isinstance(defaults, Mapping):
        raise RobotDataError(source, "sonar_defaults", f"must be a mapping, got {defaults!r}")
    min_range = number(defaults, "min_range", "sonar_defaults", positive=False) if "min_range" in defaults else 0.0
    max_range = number(defaults, "max_range", "sonar_defaults") if "max_range" in defaults else 1.0
    default_fov = number(defaults, "fov", "sonar_defaults", positive=False) if "fov" in defaults else 0.0

    raw_sonars = data.get("sonars", [])
    if not isinstance(raw_sonars, list):
        raise RobotDataError(source, "sonars", f"must be a list, got {raw_sonars!r}")
    sonars: list[SonarMount] = []
    seen: set[str] = set()
    for index, entry in enumerate(raw_sonars):
        where = f"sonars[{index}]"
        if not isinstance(entry, Mapping):
            raise RobotDataError(source, where, f"must be a mapping, got {entry!r}")
        sonar_name = entry.get("name")
        if not isinstance(sonar_name, str) or not sonar_name or " " in sonar_name:
            raise RobotDataError(source, f"{where}.name", f"must be a one-word string, got {sonar_name!r}")
        if sonar_name in seen:
            raise RobotDataError(source, f"{where}.name", f"duplicate sonar name {sonar_name!r}")
        seen.add(sonar_name)
        sonars.append(
            SonarMount(
                name=sonar_name,
                x=number(entry, "x", where, positive=False),
                y=number(entry, "y", where, positive=False),
                angle_deg=number(entry, "angle", where, positive=False),
                fov=number(entry, "fov", where, positive=False) if "fov" in entry else default_fov,
            )
        )
    return RobotData(
        name=name,
        wheels=wheels,
        sonars=tuple(sonars),
        sonar_min_range=min_range,
        sonar_max_range=max_range,
        has_compass=isinstance(data.get("compass"), Mapping),
        source=source,
    )
