"""Maze exploration in report 002's style: a two-state machine, corridor or turn.

The robot keeps its right hand on the wall (in a perfect maze, whose walls are all joined
to the outer wall, that reaches any gap in the outer wall: the exit). It moves cell by cell
(``cell`` metres, the maze's grid) and, standing at a cell centre, looks with its sonars:

    deciding --right open--> turn (right 90 deg) --> corridor
    deciding --else front open--> corridor
    deciding --else left open--> turn (left 90 deg) --> corridor
    deciding --dead end (front, left and right walls)--> turn (U-turn, 180 deg) --> corridor
    corridor --one cell travelled (odometry)--> deciding
    deciding --no wall within sonar range ahead and on both sides--> SUCCEEDED (out of the maze)

In the corridor a wall-distance controller keeps the robot centred: the error is the
difference of the side readings (or the one side wall's distance from where a centred
robot reads it), and its integral term is the sum of a short circular buffer of the last
errors (report 002 used four), so an old disturbance is forgotten after a few samples
instead of winding up; a heading term (odometry, towards the cell line) keeps it square. A
side reading counts as a wall only within 0.12 m of where a centred robot reads it (a cone
grazing the end of a wall at an opening reads far and slanted).
Turns are by the odometers, to multiples of 90 degrees from the start heading.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Mapping, Sequence

from rob1a_control.observation import STOP, Observation, WheelCommand, nearest_range
from rob1a_control.tasks.base import StillnessDetector, Task, TaskStep, ramp_speed
from rob1a_control.tasks.registry import register_task
from rob1a_control.tasks.schema import SPEED, Choice, Integer, Number, Param
from rob1a_control.tasks.turn import _OdometryTurn
from rob1a_interfaces.robot import RobotSpec

__all__ = ["CircularErrorBuffer", "MazeExplore"]


class CircularErrorBuffer:
    """The last ``size`` control errors; the integral term is their sum (report 002)."""

    def __init__(self, size: int = 4) -> None:
        if size < 1:
            raise ValueError(f"buffer size must be >= 1, got {size!r}")
        self._values: deque[float] = deque([0.0] * size, maxlen=size)

    def record(self, error: float) -> None:
        self._values.append(float(error))

    def total(self) -> float:
        return float(sum(self._values))

    def clear(self) -> None:
        for _ in range(len(self._values)):
            self._values.append(0.0)


@register_task
class MazeExplore(Task):
    """Right-hand maze explorer on a grid of ``cell`` metres; ends outside the maze."""

    kind = "maze_explore"
    default_timeout = 600.0
    needs_sonars = ("front", "left", "right")
    params = (
        Param("cell", Number(above=0.0), "the maze's grid, metres"),
        Param("speed", SPEED, "corridor wheel %"),
        Param("turn_speed", SPEED, "turn wheel %"),
        Param("open_beyond", Number(above=0.0), "m: a side reading beyond this is a way"),
        Param("settle_time", Number(minimum=0.0), "s standing before each decision"),
        Param("buffer", Integer(minimum=1), "errors in the circular buffer whose sum is the integral term"),
        Param("kp", Number(minimum=0.0), "wall-distance gain"),
        Param("ki", Number(minimum=0.0), "gain of the buffer's sum"),
        Param("heading_gain", Number(minimum=0.0), "odometry heading term, towards the cell line"),
        Param("hand", Choice("right", "left"), "the hand kept on the wall"),
    )

    def __init__(
        self,
        robot: RobotSpec,
        *,
        cell: float = 1.2,
        speed: float = 35.0,
        turn_speed: float = 20.0,
        open_beyond: float = 0.8,
        settle_time: float = 0.3,
        buffer: int = 4,
        kp: float = 40.0,
        ki: float = 8.0,
        heading_gain: float = 0.8,
        hand: str = "right",
        timeout: float | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(robot, timeout=timeout, name=name)
        if not cell > 0:
            raise ValueError(f"cell must be > 0, got {cell!r}")
        if hand not in ("right", "left"):
            raise ValueError(f"hand must be 'right' or 'left', got {hand!r}")
        self.cell = float(cell)
        self.speed = float(speed)
        self.turn_speed = float(turn_speed)
        self.open_beyond = float(open_beyond)
        self.settle_time = float(settle_time)
        self.errors = CircularErrorBuffer(buffer)
        self.kp, self.ki, self.heading_gain = float(kp), float(ki), float(heading_gain)
        self.hand = hand
        self.front = robot.direction_group("front")
        self.left = robot.direction_group("left")
        self.right = robot.direction_group("right")
        self.ahead = tuple(s.name for s in robot.sonars if s.x >= 0.0)   # the front half: out of the maze?
        # A centred robot reads the side wall at half a cell less the sonar's offset.
        offsets = [abs(robot.sonar(n).y) for n in self.left + self.right] or [0.0]
        self.nominal = self.cell / 2.0 - max(offsets) - 0.025
        self._turn = _OdometryTurn(self, turn_speed, 6.0, 25.0, 0.5)
        self._still = StillnessDetector(0.15)
        self.heading_goal = 0.0           # cw degrees from the start heading, a multiple of 90
        self.centre = (0.0, 0.0)          # the current cell's centre, odometry frame (start = origin, +x ahead)
        self.goal = (0.0, 0.0)
        self._since = 0.0
        self.cells = 0
        self.turns = {"right": 0, "left": 0, "u_turn": 0}

    # --- geometry in the odometry frame ----------------------------------------------
    def _direction(self) -> tuple[float, float]:
        yaw = -math.radians(self.heading_goal)
        return math.cos(yaw), math.sin(yaw)

    def on_start(self, obs: Observation) -> None:
        self._enter("deciding", obs)

    def _enter(self, state: str, obs: Observation) -> None:
        self.state = state
        self._since = obs.time
        self._still.reset()

    def metrics(self) -> dict[str, object]:
        data = super().metrics()
        data.update({"cells": self.cells, "turns_right": self.turns["right"], "turns_left": self.turns["left"],
                     "u_turns": self.turns["u_turn"]})
        return data

    # --- sensing ------------------------------------------------------------------------
    def _is_open(self, sonars: Mapping[str, float], names: Sequence[str], beyond: float) -> bool:
        value = nearest_range(sonars, names)
        return value is None or value > beyond

    def update(self, obs: Observation) -> TaskStep:
        if self.state == "deciding":
            return self._decide(obs)
        if self.state.startswith("turn"):
            dt = self.period_estimate(obs)
            command = self._turn.command(dt)
            if command is not None:
                return self.running(command)
            if not self._still.update(obs):
                return self.running(STOP)
            if abs(self._turn.remaining) > self._turn.tolerance:
                return self.running(STOP)   # overshot: the next tick turns back
            self._start_corridor(obs)
            return self.running(STOP)
        return self._corridor(obs)

    def _decide(self, obs: Observation) -> TaskStep:
        if not self._still.update(obs) or obs.time - self._since < self.settle_time - 1e-9:
            return self.running(STOP)
        sonars = obs.sonars
        if self.ahead and all(sonars.get(name) == math.inf for name in self.ahead):
            return self.succeed(f"out of the maze: no wall within sonar range ahead after {self.cells} cells")
        front = self._is_open(sonars, self.front, self.open_beyond + 0.2)
        left = self._is_open(sonars, self.left, self.open_beyond)
        right = self._is_open(sonars, self.right, self.open_beyond)
        first, second = (right, left) if self.hand == "right" else (left, right)
        sign = 1.0 if self.hand == "right" else -1.0      # cw degrees towards the hand
        if first:
            return self._start_turn(obs, 90.0 * sign, "turn " + self.hand, self.hand)
        if front:
            self._start_corridor(obs)
            return self.running(STOP)
        other = "left" if self.hand == "right" else "right"
        if second:
            return self._start_turn(obs, -90.0 * sign, "turn " + other, other)
        return self._start_turn(obs, 180.0, "turn u_turn (dead end)", "u_turn")

    def _start_turn(self, obs: Observation, by_deg: float, state: str, kind: str) -> TaskStep:
        self.turns[kind] += 1
        self.heading_goal += by_deg
        self._turn.goal = self.heading_goal
        self._turn._direction = 0.0
        self._enter(state, obs)
        return self.running(STOP)

    def _start_corridor(self, obs: Observation) -> None:
        dx, dy = self._direction()
        self.goal = (self.centre[0] + dx * self.cell, self.centre[1] + dy * self.cell)
        self.errors.clear()
        self._enter("corridor", obs)

    def _corridor(self, obs: Observation) -> TaskStep:
        dx, dy = self._direction()
        ox, oy = self.odometry.x, self.odometry.y
        gx, gy = self.goal
        remaining = (gx - ox) * dx + (gy - oy) * dy
        if remaining <= 0.01:
            self.centre = self.goal
            self.cells += 1
            self._enter("deciding", obs)
            return self.running(STOP)
        # Heading term: towards a point 0.5 m ahead on the cell line (odometry).
        lateral = -(ox - gx) * dy + (oy - gy) * dx          # > 0: left of the line
        line_heading = self.heading_goal + math.degrees(math.atan2(lateral, 0.5))
        heading_error = line_heading - self.odometry.heading_change_deg     # > 0: turn cw (right)
        # Wall-distance term with the circular-buffer integral.
        sonars = obs.sonars
        l_value = nearest_range(sonars, self.left)
        r_value = nearest_range(sonars, self.right)
        # A side wall counts only near where a centred robot sees it: a cone grazing a wall's
        # end (at an opening) reads far and slanted, and would pull the robot into the gap.
        near = self.nominal + 0.12
        l_wall = l_value is not None and l_value < near
        r_wall = r_value is not None and r_value < near
        if l_wall and r_wall and l_value is not None and r_value is not None:
            error = (r_value - l_value) / 2.0
        elif r_wall and r_value is not None:
            error = r_value - self.nominal
        elif l_wall and l_value is not None:
            error = self.nominal - l_value
        else:
            error = 0.0
        error = max(-0.1, min(0.1, error))
        self.errors.record(error)                                           # > 0: nearer the left wall
        delta = self.kp * error + self.ki * self.errors.total() + self.heading_gain * heading_error
        speed = ramp_speed(remaining, self.speed, 8.0, 0.25)
        delta = max(-0.6 * speed, min(0.6 * speed, delta))
        return self.running(WheelCommand.capped(speed + delta, speed - delta))
