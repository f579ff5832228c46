"""The Python API of one run: ``rob1a.run(scene="lite1", scenario="lite", seed=3)``.

:func:`run` takes the keyword arguments of ``rob1a run``'s options, builds the same
:class:`~rob1a_bringup.run.request.RunRequest` and calls the same parts of
:mod:`rob1a_bringup.run.pipeline` (prepare, execute, summarize, write), so a run from Python is
the run the command makes for the same seed. It returns an :class:`Outcome`: the result
and its reason, the marks per waypoint, the summary figures, the trajectory (one
:class:`Pose` per tick, the rows of ``trajectory.csv``), the run log, and the run folder and
bag when the run was recorded. Bad arguments raise :class:`RunError` with the command's
one-line message.

The run is in this process by default (every node on one executor, in its own claimed ROS
domain); ``processes=True`` starts each node in its own process, as ``--processes``.
"""

from __future__ import annotations

import contextlib
import json
import math
import shutil
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, NamedTuple, Sequence

from rob1a_interfaces.errors import Rob1aError

if TYPE_CHECKING:
    from rob1a_bringup.run.controller import Controller
    from rob1a_bringup.run.request import RunRequest

__all__ = ["LogEntry", "Marks", "Outcome", "Pose", "RunError", "Waypoint", "run", "write_track"]


class RunError(Rob1aError):
    """A run that cannot start: a bad argument, an unknown or malformed scene, robot,
    scenario, program or override, an unusable output folder. The message is the one line
    ``rob1a run`` prints for the same input."""


class Pose(NamedTuple):
    """The robot's true pose at sim time ``t`` (s): position (m) and yaw (rad, REP 103:
    0 = East, counter-clockwise), in the map frame."""

    t: float
    x: float
    y: float
    yaw: float


class LogEntry(NamedTuple):
    """One line of the run log (``run.log``): what happened at sim time ``t``."""

    t: float
    text: str


class Waypoint(NamedTuple):
    """A scene's waypoint and the mark the run earned there (None without marks)."""

    name: str
    x: float
    y: float
    green_radius: float
    red_radius: float
    kind: str
    mark: float | None


@dataclass(frozen=True)
class Marks:
    """The marks as the sim gave them: per waypoint (``wp1``...), their sum, the score of
    the challenge's points; ``final`` once the end of the run froze them."""

    per_waypoint: dict[str, float] = field(default_factory=dict)
    total: float | None = None
    score: float | None = None
    points: float | None = None
    final: bool = False


@dataclass(frozen=True)
class Outcome:
    """What one run did (see :func:`run`)."""

    result: str
    """succeeded | failed | finished (a program ended) | crashed | timeout | time limit | stalled | void | interrupted"""
    reason: str
    scene: str
    robot: str
    scenario: str
    seed: int
    marks: Marks
    waypoints: tuple[Waypoint, ...]
    trajectory: tuple[Pose, ...]
    log: tuple[LogEntry, ...]
    sim_time_s: float
    wall_time_s: float
    distance_m: float | None
    collisions: int
    collision_times_s: tuple[float, ...]
    summary: dict[str, Any]
    """Everything ``summary.json`` holds (the same dict)."""
    folder: Path | None = None
    """The run folder (bag/, run.log, trajectory.csv, summary.json, plot.png) when recorded."""
    bag: Path | None = None
    """The rosbag2 bag when recorded."""

    @property
    def succeeded(self) -> bool:
        """The controller reached its goal (a scenario succeeded, a program finished)."""
        return self.result in ("succeeded", "finished")

    @property
    def events(self) -> tuple[str, ...]:
        """The sim's mark events, as in the run log (``marks: ...`` lines, without the prefix)."""
        return tuple(e.text.removeprefix("marks: ") for e in self.log if e.text.startswith("marks: "))

    def closest_approach(self, x: float, y: float) -> tuple[float, Pose] | None:
        """The smallest distance (m) of the trajectory to the point (x, y) and the pose where
        it was; None without a trajectory."""
        if not self.trajectory:
            return None
        best = min(self.trajectory, key=lambda p: math.hypot(p.x - x, p.y - y))
        return math.hypot(best.x - x, best.y - y), best

    def waypoint(self, name: str) -> Waypoint:
        """The scene's waypoint ``name`` (``wp1``... or its name in the scene, e.g. ``finish``)."""
        for i, wp in enumerate(self.waypoints):
            if name in (wp.name, f"wp{i + 1}"):
                return wp
        names = ", ".join(wp.name or f"wp{i + 1}" for i, wp in enumerate(self.waypoints)) or "none"
        raise KeyError(f"scene {self.scene!r} has no waypoint {name!r} (it has: {names})")


