"""Report 002's mazes: the seeded generator is deterministic and valid, its checks catch
broken mazes, and the reference explorer reaches the exit of every shipped maze without
touching a wall (no-ROS harness)."""

from __future__ import annotations

import math

import pytest

from rob1a_bringup.labs.sweep import run_once, stack_settings
from rob1a_interfaces.config import resolve_config
from rob1a_sim import load_robot, load_scene, parse_scene
from rob1a_sim.mazes import MazeError, check_maze, generate_maze, maze_path
from rob1a_control.tasks import CircularErrorBuffer

P3DX = load_robot("p3dx")


def test_same_seed_same_maze_and_different_seeds_differ():
    assert generate_maze(7) == generate_maze(7)
    assert generate_maze(7)["walls"] != generate_maze(8)["walls"]


@pytest.mark.parametrize("seed", range(200, 215))
def test_generated_mazes_are_valid_with_dead_ends_and_an_exit(seed):
    data = generate_maze(seed)
    scene = parse_scene(data)
    assert scene.robot == "p3dx" and [w.name for w in scene.waypoints] == ["exit"]
    check_maze(scene)   # walls never cross, corridors wide enough, exit reachable
    cols, rows, cell = (data["generator"][k] for k in ("cols", "rows", "cell"))
    path = maze_path(scene)
    assert len(path) >= 3
    exit_wp = scene.waypoints[0]
    # the exit lies outside the grid, one cell beyond a gap in the outer wall
    assert not (0 < exit_wp.x < cols * cell and 0 < exit_wp.y < rows * cell)
    # dead ends: cells with three walls (one way out)
    dead_ends = 0
    for i in range(cols):
        for j in range(rows):
            centre = ((i + 0.5) * cell, (j + 0.5) * cell)
            ways = sum(not _blocked(scene, centre, (centre[0] + dx * cell, centre[1] + dy * cell))
                       for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)))
            dead_ends += ways == 1
    assert dead_ends >= 2


def _blocked(scene, a, b) -> bool:
    """True when a wall crosses the segment a-b (an independent orientation test)."""
    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])

    return any(orient(w.a, w.b, a) * orient(w.a, w.b, b) < 0 and orient(a, b, w.a) * orient(a, b, w.b) < 0
               for w in scene.walls)


def test_check_maze_names_a_closed_exit_and_crossing_walls():
    data = generate_maze(3)
    check_maze(parse_scene(data))
    ex = data["waypoints"][0]
    cap = {"points": [[ex["x"] - 0.5, ex["y"] - 0.5], [ex["x"] + 0.5, ex["y"] - 0.5], [ex["x"] + 0.5, ex["y"] + 0.5],
                      [ex["x"] - 0.5, ex["y"] + 0.5]], "closed": True}
    with pytest.raises(MazeError, match="the exit is not reachable from the start"):
        check_maze(parse_scene(dict(data, walls=data["walls"] + [cap])))
    across = {"points": [[-1.0, 0.6], [50.0, 0.6]]}
    with pytest.raises(MazeError, match=r"crosses wall"):
        check_maze(parse_scene(dict(data, walls=data["walls"] + [across])))


def test_too_narrow_cells_are_refused():
    with pytest.raises(MazeError, match="too narrow for a P3-DX"):
        generate_maze(1, cell=0.6)


def test_circular_buffer_integral_forgets_old_errors():
    buffer = CircularErrorBuffer(4)
    for e in (1.0, 1.0, 1.0, 1.0):
        buffer.record(e)
    assert buffer.total() == 4.0
    for _ in range(4):
        buffer.record(0.0)
    assert buffer.total() == 0.0


@pytest.mark.parametrize("maze", ["maze1", "maze2", "maze3"])
def test_explorer_reaches_the_exit_of_every_shipped_maze(maze):
    scene = load_scene(maze)
    assert scene.robot == "p3dx"
    check_maze(scene)
    trace: list = []
    record = run_once(scene, resolve_config("scenarios", "maze_explorer"), 1,
                      stack_settings("lab", sonars=P3DX.sonar_names), trace=trace, max_time=900)
    exit_wp = scene.waypoints[0]
    closest = min(math.hypot(p.x - exit_wp.x, p.y - exit_wp.y) for _, p, _, _ in trace)
    assert record.final_result == "succeeded", record.final_reason
    assert closest <= exit_wp.green_radius
    assert record.collisions == 0
    explore = record.tasks[0]["metrics"]
    assert explore["cells"] >= len(maze_path(scene)) - 1


@pytest.mark.parametrize("text, message", [
    ("tasks:\n  - maze_explore: {cell: 0}", "tasks[0].maze_explore.cell: must be > 0, got 0"),
    ("tasks:\n  - maze_explore: {hand: up}", "tasks[0].maze_explore.hand: must be one of right, left; got 'up'"),
    ("tasks:\n  - maze_explore: {buffer: 0}", "tasks[0].maze_explore.buffer: must be >= 1, got 0"),
    ("tasks:\n  - subsumption: {layers: 3}", "tasks[0].subsumption.layers: unknown field"),
    ("run: 3\ntasks:\n  - stop", "run: must be a run description name or path, got 3"),
])
def test_maze_and_subsumption_fields_fail_with_located_errors(tmp_path, text, message):
    from rob1a_control import ScenarioError, load_scenario

    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert str(info.value).startswith(f"{path}: {message}")
