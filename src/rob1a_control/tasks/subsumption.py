"""Report 001's behaviour arbitration: avoid > follow edge > wander, all running together.

Every tick each layer looks at the sonars and says whether it wants control and with
which command; the highest layer that wants it wins (subsumption: a higher layer
subsumes the ones below). The task's state names the layer in control, so the log and
``control/state`` show the arbitration.

- avoid: something closer than ``avoid_below`` in front (the +-10 and +-30 degree sonars):
  turn away on the spot, towards the side with more room;
- follow edge: a wall within ``follow_within`` on one side (the 90 degree sonars): keep
  ``set_point`` from it with report 001's PID (gains 5 / 0.015 / 2.5; the integral is the
  average of the last 5 errors, as its ``pastErrors`` array), on the nearer side;
- wander: always wants control: forward with a gentle turn that a seeded draw changes
  every few seconds (the layer report 001 did not finish).

Ends (SUCCEEDED) after ``duration`` sim seconds.
"""

from __future__ import annotations

import math
import random
from collections import deque
from typing import NamedTuple

from rob1a_control.observation import Observation, WheelCommand, nearest_range
from rob1a_control.tasks.base import Task, TaskStep
from rob1a_control.tasks.registry import register_task
from rob1a_control.tasks.schema import SPEED, Integer, Number, Param
from rob1a_interfaces.robot import RobotSpec

__all__ = ["LayerOutput", "Subsumption"]


class LayerOutput(NamedTuple):
    """A layer's bid for one tick: whether it wants control, and its command."""

    active: bool
    command: WheelCommand = WheelCommand()


@register_task
class Subsumption(Task):
    """Avoid > follow edge > wander; the state says which layer is in control."""

    kind = "subsumption"
    default_timeout = 3600.0
    needs_sonars = ("front", "left", "right")
    params = (
        Param("duration", Number(above=0.0), "s, then succeeded"),
        Param("speed", SPEED, "wheel %"),
        Param("avoid_below", Number(above=0.0), "m ahead: the avoid layer takes over"),
        Param("follow_within", Number(above=0.0), "m on a side: the follow-edge layer takes over"),
        Param("set_point", Number(above=0.0), "m from the followed wall"),
        Param("kp", Number(minimum=0.0), "follow edge PID"),
        Param("ki", Number(minimum=0.0), "follow edge PID (the integral: the mean of the last 5 errors)"),
        Param("kd", Number(minimum=0.0), "follow edge PID"),
        Param("gain", Number(above=0.0), "% per unit of PID output"),
        Param("seed", Integer(), "the wander layer's turns"),
    )
    LAYERS = ("avoid", "follow_edge", "wander")

    def __init__(
        self,
        robot: RobotSpec,
        *,
        duration: float = 180.0,
        speed: float = 30.0,
        avoid_below: float = 0.4,
        follow_within: float = 0.8,
        set_point: float = 0.5,
        kp: float = 5.0,
        ki: float = 0.015,
        kd: float = 2.5,
        gain: float = 12.0,
        seed: int = 0,
        timeout: float | None = None,
        name: str | None = None,
    ) -> None:
        super().__init__(robot, timeout=timeout, name=name)
        self.duration = float(duration)
        self.speed = float(speed)
        self.avoid_below = float(avoid_below)
        self.follow_within = float(follow_within)
        self.set_point = float(set_point)
        self.kp, self.ki, self.kd, self.gain = float(kp), float(ki), float(kd), float(gain)
        self.front = tuple(n for n in ("s2", "s3", "s4", "s5") if n in robot.sonar_names) or robot.direction_group("front")
        self.front_left = tuple(n for n in ("s1", "s2", "s3") if n in robot.sonar_names)
        self.front_right = tuple(n for n in ("s4", "s5", "s6") if n in robot.sonar_names)
        self.left = robot.direction_group("left")
        self.right = robot.direction_group("right")
        self._past: deque[float] = deque([0.0] * 5, maxlen=5)
        self._previous_error = 0.0
        self._rng = random.Random(seed)
        self._wander_turn = 0.0
        self._wander_until = 0.0
        self._avoid_sign = 0.0
        self.ticks_in = {layer: 0 for layer in self.LAYERS}

    def metrics(self) -> dict[str, object]:
        data = super().metrics()
        total = max(1, sum(self.ticks_in.values()))
        data.update({f"share_{k}": round(v / total, 3) for k, v in self.ticks_in.items()})
        return data

    # --- the layers ---------------------------------------------------------------------
    def avoid(self, obs: Observation) -> LayerOutput:
        front = nearest_range(obs.sonars, self.front)
        if front is None or front >= self.avoid_below:
            self._avoid_sign = 0.0
            return LayerOutput(False)
        if not self._avoid_sign:   # choose once per encounter: towards the side with more room
            left = nearest_range(obs.sonars, self.front_left + self.left)
            right = nearest_range(obs.sonars, self.front_right + self.right)
            left = math.inf if left is None else left
            right = math.inf if right is None else right
            self._avoid_sign = 1.0 if right >= left else -1.0     # +1: turn right (cw)
        s = self.speed * 0.7 * self._avoid_sign
        return LayerOutput(True, WheelCommand(s, -s))

    def follow_edge(self, obs: Observation) -> LayerOutput:
        left = nearest_range(obs.sonars, self.left)
        right = nearest_range(obs.sonars, self.right)
        left = math.inf if left is None else left
        right = math.inf if right is None else right
        side, reading = ("left", left) if left <= right else ("right", right)
        if reading >= self.follow_within:
            self._past.extend([0.0] * 5)
            self._previous_error = 0.0
            return LayerOutput(False)
        error = self.set_point - reading              # > 0: too close
        self._past.append(error)
        p = self.kp * error
        i = self.ki * sum(self._past) / len(self._past)
        d = self.kd * (error - self._previous_error)
        self._previous_error = error
        delta = max(-0.8 * self.speed, min(0.8 * self.speed, self.gain * (p + i + d)))
        sign = 1.0 if side == "left" else -1.0       # too close to the left wall: turn right
        return LayerOutput(True, WheelCommand.capped(self.speed + sign * delta, self.speed - sign * delta))

    def wander(self, obs: Observation) -> LayerOutput:
        if obs.time >= self._wander_until:
            self._wander_turn = self._rng.uniform(-0.35, 0.35) * self.speed
            self._wander_until = obs.time + self._rng.uniform(2.0, 5.0)
        t = self._wander_turn
        return LayerOutput(True, WheelCommand.capped(self.speed + t, self.speed - t))

    def update(self, obs: Observation) -> TaskStep:
        if self.elapsed(obs) >= self.duration - 1e-9:
            shares = ", ".join(f"{k} {v}" for k, v in self.ticks_in.items())
            return self.succeed(f"ran {self.duration:g} s (ticks per layer: {shares})")
        bids = [(layer, getattr(self, layer)(obs)) for layer in self.LAYERS]   # every layer, every tick
        layer, bid = next((layer, bid) for layer, bid in bids if bid.active)
        self.ticks_in[layer] += 1
        return self.running(bid.command, layer)