def run(*, scene: str = "basic", scenario: str | None = None, program: str | Path | None = None,
        lua: str | Path | None = None, node: str | None = None, robot: str | None = None, seed: int = 0,
        mode: str = "fast", rtf: float = 1.0, max_time: float = 600.0, record: bool = False,
        output: str | Path | None = None, params: Mapping[str, Any] | Sequence[str] = (), processes: bool = False,
        run_description: str | None = None, verbose: bool = False) -> Outcome:
    """Run one lab run and return its :class:`Outcome` (``rob1a run`` as a function).

    ``scene``, ``robot``, ``scenario`` (a name or a file), ``program`` (a student's
    program, docs/programs.md), ``lua`` (a CoppeliaSim child script, docs/vrep.md) and ``node``
    (``"module:Class"`` or ``"path/file.py:Class"``: your rclpy node as the controller, in
    this process, docs/own_controller.md; its own parameters are ``node.NAME`` in
    ``params``) as their options; give one controller (none: the scenario ``square``).
    ``params`` overrides node parameters, as a mapping ``{"control.period": 0.1}`` or ``-p``
    texts ``["control.period=0.1"]``. ``record`` keeps the run folder (bag, run log,
    trajectory.csv, summary.json, plot) in ``output`` (giving ``output`` records too;
    default ``runs/<scene>-<scenario>-seed<N>-<time>``); otherwise the run is recorded in a
    temporary folder that is gone once the trajectory is read from it. ``processes=True``:
    each node in its own process. Raises :class:`RunError` for bad input; a Ctrl-C during
    the run ends it (its folder written in full, when recorded) and is raised again as
    KeyboardInterrupt."""
    from rob1a_bringup.run.request import RunRequest

    if node is not None and processes:
        raise RunError("node= runs your node in this process: drop processes=True")
    keep = record or output is not None
    scratch = None if keep else Path(tempfile.mkdtemp(prefix="rob1a-run-"))
    try:
        try:
            request = RunRequest(
                scene=str(scene), controller=_controller(scenario=scenario, program=program, lua=lua, node=node,
                                                         verbose=verbose),
                robot=robot, seed=seed, mode=mode, rtf=rtf, max_time=max_time, processes=processes,
                run_description=run_description, params=_override_texts(params),
                out=Path(output) if output is not None else (scratch / "run" if scratch is not None else None),
                verbose=verbose)
        except Rob1aError as exc:
            raise RunError(str(exc)) from None
        return _run_request(request, keep=keep)
    finally:
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)


def _controller(*, scenario: str | None, program: str | Path | None, lua: str | Path | None, node: str | None,
                verbose: bool) -> Controller:
    """The one controller the keywords name (none: the scenario ``square``)."""
    from rob1a_bringup.controllers.choice import choose_controller

    given = {k: v for k, v in (("scenario", scenario), ("program", program), ("lua", lua), ("node", node))
             if v is not None}
    if len(given) > 1:
        raise RunError("give one controller, a scenario, a program, a Lua script or a node (got "
                       + " and ".join(f"{k} {v!r}" for k, v in given.items()) + ")")
    return choose_controller(scenario=scenario, program=program, lua=lua, node=node, verbose=verbose)


