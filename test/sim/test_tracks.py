"""Lab tracks: shipped ones and generated ones are valid; the checks catch bad tracks."""

from __future__ import annotations

import pytest

from rob1a_sim import Simulation, load_robot, load_scene, parse_scene
from rob1a_sim.tracks import CHALLENGES, TrackError, check_track, generate_track

SHIPPED = ["qualify1", "qualify2", "lite1", "lite2", "lite3", "advanced1", "advanced2", "advanced3"]


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_tracks_are_valid_and_marked(name):
    scene = load_scene(name)
    check_track(scene)
    assert scene.waypoints and scene.waypoints[-1].kind == "stop"
    assert scene.points == {"qualify1": 2, "qualify2": 2, "lite": 8, "advanced": 6}[scene.challenge]
    assert name.startswith(scene.challenge)


@pytest.mark.parametrize("challenge", CHALLENGES)
def test_generated_tracks_are_valid_for_many_seeds(challenge):
    for seed in range(60):
        check_track(parse_scene(generate_track(challenge, seed)))


def test_same_seed_same_track_other_seed_other_track():
    assert generate_track("lite", 7) == generate_track("lite", 7)
    assert generate_track("lite", 7)["walls"] != generate_track("lite", 8)["walls"]


def test_lite_tracks_turn_both_ways_with_random_lengths():
    turns = set()
    lengths = set()
    for seed in range(20):
        wps = [(0.0, 0.0)] + [(w["x"], w["y"]) for w in generate_track("lite", seed)["waypoints"]]
        for a, b in zip(wps, wps[1:]):
            lengths.add(round(abs(b[0] - a[0]) + abs(b[1] - a[1]), 2))
        for a, b, c in zip(wps, wps[1:], wps[2:]):
            cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0])
            turns.add(cross > 0)
    assert turns == {True, False}
    assert len(lengths) > 50 and min(lengths) >= 2.0


def test_qualify1_starts_facing_away_from_the_free_direction():
    for seed in range(20):
        scene = parse_scene(generate_track("qualify1", seed))
        sim = Simulation(load_robot("rob1a"), scene, seed=0)
        true = sim.true_sonar_ranges()
        free = [name for name, r in true.items() if r == float("inf")]
        assert len(free) == 1 and free[0] != "front"


def bad_scene(walls, waypoints=(), start=(0.0, 0.0)):
    return parse_scene({
        "name": "bad", "walls": [{"points": w, "thickness": 0.05} for w in walls],
        "start": {"x": start[0], "y": start[1], "heading": 0},
        "waypoints": [{"x": x, "y": y, "green_radius": 0.1, "red_radius": 0.3} for x, y in waypoints],
    })


def test_check_catches_crossing_walls():
    scene = bad_scene([[[-1, 1], [1, 1]], [[0, 0.5], [0, 2]]], waypoints=[(3, 3)])
    with pytest.raises(TrackError, match=r"wall 0 \[-1.0, 1.0\]-\[1.0, 1.0\] crosses wall 1"):
        check_track(scene)


def test_check_catches_unreachable_waypoint_and_narrow_corridor():
    walls = [[[-1, 0.3], [5, 0.3]], [[-1, -0.3], [5, -0.3]]]
    with pytest.raises(TrackError, match="waypoint 1 at \\(2.0, 0.28\\) is .* unreachable"):
        check_track(bad_scene(walls, waypoints=[(2.0, 0.28)]))
    narrow = [[[-1, 0.15], [5, 0.15]], [[-1, -0.3], [5, -0.3]]]
    with pytest.raises(TrackError, match="too narrow"):
        check_track(bad_scene(narrow, waypoints=[(3.0, -0.05)]))


def test_unknown_challenge():
    with pytest.raises(TrackError, match="unknown challenge 'expert'"):
        generate_track("expert", 1)
