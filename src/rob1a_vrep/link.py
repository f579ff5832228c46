"""The robot link: what every V-REP front end needs from a running robot, and nothing more.

:class:`RobotLink` is the small synchronous protocol the object model talks to. It has two
implementations: :class:`SimulationLink` here, over the pure simulator core (tests,
benchmarks, batch runs), and a lockstep participant over ROS (in the bringup package).
"""

from __future__ import annotations

import math
from typing import Mapping, NamedTuple, Protocol, runtime_checkable

from rob1a_interfaces.errors import Rob1aError
from rob1a_interfaces.robot import RobotSpec, load_robot
from rob1a_sim import Simulation, load_scene

__all__ = ["LinkFinished", "LinkReadings", "RobotLink", "SimulationLink"]


class LinkFinished(Rob1aError):
    """The run is over (time limit reached or stopped): the link cannot step any more."""


class LinkReadings(NamedTuple):
    """The robot's sensors at one tick, plus the ground truth.

    ``sonars``: name -> range in metres (REP 117: +inf nothing within max range, -inf
    closer than min range). ``heading_deg``: compass, 0 = North, clockwise (None without a
    compass). ``ticks``: wheel encoder counts (left, right), ``ticks_per_rev`` per turn.
    ``pose``: ground truth (x m, y m, yaw rad) in the world frame (ENU, yaw 0 = East, CCW).
    ``wheel_speeds``: actual wheel joint speeds (left, right) in rad/s.
    """

    time: float
    sonars: Mapping[str, float]
    heading_deg: float | None
    ticks: tuple[int, int]
    pose: tuple[float, float, float]
    wheel_speeds: tuple[float, float]


@runtime_checkable
class RobotLink(Protocol):
    """One robot in lockstep: read the tick's readings, set the wheels, step one tick.

    The object model calls :meth:`readings` many times per tick (once per sensor read):
    an implementation should return the same object until the next :meth:`step`.
    :meth:`set_wheel_speeds` is called at most once per tick, just before :meth:`step`,
    and only when the targets changed.
    """

    @property
    def robot(self) -> RobotSpec:
        """The robot model (wheels, sonars, body)."""
        ...

    @property
    def tick_period(self) -> float:
        """Seconds per tick."""
        ...

    @property
    def finished(self) -> bool:
        """True once the run is over (e.g. its time limit): :meth:`step` may not be called."""
        ...

    def readings(self) -> LinkReadings:
        """The readings of the current tick."""
        ...

    def set_wheel_speeds(self, left: float, right: float) -> None:
        """Wheel joint target speeds in rad/s, applied from the next step on."""
        ...

    def step(self) -> None:
        """Advance exactly one tick; returns when that tick's readings are there."""
        ...


class SimulationLink:
    """A :class:`RobotLink` over the pure simulator core, in one process.

    ``robot`` and ``scene`` are names or paths (``p3dx``, ``basic``) or loaded objects;
    ``time_limit`` (s of sim time) ends the run; None runs until :meth:`finish`.
    """

    def __init__(
        self,
        robot: str | RobotSpec = "p3dx",
        scene: object = "basic",
        seed: int = 0,
        *,
        time_limit: float | None = None,
        tick_period: float = 0.05,
    ) -> None:
        spec = robot if isinstance(robot, RobotSpec) else load_robot(robot)
        loaded = load_scene(scene) if isinstance(scene, str) else scene
        self._sim = Simulation(spec, loaded, seed, tick_period=tick_period, physics_step=tick_period)  # type: ignore[arg-type]
        self._time_limit = time_limit
        self._finished = False
        self._cached_tick = -1
        self._cached: LinkReadings | None = None

    @property
    def simulation(self) -> Simulation:
        """The simulator core (for tests and benchmarks)."""
        return self._sim

    @property
    def robot(self) -> RobotSpec:
        return self._sim.robot

    @property
    def tick_period(self) -> float:
        return self._sim.tick_period

    @property
    def finished(self) -> bool:
        if self._finished:
            return True
        limit = self._time_limit
        return limit is not None and self._sim.time >= limit - 1e-9

    def finish(self) -> None:
        """End the run now."""
        self._finished = True

    def readings(self) -> LinkReadings:
        r = self._sim.readings
        if r.tick != self._cached_tick or self._cached is None:
            pose = r.pose
            self._cached = LinkReadings(r.time, r.sonar_ranges, r.heading_deg, r.ticks,
                                        (pose.x, pose.y, pose.yaw), r.wheel_speeds)
            self._cached_tick = r.tick
        return self._cached

    def set_wheel_speeds(self, left: float, right: float) -> None:
        if not (math.isfinite(left) and math.isfinite(right)):
            raise Rob1aError(f"wheel speeds must be finite numbers, got ({left}, {right})")
        self._sim.command_wheels(float(left), float(right))

    def step(self) -> None:
        if self.finished:
            raise LinkFinished(f"the run is over at t = {self._sim.time:.3f} s: no more steps")
        self._sim.step()
