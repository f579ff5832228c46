"""In-place turns, measured by the odometers or by the compass.

Sign convention: positive degrees turn clockwise (to the right), as the compass counts;
the left wheel goes forward and the right wheel backward.

State machine (odometry)::

    turning --|remaining| <= tolerance or overshoot--> settling
    settling --robot still, |remaining| <= tolerance--> SUCCEEDED
    settling --robot still, |remaining| > tolerance--> turning   (small correction)

State machine (compass)::

    sampling_start --N headings averaged--> turning       (by_deg only)
    turning --|heading error| <= tolerance--> sampling_end
    sampling_end --N headings averaged, |error| <= tolerance--> SUCCEEDED
    sampling_end --|error| > tolerance--> correcting      (turn the measured error by odometry)
    correcting --done--> sampling_end   (at most ``max_corrections`` times, then FAILED)

With ``grid_deg`` (odometry only) the goal is moved to the nearest multiple of ``grid_deg``
in the run's odometry heading: the heading since the start of the run from the cumulative
wheel ticks (0 = the start heading, the lab's odometers start at 0). The small errors of
successive turns then do not add up: on a track of right angles, ``grid_deg: 90`` brings
the robot back square with the start after every turn.

Compass readings are noisy: while turning the live reading is used, but the decision to
finish is taken on the mean of ``samples`` readings with the robot standing still, and
the remaining error is then turned by the (perfect) odometers.
"""

from __future__ import annotations

import math
from typing import Any

from rob1a_control.angles import circular_mean_deg, heading_error_deg, wrap_180, wrap_360
from rob1a_control.observation import STOP, Observation, WheelCommand
from rob1a_interfaces.robot import RobotSpec
from rob1a_control.tasks.base import StillnessDetector, Task, TaskStep, ramp_speed
from rob1a_control.tasks.registry import register_task
from rob1a_control.tasks.schema import SPEED, USING, Integer, Number, Param, Where

__all__ = ["Turn", "check_grid", "check_min_speed", "exactly_one", "spin_command"]

MAX_CORRECTIONS = 4


def spin_command(speed_pct: float, clockwise_positive: float) -> WheelCommand:
    """In-place rotation at ``speed_pct``, clockwise if ``clockwise_positive`` > 0."""
    s = abs(speed_pct) if clockwise_positive > 0 else -abs(speed_pct)
    return WheelCommand(s, -s)


def exactly_one(fields: dict[str, Any], a: str, b: str, at: Where) -> None:
    """Scenario rule: exactly one of the fields ``a`` and ``b``."""
    if (a in fields) == (b in fields):
        given = "both" if a in fields else "neither"
        raise at.error(f"give exactly one of '{a}' and '{b}' ({given} given)")


def check_grid(fields: dict[str, Any], at: Where) -> None:
    """Scenario rule: ``grid_deg`` needs ``using: odometry``."""
    if "grid_deg" in fields and fields.get("using", "odometry") != "odometry":
        raise at.child("grid_deg").error(
            f"needs 'using: odometry' (the run's odometry heading), got using {fields['using']!r}")


def check_min_speed(fields: dict[str, Any], at: Where) -> None:
    """Scenario rule: ``min_speed`` must not exceed ``speed``."""
    if "min_speed" in fields and fields["min_speed"] > fields.get("speed", 100.0):
        raise at.child("min_speed").error(f"must not exceed speed ({fields.get('speed')!r}), got {fields['min_speed']!r}")


GRID_DOC = ("odometry only: end the turn on the nearest multiple of this in the **run's** odometry heading "
            "(below)")


class _OdometryTurn:
    """Turn a relative angle with the odometers (used alone and inside other tasks)."""

    def __init__(self, task: Task, speed: float, min_speed: float, slow_down_deg: float, tolerance_deg: float) -> None:
        self.task = task
        self.speed = speed
        self.min_speed = min_speed
        self.slow_down = slow_down_deg
        self.tolerance = tolerance_deg
        self.goal = 0.0
        self._direction = 0.0
        drive = task.drive
        self.full_rate_deg_s = math.degrees(2.0 * drive.max_linear_speed / drive.track)  # at 100 %

    def aim(self, by_deg: float) -> None:
        """Set the goal ``by_deg`` (cw) from the current odometry heading."""
        self.goal = self.task.odometry.heading_change_deg + by_deg
        self._direction = 0.0

    @property
    def remaining(self) -> float:
        return self.goal - self.task.odometry.heading_change_deg

    def command(self, dt: float | None = None) -> WheelCommand | None:
        """The spin command, or None when the goal is reached (or just overshot).

        ``dt``: the control period, to keep the last step from jumping over the goal."""
        remaining = self.remaining
        if abs(remaining) <= self.tolerance:
            return None
        direction = 1.0 if remaining > 0 else -1.0
        if self._direction and direction != self._direction:
            self._direction = 0.0
            return None  # overshot: stop and let the settle check decide
        self._direction = direction
        one_step = None if dt is None else abs(remaining) / (self.full_rate_deg_s * dt) * 100.0
        return spin_command(ramp_speed(remaining, self.speed, self.min_speed, self.slow_down, one_step), direction)


