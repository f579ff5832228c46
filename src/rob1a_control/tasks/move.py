"""Straight moves: a distance by the odometers, or until the front sonar reads a set distance.

Both wheels get the same speed, corrected by the heading change the odometers measured
since the start (so the robot keeps a straight line), slowed down over the last
``slow_down`` metres. Whatever the battery level, the distance comes from the ticks.

State machine (distance)::

    moving --|remaining| <= tolerance or overshoot--> settling
    settling --still, |remaining| <= tolerance--> SUCCEEDED
    settling --still, |remaining| > tolerance--> moving            (correction)

State machine (until_front)::

    approaching --|front - set| <= tolerance or overshoot--> settling
    settling --still, front reading averaged over ``samples`` ticks within tolerance--> SUCCEEDED
    settling --otherwise--> correcting     (the averaged error, forward or back, by odometry)
    correcting --done (2 mm)--> settling
    approaching --travelled > max_distance--> FAILED

The correction drives the error of the *averaged* reading by the odometers: driving it
by the live (noisy) reading again could find it "within tolerance" at once and stand
still through settling after settling, and the lab's marks are lost after 5 s still.

In every state an obstacle closer than ``safety_stop`` in the direction of travel (front
sonars going forward, back sonars going backward) stops the robot: FAILED (safety stop).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from rob1a_control.controllers import clamp
from rob1a_control.observation import STOP, Observation, WheelCommand, nearest_range
from rob1a_interfaces.robot import RobotSpec
from rob1a_control.tasks.base import StillnessDetector, Task, TaskStep, is_obstacle, ramp_speed
from rob1a_control.tasks.registry import register_task
from rob1a_control.tasks.schema import SPEED, Integer, Number, Param, SonarList, Where
from rob1a_control.tasks.turn import check_min_speed, exactly_one

__all__ = ["CORRECTION_TOLERANCE", "Move", "straight_command"]

CORRECTION_TOLERANCE = 0.002
"""Metres: how close by odometry an until_front correction drives to its goal."""


def straight_command(speed_pct: float, heading_change_deg: float, gain: float) -> WheelCommand:
    """Both wheels at ``speed_pct`` (signed), steering back by ``gain`` % per degree of drift.

    ``heading_change_deg`` is positive clockwise: a robot that drifted right gets its right
    wheel sped up and its left wheel slowed down, whichever way it drives.
    """
    correction = clamp(gain * heading_change_deg, -0.5 * abs(speed_pct), 0.5 * abs(speed_pct))
    return WheelCommand.capped(speed_pct - correction, speed_pct + correction)


@register_task
class Move(Task):
    """Drive straight ``distance`` metres (negative = backwards), or ``until_front`` metres from a wall."""

    kind = "move"
    default_timeout = 60.0
    params = (
        Param("distance", Number(nonzero=True), "metres by odometry, negative = backwards", shown="—"),
        Param("until_front", Number(above=0.0),
              "stop when the front sonars read this many metres (backs up if closer)", shown="—"),
        Param("speed", SPEED, "wheel % far from the goal"),
        Param("min_speed", SPEED, "wheel % floor near the goal"),
        Param("slow_down", Number(minimum=0.0), "metres over which the speed ramps down before the goal"),
        Param("tolerance", Number(above=0.0), "accepted final error, metres",
              shown="0.002 (distance), 0.01 (until_front)"),
        Param("safety_stop", Number(minimum=0.0),
              "an obstacle closer than this in the direction of travel (front sonars forward, back sonars "
              "backward) stops the robot and **fails** the task (`safety stop: ...`); 0 disables; must be "
              "below `until_front`"),
        Param("max_distance", Number(above=0.0), "until_front: fail if no wall after this much travel"),
        Param("sensors", SonarList(), "until_front: a direction word or a list of sonar names", shown="`front`"),
        Param("samples", Integer(minimum=1),
              "until_front: ticks of front readings averaged, standing still, for the final check"),
        Param("straight_gain", Number(minimum=0.0),
              "% of wheel difference per degree of heading drift measured by odometry (keeps the line straight)"),
        Param("settle_time", Number(minimum=0.0), "seconds without tick change that count as standing still"),
    )

    @classmethod
    def check_params(cls, fields: dict[str, Any], at: Where) -> None:
        check_min_speed(fields, at)
        exactly_one(fields, "distance", "until_front", at)
        if "until_front" in fields:
            safety = fields.get("safety_stop", 0.1)
            if safety >= fields["until_front"]:
                raise at.child("safety_stop").error(
                    f"must be below until_front ({fields['until_front']!r}) or 0 to disable, got {safety!r}")

    @classmethod
    def bind_robot(cls, fields: Mapping[str, Any], robot: RobotSpec, at: Where) -> None:
        if "until_front" in fields and "sensors" not in fields and not robot.direction_group("front"):
            raise at.child("until_front").error(f"robot {robot.name!r} has no front sonar")

    def __init__(
        self,
        robot: RobotSpec,
        *,
        distance: float | None = None,
        until_front: float | None = None,
        speed: float = 50.0,
        min_speed: float = 8.0,
        slow_down: float = 0.1,
        tolerance: float | None = None,
        safety_stop: float = 0.1,
        max_distance: float | None = None,
        sensors: Sequence[str] | None = None,
        samples: int = 6,
        straight_gain: float = 3.0,
        settle_time: float = 0.15,
        timeout: float | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(robot, timeout=timeout, name=name)
        if (distance is None) == (until_front is None):
            raise ValueError("give exactly one of distance and until_front")
        self.distance = distance
        self.until_front = until_front
        self.speed = abs(speed)
        self.min_speed = abs(min_speed)
        self.slow_down = slow_down
        self.tolerance = tolerance if tolerance is not None else (0.002 if distance is not None else 0.01)
        self.safety_stop = safety_stop
        self.max_distance = max_distance
        self.front = tuple(sensors) if sensors else robot.direction_group("front")
        self.back = robot.direction_group("back")
        self.samples = max(1, int(samples))
        self.gain = straight_gain
        self._still = StillnessDetector(settle_time)
        self._direction = 0.0
        self._readings: list[float] = []
        self._is_still = False
        self._dt: float | None = None
        self.final_error: float | None = None
        self.corrections = 0
        self._correction_goal = 0.0

    def on_start(self, obs: Observation) -> None:
        self.state = "moving" if self.distance is not None else "approaching"

    def metrics(self) -> dict[str, object]:
        data = super().metrics()
        data["displacement_m"] = round(self.odometry.displacement, 4)
        if self.final_error is not None:
            data["final_error_m"] = round(self.final_error, 4)
        if self.until_front is not None:
            data["corrections"] = self.corrections
        return data

    # ---------------------------------------------------------------------------------
    def _safety(self, obs: Observation, direction: float) -> TaskStep | None:
        if self.safety_stop <= 0 or direction == 0:
            return None
        names = self.front if direction > 0 else self.back
        nearest = nearest_range(obs.sonars, names)
        if is_obstacle(nearest, self.safety_stop):
            where = "ahead" if direction > 0 else "behind"
            shown = "closer than the sonar minimum" if nearest == -math.inf else f"{nearest:.3f} m"
            return self.fail(f"safety stop: obstacle {where} at {shown} (< {self.safety_stop:g} m)")
        return None

    def _drive(self, error: float, tolerance: float | None = None) -> WheelCommand | None:
        """Command toward zero ``error`` (positive = go forward), None when there (or overshot)."""
        if abs(error) <= (self.tolerance if tolerance is None else tolerance):
            return None
        direction = 1.0 if error > 0 else -1.0
        if self._direction and direction != self._direction:
            return None
        self._direction = direction
        one_step = None if self._dt is None else abs(error) / (self.drive.max_linear_speed * self._dt) * 100.0
        speed = direction * ramp_speed(error, self.speed, self.min_speed, self.slow_down, one_step)
        return straight_command(speed, self.odometry.heading_change_deg, self.gain)

    def update(self, obs: Observation) -> TaskStep:
        self._is_still = self._still.update(obs)
        self._dt = self.period_estimate(obs)
        moving_dir = self._direction if self.state in ("moving", "approaching", "correcting") else 0.0
        stop = self._safety(obs, moving_dir)
        if stop is not None:
            return stop
        if self.distance is not None:
            return self._update_distance(obs)
        return self._update_front(obs)

    def _update_distance(self, obs: Observation) -> TaskStep:
        assert self.distance is not None
        remaining = self.distance - self.odometry.displacement
        if self.state == "moving":
            command = self._drive(remaining)
            if command is not None:
                stop = self._safety(obs, self._direction)
                return stop or self.running(command)
            self.state = "settling"
        if not self._is_still:
            return self.running(STOP)
        if abs(remaining) <= self.tolerance:
            self.final_error = -remaining + 0.0
            return self.succeed(f"moved {self.odometry.displacement:.3f} m by odometry (error {-remaining:+.4f} m)")
        self._direction = 0.0
        command = self._drive(remaining)
        return self.running(command or STOP, "moving")

    def _update_front(self, obs: Observation) -> TaskStep:
        assert self.until_front is not None
        front = nearest_range(obs.sonars, self.front)
        if self.max_distance is not None and self.odometry.path_length > self.max_distance:
            return self.fail(f"no wall at {self.until_front:g} m within {self.max_distance:g} m of travel")
        if self.state == "correcting":
            command = self._drive(self._correction_goal - self.odometry.displacement, CORRECTION_TOLERANCE)
            if command is not None:
                stop = self._safety(obs, self._direction)
                return stop or self.running(command)
            self._readings = []
            self.state = "settling"
            return self.running(STOP)
        if self.state == "approaching":
            if front is None or front == math.inf:
                command = straight_command(self.speed, self.odometry.heading_change_deg, self.gain)
                self._direction = 1.0
            else:
                error = (0.0 if front == -math.inf else front) - self.until_front
                command = self._drive(error)
            if command is not None:
                stop = self._safety(obs, self._direction)
                return stop or self.running(command)
            self._readings = []
            self.state = "settling"
        # settling: stand still, then average the front reading over ``samples`` ticks
        if not self._is_still:
            return self.running(STOP)
        if front is not None:
            self._readings.append(0.0 if front == -math.inf else front)
        if len(self._readings) < self.samples:
            return self.running(STOP)
        finite = [r for r in self._readings if math.isfinite(r)]
        mean = sum(finite) / len(finite) if finite else math.inf
        error = mean - self.until_front
        if abs(error) <= self.tolerance:
            self.final_error = error
            corrected = f", {self.corrections} correction(s)" if self.corrections else ""
            return self.succeed(f"front sonar {mean:.3f} m (set {self.until_front:g} m, error {error:+.4f} m{corrected})")
        self._direction = 0.0
        if not math.isfinite(error):         # no wall in sight any more: approach it again
            self.state = "approaching"
            return self.running(STOP)
        self.corrections += 1
        self._correction_goal = self.odometry.displacement + error
        self._readings = []
        self.state = "correcting"
        return self.running(STOP)
