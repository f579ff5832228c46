"""The mapping core: sonar hits land where the walls are, the log-odds grid marks a cone's
end occupied and its inside free, and the score tells a good map from an empty one."""

from __future__ import annotations

import csv
import math

import pytest

from rob1a_mapping import GridSpec, OccupancyGrid, score_map, sonar_hits, write_hits_csv
from rob1a_sim import Simulation, load_robot, load_scene, parse_scene

P3DX = load_robot("p3dx")


def test_hits_of_true_ranges_lie_on_the_walls():
    scene = load_scene("p3dx_room")
    sim = Simulation(P3DX, scene, seed=0)
    pose = sim.pose
    hits = sonar_hits(P3DX, (pose.x, pose.y, pose.yaw), sim.true_sonar_ranges())
    assert hits, "the start pose sees at least one wall"
    def wall_distance(x: float, y: float) -> float:
        best = math.inf
        for w in scene.walls:
            (ax, ay), (bx, by) = w.a, w.b
            t = max(0.0, min(1.0, ((x - ax) * (bx - ax) + (y - ay) * (by - ay)) / ((bx - ax) ** 2 + (by - ay) ** 2)))
            best = min(best, math.hypot(x - ax - t * (bx - ax), y - ay - t * (by - ay)))
        return best

    for h in hits:
        # a cone reports its nearest ray: the point on its axis is off the wall by at most
        # range x sin(half the cone) (plus half a wall's thickness)
        off = h.range_m * math.sin(P3DX.sonar(h.sonar).fov / 2) + 0.03
        assert wall_distance(h.x, h.y) < off, h


def test_hit_geometry_uses_mount_angle_and_pose():
    hit = sonar_hits(P3DX, (1.0, 2.0, math.pi / 2), {"s3": 0.5})[0]
    s3 = P3DX.sonar("s3")
    lx = s3.x + 0.5 * math.cos(s3.angle)
    ly = s3.y + 0.5 * math.sin(s3.angle)
    assert (hit.x, hit.y) == pytest.approx((1.0 - ly, 2.0 + lx))
    assert sonar_hits(P3DX, (0, 0, 0), {"s3": math.inf, "s4": -math.inf}) == []


def test_hits_csv_round_trip(tmp_path):
    hits = sonar_hits(P3DX, (0.0, 0.0, 0.0), {"s0": 0.3, "s7": 0.4}, time=1.5)
    assert write_hits_csv(hits, tmp_path / "hits.csv") == 2
    rows = list(csv.DictReader(open(tmp_path / "hits.csv")))
    assert [r["sonar"] for r in rows] == ["s0", "s7"] and float(rows[0]["time_s"]) == 1.5


def test_a_cone_marks_its_end_occupied_and_its_inside_free():
    grid = OccupancyGrid(GridSpec(-1.0, -1.0, 40, 40, 0.05))
    s3 = P3DX.sonar("s3")
    for _ in range(3):
        grid.update_cone(s3, (0.0, 0.0, -s3.angle), 0.6)   # axis along +x
    p = grid.probabilities()

    def cell(x, y):
        return p[int((y + 1.0) / 0.05), int((x + 1.0) / 0.05)]

    assert cell(s3.x + 0.6, s3.y) > 0.8      # the echo
    assert cell(s3.x + 0.3, s3.y) < 0.3      # the way there (3 x free: P 0.23)
    assert cell(-0.5, -0.5) == 0.5           # never seen
    values = grid.occupancy_values()
    assert -1 in values and max(values) > 80


def test_score_tells_a_good_map_from_an_empty_one():
    scene = parse_scene({"name": "box", "walls": [{"points": [[0, 0], [2, 0], [2, 2], [0, 2]], "closed": True}],
                         "start": {"x": 1.0, "y": 1.0}})
    empty = OccupancyGrid(GridSpec.around(scene.walls))
    assert score_map(empty, scene)[:2] == (0.0, 0.0)
    sim = Simulation(P3DX, scene, seed=0)
    grid = OccupancyGrid(GridSpec.around(scene.walls))
    for _ in range(72):                       # spin on the spot: the sonar ring sees all four walls
        sim.command_twist(0.0, 1.0)
        sim.step()
        pose = sim.pose
        grid.update(P3DX, (pose.x, pose.y, pose.yaw), sim.true_sonar_ranges())
    score = score_map(grid, scene)
    assert score.walls_found > 0.5 and score.free_marked_free > 0.5