@register_task
class Turn(Task):
    """Turn in place ``by_deg`` (odometry or compass) or ``to_heading`` (compass, shortest way)."""

    kind = "turn"
    default_timeout = 30.0
    params = (
        Param("by_deg", Number(), "turn this many degrees, positive clockwise (right); any size (e.g. 450)",
              shown="—"),
        Param("to_heading", Number(minimum=0.0, maximum=360.0),
              "turn to this compass heading the shortest way; needs `using: compass`", shown="—"),
        Param("using", USING, "`odometry` (the wheel ticks) or `compass`"),
        Param("speed", SPEED, "wheel % while far from the goal"),
        Param("min_speed", SPEED, "wheel % floor near the goal (≤ `speed`)"),
        Param("slow_down_deg", Number(minimum=0.0),
              "within this angle of the goal the speed ramps down linearly (a P law with a floor)"),
        Param("tolerance_deg", Number(above=0.0), "accepted final error", shown="1.0"),
        Param("samples", Integer(minimum=1), "compass: readings averaged, standing still, before and after the turn"),
        Param("settle_time", Number(minimum=0.0), "seconds without tick change that count as standing still"),
        Param("grid_deg", Number(above=0.0, maximum=360.0), GRID_DOC),
    )

    @classmethod
    def check_params(cls, fields: dict[str, Any], at: Where) -> None:
        exactly_one(fields, "by_deg", "to_heading", at)
        if "to_heading" in fields and fields.get("using", "odometry") != "compass":
            raise at.child("using").error(
                f"to_heading needs 'using: compass', got {fields.get('using', 'odometry')!r}")
        check_grid(fields, at)
        check_min_speed(fields, at)

    def __init__(
        self,
        robot: RobotSpec,
        *,
        by_deg: float | None = None,
        to_heading: float | None = None,
        using: str = "odometry",
        speed: float = 40.0,
        min_speed: float = 8.0,
        slow_down_deg: float = 30.0,
        tolerance_deg: float | None = None,
        samples: int = 20,
        settle_time: float = 0.15,
        grid_deg: float | None = None,
        timeout: float | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(robot, timeout=timeout, name=name)
        if (by_deg is None) == (to_heading is None):
            raise ValueError("give exactly one of by_deg and to_heading")
        if grid_deg is not None and (using != "odometry" or not grid_deg > 0):
            raise ValueError("grid_deg (> 0) needs using: odometry")
        self.grid_deg = grid_deg
        if using not in ("odometry", "compass"):
            raise ValueError(f"using must be 'odometry' or 'compass', got {using!r}")
        if to_heading is not None and using != "compass":
            raise ValueError("to_heading needs using: compass")
        self.by_deg = by_deg
        self.to_heading = None if to_heading is None else wrap_360(to_heading)
        self.using = using
        self.tolerance = tolerance_deg if tolerance_deg is not None else 1.0
        self.samples = max(1, int(samples))
        self._odo = _OdometryTurn(self, speed, min_speed, slow_down_deg, min(self.tolerance, 1.0))
        self.speed = speed
        self.min_speed = min_speed
        self.slow_down = slow_down_deg
        self._still = StillnessDetector(settle_time)
        self._readings: list[float] = []
        self._goal_unwrapped = 0.0
        self._unwrapped: float | None = None
        self._last_heading: float | None = None
        self._corrections = 0
        self._is_still = False
        self._dt: float | None = None
        self._goal_set = by_deg is not None
        self.goal_deg: float | None = by_deg      # the turn asked of the odometers (after grid_deg)
        self.final_error_deg: float | None = None

    # --- shared ----------------------------------------------------------------------
    def on_start(self, obs: Observation) -> None:
        if self.using == "odometry":
            by_deg = float(self.by_deg or 0.0)
            if self.grid_deg is not None:
                # the run's odometry heading (cumulative ticks since the start), clockwise
                start = -math.degrees(self.drive.tick_motion(obs.ticks_left, obs.ticks_right)[1])
                goal = round((start + by_deg) / self.grid_deg) * self.grid_deg
                by_deg = goal - start
            self.goal_deg = by_deg
            self._odo.aim(by_deg)
            self.state = "turning"
        elif self.by_deg is not None:
            self.state = "sampling_start"
        else:
            self.state = "turning"

    def update(self, obs: Observation) -> TaskStep:
        self._is_still = self._still.update(obs)
        self._dt = self.period_estimate(obs)
        if self.using == "odometry":
            return self._update_odometry(obs)
        return self._update_compass(obs)

    def metrics(self) -> dict[str, object]:
        data = super().metrics()
        data["turned_deg"] = round(self.odometry.heading_change_deg, 3)
        if self.final_error_deg is not None:
            data["final_error_deg"] = round(self.final_error_deg, 3)
        return data

    # --- odometry --------------------------------------------------------------------
    def _update_odometry(self, obs: Observation) -> TaskStep:
        if self.state == "turning":
            command = self._odo.command(self._dt)
            if command is not None:
                return self.running(command)
            self.state = "settling"
        # settling
        if not self._is_still:
            return self.running(STOP)
        remaining = self._odo.remaining
        if abs(remaining) <= self.tolerance:
            self.final_error_deg = -remaining + 0.0
            return self.succeed(
                f"turned {self.odometry.heading_change_deg:.1f} deg by odometry "
                f"(error {self.final_error_deg:+.2f} deg)"
            )
        self._odo._direction = 0.0
        command = self._odo.command(self._dt)
        return self.running(command or STOP, "turning")

    # --- compass ---------------------------------------------------------------------
    def _track_heading(self, heading: float) -> None:
        if self._unwrapped is None or self._last_heading is None:
            self._unwrapped = heading
        else:
            self._unwrapped += wrap_180(heading - self._last_heading)
        self._last_heading = heading

    def _update_compass(self, obs: Observation) -> TaskStep:
        heading = obs.heading
        if heading is None or math.isnan(heading):
            return self.running(STOP)  # no reading yet: wait (the timeout ends a lost compass)
        self._track_heading(heading)
        assert self._unwrapped is not None

        if self.state == "sampling_start":
            if not self._collect(obs, heading):
                return self.running(STOP)
            start = circular_mean_deg(self._readings)
            # goal in the unwrapped frame: the mean start plus the requested turn
            self._goal_unwrapped = self._unwrapped + wrap_180(start - heading) + float(self.by_deg or 0.0)
            self.state = "turning"

        if self.state == "turning":
            if self.to_heading is not None and not self._goal_set:
                self._goal_unwrapped = self._unwrapped + heading_error_deg(self.to_heading, heading)
                self._goal_set = True
            error = self._goal_unwrapped - self._unwrapped
            if abs(error) > self.tolerance:
                speed = ramp_speed(error, self.speed, self.min_speed, self.slow_down)
                return self.running(spin_command(speed, error))
            self._readings = []
            self.state = "sampling_end"

        if self.state == "sampling_end":
            if not self._collect(obs, heading):
                return self.running(STOP)
            mean = circular_mean_deg(self._readings)
            error = wrap_180(self._goal_unwrapped - self._unwrapped - wrap_180(mean - heading))
            if abs(error) <= self.tolerance:
                self.final_error_deg = -error
                return self.succeed(
                    f"heading {mean:.1f} deg by compass (error {-error:+.2f} deg, "
                    f"{self._corrections} correction(s))"
                )
            if self._corrections >= MAX_CORRECTIONS:
                return self.fail(
                    f"heading error {-error:+.2f} deg still above {self.tolerance:g} deg after "
                    f"{self._corrections} corrections"
                )
            self._corrections += 1
            self._odo.aim(error)
            self.state = "correcting"

        # correcting: turn the measured error with the odometers, then measure again
        command = self._odo.command(self._dt)
        if command is not None:
            return self.running(command)
        self._readings = []
        self.state = "sampling_end"
        return self.running(STOP)

    def _collect(self, obs: Observation, heading: float) -> bool:
        """Stand still, then gather ``samples`` readings; True once enough are in."""
        if not self._readings and not self._is_still:
            return False
        self._readings.append(heading)
        return len(self._readings) >= self.samples
