"""The simulator core, driven directly (no ROS)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from rob1a_sim import (
    ConfigError,
    Simulation,
    compass_to_yaw,
    load_robot,
    load_scene,
    parse_scene,
    yaw_to_compass,
)

ROB1A = load_robot("rob1a")
P3DX = load_robot("p3dx")
WHEEL_CIRCUMFERENCE = 2 * math.pi * ROB1A.wheels.radius


def scene(walls=(), start=(0.0, 0.0, 90.0), noise=None, name="test"):
    data = {
        "name": name,
        "walls": [{"points": [list(a), list(b)], "thickness": 0.05} for a, b in walls],
        "start": {"x": start[0], "y": start[1], "heading": start[2]},
    }
    if noise is not None:
        data["noise"] = noise
    return parse_scene(data, "<test scene>")


QUIET = {"sonar": {"sigma": 0.0}, "compass": {"sigma_deg": 0.0, "bias_max_deg": 0.0}}
# A wall across the robot's path 1 m ahead (its surface at x = 1.0).
WALL_AHEAD = [((1.025, -2.0), (1.025, 2.0))]


def test_equal_wheel_speeds_drive_straight_and_ticks_match_distance():
    sim = Simulation(ROB1A, scene(noise=QUIET), seed=4)
    sim.command_percent(60, 60)
    for _ in range(40):  # 2 s
        r = sim.step()
    assert abs(r.pose.y) < 1e-9 and abs(r.pose.yaw) < 1e-9
    assert r.ticks[0] == r.ticks[1]
    distance_from_ticks = r.ticks[0] / ROB1A.wheels.ticks_per_rev * WHEEL_CIRCUMFERENCE
    # Ticks are whole numbers: they agree with the travelled distance to one tick.
    assert abs(distance_from_ticks - r.pose.x) <= WHEEL_CIRCUMFERENCE / ROB1A.wheels.ticks_per_rev
    # The battery level scales the actual speed.
    expected = 0.6 * ROB1A.wheels.max_linear_speed * sim.battery * 2.0
    assert r.pose.x == pytest.approx(expected, rel=1e-6)


def test_ticks_count_down_when_the_wheels_go_back():
    sim = Simulation(ROB1A, scene(noise=QUIET), seed=4)
    sim.command_percent(-50, -50)
    for _ in range(20):
        r = sim.step()
    assert r.ticks[0] < 0 and r.ticks[0] == r.ticks[1]
    assert r.pose.x < 0


def test_opposite_speeds_turn_in_place():
    sim = Simulation(ROB1A, scene(noise=QUIET), seed=1)
    sim.command_percent(40, -40)  # left forward, right back: turns right (clockwise)
    for _ in range(10):
        r = sim.step()
    assert math.hypot(r.pose.x, r.pose.y) < 1e-9
    assert r.pose.yaw < 0  # clockwise seen from above = heading increases
    assert r.ticks[0] == -r.ticks[1] - 1 or r.ticks[0] == -r.ticks[1]
    w = ROB1A.wheels
    expected_rate = 2 * 0.4 * w.max_speed * w.radius * sim.battery / w.track
    assert r.pose.yaw == pytest.approx(-expected_rate * 0.5, rel=1e-9)


def test_wall_stops_the_robot_and_the_contact_is_counted():
    sim = Simulation(ROB1A, scene(walls=WALL_AHEAD, noise=QUIET), seed=2)
    sim.command_percent(100, 100)
    for _ in range(200):  # 10 s: would be > 2.5 m in free space
        r = sim.step()
    front_of_robot = r.pose.x + ROB1A.body.length / 2
    assert front_of_robot == pytest.approx(1.0, abs=0.01)
    assert r.collisions == 1 and r.in_contact
    # The wheels spin on: ticks go on counting past the wall.
    assert r.ticks[0] / ROB1A.wheels.ticks_per_rev * WHEEL_CIRCUMFERENCE > 2.0


def test_sonar_reads_the_wall_distance_within_its_noise():
    sim = Simulation(ROB1A, scene(walls=WALL_AHEAD), seed=7)
    sigma = ROB1A.sonar("front").noise.sigma
    readings = []
    for _ in range(400):
        r = sim.step()
        if "front" in r.fresh_sonars:
            readings.append(r.sonar_ranges["front"])
    true = 1.0 - 0.09  # wall surface minus the sonar's mounting offset
    mean = sum(readings) / len(readings)
    std = math.sqrt(sum((x - mean) ** 2 for x in readings) / len(readings))
    assert mean == pytest.approx(true, abs=3 * sigma / math.sqrt(len(readings)) + 1e-3)
    assert std == pytest.approx(sigma, rel=0.2)
    assert all(abs(x - true) < 5 * sigma for x in readings)


def test_nothing_within_range_gives_no_detection():
    sim = Simulation(ROB1A, scene(walls=[((2.0, -2.0), (2.0, 2.0))]), seed=1)
    r = sim.readings
    assert r.sonar_ranges["front"] == math.inf  # 1.975 - 0.09 > 1.5 m
    assert all(r.sonar_ranges[n] == math.inf for n in ("back", "left", "right"))


def test_closer_than_min_range_reads_minus_inf():
    robot = load_robot("rob1a")
    sim = Simulation(robot, scene(walls=[((0.125, -1), (0.125, 1))], noise=QUIET), seed=1)
    assert 0 < sim.true_sonar_ranges()["front"] < robot.sonar("front").min_range
    assert sim.readings.sonar_ranges["front"] == -math.inf


def test_cone_reports_the_nearest_of_its_rays():
    # A short wall piece off the sonar axis, inside the cone only for its edge rays:
    # the central ray sees the far wall, an edge ray sees the near piece.
    half_fov = ROB1A.sonar("front").fov / 2
    near_x = 0.6
    y_edge = (near_x - 0.09) * math.tan(half_fov)
    walls = [((1.225, -2), (1.225, 2)), ((near_x + 0.025, y_edge - 0.02), (near_x + 0.025, y_edge + 0.3))]
    sim = Simulation(ROB1A, scene(walls=walls, noise=QUIET), seed=1)
    front = sim.readings.sonar_ranges["front"]
    assert front == pytest.approx(near_x - 0.09 - 0.0, abs=0.01)
    # Without the near piece the same sonar sees the far wall.
    far = Simulation(ROB1A, scene(walls=walls[:1], noise=QUIET), seed=1)
    assert far.readings.sonar_ranges["front"] == pytest.approx(1.2 - 0.09, abs=1e-6)


def test_sonar_readings_change_only_every_100_ms():
    sim = Simulation(ROB1A, scene(walls=WALL_AHEAD), seed=3)
    sim.command_percent(30, 30)
    values = [sim.readings.sonar_ranges["front"]]
    fresh = [sim.readings.fresh_sonars]
    for _ in range(20):
        r = sim.step()
        values.append(r.sonar_ranges["front"])
        fresh.append(r.fresh_sonars)
    for tick, (value, names) in enumerate(zip(values, fresh)):
        if tick % 2:  # 50 ms ticks: odd ticks fall between two sonar readings
            assert names == () and value == values[tick - 1]
        else:
            assert "front" in names
    assert len(set(values)) == 11


def test_compass_to_yaw_and_back_with_wrap_around():
    cases = [(0.0, math.pi / 2), (90.0, 0.0), (180.0, -math.pi / 2), (270.0, math.pi), (45.0, math.pi / 4),
             (359.0, math.radians(91.0)), (1.0, math.radians(89.0))]
    for heading, yaw in cases:
        assert compass_to_yaw(heading) == pytest.approx(yaw, abs=1e-12)
        assert yaw_to_compass(yaw) == pytest.approx(heading, abs=1e-9)
    assert yaw_to_compass(-math.pi) == pytest.approx(270.0)
    assert yaw_to_compass(math.radians(90.5)) == pytest.approx(359.5)
    assert yaw_to_compass(math.radians(450.0)) == pytest.approx(0.0, abs=1e-9)
    assert compass_to_yaw(-90.0) == pytest.approx(math.pi)
    assert compass_to_yaw(360.0 + 45.0) == pytest.approx(math.pi / 4)


def test_compass_reads_true_heading_plus_bias_plus_noise():
    sim = Simulation(ROB1A, scene(start=(0, 0, 350.0)), seed=11)
    samples = []
    for _ in range(400):
        r = sim.step()
        if r.heading_fresh:
            # Unwrap around the true heading, which sits close to North.
            samples.append((r.heading_deg - 350.0 + 180.0) % 360.0 - 180.0)
    mean = sum(samples) / len(samples)
    assert abs(sim.compass_bias_deg) <= ROB1A.compass.bias_max_deg
    assert mean == pytest.approx(sim.compass_bias_deg, abs=0.3)
    assert all(0.0 <= h < 360.0 for h in [sim.readings.heading_deg])


def run_trajectory(seed):
    sim = Simulation(ROB1A, load_scene("basic"), seed=seed)
    trace = []
    for i in range(300):
        sim.command_percent(80 if (i // 40) % 2 == 0 else 20, 60)
        r = sim.step()
        trace.append((r.pose, r.ticks, tuple(r.sonar_ranges.values()), r.heading_deg))
    return sim, trace


def test_same_seed_gives_identical_run_different_seed_differs():
    sim_a, a = run_trajectory(5)
    sim_b, b = run_trajectory(5)
    assert a == b  # bit for bit
    sim_c, c = run_trajectory(6)
    assert sim_c.battery != sim_a.battery
    assert sim_c.compass_bias_deg != sim_a.compass_bias_deg
    assert c != a


def test_twist_command_is_clamped_keeping_curvature():
    sim = Simulation(ROB1A, scene(), seed=1)
    left, right = sim.command_twist(10.0, 10.0)
    w = ROB1A.wheels
    assert max(abs(left), abs(right)) == pytest.approx(w.max_speed)
    v = w.radius * (left + right) / 2
    omega = w.radius * (right - left) / w.track
    assert omega / v == pytest.approx(1.0)


def test_p3dx_has_16_sonars_at_the_ring_angles_and_1m_range():
    front = [90, 50, 30, 10, -10, -30, -50, -90]
    angles = [round(math.degrees(s.angle)) for s in P3DX.sonars]
    assert angles[:8] == front
    assert angles[8:] == [-90, -130, -150, -170, 170, 150, 130, 90]
    assert all(s.max_range == 1.0 for s in P3DX.sonars)
    assert P3DX.wheels.radius * 2 == pytest.approx(0.195)
    assert P3DX.wheels.max_linear_speed == pytest.approx(1.2, abs=0.001)
    # In a 1.6 m wide corridor the side sonars see the walls, the front ones nothing.
    sim = Simulation(P3DX, scene(walls=[((-3, 0.8), (3, 0.8)), ((-3, -0.8), (3, -0.8))], noise=QUIET), seed=1)
    r = sim.readings.sonar_ranges
    assert r["s0"] == pytest.approx(0.8 - 0.025 - 0.136, abs=0.005)
    assert r["s7"] == pytest.approx(0.8 - 0.025 - 0.136, abs=0.005)
    assert r["s3"] == math.inf and r["s4"] == math.inf


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "text, key, message",
    [
        ("name: x\nwalls: []\nstart: {x: 0, y: 0}\nwaypoints: [{x: 1, y: 1, green_radius: 0.5, red_radius: 0.2}]\n",
         "waypoints[0].red_radius", "must be larger than green_radius (0.5), got 0.2"),
        ("name: x\nwalls: [{points: [[0, 0], [1, 0]], thickness: -1}]\nstart: {x: 0, y: 0}\n",
         "walls[0].thickness", "must be > 0, got -1"),
        ("name: x\nwalls: [{points: [[0, 0], [1]]}]\nstart: {x: 0, y: 0}\n",
         "walls[0].points[1]", "must be a point [x, y] of two numbers, got [1]"),
        ("name: x\nwalls: []\nstart: {x: 0, y: zero}\n", "start.y", "must be a finite number, got 'zero'"),
        ("name: x\nwalls: []\nstart: {x: 0, y: 0}\nwaypionts: []\n", "waypionts", "unknown field"),
        ("name: x\nwalls: []\n", "start", "missing required field"),
        ("name: x\nwalls: [\n", "", "not valid YAML at line"),
    ],
)
def test_bad_scene_file_names_file_key_and_value(tmp_path, text, key, message):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_scene(path)
    assert info.value.file == str(path)
    assert info.value.key == key
    assert message in str(info.value)
    assert str(info.value).startswith(f"{path}: ")


def test_unknown_scene_name_lists_known_scenes():
    with pytest.raises(ConfigError) as info:
        load_scene("no_such_track")
    assert str(info.value).startswith("unknown scene 'no_such_track' (looked in ")
    assert "basic" in str(info.value)


def test_bad_robot_file(tmp_path):
    text = Path(ROB1A.file).read_text().replace("ticks_per_rev: 200", "ticks_per_rev: 0")
    path = write(tmp_path, text)
    with pytest.raises(ConfigError, match=r"wheels\.ticks_per_rev: must be >= 1, got 0"):
        load_robot(path)


def test_shipped_scenes_and_robots_load():
    for path in sorted(Path(ROB1A.file).parent.parent.joinpath("scenes").glob("*.yaml")):
        scene_ = load_scene(path)
        for robot in (ROB1A, P3DX):
            Simulation(robot, scene_, seed=0).step()


def test_back_face_culling_changes_no_reading():
    from rob1a_sim.sonar import SonarCones, wall_edges
    import numpy as np

    scene = load_scene("advanced2")
    starts, vectors = wall_edges([w.corners() for w in scene.walls])
    culled = SonarCones(P3DX.sonars, starts, vectors)
    plain = SonarCones(P3DX.sonars, starts, vectors)
    plain._backface = plain._cull = False
    assert culled._backface
    rng = np.random.default_rng(1)
    ends = starts + vectors
    reach = max(math.hypot(s.x, s.y) for s in P3DX.sonars) + 0.03  # robot body clear of every wall
    checked = 0
    while checked < 300:
        x, y = rng.uniform(-1, 11), rng.uniform(-1, 7)
        d = ends - starts
        t = np.clip(((x - starts[:, 0]) * d[:, 0] + (y - starts[:, 1]) * d[:, 1]) / (d * d).sum(axis=1), 0, 1)
        if np.hypot(starts[:, 0] + t * d[:, 0] - x, starts[:, 1] + t * d[:, 1] - y).min() < reach:
            continue  # the robot would overlap a wall: not a pose it can reach
        yaw = rng.uniform(-math.pi, math.pi)
        assert np.array_equal(culled.ranges(x, y, yaw), plain.ranges(x, y, yaw))
        checked += 1


def test_a_pose_inside_a_wall_reads_nothing_instead_of_failing():
    """Culling can leave no edge facing the sonars (the robot's centre inside a block, as a
    test or a teleport may ask): every sonar reads +inf, not a numpy error."""
    from rob1a_sim.sonar import SonarCones, wall_edges

    blocks = [[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]]
    blocks += [[(20.0 + i, 20.0), (20.5 + i, 20.0), (20.5 + i, 20.5), (20.0 + i, 20.5)] for i in range(30)]
    cones = SonarCones(P3DX.sonars, *wall_edges(blocks))
    assert cones._cull and cones._backface   # the culled path: many edges, most far away
    assert list(cones.ranges(0.5, 0.5, 0.0)) == [math.inf] * 16
    assert min(cones.ranges(-0.5, 0.5, 0.0)) == pytest.approx(0.5 - P3DX.sonars[0].x, abs=0.2)  # outside: the block