def _run_request(request: RunRequest, *, keep: bool) -> Outcome:
    """One run of :func:`run` through the pipeline: a bad input either step reports is a
    :class:`RunError`; an interrupted run is written (when kept), then raised again as
    KeyboardInterrupt."""
    from rob1a_bringup.run import pipeline
    from rob1a_bringup.run.interrupts import StopRequests
    from rob1a_interfaces.ros.domain import use_localhost_discovery

    use_localhost_discovery()
    try:
        prepared = pipeline.prepare_run(request)
    except Rob1aError as exc:
        raise RunError(str(exc)) from None
    # Signals can be taken over only in the main thread; elsewhere a Ctrl-C stays Python's.
    in_main = threading.current_thread() is threading.main_thread()
    with StopRequests() if in_main else contextlib.nullcontext(StopRequests()) as stop:
        try:
            outcome, summary = pipeline.execute_prepared(prepared, stop)
        except Rob1aError as exc:
            raise RunError(str(exc)) from None
        if keep:
            pipeline.write_run_folder(prepared.out, outcome, summary)
        trajectory = _trajectory(outcome.bag)
    if outcome.result == "interrupted":
        raise KeyboardInterrupt(outcome.reason)
    return _outcome(prepared, outcome, summary, trajectory, keep)


def write_track(challenge: str, seed: int, path: str | Path, *, name: str | None = None) -> Path:
    """Write a new ``challenge`` track (qualify1, qualify2, lite, advanced) made from
    ``seed`` to the scene file ``path``, as ``rob1a track CHALLENGE --seed N -o PATH``
    does; returns the path, for ``run(scene=...)``. Raises RunError for a bad challenge or seed."""
    import yaml

    from rob1a_bringup.run.seeds import SeedError, check_seed
    from rob1a_sim import generate_track

    try:
        check_seed(seed)
    except SeedError as exc:
        raise RunError(str(exc)) from None
    try:
        data = generate_track(challenge, seed, name=name)
    except Rob1aError as exc:
        raise RunError(str(exc)) from None
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(f"# {data['name']}: generated by rob1a.write_track({challenge!r}, {seed}) (rob1a_sim.tracks).\n"
                   + yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    return out


def _override_texts(params: Mapping[str, Any] | Sequence[str]) -> tuple[str, ...]:
    """``-p`` texts of the overrides: a mapping's values as JSON (which is YAML)."""
    if isinstance(params, str):
        return (params,)
    if isinstance(params, Mapping):
        return tuple(f"{key}={json.dumps(value)}" for key, value in params.items())
    return tuple(str(p) for p in params)


def _trajectory(bag: Path | None) -> tuple[Pose, ...]:
    """The rows of trajectory.csv (one per tick), from the bag as ``rob1a run`` writes them."""
    if bag is None or not bag.exists():
        return ()
    from rob1a_bringup.run.folder import recorded_run
    from rob1a_recording import BagError
    from rob1a_recording.run_summary import trajectory_rows

    try:
        rows = trajectory_rows(recorded_run(bag))
    except BagError:
        return ()
    return tuple(Pose(float(r["t"]), float(r["x"]), float(r["y"]), float(r["yaw"])) for r in rows)


def _outcome(prepared, outcome, summary: dict[str, Any], trajectory: tuple[Pose, ...], keep: bool) -> Outcome:
    per = dict(summary["marks"])
    marks = Marks(per_waypoint=per, total=summary["marks_total"], score=summary["score"],
                  points=summary["points"], final=bool(summary["marks_final"]))
    waypoints = tuple(Waypoint(wp.name or f"wp{i + 1}", wp.x, wp.y, wp.green_radius, wp.red_radius, wp.kind,
                               per.get(f"wp{i + 1}"))
                      for i, wp in enumerate(prepared.inputs.scene.waypoints))
    bag_summary = summary.get("bag") or {}
    return Outcome(
        result=summary["result"], reason=summary["reason"], scene=summary["scene"], robot=summary["robot"],
        scenario=summary["scenario"], seed=summary["seed"], marks=marks, waypoints=waypoints,
        trajectory=trajectory, log=tuple(LogEntry(line.sim_time, line.text) for line in outcome.log),
        sim_time_s=summary["sim_time_s"], wall_time_s=summary["wall_time_s"], distance_m=summary["distance_m"],
        collisions=summary["collisions"], collision_times_s=tuple(bag_summary.get("collision_times_s") or ()),
        summary=summary, folder=prepared.out if keep else None,
        bag=(prepared.out / "bag") if keep and outcome.bag is not None else None)
