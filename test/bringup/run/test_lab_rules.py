"""The P3-DX labs' rules, on their own: a maze's exit, a closed loop, no wall contact."""

from __future__ import annotations

import math

import pytest

from rob1a_bringup.run.lab_rules import LOOP_CLOSURE_M, judge_lab_run
from rob1a_interfaces.config import ConfigError
from rob1a_sim import load_scene
from rob1a_sim.scene import parse_scene


def _circle(laps: float, radius: float = 1.0, steps: int = 400, miss: float = 0.0):
    """(t, x, y) round a circle, ``laps`` times; the last point ``miss`` m off the path."""
    points = []
    for i in range(steps + 1):
        a = math.tau * laps * i / steps
        points.append((i * 0.05, radius * math.cos(a), radius * math.sin(a)))
    t, x, y = points[-1]
    points[-1] = (t, x + miss, y)
    return points


def test_a_closed_loop_passes_the_wall_follow_lab_and_an_open_or_small_one_fails():
    arena = load_scene("p3dx_arena")   # walls' box 5.4 m x 3.0 m
    passed = judge_lab_run(arena, "finished", "the program ended", collisions=0, trajectory=_circle(1.0, radius=1.4))
    assert passed is not None and passed.result == "succeeded" and "the loop is closed" in passed.reason
    short = judge_lab_run(arena, "time limit", "", collisions=0, trajectory=_circle(0.2, radius=1.4))
    assert short is not None and short.result == "failed" and "no lap driven" in short.reason
    off = judge_lab_run(arena, "finished", "", collisions=0,
                        trajectory=_circle(1.0, radius=1.4, miss=LOOP_CLOSURE_M * 1.5))
    assert off is not None and off.result == "failed" and "not closed within 7 cm" in off.reason
    # circling on the spot, round and round: laps that close, but none round the arena
    orbit = judge_lab_run(arena, "time limit", "", collisions=0, trajectory=_circle(6.0, radius=0.5, steps=2400))
    assert orbit is not None and orbit.result == "failed" and "went round a small lap" in orbit.reason


def test_the_reference_loop_along_the_arenas_walls_passes_the_labs_rule():
    """Report 003's loop as the reference scenario drives it (the no-ROS harness): one lap of
    about 20 m along the walls, closed within 7 cm."""
    from rob1a_bringup.labs.sweep import run_once, stack_settings
    from rob1a_interfaces.config import resolve_config

    arena = load_scene("p3dx_arena")
    trace: list = []
    record = run_once(arena, resolve_config("scenarios", "p3dx_loop_min"), 1,
                      stack_settings("lab", sonars=[f"s{i}" for i in range(16)]), trace=trace)
    assert record.final_result == "succeeded" and record.collisions == 0
    verdict = judge_lab_run(arena, "finished", "", collisions=0,
                            trajectory=[(t, pose.x, pose.y) for t, pose, _, _ in trace])
    assert verdict is not None and verdict.result == "succeeded", verdict
    assert "from where it passed a lap of 19." in verdict.reason or "lap of 20." in verdict.reason


def test_every_lab_fails_a_run_with_a_wall_contact():
    for scene in ("p3dx_arena", "p3dx_room", "maze1"):
        verdict = judge_lab_run(load_scene(scene), "finished", "the program ended at t = 3.00 s", collisions=2,
                                trajectory=_circle(1.0))
        assert verdict is not None and verdict.result == "failed"
        assert verdict.reason.startswith("2 wall contact(s): the ") and "allows none" in verdict.reason


def test_the_maze_lab_wants_its_exit_reached():
    maze = load_scene("maze1")
    exit_wp = next(w for w in maze.waypoints if w.name == "exit")
    reached = [(0.0, maze.start.x, maze.start.y), (9.5, exit_wp.x, exit_wp.y)]
    verdict = judge_lab_run(maze, "time limit", "", collisions=0, trajectory=reached)
    assert verdict is not None and verdict.result == "succeeded" and "at t = 9.50 s" in verdict.reason
    stayed = judge_lab_run(maze, "finished", "", collisions=0, trajectory=[(0.0, maze.start.x, maze.start.y)])
    assert stayed is not None and stayed.result == "failed" and "did not reach the maze's exit" in stayed.reason


def test_results_a_lab_does_not_judge_stand_and_scenes_without_a_lab_judge_nothing():
    arena = load_scene("p3dx_arena")
    for result in ("crashed", "stalled", "interrupted", "void", "timeout"):
        assert judge_lab_run(arena, result, "", collisions=3, trajectory=[]) is None
    assert judge_lab_run(load_scene("lite1"), "finished", "", collisions=3, trajectory=[]) is None


def test_a_scene_names_a_known_lab_and_a_maze_lab_needs_its_exit():
    base = {"name": "x", "walls": [{"points": [[0, 0], [1, 0]]}], "start": {"x": 0.5, "y": 0.5}}
    with pytest.raises(ConfigError, match=r"lab: must be one of wall_follow, maze, mapping, got 'race'"):
        parse_scene({**base, "lab": "race"}, "x.yaml")
    with pytest.raises(ConfigError, match=r"lab: maze: the scene needs a waypoint named 'exit'"):
        parse_scene({**base, "lab": "maze"}, "x.yaml")
