"""Assertions on what a robot did, for your tests (docs/testing.md).

Each takes a *source*: the :class:`~rob1a.Outcome` of :func:`rob1a.run` or of
``rob1a_stack(...).run_to_end()``, or anything with a ``trajectory`` of poses (the pytest
plugin's lockstep driver, a stack harness). A failure is an ``AssertionError`` whose
message says what happened: ``never came within 0.10 m of waypoint wp2 at (-3.33, -2.50):
closest approach 0.31 m at t = 12.40 s``.

The harness objects the fixtures hand out are here too: :class:`SimHarness`,
:class:`StackHarness`, :class:`LockstepDriver` and the :class:`WaitTimeout` their bounded
waits raise.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

from rob1a_bringup.api import Outcome, Pose

__all__ = ["assert_collisions", "assert_marks", "assert_reached", "assert_stopped", "assert_succeeded", "assert_topic_rate", "closest_approach"]


def __getattr__(name: str) -> Any:
    # The harness (LockstepDriver, SimHarness, StackHarness, WaitTimeout) needs rclpy:
    # imported when asked for, so the assertions work without it.
    if name in ("LockstepDriver", "SimHarness", "StackHarness", "WaitTimeout"):
        from rob1a_bringup.testing import harness

        return getattr(harness, name)
    raise AttributeError(f"module 'rob1a.testing' has no attribute {name!r}")


def _trajectory(source: Any) -> Sequence[Pose]:
    trajectory = getattr(source, "trajectory", None)
    if trajectory is None:
        raise TypeError(f"expected an Outcome or something with a trajectory, got {type(source).__name__}")
    return trajectory


def closest_approach(source: Any, x: float, y: float) -> tuple[float, Pose] | None:
    """The smallest distance (m) of the source's trajectory to (x, y), and the pose where it was."""
    trajectory = _trajectory(source)
    if not trajectory:
        return None
    best = min(trajectory, key=lambda p: math.hypot(p.x - x, p.y - y))
    return math.hypot(best.x - x, best.y - y), best


def _target(source: Any, target: str | tuple[float, float]) -> tuple[str, float, float, float | None]:
    """(label, x, y, green radius or None) of a waypoint name or a point."""
    if isinstance(target, str):
        if not isinstance(source, Outcome):
            raise TypeError("a waypoint by name needs an Outcome (it knows the scene); give a point (x, y)")
        wp = source.waypoint(target)
        return f"waypoint {wp.name} at ({wp.x:.2f}, {wp.y:.2f})", wp.x, wp.y, wp.green_radius
    x, y = float(target[0]), float(target[1])
    return f"({x:.2f}, {y:.2f})", x, y, None


def assert_reached(source: Any, target: str | tuple[float, float], within: float | None = None) -> float:
    """The robot came within ``within`` metres of a waypoint (by name, ``wp2`` or ``finish``;
    default: its green disk) or a point ``(x, y)``; returns the closest approach (m)."""
    label, x, y, green = _target(source, target)
    limit = within if within is not None else green
    if limit is None:
        raise TypeError("give within= (metres) for a point")
    found = closest_approach(source, x, y)
    if found is None:
        raise AssertionError(f"never came within {limit:.2f} m of {label}: no trajectory recorded")
    distance, pose = found
    if distance > limit:
        raise AssertionError(f"never came within {limit:.2f} m of {label}: closest approach {distance:.2f} m "
                             f"at t = {pose.t:.2f} s (robot at ({pose.x:.2f}, {pose.y:.2f}))")
    return distance


def assert_collisions(source: Outcome, at_most: int = 0) -> None:
    """At most ``at_most`` wall contacts in the run (default none)."""
    if source.collisions > at_most:
        times = ", ".join(f"{t:.2f} s" for t in source.collision_times_s[:10])
        raise AssertionError(f"{source.collisions} wall contact(s), at most {at_most} allowed"
                             + (f": at t = {times}" if times else ""))


