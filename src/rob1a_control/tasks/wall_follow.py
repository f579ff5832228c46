"""Wall following on one side with a bang-bang, P, PD or PID controller.

Measurement (``sensing``):

* ``min``: the smallest reading of the chosen sonars (a single side sonar on Rob1A), so
  the set point is what the side sonar reads, as in the handout.
* ``weighted``: every detecting sonar's reading is projected onto the robot's lateral axis
  (mount offset + range x |sin(angle)|, the angle of the cone ray nearest to a parallel
  wall: axis + half the cone, at most 90 degrees) and expressed as what the side-most sonar would
  read for a wall parallel to the robot; the estimates are averaged with the given
  weights. Forward-looking sonars see a wall coming ahead (inside corners) earlier.

A sonar with no detection counts as ``max_range`` in ``min`` mode and is left out in
``weighted`` mode; with no detection at all the wall is *lost* and the measurement is the
sonar maximum range, so the controller steers back toward the wall (limited by
``delta_max``). Two options make that steadier on noisy sonars:

* ``lost_hold`` (s): a sonar that reads "no detection" for no longer than this keeps its
  last reading, for the measurement and for the end tests alike (a dropout is one missing
  reading, not a wall that went away);
* ``far_limit`` (m): measurements beyond this, and a lost wall, count as this distance, so
  a wall that recedes at an inside corner gives one steady correction toward it instead of
  readings that jump between "far" and "none" (each jump a derivative kick).

Control error = set point - measurement (positive = too close). The correction turns
away from the wall when too close: left wall ``(nominal + delta, nominal - delta)``,
right wall ``(nominal - delta, nominal + delta)``. The controller is updated when a new
measurement arrives (sonars refresh slower than the control loop), with the time since
the previous measurement as ``dt``.

With ``side: auto`` the side is chosen on the first tick: the side whose sonars read the
nearer wall (ties: right); the given sonars are then restricted to that side's
front-half sonars (so one weight table can serve both sides).

State machine::

    following <--> wall_lost        (no detection on the chosen sonars)
    following --front < corner_turn--> corner (spin away from the wall until front > corner_clear;
                                              with corner_pivot: about the inner wheel)
    corner --spun until.dead_end_spin degrees, front never > corner_clear--> SUCCEEDED (dead end)
    any --front < until.front_below--> SUCCEEDED (obstacle ahead)
    any --path length >= until.distance--> SUCCEEDED
    any --elapsed >= until.duration--> SUCCEEDED
    any --elapsed >= until.back_at_start.after and within radius of the start--> SUCCEEDED

``back_at_start`` measures the distance to where the wall following started by odometry
(``using: odometry``) or by the ground-truth pose (``using: ground_truth``, what report 003
read with ``simxGetObjectPosition``: the task then sets ``needs_ground_truth`` and fails at
once if the observations carry no pose).

Speed law (report 003): with ``speed_gain`` the forward speed is not constant but
``speed_gain`` x a figure of the ``speed_sonars`` (m/s): in ``min`` mode the nearest
reading, in ``weighted`` mode the weighted sum of the readings (each capped at the sonar
range, no detection = the range), so with report 003's Table I weights (in radians) and
gains (min 1.3 / 1.6, weighted 6.1 / 7.5) the robot slows down where walls come near and
speeds up along clear walls as the report's did, up to ``speed`` (the cap, as the report
capped at the datasheet's top speed). The steering stays the controller's.
With ``clip_wheels`` the cap is the report's instead: the speed law is not capped, each
wheel is clipped at ``speed`` on its own after the steering is added, so near the cap the
steering loses its outer half and the turn widens (report 003's min follower, fast,
swinging wide of outside corners); without it both wheels are scaled (same curvature).
``speed_figure`` (``min`` / ``weighted``, default: the sensing mode) picks the figure on
its own: report 003's weighted follower summed its weighted sonars for the speed but
steered on the nearest reading, as its min follower did (``sensing: min``,
``speed_figure: weighted``).

Metrics: ``navigation_error_cm`` is report 003's navigation error, the sum over control
ticks (corner spins included) of |distance - set point| (cm), where the distance is, as in
the report for both its methods, the nearest reading of the front-half sonars (the P3-DX's 8 front ones; no
detection = the sonar range), so that methods are compared on one measure; ``loop_closure_m`` the distance to the start at the
end (by the back-at-start method); ``loop_time_s``, ``distance_m``, ``average_speed_m_s``;
``collisions`` (wall contacts during the task) when the observations carry them.

``front_hold`` (s): the front must read below ``corner_turn`` (or ``until.front_below``)
that long without a break before the spin starts (or the task ends), so that an outlier
that got through the filters (a spike) does neither. The dead-end spin tells the dead end
at a corridor's end from a sharp outside bend: a bend opens within its angle, a dead end
as wide as the corridor only when the robot faces back the way it came.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

from rob1a_control.controllers import Controller, ControllerSpec, make_controller
from rob1a_control.observation import Observation, WheelCommand, nearest_range
from rob1a_interfaces.robot import RobotSpec, SonarSpec
from rob1a_control.tasks.base import Task, TaskStep, is_obstacle
from rob1a_control.tasks.turn import spin_command

__all__ = ["ErrorStats", "WallFollow", "WallMeasurement"]


@dataclass
class ErrorStats:
    """Control error statistics over a run (metres)."""

    count: int = 0
    sum_abs: float = 0.0
    sum_sq: float = 0.0
    max_abs: float = 0.0

    def add(self, error: float) -> None:
        self.count += 1
        self.sum_abs += abs(error)
        self.sum_sq += error * error
        self.max_abs = max(self.max_abs, abs(error))

    def as_dict(self) -> dict[str, float | int]:
        n = max(self.count, 1)
        return {
            "samples": self.count,
            "mean_abs_error_m": round(self.sum_abs / n, 5),
            "rms_error_m": round(math.sqrt(self.sum_sq / n), 5),
            "max_abs_error_m": round(self.max_abs, 5),
            "sum_abs_error_m": round(self.sum_abs, 4),
        }


def _nearest_ray_sine(mount: SonarSpec) -> float:
    """|sin| of the cone ray nearest to a wall parallel to the robot.

    A cone reports its nearest hit: for a wall beside the robot that is the ray closest
    to the wall normal, half a cone angle beyond the axis (up to 90 degrees).
    """
    angle = min(abs(math.radians(mount.angle_deg)) + mount.fov / 2.0, math.pi / 2.0)
    if abs(math.radians(mount.angle_deg)) > math.pi / 2.0:  # rear-facing: mirror
        angle = min(math.pi - abs(math.radians(mount.angle_deg)) + mount.fov / 2.0, math.pi / 2.0)
    return abs(math.sin(angle))


class WallMeasurement:
    """Turns sonar readings into one wall distance (see the module docstring)."""

    def __init__(self, robot: RobotSpec, mode: str, weights: Mapping[str, float]) -> None:
        if mode not in ("min", "weighted"):
            raise ValueError(f"sensing mode must be 'min' or 'weighted', got {mode!r}")
        if not weights:
            raise ValueError("wall following needs at least one sonar")
        self.mode = mode
        self.weights = dict(weights)
        self.max_range = robot.sonar_max_range
        mounts = [robot.sonar(name) for name in self.weights]
        self._geometry = {m.name: (abs(m.y), _nearest_ray_sine(m)) for m in mounts}
        side_most = max(mounts, key=lambda m: self._geometry[m.name][1])
        self._reference_offset = abs(side_most.y)

    def measure(self, sonars: Mapping[str, float]) -> float | None:
        """Wall distance (m), or None if the wall is lost (no detection)."""
        if self.mode == "min":
            nearest = nearest_range(sonars, self.weights)
            if nearest is None or nearest == math.inf:
                return None
            return max(nearest, 0.0)
        total = weight_sum = 0.0
        for name, weight in self.weights.items():
            value = sonars.get(name)
            if value is None or math.isnan(value) or value == math.inf:
                continue
            value = max(value, 0.0)
            offset, sine = self._geometry[name]
            total += weight * (offset + value * sine - self._reference_offset)
            weight_sum += weight
        if weight_sum <= 0.0:
            return None
        return total / weight_sum


class WallFollow(Task):
    """Follow the wall on ``side`` at ``set_point`` metres; ends on the ``until`` conditions."""

    kind = "wall_follow"
    default_timeout = 300.0

    def __init__(
        self,
        robot: RobotSpec,
        *,
        side: str,
        set_point: float,
        speed: float = 40.0,
        controller: ControllerSpec | Controller | Mapping[str, object] | None = None,
        mode: str = "min",
        sonars: Sequence[str] | Mapping[str, float] | None = None,
        corner_turn: float | None = None,
        turn_speed: float = 30.0,
        corner_pivot: bool = False,
        corner_clear: float | None = None,
        dead_end_spin: float | None = None,
        front_below: float | None = None,
        distance: float | None = None,
        duration: float | None = None,
        back_at_start_radius: float | None = None,
        back_at_start_after: float = 10.0,
        back_at_start_using: str = "odometry",
        speed_gain: float | None = None,
        speed_sonars: Sequence[str] | Mapping[str, float] | None = None,
        speed_figure: str | None = None,
        clip_wheels: bool = False,
        front_hold: float = 0.0,
        far_limit: float | None = None,
        lost_hold: float = 0.0,
        timeout: float | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(robot, timeout=timeout, name=name)
        if side not in ("left", "right", "auto"):
            raise ValueError(f"side must be 'left', 'right' or 'auto', got {side!r}")
        self.side = side
        self.sign = 1.0 if side == "left" else -1.0
        self.set_point = set_point
        self.speed = speed
        if controller is None:
            controller = ControllerSpec(type="pd", kp=100.0, kd=80.0, delta_max=20.0)
        if isinstance(controller, Controller):
            self.controller = controller
        else:
            self.controller = make_controller(controller)
        self._mode = mode
        self._sonars = sonars
        self._speed_sonars = speed_sonars
        self._speed_weights: dict[str, float] = {}
        self.measurement: WallMeasurement | None = None
        if side != "auto":
            self._choose_side(side)
        self.front = robot.direction_group("front")
        self.corner_turn = corner_turn
        if corner_clear is not None and corner_turn is not None and corner_clear <= corner_turn:
            raise ValueError(f"corner_clear must be above corner_turn ({corner_turn:g} m), got {corner_clear!r}")
        self.corner_clear = corner_clear if corner_clear is not None else (
            corner_turn + 0.05 if corner_turn is not None else math.inf)
        if dead_end_spin is not None and corner_turn is None:
            raise ValueError("dead_end_spin needs corner_turn (it watches the corner spin)")
        self.dead_end_spin = dead_end_spin
        self._corner_start = 0.0
        self.turn_speed = turn_speed
        self.corner_pivot = bool(corner_pivot)
        self.front_below = front_below
        self.distance = distance
        self.duration = duration
        self.back_radius = back_at_start_radius
        self.back_after = back_at_start_after
        if back_at_start_using not in ("odometry", "ground_truth"):
            raise ValueError(f"back_at_start using must be 'odometry' or 'ground_truth', got {back_at_start_using!r}")
        self.back_using = back_at_start_using
        self.needs_ground_truth = back_at_start_using == "ground_truth" and back_at_start_radius is not None
        self._start_pose: tuple[float, float, float] | None = None
        self._collisions: tuple[int | None, int | None] = (None, None)   # (at the start, latest)
        self._last_pose: tuple[float, float, float] | None = None
        if speed_gain is not None and not speed_gain > 0:
            raise ValueError(f"speed_gain must be > 0, got {speed_gain!r}")
        self.speed_gain = speed_gain
        if speed_sonars is not None and speed_gain is None:
            raise ValueError("speed_sonars go with speed_gain: give speed_gain too")
        if speed_figure not in (None, "min", "weighted"):
            raise ValueError(f"speed_figure must be 'min' or 'weighted', got {speed_figure!r}")
        self.speed_figure = speed_figure or mode
        self.clip_wheels = bool(clip_wheels)
        self.navigation_error_m = 0.0
        self.front_hold = max(0.0, float(front_hold))
        if far_limit is not None and not far_limit > set_point:
            raise ValueError(f"far_limit must be above the set point ({set_point:g} m), got {far_limit!r}")
        self.far_limit = far_limit
        self.lost_hold = max(0.0, float(lost_hold))
        self._seen: dict[str, tuple[float, float]] = {}   # sonar -> (time, reading) of its last detection
        self._holding: dict[str, float] = {}
        self.errors = ErrorStats()
        self._last_measure: float | None = None
        self._last_update_time: float | None = None
        self._delta = 0.0
        self.lost_count = 0

    def _choose_side(self, side: str, *, restrict: bool = False) -> None:
        self.side = side
        self.sign = 1.0 if side == "left" else -1.0
        sonars = self._sonars if self._sonars is not None else self.robot.side_sonars(side)
        weights = dict(sonars) if isinstance(sonars, Mapping) else {name: 1.0 for name in sonars}
        if restrict:
            on_side = set(self.robot.side_sonars(side))
            weights = {name: w for name, w in weights.items() if name in on_side} or weights
        self.measurement = WallMeasurement(self.robot, self._mode, weights)
        speed = self._speed_sonars if self._speed_sonars is not None else weights
        self._speed_weights = dict(speed) if isinstance(speed, Mapping) else {name: 1.0 for name in speed}

    def on_start(self, obs: Observation) -> None:
        self.state = "following"
        self.controller.reset()
        self._start_pose = obs.pose
        self._collisions = (obs.collisions, obs.collisions)
        if self.side == "auto":
            # The wall to follow is on the side whose sonars read nearer (ties: right).
            left = nearest_range(obs.sonars, self.robot.side_sonars("left"))
            right = nearest_range(obs.sonars, self.robot.side_sonars("right"))
            left = math.inf if left is None else left
            right = math.inf if right is None else right
            self._choose_side("left" if left < right else "right", restrict=True)

    def metrics(self) -> dict[str, object]:
        data = super().metrics()
        data["side"] = self.side
        data.update(self.errors.as_dict())
        elapsed = (self.last_time or 0.0) - (self.start_time or 0.0)
        data["average_speed_m_s"] = round(self.odometry.path_length / elapsed, 4) if elapsed > 0 else 0.0
        data["wall_lost_ticks"] = self.lost_count
        data["loop_time_s"] = round(elapsed, 4)
        data["navigation_error_cm"] = round(100.0 * self.navigation_error_m, 2)
        first, last = self._collisions
        if first is not None and last is not None:
            data["collisions"] = last - first
        closure = self._distance_from_start()
        if closure is not None:
            data["loop_closure_m"] = round(closure, 4)
            data["loop_closure_using"] = self.back_using
        return data

    def _distance_from_start(self) -> float | None:
        """How far the robot is from where the task started, by the back-at-start method."""
        if self.back_using == "odometry":
            return self.odometry.distance_from_start if self.start_time is not None else None
        if self._start_pose is None or self._last_pose is None:
            return None
        return math.hypot(self._last_pose[0] - self._start_pose[0], self._last_pose[1] - self._start_pose[1])

    def _nearest_ahead(self, sonars: Mapping[str, float]) -> float:
        """The nearest reading of the front-half sonars (report 003's distance), capped at the range."""
        reach = self.robot.sonar_max_range
        values = [sonars.get(s.name) for s in self.robot.sonars if s.x >= 0.0]
        finite = [max(v, 0.0) for v in values if v is not None and not math.isnan(v) and v < reach]
        return min(finite, default=reach)

    def forward_speed(self, sonars: Mapping[str, float]) -> float:
        """The forward speed (% of full speed): ``speed``, or the report-003 speed law."""
        if self.speed_gain is None:
            return self.speed
        reach = self.robot.sonar_max_range
        values = {}
        for name in self._speed_weights:
            value = sonars.get(name)
            if value is None or math.isnan(value) or value > reach:
                value = reach
            values[name] = max(value, 0.0)
        if self.speed_figure == "min":
            figure = min(values.values())
        else:
            figure = sum(w * values[name] for name, w in self._speed_weights.items())
        law = 100.0 * self.speed_gain * figure / self.drive.max_linear_speed
        return law if self.clip_wheels else min(self.speed, law)

    def _corner_command(self, front: float | None) -> WheelCommand:
        """Turn away from the wall: in place, or (``corner_pivot``) about the inner wheel, so
        that the long rear of a P3-DX does not swing into the wall being left; a pivot moves
        the nose forward, so it is used only while the front reads more than 3/4 of
        ``corner_turn`` (closer: in place)."""
        room = front is None or self.corner_turn is None or front > 0.75 * self.corner_turn
        if not self.corner_pivot or not room:
            return spin_command(self.turn_speed, self.sign)
        speed = 2.0 * abs(self.turn_speed)   # same turn rate as the spin
        return WheelCommand(speed, 0.0) if self.sign > 0 else WheelCommand(0.0, speed)

    def _held(self, key: str, holds: bool, now: float) -> bool:
        """True once a front condition has held for ``front_hold`` seconds without a break."""
        if not holds:
            self._holding.pop(key, None)
            return False
        since = self._holding.setdefault(key, now)
        return now - since >= self.front_hold - 1e-9

    def _exit(self, obs: Observation, front: float | None) -> TaskStep | None:
        held = f" for {self.front_hold:g} s" if self.front_hold > 0 else ""
        if self.front_below is not None and self._held("front_below", is_obstacle(front, self.front_below), obs.time):
            shown = "closer than the sonar minimum" if front == -math.inf else f"{front:.3f} m"
            return self.succeed(f"obstacle ahead at {shown} (< {self.front_below:g} m{held})")
        if self.distance is not None and self.odometry.path_length >= self.distance:
            return self.succeed(f"travelled {self.odometry.path_length:.2f} m")
        elapsed = self.elapsed(obs)
        if self.duration is not None and elapsed >= self.duration - 1e-9:
            return self.succeed(f"followed the wall for {elapsed:.1f} s")
        if self.back_radius is not None and elapsed >= self.back_after \
                and self.odometry.path_length > 2.0 * self.back_radius:
            away = self._distance_from_start()
            if away is not None and away <= self.back_radius:
                by = "by odometry" if self.back_using == "odometry" else "by ground truth"
                return self.succeed(
                    f"back at the start ({away:.3f} m away {by}) after {elapsed:.1f} s and "
                    f"{self.odometry.path_length:.2f} m")
        return None


    def _bridge_dropouts(self, obs: Observation) -> Observation:
        """The observation with each sonar's no-detection replaced by its last detection when
        that is at most ``lost_hold`` seconds old (a dropout, not a wall that went away)."""
        if self.lost_hold <= 0:
            return obs
        sonars = dict(obs.sonars)
        for name, value in obs.sonars.items():
            if value == math.inf:
                seen = self._seen.get(name)
                if seen is not None and obs.time - seen[0] <= self.lost_hold + 1e-9:
                    sonars[name] = seen[1]
            elif not math.isnan(value):
                self._seen[name] = (obs.time, value)
        return obs._replace(sonars=sonars)

    def update(self, obs: Observation) -> TaskStep:
        if self.needs_ground_truth:
            if obs.pose is None:
                return self.fail("back_at_start using ground_truth, but the observations carry no pose "
                                 "(the control node must subscribe the ground truth)")
            if self._start_pose is None:
                self._start_pose = obs.pose
            self._last_pose = obs.pose
            self._collisions = (self._collisions[0], obs.collisions)
        obs = self._bridge_dropouts(obs)
        front = nearest_range(obs.sonars, self.front)
        finished = self._exit(obs, front)
        if finished is not None:
            return finished
        # Every control tick of the task counts, corner spins too: report 003 summed each cycle.
        self.navigation_error_m += abs(self.set_point - self._nearest_ahead(obs.sonars))

        if self.corner_turn is not None:
            if self.state == "corner":
                clear = front is None or front == math.inf or front > self.corner_clear
                if not clear:
                    spun = abs(self.odometry.heading_change_deg - self._corner_start)
                    if self.dead_end_spin is not None and spun >= self.dead_end_spin:
                        return self.succeed(
                            f"dead end: the corner spin turned {spun:.0f} deg and the front never read more "
                            f"than {self.corner_clear:g} m (front {front:.2f} m)")
                    return self.running(self._corner_command(front))
                self.controller.reset()
                self._last_measure = None
                self.state = "following"
            elif self._held("corner", is_obstacle(front, self.corner_turn), obs.time):
                self._corner_start = self.odometry.heading_change_deg
                return self.running(self._corner_command(front), "corner")

        assert self.measurement is not None
        measured = self.measurement.measure(obs.sonars)
        lost = measured is None
        if measured is None:
            measured = self.measurement.max_range
        if self.far_limit is not None:
            measured = min(measured, self.far_limit)
        error = self.set_point - measured
        if lost:
            self.lost_count += 1
        self.state = "wall_lost" if lost else "following"
        if measured != self._last_measure:
            dt = 0.0 if self._last_update_time is None else obs.time - self._last_update_time
            self._delta = self.controller.update(error, dt)
            self._last_measure = measured
            self._last_update_time = obs.time
            self.errors.add(error)
        delta = self.sign * self._delta
        speed = self.forward_speed(obs.sonars)
        if self.clip_wheels:   # report 003: each motor clipped at the top speed on its own
            left, right = (max(-self.speed, min(self.speed, v)) for v in (speed + delta, speed - delta))
            return self.running(WheelCommand(left, right))
        return self.running(WheelCommand.capped(speed + delta, speed - delta))
