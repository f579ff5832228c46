"""The simulator core: a differential-drive robot in a 2D world of walls, stepped by pymunk.

Time is counted in integer nanoseconds of ticks, so long runs never drift. One call to
:meth:`Simulation.step` advances one tick (``tick_period``) in ``physics_step`` substeps.
Sensors are sampled at tick boundaries: each sonar every ``period`` (a multiple of the
tick), the compass every compass period, the wheel ticks at every tick.

Wheel ticks count the wheel's own rotation (actual speed = command x battery level):
a robot pushing against a wall spins its wheels and its ticks go on counting, as real
encoders do; only the ground-truth pose shows that it stopped.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Mapping, NamedTuple

import numpy as np
import pymunk

from rob1a_interfaces.heading import compass_to_yaw, wrap_pi, yaw_to_compass
from rob1a_sim.marks import MarkEvent, WaypointMarks
from rob1a_sim.noise import CompassNoise, SonarNoise
from rob1a_interfaces.robot import RobotSpec, SonarSpec
from rob1a_sim.scene import Scene
from rob1a_sim.sonar import SonarCones, wall_edges
from rob1a_interfaces.errors import Rob1aError

__all__ = ["Pose2D", "Simulation", "SimulationError", "TickReadings", "NS_PER_S"]

NS_PER_S = 1_000_000_000
_ROBOT_TYPE = 1
_WALL_TYPE = 2
_HUGE = 1e100
"""Twist components above this are scaled before use (far above any wheel limit, far below overflow)."""


class SimulationError(Rob1aError):
    """Settings that the simulator cannot run with (names the setting and the value)."""


class Pose2D(NamedTuple):
    """Ground-truth pose in the world frame (ENU): metres and yaw in radians (0 = East, CCW)."""

    x: float
    y: float
    yaw: float

    @property
    def heading_deg(self) -> float:
        """The same orientation as a compass heading (0 = North, clockwise)."""
        return yaw_to_compass(self.yaw)


class TickReadings(NamedTuple):
    """Everything the robot's sensors say at one tick, plus the ground truth.

    ``sonar_ranges`` holds the latest reading of every sonar (metres, +inf = nothing
    detected, -inf = closer than min range); ``fresh_sonars`` names those measured at this
    tick. ``heading_deg`` is the compass (0 = North, clockwise), None without a compass.
    """

    tick: int
    time_ns: int
    sonar_ranges: Mapping[str, float]
    fresh_sonars: tuple[str, ...]
    heading_deg: float | None
    heading_fresh: bool
    ticks: tuple[int, int]
    pose: Pose2D
    wheel_speeds: tuple[float, float]
    in_contact: bool
    collisions: int

    @property
    def time(self) -> float:
        """Sim time in seconds."""
        return self.time_ns / NS_PER_S


class Simulation:
    """One robot in one scene, seeded: the same seed and commands give the same run, bit for bit.

    ``robot`` and ``scene`` come from :func:`load_robot` / :func:`load_scene`.
    """

    def __init__(
        self,
        robot: RobotSpec,
        scene: Scene,
        seed: int = 0,
        *,
        tick_period: float = 0.05,
        physics_step: float = 0.05,
    ) -> None:
        self.robot = robot
        self.scene = scene
        self.seed = int(seed)
        self._tick_ns = _period_ns("tick_period", tick_period)
        physics_ns = _period_ns("physics_step", physics_step)
        if self._tick_ns % physics_ns:
            raise SimulationError(
                f"tick_period ({tick_period} s) must be a whole multiple of physics_step ({physics_step} s)"
            )
        self._substeps = self._tick_ns // physics_ns
        self._dt = physics_ns / NS_PER_S
        self._sonars = _apply_scene_noise(robot, scene)
        self._sonar_every = [self._ticks_per(f"sonar {s.name} period", s.period) for s in self._sonars]
        # Usually every sonar has the same period: then one modulo tells which are fresh.
        self._common_sonar_every = self._sonar_every[0] if len(set(self._sonar_every)) == 1 else 0
        self._ticks_per_radian = robot.wheels.ticks_per_rev / math.tau
        compass = robot.compass
        self._compass_every = self._ticks_per("compass period", compass.period) if compass else 0

        # All random draws come from one seed, split into independent streams.
        streams = np.random.SeedSequence(self.seed).spawn(3)
        draw_rng = np.random.default_rng(streams[0])
        bmin = scene.noise.battery_min if scene.noise.battery_min is not None else robot.battery_min
        bmax = scene.noise.battery_max if scene.noise.battery_max is not None else robot.battery_max
        self.battery = float(bmin + (bmax - bmin) * draw_rng.random())
        self.compass_bias_deg = 0.0
        self._compass_noise: CompassNoise | None = None
        if compass is not None:
            bias_max = scene.noise.compass_bias_max_deg
            bias_max = compass.bias_max_deg if bias_max is None else bias_max
            sigma = scene.noise.compass_sigma_deg
            sigma = compass.sigma_deg if sigma is None else sigma
            self.compass_bias_deg = float(bias_max * (2.0 * draw_rng.random() - 1.0))
            self._compass_noise = CompassNoise(sigma, self.compass_bias_deg, np.random.default_rng(streams[2]))
        self._sonar_noise = SonarNoise(self._sonars, np.random.default_rng(streams[1]))

        self._build_world()
        self._tick = 0
        self._wheel_cmd = (0.0, 0.0)
        self._drive = (0.0, 0.0)
        self._wheel_angle = [0.0, 0.0]
        self.collisions = 0
        self._contacts = 0
        self._sonar_values: dict[str, float] = {s.name: math.inf for s in self._sonars}
        self._heading_value: float | None = None
        self.marks = WaypointMarks(scene.waypoints, scene.points)
        self._new_mark_events: list[MarkEvent] = []
        self._readings = self._sense()
        self._update_marks()

    # -- construction -----------------------------------------------------------------

    def _ticks_per(self, what: str, period: float) -> int:
        ns = _period_ns(what, period)
        if ns % self._tick_ns:
            raise SimulationError(
                f"{what} ({period} s) must be a whole multiple of tick_period ({self._tick_ns / NS_PER_S} s)"
            )
        return ns // self._tick_ns

    def _build_world(self) -> None:
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.iterations = 10
        polygons = [wall.corners() for wall in self.scene.walls]
        for poly in polygons:
            shape = pymunk.Poly(space.static_body, poly)
            shape.friction = 0.3
            shape.elasticity = 0.0
            shape.collision_type = _WALL_TYPE
            space.add(shape)
        body_spec = self.robot.body
        size = (body_spec.length, body_spec.width)
        body = pymunk.Body(body_spec.mass, pymunk.moment_for_box(body_spec.mass, size))
        hx, hy, ox = body_spec.length / 2, body_spec.width / 2, body_spec.offset_x
        shape = pymunk.Poly(body, [(ox - hx, -hy), (ox + hx, -hy), (ox + hx, hy), (ox - hx, hy)], radius=0.002)
        shape.friction = 0.3
        shape.elasticity = 0.0
        shape.collision_type = _ROBOT_TYPE
        start = self.scene.start
        body.position = (start.x, start.y)
        body.angle = compass_to_yaw(start.heading)
        space.add(body, shape)
        self._drive_in_solver = False
        space.on_collision(_ROBOT_TYPE, _WALL_TYPE, begin=self._on_begin, separate=self._on_separate)
        self._space = space
        self._body = body
        starts, vectors = wall_edges(polygons)
        self._cones = SonarCones(self._sonars, starts, vectors)

    def _on_begin(self, arbiter, space, data) -> None:
        if self._contacts == 0:
            self.collisions += 1
        self._contacts += 1

    def _on_separate(self, arbiter, space, data) -> None:
        self._contacts = max(0, self._contacts - 1)

    # -- commands ---------------------------------------------------------------------

    @property
    def tick_period(self) -> float:
        """Seconds per tick."""
        return self._tick_ns / NS_PER_S

    @property
    def tick_ns(self) -> int:
        """Nanoseconds per tick."""
        return self._tick_ns

    @property
    def sonars(self) -> tuple[SonarSpec, ...]:
        """The sonars as simulated (scene noise applied)."""
        return self._sonars

    def command_wheels(self, left: float, right: float) -> tuple[float, float]:
        """Set the wheel joint speeds (rad/s); each is clamped to the robot's limit, so any
        finite value is taken (1e308 is full speed). Returns the speeds actually commanded.
        Non-finite values are refused."""
        if not (math.isfinite(left) and math.isfinite(right)):
            raise SimulationError(f"wheel speeds must be finite, got ({left}, {right})")
        limit = self.robot.wheels.max_speed
        self._wheel_cmd = (max(-limit, min(limit, float(left))), max(-limit, min(limit, float(right))))
        return self._wheel_cmd

    def command_percent(self, left: float, right: float) -> tuple[float, float]:
        """The lab's ``set_speed(left %, right %)``: percent of full wheel speed, clamped to +-100."""
        if not (math.isfinite(left) and math.isfinite(right)):
            raise SimulationError(f"wheel speeds must be finite, got ({left} %, {right} %)")
        limit = self.robot.wheels.max_speed
        left, right = (max(-100.0, min(100.0, float(v))) for v in (left, right))
        return self.command_wheels(left / 100.0 * limit, right / 100.0 * limit)

    def command_twist(self, linear: float, angular: float) -> tuple[float, float]:
        """Set a body velocity (m/s, rad/s). When a wheel would exceed its limit both are
        scaled down together, so the commanded curvature is kept. Any finite value is taken:
        huge ones are scaled before the wheel speeds are formed, so nothing overflows."""
        if not (math.isfinite(linear) and math.isfinite(angular)):
            raise SimulationError(f"twist must be finite, got ({linear}, {angular})")
        w = self.robot.wheels
        size = max(abs(linear), abs(angular))
        if size > _HUGE:
            # Wheel speeds of (linear/size, angular/size), times size, which the cap
            # below then removes again: only their ratio (the curvature) survives.
            left = (linear / size - angular / size * w.track / 2.0) / w.radius
            right = (linear / size + angular / size * w.track / 2.0) / w.radius
            biggest = max(abs(left), abs(right))
            if biggest == 0.0:
                return self.command_wheels(0.0, 0.0)
            scale = w.max_speed / biggest
            return self.command_wheels(left * scale, right * scale)
        left = (linear - angular * w.track / 2.0) / w.radius
        right = (linear + angular * w.track / 2.0) / w.radius
        biggest = max(abs(left), abs(right))
        if biggest > w.max_speed:
            scale = w.max_speed / biggest
            left, right = left * scale, right * scale
        return self.command_wheels(left, right)

    @property
    def wheel_command(self) -> tuple[float, float]:
        """The commanded wheel joint speeds (rad/s), before the battery scales them."""
        return self._wheel_cmd

    def stop(self) -> None:
        """Both wheels to zero."""
        self._wheel_cmd = (0.0, 0.0)

    # -- stepping ---------------------------------------------------------------------

    @property
    def readings(self) -> TickReadings:
        """The readings at the current tick."""
        return self._readings

    @property
    def time_ns(self) -> int:
        return self._tick * self._tick_ns

    @property
    def time(self) -> float:
        return self.time_ns / NS_PER_S

    @property
    def pose(self) -> Pose2D:
        """Ground-truth pose now."""
        return self._readings.pose

    def step(self) -> TickReadings:
        """Advance one tick and return the readings at the new time."""
        w = self.robot.wheels
        left = self._wheel_cmd[0] * self.battery
        right = self._wheel_cmd[1] * self.battery
        self._drive = (w.radius * (left + right) / 2.0, w.radius * (right - left) / w.track)
        # Chipmunk integrates positions with the velocity left by the previous step's
        # contact solver, then calls velocity_func, then solves contacts. In free space the
        # command is set here, so it moves the body from the first substep on; in contact
        # velocity_func sets it before the solver, so that walls can cancel it.
        body = self._body
        if self._contacts == 0:
            if self._drive_in_solver:
                body.velocity_func = pymunk.Body.update_velocity
                self._drive_in_solver = False
            self._apply_drive(body)
        elif not self._drive_in_solver:
            body.velocity_func = self._velocity_func
            self._drive_in_solver = True
        # pymunk's public step (calling Chipmunk directly measured 2-4 % of a whole-stack
        # tick, below the 10 % a private API needs: bench/stack.py --ab, issue 11).
        dt, space = self._dt, self._space
        for _ in range(self._substeps):
            space.step(dt)
        self._wheel_angle[0] += left * dt * self._substeps
        self._wheel_angle[1] += right * dt * self._substeps
        self._tick += 1
        self._readings = self._sense()
        if self.marks.waypoints:
            self._update_marks()
        return self._readings

    def _update_marks(self) -> None:
        pose = self._readings.pose
        self._new_mark_events.extend(self.marks.update(self.time, pose.x, pose.y, pose.yaw))

    def finish_marks(self) -> None:
        """End of the run: mark the stop waypoints where the robot is now and freeze the marks."""
        pose = self._readings.pose
        self._new_mark_events.extend(self.marks.finalize(self.time, pose.x, pose.y))

    @property
    def has_mark_events(self) -> bool:
        """True when :meth:`take_mark_events` has something to give."""
        return bool(self._new_mark_events)

    def take_mark_events(self) -> list[MarkEvent]:
        """Mark events since the last call (entered / improved / reset / final)."""
        events, self._new_mark_events = self._new_mark_events, []
        return events

    def _apply_drive(self, body: pymunk.Body) -> None:
        v, omega = self._drive
        # Drive at the mid-step heading: second-order accurate arcs.
        mid = body.angle + omega * self._dt / 2.0
        body.velocity = (v * math.cos(mid), v * math.sin(mid))
        body.angular_velocity = omega

    def _velocity_func(self, body: pymunk.Body, gravity, damping: float, dt: float) -> None:
        self._apply_drive(body)

    def _sense(self) -> TickReadings:
        tick = self._tick
        body = self._body
        x, y = body.position
        pose = Pose2D(x, y, wrap_pi(body.angle))
        fresh_names: tuple[str, ...] = ()
        if self._common_sonar_every:  # every sonar at one rate (the usual case): all or none
            fresh = None if tick % self._common_sonar_every else True
        else:
            fresh = [tick % every == 0 for every in self._sonar_every]
            fresh = None if not any(fresh) else (True if all(fresh) else fresh)
        if fresh is not None:
            noisy = self._sonar_noise.apply(self._cones.ranges(pose.x, pose.y, pose.yaw).tolist())
            names = self._cones.names
            if fresh is True:
                self._sonar_values = dict(zip(names, noisy))
                fresh_names = names
            else:
                values = dict(self._sonar_values)
                for name, is_fresh, value in zip(names, fresh, noisy):
                    if is_fresh:
                        values[name] = value
                self._sonar_values = values
                fresh_names = tuple(name for name, is_fresh in zip(names, fresh) if is_fresh)
        heading_fresh = False
        if self._compass_noise is not None and tick % self._compass_every == 0:
            self._heading_value = self._compass_noise.apply(pose.heading_deg)
            heading_fresh = True
        scale = self._ticks_per_radian
        left_angle, right_angle = self._wheel_angle
        # Positional: tick, time_ns, sonar_ranges, fresh_sonars, heading_deg, heading_fresh,
        # ticks, pose, wheel_speeds, in_contact, collisions (the TickReadings order).
        return TickReadings(
            tick, tick * self._tick_ns, self._sonar_values, fresh_names, self._heading_value, heading_fresh,
            (math.floor(left_angle * scale + 1e-9), math.floor(right_angle * scale + 1e-9)), pose,
            (self._wheel_cmd[0] * self.battery, self._wheel_cmd[1] * self.battery), self._contacts > 0,
            self.collisions,
        )

    def true_sonar_ranges(self) -> dict[str, float]:
        """Noise-free ranges at the current pose (for tests and debugging)."""
        pose = self._readings.pose
        values = self._cones.ranges(pose.x, pose.y, pose.yaw)
        return {name: float(values[i]) for i, name in enumerate(self._cones.names)}


def _period_ns(what: str, seconds: float) -> int:
    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds > 0):
        raise SimulationError(f"{what} must be a positive number of seconds, got {seconds!r}")
    ns = round(seconds * NS_PER_S)
    if abs(ns - seconds * NS_PER_S) > 1.0:
        raise SimulationError(f"{what} must be a whole number of nanoseconds, got {seconds!r}")
    return ns


def _apply_scene_noise(robot: RobotSpec, scene: Scene) -> tuple[SonarSpec, ...]:
    if scene.noise.sonar is None:
        return robot.sonars
    return tuple(replace(s, noise=scene.noise.sonar) for s in robot.sonars)
