"""Decisions from the sonars, then a turn: find the free direction, choose the turn side, wander.

FreeDirection (the qualify tasks: "the right direction is the one free of walls")::

    sensing --robot still for settle_time, all four directions reported--> turning
    turning --inner Turn succeeded--> SUCCEEDED   (front free: no turn at all)

The chosen direction is the first with no detection in the order front, right, left,
back (the smallest turn first, ties to the right); if every direction detects a wall,
the one with the largest range. Directions in ``exclude`` are never chosen.

TurnSide: the same sensing on the left and right sonars, then a turn of ``angle_deg``
toward the side with the larger range (no detection = largest); ties go to ``prefer``.

Wander (seed 003's "wander with a random bearing")::

    turning --random turn done--> moving --front within stop_at--> SUCCEEDED

The bearing is drawn uniformly in [-max_turn_deg, max_turn_deg] from ``seed``, so the
same seed gives the same run.
"""

from __future__ import annotations

import math
import random
from typing import Any, Sequence

from rob1a_control.observation import STOP, Observation, nearest_range
from rob1a_interfaces.robot import RobotSpec
from rob1a_control.tasks.base import StillnessDetector, Task, TaskResult, TaskStep
from rob1a_control.tasks.move import Move
from rob1a_control.tasks.registry import register_task
from rob1a_control.tasks.schema import SPEED, USING, Choice, Directions, Integer, Number, Param, Where
from rob1a_control.tasks.turn import GRID_DOC, Turn, check_grid

__all__ = ["DIRECTION_TURNS", "FreeDirection", "TurnSide", "Wander", "choose_free_direction"]

DIRECTION_TURNS = {"front": 0.0, "right": 90.0, "left": -90.0, "back": 180.0}
"""Clockwise turn (degrees) that faces each direction."""

_ORDER = ("front", "right", "left", "back")


def choose_free_direction(ranges: dict[str, float], exclude: Sequence[str] = ()) -> str | None:
    """Direction with no detection (order front, right, left, back), else the largest range."""
    candidates = [d for d in _ORDER if d in ranges and d not in exclude]
    if not candidates:
        return None
    for direction in candidates:
        if ranges[direction] == math.inf:
            return direction
    return max(candidates, key=lambda d: (ranges[d], -_ORDER.index(d)))


_TURN_PARAMS = (
    Param("tolerance_deg", Number(above=0.0), "of the turn (see `turn`)", shown="1.0"),
    Param("grid_deg", Number(above=0.0, maximum=360.0), GRID_DOC),
)


class _SenseThenTurn(Task):
    """Shared machinery: stand still, read direction groups, then run an inner Turn."""

    default_timeout = 40.0
    needs_sonars = ("front",)

    @classmethod
    def check_params(cls, fields: dict[str, Any], at: Where) -> None:
        check_grid(fields, at)

    def __init__(
        self,
        robot: RobotSpec,
        *,
        using: str,
        speed: float,
        settle_time: float,
        timeout: float | None,
        name: str | None,
        tolerance_deg: float | None = None,
        grid_deg: float | None = None,
    ) -> None:
        super().__init__(robot, timeout=timeout, name=name)
        if grid_deg is not None and using != "odometry":
            raise ValueError("grid_deg needs using: odometry")
        self.using = using
        self.turn_speed = speed
        self.tolerance_deg = tolerance_deg
        self.grid_deg = grid_deg
        self._still = StillnessDetector(settle_time)
        self._inner: Turn | None = None
        self.ranges: dict[str, float] = {}
        self.decision = ""

    def on_start(self, obs: Observation) -> None:
        self.state = "sensing"

    def directions(self) -> Sequence[str]:
        raise NotImplementedError

    def decide(self, ranges: dict[str, float]) -> tuple[float, str] | str:
        """(clockwise turn, decision text), or an error text to fail with."""
        raise NotImplementedError

    def update(self, obs: Observation) -> TaskStep:
        if self.state == "sensing":
            if not self._still.update(obs):
                return self.running(STOP)
            ranges: dict[str, float] = {}
            for direction in self.directions():
                value = nearest_range(obs.sonars, self.robot.direction_group(direction))
                if value is None:
                    return self.running(STOP)  # not every sonar reported yet
                ranges[direction] = value
            self.ranges = ranges
            decided = self.decide(ranges)
            if isinstance(decided, str):
                return self.fail(decided)
            by_deg, self.decision = decided
            if by_deg == 0.0 and self.grid_deg is None:
                return self.succeed(f"{self.decision}: no turn needed")
            self._inner = Turn(self.robot, by_deg=by_deg, using=self.using, speed=self.turn_speed,
                               tolerance_deg=self.tolerance_deg, grid_deg=self.grid_deg,
                               timeout=math.inf, name=f"{self.name}.turn")
            self.state = "turning"
        assert self._inner is not None
        step = self._inner.step(obs)
        if step.result is TaskResult.RUNNING:
            return self.running(step.command)
        if step.result is TaskResult.SUCCEEDED:
            return self.succeed(f"{self.decision}; {step.reason}")
        return self.fail(f"{self.decision}; turn failed: {step.reason}")

    def metrics(self) -> dict[str, object]:
        data = super().metrics()
        data["ranges_m"] = {k: (None if not math.isfinite(v) else round(v, 3)) for k, v in self.ranges.items()}
        data["decision"] = self.decision
        return data


