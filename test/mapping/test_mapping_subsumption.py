"""Report 001: the subsumption behaviour (avoid > follow edge > wander) runs three sim
minutes in the room without touching anything, every layer takes control, and its sonar
hits map the room: the hit CSV and scatter plot, and an occupancy grid that finds most of
the true wall cells and marks the free floor free (no-ROS harness + mapping core)."""

from __future__ import annotations

import pytest

from rob1a_bringup.labs.sweep import run_once, stack_settings
from rob1a_interfaces.config import resolve_config
from rob1a_mapping import GridSpec, OccupancyGrid, plot_hits, score_map, sonar_hits, write_hits_csv
from rob1a_sim import load_robot, load_scene

P3DX = load_robot("p3dx")
WALLS_FOUND_MIN = 0.85      # measured 0.955 (every 4th control tick mapped, seed 1)
FREE_MARKED_FREE_MIN = 0.9  # measured 1.000


@pytest.fixture(scope="module")
def run():
    scene = load_scene("p3dx_room")
    trace: list = []
    record = run_once(scene, resolve_config("scenarios", "p3dx_subsumption"), 1,
                      stack_settings("lab", sonars=P3DX.sonar_names), trace=trace)
    return scene, record, trace


def test_subsumption_runs_without_collisions_and_every_layer_drives(run):
    scene, record, trace = run
    assert record.final_result == "succeeded", record.final_reason
    assert record.collisions == 0
    states = {state.split()[-1] for _, _, state, _ in trace}
    assert {"avoid", "follow_edge", "wander"} <= states
    metrics = record.tasks[0]["metrics"]
    assert metrics["share_follow_edge"] > metrics["share_avoid"] > 0


def test_sonar_hits_map_the_room(run, tmp_path):
    scene, record, trace = run
    grid = OccupancyGrid(GridSpec.around(scene.walls))
    hits = []
    for time, pose, _, sonars in trace[::4]:
        xyz = (pose.x, pose.y, pose.yaw)
        hits += sonar_hits(P3DX, xyz, sonars, time)
        grid.update(P3DX, xyz, sonars)
    assert write_hits_csv(hits, tmp_path / "hits.csv") == len(hits) > 1000
    plot_hits(hits, tmp_path / "hits.png", walls=scene.walls)
    grid.plot(tmp_path / "grid.png", walls=scene.walls)
    assert (tmp_path / "hits.png").read_bytes()[:4] == (tmp_path / "grid.png").read_bytes()[:4] == b"\x89PNG"
    score = score_map(grid, scene)
    assert score.walls_found >= WALLS_FOUND_MIN, score
    assert score.free_marked_free >= FREE_MARKED_FREE_MIN, score
