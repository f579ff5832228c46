"""The P3-DX labs' rules, for a run whose controller brings no rules of its own.

A scenario says itself when a run succeeded (its tasks' exit tests, its ``max_collisions``).
A student's program, a Lua script or a learner's node only ends (``finished``) or is
stopped at the time limit, so on a scene made for one of the P3-DX labs (the scene's
``lab:``, rob1a_sim.scene.LABS) the run is judged by that lab's rules, as the lab's
teacher would:

- every lab: no wall contact (the P3-DX labs' ``max_collisions: 0``);
- ``wall_follow`` (report 003): the loop is closed: the robot ends within
  :data:`LOOP_CLOSURE_M` of a point it passed at least :data:`LAP_MIN_M` of travel before,
  and that lap goes round the arena (it encloses at least :data:`LAP_AREA_SHARE` of the
  walls' bounding box: circling on the spot closes no loop);
- ``maze`` (report 002): the robot reached the exit (inside the ``exit`` waypoint's green
  disk) within the time limit;
- ``mapping`` (report 001): driving the room without a contact is the task.

A run that crashed, stalled, was interrupted or made void keeps its result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterable, Sequence

if TYPE_CHECKING:
    from rob1a_sim import Scene

__all__ = ["JUDGED", "LAP_MIN_M", "LOOP_CLOSURE_M", "LabVerdict", "first_time_inside", "judge_lab_run"]

LOOP_CLOSURE_M = 0.07
"""Report 003: the loop is closed when the robot is back within 7 cm of where it passed."""
LAP_MIN_M = 2.0
"""Travel (m) between the two passes of a closed loop: a robot standing still closes nothing."""
LAP_AREA_SHARE = 0.25
"""The least area a lap encloses, as a share of the walls' bounding box: a loop along the
walls of report 003's arena encloses most of it, a robot circling in a corner a few percent."""
JUDGED = ("finished", "time limit", "succeeded", "failed")
"""The results a lab's rules turn into succeeded or failed (the others stand)."""


@dataclass(frozen=True)
class LabVerdict:
    """A run judged by its lab: ``succeeded`` or ``failed``, and why in one line."""

    result: str
    reason: str


def judge_lab_run(scene: Scene, result: str, reason: str, *, collisions: int,
                  trajectory: Sequence[tuple[float, float, float]]) -> LabVerdict | None:
    """The verdict of ``scene``'s lab on a run that ended ``result`` (``reason``), with
    ``collisions`` wall contacts and its ground-truth ``trajectory`` of (t, x, y); None when
    the scene is no lab's or the result is not one a lab judges."""
    if scene.lab is None or result not in JUDGED:
        return None
    ended = f"{result}: {reason}" if reason else result
    if collisions > 0:
        return LabVerdict("failed", f"{collisions} wall contact(s): the {scene.lab} lab allows none ({ended})")
    if scene.lab == "maze":
        return _judge_maze(scene, trajectory, ended)
    if scene.lab == "wall_follow":
        return _judge_loop(scene, trajectory, ended)
    return LabVerdict("succeeded", f"the room driven without a wall contact ({ended})")


def first_time_inside(trajectory: Iterable[tuple[float, float, float]], x: float, y: float,
                      radius: float) -> float | None:
    """The first time of ``trajectory`` ((t, x, y), in order) within ``radius`` m of (x, y);
    None when it never was (a maze's exit reached: report 002's figure)."""
    for t, px, py in trajectory:
        if math.hypot(px - x, py - y) <= radius:
            return t
    return None


def _judge_maze(scene: Scene, trajectory: Sequence[tuple[float, float, float]], ended: str) -> LabVerdict:
    exit_wp = next(w for w in scene.waypoints if w.name == "exit")
    reached = first_time_inside(trajectory, exit_wp.x, exit_wp.y, exit_wp.green_radius)
    if reached is not None:
        return LabVerdict("succeeded", f"reached the maze's exit at t = {reached:.2f} s ({ended})")
    closest = min((math.hypot(x - exit_wp.x, y - exit_wp.y) for _, x, y in trajectory), default=math.inf)
    return LabVerdict("failed", f"did not reach the maze's exit (closest {closest:.2f} m, the exit's disk "
                      f"{exit_wp.green_radius:g} m) ({ended})")


def _judge_loop(scene: Scene, trajectory: Sequence[tuple[float, float, float]], ended: str) -> LabVerdict:
    if len(trajectory) < 2:
        return LabVerdict("failed", f"no loop: nothing was driven ({ended})")
    travelled = [0.0]
    for (_, x0, y0), (_, x1, y1) in zip(trajectory, trajectory[1:]):
        travelled.append(travelled[-1] + math.hypot(x1 - x0, y1 - y0))
    _, end_x, end_y = trajectory[-1]
    best, lap_start = math.inf, None
    for i, ((_, x, y), done) in enumerate(zip(trajectory, travelled)):
        if travelled[-1] - done < LAP_MIN_M:
            break
        gap = math.hypot(end_x - x, end_y - y)
        best = min(best, gap)
        if gap <= LOOP_CLOSURE_M:
            lap_start = i   # the latest such pass: one lap back, not several
    if lap_start is None:
        where = "no lap driven" if best == math.inf else f"the nearest earlier pass is {best * 100:.1f} cm away"
        return LabVerdict("failed", f"the loop is not closed within {LOOP_CLOSURE_M * 100:.0f} cm: {where} ({ended})")
    area, box = _lap_area(trajectory[lap_start:]), _box_area(scene)
    if area < LAP_AREA_SHARE * box:
        return LabVerdict("failed", f"the robot went round a small lap ({area:.2f} m^2, {area / box:.0%} of the "
                          f"arena's {box:.1f} m^2 box), not round the arena ({ended})")
    gap = math.hypot(end_x - trajectory[lap_start][1], end_y - trajectory[lap_start][2])
    return LabVerdict("succeeded", f"the loop is closed: the robot ended {gap * 100:.1f} cm from where it passed "
                      f"a lap of {travelled[-1] - travelled[lap_start]:.1f} m before ({ended})")


def _lap_area(lap: Sequence[tuple[float, float, float]]) -> float:
    """The area the lap's path encloses (shoelace; the path is closed by its own end)."""
    twice = sum(x0 * y1 - x1 * y0 for (_, x0, y0), (_, x1, y1) in zip(lap, [*lap[1:], lap[0]]))
    return abs(twice) / 2.0


def _box_area(scene: Scene) -> float:
    xs = [p for w in scene.walls for p in (w.a[0], w.b[0])]
    ys = [p for w in scene.walls for p in (w.a[1], w.b[1])]
    return (max(xs) - min(xs)) * (max(ys) - min(ys)) if xs else 0.0