@register_task
class FreeDirection(_SenseThenTurn):
    """Turn to face the direction with no detection (or the largest range)."""

    kind = "free_direction"
    params = (
        Param("using", USING, "how to turn"),
        Param("speed", SPEED, "turn wheel %"),
        Param("exclude", Directions(), "directions never chosen, e.g. `[back]`", shown="[]"),
        Param("settle_time", Number(minimum=0.0), "stand still this long first (fresh sonar readings)"),
        *_TURN_PARAMS,
    )

    def __init__(
        self,
        robot: RobotSpec,
        *,
        using: str = "odometry",
        speed: float = 40.0,
        exclude: Sequence[str] = (),
        settle_time: float = 0.3,
        tolerance_deg: float | None = None,
        grid_deg: float | None = None,
        timeout: float | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(robot, using=using, speed=speed, settle_time=settle_time, timeout=timeout, name=name,
                         tolerance_deg=tolerance_deg, grid_deg=grid_deg)
        self.exclude = tuple(exclude)

    def directions(self) -> Sequence[str]:
        return [d for d in _ORDER if d not in self.exclude and self.robot.direction_group(d)]

    def decide(self, ranges: dict[str, float]) -> tuple[float, str] | str:
        choice = choose_free_direction(ranges, self.exclude)
        if choice is None:
            return "no direction left to choose from"
        value = ranges[choice]
        shown = "no detection" if value == math.inf else f"largest range {value:.2f} m"
        return DIRECTION_TURNS[choice], f"free direction {choice} ({shown})"


@register_task
class TurnSide(_SenseThenTurn):
    """Turn ``angle_deg`` toward the side (left/right sonar) with more room."""

    kind = "turn_side"
    needs_sonars = ("left", "right")
    params = (
        Param("angle_deg", Number(above=0.0, maximum=180.0), "size of the turn"),
        Param("prefer", Choice("left", "right"), "side taken when both read the same (e.g. both no detection)"),
        Param("using", USING, "how to turn"),
        Param("speed", SPEED, "turn wheel %"),
        Param("settle_time", Number(minimum=0.0), "stand still this long first (fresh sonar readings)"),
        *_TURN_PARAMS,
    )

    def __init__(
        self,
        robot: RobotSpec,
        *,
        angle_deg: float = 90.0,
        prefer: str = "right",
        using: str = "odometry",
        speed: float = 40.0,
        settle_time: float = 0.3,
        tolerance_deg: float | None = None,
        grid_deg: float | None = None,
        timeout: float | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(robot, using=using, speed=speed, settle_time=settle_time, timeout=timeout, name=name,
                         tolerance_deg=tolerance_deg, grid_deg=grid_deg)
        if prefer not in ("left", "right"):
            raise ValueError(f"prefer must be 'left' or 'right', got {prefer!r}")
        self.angle = abs(angle_deg)
        self.prefer = prefer

    def directions(self) -> Sequence[str]:
        return ("left", "right")

    def decide(self, ranges: dict[str, float]) -> tuple[float, str] | str:
        left, right = ranges["left"], ranges["right"]
        side = self.prefer if left == right else ("left" if left > right else "right")
        by_deg = self.angle if side == "right" else -self.angle
        shown = ", ".join(f"{k} {'none' if v == math.inf else f'{v:.2f} m'}" for k, v in (("left", left), ("right", right)))
        return by_deg, f"turn {side} ({shown})"


@register_task
class Wander(Task):
    """Turn a seeded random bearing, then drive forward until a wall is ``stop_at`` metres ahead."""

    kind = "wander"
    default_timeout = 120.0
    needs_sonars = ("front",)
    params = (
        Param("seed", Integer(), "the bearing is uniform in [−`max_turn_deg`, `max_turn_deg`] from this seed: "
              "same seed, same run"),
        Param("max_turn_deg", Number(minimum=0.0, maximum=180.0), "the largest bearing drawn"),
        Param("speed", SPEED, "move wheel %"),
        Param("stop_at", Number(above=0.0), "stop when the front sonars read this (m)"),
        Param("max_distance", Number(above=0.0), "fail if no wall within this travel"),
        Param("using", USING, "how to turn"),
    )

    def __init__(
        self,
        robot: RobotSpec,
        *,
        seed: int = 0,
        max_turn_deg: float = 180.0,
        speed: float = 50.0,
        stop_at: float = 0.4,
        max_distance: float | None = None,
        using: str = "odometry",
        timeout: float | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(robot, timeout=timeout, name=name)
        self.bearing = random.Random(seed).uniform(-abs(max_turn_deg), abs(max_turn_deg))
        self._turn = Turn(robot, by_deg=self.bearing, using=using, timeout=math.inf, name=f"{self.name}.turn")
        self._move = Move(robot, until_front=stop_at, speed=speed, max_distance=max_distance,
                          safety_stop=min(0.1, stop_at / 2.0), timeout=math.inf, name=f"{self.name}.move")

    def on_start(self, obs: Observation) -> None:
        self.state = "turning"

    def metrics(self) -> dict[str, object]:
        data = super().metrics()
        data["bearing_deg"] = round(self.bearing, 2)
        return data

    def update(self, obs: Observation) -> TaskStep:
        if self.state == "turning":
            step = self._turn.step(obs)
            if step.result is TaskResult.RUNNING:
                return self.running(step.command)
            if step.result is TaskResult.FAILED:
                return self.fail(f"turn of {self.bearing:.1f} deg failed: {step.reason}")
            self.state = "moving"
        step = self._move.step(obs)
        if step.result is TaskResult.RUNNING:
            return self.running(step.command)
        if step.result is TaskResult.FAILED:
            return self.fail(f"after a turn of {self.bearing:.1f} deg: {step.reason}")
        return self.succeed(f"turned {self.bearing:.1f} deg, {step.reason}")
