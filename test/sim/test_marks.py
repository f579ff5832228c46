"""Waypoint marks: the mark law, the 5 s stand-still reset, stop waypoints."""

from __future__ import annotations

import pytest

from rob1a_sim import Simulation, load_robot, parse_scene
from rob1a_sim.marks import WaypointMarks, mark_at
from rob1a_sim.scene import Waypoint


def test_mark_law_full_inside_green_zero_outside_red_decreasing_between():
    assert mark_at(0.0, 0.1, 0.5) == 1.0
    assert mark_at(0.1, 0.1, 0.5) == 1.0
    assert mark_at(0.5, 0.1, 0.5) == 0.0
    assert mark_at(2.0, 0.1, 0.5) == 0.0
    assert mark_at(0.3, 0.1, 0.5) == pytest.approx(0.5)
    between = [mark_at(0.1 + 0.4 * k / 20, 0.1, 0.5) for k in range(21)]
    assert all(a > b for a, b in zip(between, between[1:]))


def drive(marks, points, t0=0.0, dt=0.05):
    t = t0
    for x, y in points:
        marks.update(t, x, y, 0.0)
        t += dt
    return t


def test_pass_waypoint_keeps_the_closest_approach():
    wp = Waypoint(x=1.0, y=0.0, green_radius=0.1, red_radius=0.5)
    marks = WaypointMarks([wp], points=8.0)
    # Pass 0.3 m beside the waypoint: the best mark is 0.5 and stays after leaving.
    drive(marks, [(x / 10, 0.3) for x in range(0, 21)])
    assert marks.marks == [pytest.approx(0.5)]
    assert marks.score == pytest.approx(4.0)
    assert [e.text for e in marks.events][0].startswith("entered waypoint 1, mark ")


def test_standing_still_more_than_5_s_loses_the_marks_and_they_can_be_won_again():
    wp = Waypoint(x=0.5, y=0.0, green_radius=0.1, red_radius=0.5)
    marks = WaypointMarks([wp], points=2.0)
    t = drive(marks, [(x / 20, 0.0) for x in range(0, 21)])  # through the green disk
    assert marks.marks == [1.0]
    t = drive(marks, [(1.0, 0.0)] * 100, t0=t)   # 5.0 s still: not more than 5 s yet
    assert marks.marks == [1.0]
    t = drive(marks, [(1.0, 0.0)] * 3, t0=t)     # now more than 5 s
    assert marks.marks == [0.0]
    assert "stood still more than 5 s: marks lost (1.00), waypoints red again" in marks.events[-1].text
    drive(marks, [(1.0 - x / 20, 0.0) for x in range(0, 11)], t0=t)  # back through it
    assert marks.marks == [1.0]


def test_turning_on_the_spot_is_not_standing_still():
    wp = Waypoint(x=0.0, y=0.0, green_radius=0.1, red_radius=0.5)
    marks = WaypointMarks([wp], points=2.0)
    for k in range(200):  # 10 s turning in place on the waypoint
        marks.update(k * 0.05, 0.0, 0.0, k * 0.05)
    assert marks.marks == [1.0]


def test_stop_waypoint_is_marked_where_the_robot_ends():
    wp = Waypoint(x=1.0, y=0.0, green_radius=0.05, red_radius=0.25, kind="stop")
    marks = WaypointMarks([wp], points=2.0)
    drive(marks, [(x / 10, 0.0) for x in range(0, 16)])  # drives through it, ends 0.5 m past
    assert marks.marks == [0.0]
    marks.finalize(1.0, 1.1, 0.0)
    assert marks.marks == [pytest.approx(0.75)]
    assert marks.events[-1].text == "stopped at 0.100 m from waypoint 1, mark 0.75"
    marks.update(2.0, 1.0, 0.0, 0.0)  # frozen after the end
    assert marks.marks == [pytest.approx(0.75)]


def test_simulator_marks_a_robot_driving_through_a_waypoint():
    scene = parse_scene({"name": "t", "walls": [], "start": {"x": 0, "y": 0, "heading": 90},
                         "points": 8, "challenge": "lite",
                         "waypoints": [{"x": 1.0, "y": 0.02, "green_radius": 0.1, "red_radius": 0.4},
                                       {"x": 2.0, "y": 0.3, "green_radius": 0.1, "red_radius": 0.4}]})
    sim = Simulation(load_robot("rob1a"), scene, seed=1)
    sim.command_percent(80, 80)
    while sim.readings.pose.x < 2.5:
        sim.step()
    assert sim.marks.marks[0] == 1.0
    assert sim.marks.marks[1] == pytest.approx((0.4 - 0.3) / 0.3, abs=0.01)
    texts = [e.text for e in sim.take_mark_events()]
    assert texts[0] == "entered waypoint 1, mark " + texts[0].rsplit(" ", 1)[1]
    assert "entered waypoint 2" in texts[-1]


def test_a_robot_parked_inside_a_waypoint_loses_it_and_wins_it_only_by_entering_anew():
    wp = Waypoint(x=0.5, y=0.0, green_radius=0.1, red_radius=0.5)
    marks = WaypointMarks([wp], points=2.0)
    t = drive(marks, [(x / 20, 0.0) for x in range(0, 11)])   # into the green disk, and park there
    assert marks.marks == [1.0]
    t = drive(marks, [(0.5, 0.0)] * 110, t0=t)                 # parked more than 5 s: marks lost ...
    assert marks.marks == [0.0]
    assert [e.kind for e in marks.events].count("reset") == 1
    assert not [e for e in marks.events if e.kind == "entered" and e.time > 1.0]  # ... and not re-won
    t = drive(marks, [(0.5 + x / 20, 0.0) for x in range(1, 21)], t0=t)  # out past the red circle
    assert marks.marks == [0.0]
    drive(marks, [(1.5 - x / 20, 0.0) for x in range(0, 21)], t0=t)      # and in again: won anew
    assert marks.marks == [1.0]
