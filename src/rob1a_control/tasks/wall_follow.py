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

Metrics: ``navigation_error_cm`` is report 003's navigation error, the sum over control
ticks of |distance - set point| (cm), where the distance is, as in the report for both its
methods, the nearest reading of the front-half sonars (the P3-DX's 8 front ones; no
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
from typing import Any, Mapping, Sequence

from rob1a_control.controllers import Controller, ControllerSpec, make_controller
from rob1a_control.observation import Observation, WheelCommand, nearest_range
from rob1a_interfaces.robot import RobotSpec, SonarSpec
from rob1a_control.tasks.base import Task, TaskStep, is_obstacle
from rob1a_control.tasks.registry import register_task
from rob1a_control.tasks.schema import (SPEED, Boolean, Choice, ControllerCheck, Fields, Number, Param, SonarWeights,
                                        Where)
from rob1a_control.tasks.turn import spin_command

__all__ = ["BackAtStart", "CornerTurn", "DEFAULT_CONTROLLER", "ErrorStats", "SpeedLaw", "WallEnd", "WallFollow",
           "WallMeasurement", "WallSensing"]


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


@dataclass(frozen=True)
class WallSensing:
    """How the wall distance is measured (module docstring: ``min`` / ``weighted``, holds)."""

    mode: str = "min"
    sonars: Sequence[str] | Mapping[str, float] | None = None   # None: the side's front-half sonars
    far_limit: float | None = None
    lost_hold: float = 0.0
    front_hold: float = 0.0


@dataclass(frozen=True)
class CornerTurn:
    """Inside corners: spin away from the wall once the front reads less than ``below`` (m),
    until it reads more than ``clear`` (None: ``below`` + 0.05), at ``speed`` %."""

    below: float
    clear: float | None = None
    speed: float = 30.0
    pivot: bool = False


@dataclass(frozen=True)
class BackAtStart:
    """End test: within ``radius`` m of the start, after ``after`` s, measured ``using``."""

    radius: float = 0.15
    after: float = 10.0
    using: str = "odometry"


@dataclass(frozen=True)
class WallEnd:
    """End conditions (the scenario's ``until``); each ends the task as succeeded."""

    front_below: float | None = None
    dead_end_spin: float | None = None
    distance: float | None = None
    duration: float | None = None
    back_at_start: BackAtStart | None = None


@dataclass(frozen=True)
class SpeedLaw:
    """Report 003's speed law: forward speed (m/s) = ``gain`` x a figure of ``sonars``."""

    gain: float
    sonars: Sequence[str] | Mapping[str, float] | None = None   # None: the sensing sonars
    figure: str | None = None     # "min" / "weighted"; None: the sensing mode
    clip_wheels: bool = False     # report 003's cap: each wheel clipped at speed, the law uncapped


DEFAULT_CONTROLLER = ControllerSpec(type="pd", kp=100.0, kd=80.0, delta_max=20.0)

_SONARS_DOC = ("a direction word, a list of names, or (weighted) a mapping name → weight; default: the side's "
               "front-half sonars (Rob1A `left`/`right`; P3-DX left `s0..s3`, right `s4..s7`) with weight 1")
_BACK_DOC = ("within `radius` m of where the following started, after `after` s and more than 2 × radius of "
             "travel")
_PARAMS = (
    Param("side", Choice("left", "right", "auto"),
          "`auto`: the side whose sonars read the nearer wall on the first tick (ties: right). Inside an "
          "enclosure, `left` goes round clockwise, `right` counter-clockwise (report 003's cw / ccw)",
          required=True),
    Param("set_point", Number(above=0.0), "wall distance to hold, metres (see `sensing`)", required=True),
    Param("speed", SPEED, "nominal wheel %"),
    Param("controller", ControllerCheck(), "the steering controller",
          shown="`{type: pd, kp: 100, kd: 80, delta_max: 20}`"),
    Param("sensing", Fields(
        Param("mode", Choice("min", "weighted"), "how the sonars' readings make one distance (below)"),
        Param("sonars", SonarWeights(), _SONARS_DOC, shown="the side's"),
    ), "the measurement"),
    Param("corner_turn", Number(above=0.0),
          "when the front sonars read less than this, spin in place away from the wall (state `corner`) "
          "until they read more than `corner_clear` (inside corners)", to="corner.below", needs=("front",)),
    Param("corner_clear", Number(above=0.0), "front reading that ends the corner spin (the way on)",
          to="corner.clear", shown="`corner_turn + 0.05`"),
    Param("turn_speed", SPEED, "wheel % of that spin", to="corner.speed"),
    Param("corner_pivot", Boolean(),
          "turn inside corners about the inner wheel instead of on the spot (the P3-DX's long rear would swing "
          "into the wall); on the spot when the front is nearer than 3/4 of `corner_turn`", to="corner.pivot"),
    Param("far_limit", Number(above=0.0),
          "m, above `set_point`: a measurement beyond this, and a lost wall, count as this distance (one "
          "steady correction toward a wall that goes away)", to="sensing.far_limit"),
    Param("lost_hold", Number(minimum=0.0),
          "s: a sonar reading \"no detection\" for no longer than this keeps its last reading (dropouts), for "
          "the measurement and the front tests", to="sensing.lost_hold"),
    Param("front_hold", Number(minimum=0.0),
          "s: the front must read below `corner_turn` (or `until.front_below`) this long without a break "
          "before the spin starts (or the task ends): an outlier does not", to="sensing.front_hold"),
    Param("speed_gain", Number(above=0.0),
          "report 003's speed law: forward speed (m/s) = gain × the nearest `speed_sonars` reading (`min`) "
          "or their weighted sum (`weighted`, each capped at the range), capped at `speed`",
          to="speed_law.gain", shown="none"),
    Param("speed_sonars", SonarWeights(), "list or `{name: weight}` for `speed_gain`", to="speed_law.sonars",
          shown="the sensing sonars"),
    Param("speed_figure", Choice("min", "weighted"),
          "the figure of `speed_gain` on its own: report 003's weighted follower summed its weighted sonars "
          "for the speed but steered on the nearest reading", to="speed_law.figure", shown="the sensing mode"),
    Param("clip_wheels", Boolean(),
          "report 003's cap: the speed law is not capped, each wheel is clipped at `speed` on its own after "
          "the steering is added (near the cap the turn widens); otherwise both wheels are scaled",
          to="speed_law.clip_wheels"),
    Param("until", Fields(
        Param("front_below", Number(above=0.0), "m: an obstacle ahead", needs=("front",)),
        Param("dead_end_spin", Number(above=0.0, maximum=360.0), "deg: a dead end (below; needs `corner_turn`)"),
        Param("distance", Number(above=0.0), "m travelled by odometry"),
        Param("duration", Number(above=0.0), "s"),
        Param("back_at_start", Fields(
            Param("radius", Number(above=0.0), "m from the start"),
            Param("after", Number(minimum=0.0), "s at least since the start"),
            Param("using", Choice("odometry", "ground_truth"),
                  "`ground_truth` measures on the ground-truth pose, as report 003 did: the task then needs "
                  "`Observation.pose`"),
        ), _BACK_DOC),
    ), "end conditions, at least one; each ends the task as **succeeded**", required=True),
)


@register_task
class WallFollow(Task):
    """Follow the wall on ``side`` at ``set_point`` metres; ends on the ``until`` conditions.

    The scenario's flat fields arrive in typed groups: ``sensing`` (:class:`WallSensing`),
    ``corner`` (:class:`CornerTurn`), ``until`` (:class:`WallEnd`) and ``speed_law``
    (:class:`SpeedLaw`); ``controller`` is a :class:`ControllerSpec` (or a controller).
    """

    kind = "wall_follow"
    default_timeout = 300.0
    params = _PARAMS
    groups = {"sensing": WallSensing, "corner": CornerTurn, "until": WallEnd, "until.back_at_start": BackAtStart,
              "speed_law": SpeedLaw}

    def __init__(
        self,
        robot: RobotSpec,
        *,
        side: str,
        set_point: float,
        speed: float = 40.0,
        controller: ControllerSpec | Controller | Mapping[str, object] = DEFAULT_CONTROLLER,
        sensing: WallSensing = WallSensing(),
        corner: CornerTurn | None = None,
        until: WallEnd = WallEnd(),
        speed_law: SpeedLaw | None = None,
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
        self.controller = controller if isinstance(controller, Controller) else make_controller(controller)
        self._mode = sensing.mode
        self._sonars = sensing.sonars
        self._speed_sonars = None if speed_law is None else speed_law.sonars
        self._speed_weights: dict[str, float] = {}
        self.measurement: WallMeasurement | None = None
        if side != "auto":
            self._choose_side(side)
        self.front = robot.direction_group("front")
        self._init_corner(corner, until)
        self._init_end(until)
        self._start_pose: tuple[float, float, float] | None = None
        self._collisions: tuple[int | None, int | None] = (None, None)   # (at the start, latest)
        self._last_pose: tuple[float, float, float] | None = None
        if speed_law is not None and not speed_law.gain > 0:
            raise ValueError(f"speed_gain must be > 0, got {speed_law.gain!r}")
        self.speed_gain = None if speed_law is None else speed_law.gain
        if speed_law is not None and speed_law.figure not in (None, "min", "weighted"):
            raise ValueError(f"speed_figure must be 'min' or 'weighted', got {speed_law.figure!r}")
        self.speed_figure = (speed_law.figure if speed_law is not None else None) or sensing.mode
        self.clip_wheels = bool(speed_law is not None and speed_law.clip_wheels)
        self.navigation_error_m = 0.0
        self.front_hold = max(0.0, float(sensing.front_hold))
        if sensing.far_limit is not None and not sensing.far_limit > set_point:
            raise ValueError(f"far_limit must be above the set point ({set_point:g} m), got {sensing.far_limit!r}")
        self.far_limit = sensing.far_limit
        self.lost_hold = max(0.0, float(sensing.lost_hold))
        self._seen: dict[str, tuple[float, float]] = {}   # sonar -> (time, reading) of its last detection
        self._holding: dict[str, float] = {}
        self.errors = ErrorStats()
        self._last_measure: float | None = None
        self._last_update_time: float | None = None
        self._delta = 0.0
        self.lost_count = 0

    def _init_corner(self, corner: CornerTurn | None, until: WallEnd) -> None:
        self.corner_turn = None if corner is None else corner.below
        clear = None if corner is None else corner.clear
        if clear is not None and self.corner_turn is not None and clear <= self.corner_turn:
            raise ValueError(f"corner_clear must be above corner_turn ({self.corner_turn:g} m), got {clear!r}")
        self.corner_clear = clear if clear is not None else (
            self.corner_turn + 0.05 if self.corner_turn is not None else math.inf)
        if until.dead_end_spin is not None and self.corner_turn is None:
            raise ValueError("dead_end_spin needs corner_turn (it watches the corner spin)")
        self.dead_end_spin = until.dead_end_spin
        self._corner_start = 0.0
        self.turn_speed = 30.0 if corner is None else corner.speed
        self.corner_pivot = corner is not None and bool(corner.pivot)

    def _init_end(self, until: WallEnd) -> None:
        self.front_below = until.front_below
        self.distance = until.distance
        self.duration = until.duration
        back = until.back_at_start
        self.back_radius = None if back is None else back.radius
        self.back_after = 10.0 if back is None else back.after
        using = "odometry" if back is None else back.using
        if using not in ("odometry", "ground_truth"):
            raise ValueError(f"back_at_start using must be 'odometry' or 'ground_truth', got {using!r}")
        self.back_using = using
        self.needs_ground_truth = using == "ground_truth" and self.back_radius is not None

    @classmethod
    def check_params(cls, fields: dict[str, Any], at: Where) -> None:
        if "far_limit" in fields and fields["far_limit"] <= fields["set_point"]:
            raise at.child("far_limit").error(
                f"must be above set_point ({fields['set_point']!r}), got {fields['far_limit']!r}")
        if "speed_sonars" in fields and "speed_gain" not in fields:
            raise at.child("speed_sonars").error("go with speed_gain (the report-003 speed law): give speed_gain too")
        for name in ("speed_figure", "clip_wheels"):
            if name in fields and "speed_gain" not in fields:
                raise at.child(name).error("goes with speed_gain (the report-003 speed law): give speed_gain too")
        until = fields["until"]
        if "dead_end_spin" in until and "corner_turn" not in fields:
            raise at.child("until").child("dead_end_spin").error("watches the corner spin: give corner_turn too")
        for key in ("corner_clear", "turn_speed", "corner_pivot"):
            if key in fields and "corner_turn" not in fields:
                raise at.child(key).error("goes with corner_turn: give corner_turn too")
        if "corner_clear" in fields and fields["corner_clear"] <= fields["corner_turn"]:
            raise at.child("corner_clear").error(
                f"must be above corner_turn ({fields['corner_turn']!r}), got {fields['corner_clear']!r}")
        if not until:
            raise at.child("until").error(
                "needs at least one end condition (front_below, dead_end_spin, distance, duration, back_at_start)")

    @classmethod
    def bind_robot(cls, fields: Mapping[str, Any], robot: RobotSpec, at: Where) -> None:
        if fields.get("sensing", {}).get("sonars") is None:
            for side in (("left", "right") if fields["side"] == "auto" else (fields["side"],)):
                if not robot.side_sonars(side):
                    raise at.child("side").error(f"robot {robot.name!r} has no sonar on the {side} side")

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
