"""A batch's plan: generated tracks written once, and the runs started longest route first."""

from __future__ import annotations

import math

import yaml

from rob1a_bringup.grade import plan_grading
from rob1a_bringup.grade.jobs import longest_first, route_length, track_data
from rob1a_bringup.grade.request import GradeRequest


def test_a_route_runs_from_the_start_through_each_waypoint_in_turn():
    assert route_length((0.0, 0.0), [(3.0, 4.0), (3.0, 0.0)]) == 9.0
    assert route_length((1.0, 1.0), []) == 0.0


def test_the_longest_route_starts_first_and_equal_routes_keep_their_order():
    assert longest_first({0: 12.5, 1: 20.0, 2: 12.5, 3: 3.0}) == [1, 0, 2, 3]


def test_the_plan_writes_each_generated_track_as_generated_with_its_route(tmp_path):
    plan = plan_grading(GradeRequest(challenge="lite", generate="1000-1003", out=tmp_path / "g"))
    assert [job.label for job in plan.jobs] == [f"lite_seed{seed}" for seed in range(1000, 1004)]
    for job in plan.jobs:
        assert job.scene == tmp_path / "g" / "tracks" / f"{job.label}.yaml"
        written = yaml.safe_load(job.scene.read_text())
        assert written == track_data("lite", job.seed)
        points = [(written["start"]["x"], written["start"]["y"])] + [(w["x"], w["y"]) for w in written["waypoints"]]
        assert job.route_m == sum(math.dist(a, b) for a, b in zip(points, points[1:]))
    assert sorted(p.name for p in (tmp_path / "g" / "tracks").iterdir()) == [f"{j.label}.yaml" for j in plan.jobs]
    # generated tracks differ in length: the order is not just the seeds' order
    assert longest_first({i: j.route_m for i, j in enumerate(plan.jobs)}) != [0, 1, 2, 3]
