"""The P3-DX labs' rules, for a run whose controller brings no rules of its own.

A scenario says itself when a run succeeded (its tasks' exit tests, its ``max_collisions``).
A student's program, a Lua script or a learner's node only ends (``finished``) or is
stopped at the time limit, so on a scene made for one of the P3-DX labs (the scene's
``lab:``, rob1a_sim.scene.LABS) the run is judged by that lab's rules, as the lab's
teacher would:

- every lab: no wall contact (the P3-DX labs' ``max_collisions: 0``);
- ``wall_follow`` (report 003): the loop is closed: the robot ends within
  :data:`LOOP_CLOSURE_M` of a point it passed at least :data:`LAP_MIN_M` of travel before;
- ``maze`` (report 002): the robot reached the exit (inside the ``exit`` waypoint's green
  disk) within the time limit;
- ``mapping`` (report 001): driving the room without a contact is the task.

A run that crashed, stalled, was interrupted or made void keeps its result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

if TYPE_CHECKING:
    from rob1a_sim import Scene

__all__ = ["JUDGED", "LAP_MIN_M", "LOOP_CLOSURE_M", "LabVerdict", "judge_lab_run"]

LOOP_CLOSURE_M = 0.07
"""Report 003: the loop is closed when the robot is back within 7 cm of where it passed."""
LAP_MIN_M = 2.0
"""Travel (m) between the two passes of a closed loop: a robot standing still closes nothing."""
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
        return _judge_loop(trajectory, ended)
    return LabVerdict("succeeded", f"the room driven without a wall contact ({ended})")


def _judge_maze(scene: Scene, trajectory: Sequence[tuple[float, float, float]], ended: str) -> LabVerdict:
    exit_wp = next(w for w in scene.waypoints if w.name == "exit")
    for t, x, y in trajectory:
        if math.hypot(x - exit_wp.x, y - exit_wp.y) <= exit_wp.green_radius:
            return LabVerdict("succeeded", f"reached the maze's exit at t = {t:.2f} s ({ended})")
    closest = min((math.hypot(x - exit_wp.x, y - exit_wp.y) for _, x, y in trajectory), default=math.inf)
    return LabVerdict("failed", f"did not reach the maze's exit (closest {closest:.2f} m, the exit's disk "
                      f"{exit_wp.green_radius:g} m) ({ended})")


def _judge_loop(trajectory: Sequence[tuple[float, float, float]], ended: str) -> LabVerdict:
    if len(trajectory) < 2:
        return LabVerdict("failed", f"no loop: nothing was driven ({ended})")
    travelled = [0.0]
    for (_, x0, y0), (_, x1, y1) in zip(trajectory, trajectory[1:]):
        travelled.append(travelled[-1] + math.hypot(x1 - x0, y1 - y0))
    _, end_x, end_y = trajectory[-1]
    best = math.inf
    for (_, x, y), done in zip(trajectory, travelled):
        if travelled[-1] - done >= LAP_MIN_M:
            best = min(best, math.hypot(end_x - x, end_y - y))
    if best <= LOOP_CLOSURE_M:
        return LabVerdict("succeeded", f"the loop is closed: the robot ended {best * 100:.1f} cm from where it "
                          f"passed before ({ended})")
    where = "no lap driven" if best == math.inf else f"the nearest earlier pass is {best * 100:.1f} cm away"
    return LabVerdict("failed", f"the loop is not closed within {LOOP_CLOSURE_M * 100:.0f} cm: {where} ({ended})")
