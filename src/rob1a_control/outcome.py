"""The final result of a run: the scenario's own result, judged against its collision limit.

A robot that reached its goal by scraping along the walls has not "succeeded": when the
scenario sets ``max_collisions``, a run with more wall contacts than that fails, and the
reason says so. Without a limit the result stays as it is, but a succeeded run that hit
walls says how often. Pure: the run summary, the grader and the harness all call it.
"""

from __future__ import annotations

from typing import NamedTuple

from rob1a_control.tasks.base import TaskResult

__all__ = ["RunOutcome", "judge_collisions"]


class RunOutcome(NamedTuple):
    """The result to report for a whole run and why."""

    result: TaskResult
    reason: str


def judge_collisions(result: TaskResult, reason: str, collisions: int, limit: int | None) -> RunOutcome:
    """The run's final result from the scenario's ``result``/``reason``, the number of wall
    ``collisions`` the simulator counted and the scenario's ``max_collisions`` (None = no limit)."""
    if collisions < 0:
        raise ValueError(f"collisions must be >= 0, got {collisions!r}")
    hits = f"{collisions} collision{'s' if collisions != 1 else ''}"
    if limit is not None and collisions > limit:
        if result is TaskResult.SUCCEEDED:
            return RunOutcome(TaskResult.FAILED, f"{reason}, but {hits} with the walls (limit {limit})")
        return RunOutcome(result, f"{reason}; {hits} with the walls (limit {limit})")
    if collisions and result is TaskResult.SUCCEEDED:
        return RunOutcome(result, f"{reason}, with {hits} with the walls")
    return RunOutcome(result, reason)