def _rest_time(trajectory: Sequence[Pose], tolerance: float) -> float | None:
    """The sim time from which the robot stayed within ``tolerance`` m of its final position."""
    if not trajectory:
        return None
    end = trajectory[-1]
    rest = end.t
    for p in reversed(trajectory):
        if math.hypot(p.x - end.x, p.y - end.y) > tolerance:
            break
        rest = p.t
    return rest


def assert_stopped(source: Any, by: float, *, tolerance: float = 0.01, hold: float = 0.2) -> float:
    """The robot came to rest by sim time ``by`` (s) and stayed there to the end (within
    ``tolerance`` m of its final position, for at least ``hold`` s); returns the time it
    came to rest."""
    trajectory = _trajectory(source)
    rest = _rest_time(trajectory, tolerance)
    if rest is None:
        raise AssertionError("no trajectory recorded: cannot tell when the robot stopped")
    end = trajectory[-1]
    if end.t - rest < hold:
        earlier = next((p for p in reversed(trajectory) if p.t <= end.t - hold), trajectory[0])
        moved = math.hypot(end.x - earlier.x, end.y - earlier.y)
        raise AssertionError(f"never came to rest: still moving at the end of the run (t = {end.t:.2f} s, "
                             f"{moved:.3f} m in its last {end.t - earlier.t:.2f} s)")
    if rest > by:
        raise AssertionError(f"not stopped by t = {by:.2f} s: it came to rest only at t = {rest:.2f} s, "
                             f"at ({end.x:.2f}, {end.y:.2f})")
    return rest


def assert_marks(source: Outcome, at_least: float) -> float:
    """The run's score is at least ``at_least`` (of the challenge's points); returns it.
    The message lists the waypoints short of full marks, each with its closest approach."""
    score = source.marks.score
    if score is None:
        raise AssertionError(f"no marks: scene {source.scene!r} has no waypoints, or the run gave none "
                             f"({source.result}: {source.reason})")
    if score + 1e-9 < at_least:
        short = []
        for wp in source.waypoints:
            if wp.mark is not None and wp.mark < 1.0:
                found = closest_approach(source, wp.x, wp.y)
                near = f", closest {found[0]:.2f} m at t = {found[1].t:.2f} s" if found else ""
                short.append(f"{wp.name} {wp.mark:.2f}{near}")
        points = f" / {source.marks.points:g}" if source.marks.points else ""
        raise AssertionError(f"marks {score:.2f}{points}, expected at least {at_least:.2f} ({source.result}: "
                             f"{source.reason})" + (f"; short: {'; '.join(short)}" if short else ""))
    return score


def assert_succeeded(source: Outcome) -> None:
    """The controller reached its goal (a scenario succeeded, a program finished)."""
    if not source.succeeded:
        raise AssertionError(f"run {source.result}: {source.reason} (at t = {source.sim_time_s:.2f} s)")


def assert_topic_rate(source: Any, topic: str, hz: float, *, tolerance: float = 0.1) -> float:
    """``topic`` was published at ``hz`` (within ``tolerance``, a fraction) over sim time;
    returns the measured rate. ``source``: a recorded :class:`~rob1a.Outcome` (counts
    from its bag) or a lockstep driver (the stamps it took)."""
    name = topic.lstrip("/")
    if isinstance(source, Outcome):
        bag = source.summary.get("bag") or {}
        count = (bag.get("message_counts") or {}).get(f"/{name}")
        duration = bag.get("sim_duration_s") or source.sim_time_s
        if count is None:
            raise AssertionError(f"{name} was not published in this run (recorded topics: "
                                 f"{', '.join(sorted(bag.get('message_counts') or {})) or 'none'})")
    else:
        stamps = source.stamps(name)
        if len(stamps) < 2:
            raise AssertionError(f"{name}: {len(stamps)} message(s) taken, too few for a rate")
        count, duration = len(stamps) - 1, stamps[-1] - stamps[0]
    rate = count / duration if duration > 0 else math.inf
    if abs(rate - hz) > tolerance * hz:
        raise AssertionError(f"{name} published at {rate:.2f} Hz ({count} messages over {duration:.2f} s of sim "
                             f"time), expected {hz:g} Hz +/- {tolerance:.0%}")
    return rate
