"""The view's pure state model: messages in (real ROS message classes), frames out."""

from __future__ import annotations

import base64
import json
import math

import pytest
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Range
from std_msgs.msg import String

from rob1a_bringup.view import ClientCursor, LiveFeed, Pose, ViewState
from rob1a_interfaces.heading import yaw_to_quaternion
from rob1a_sim import describe_scene, load_robot, load_scene


def clock(t: float) -> Clock:
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = int(t), round((t - int(t)) * 1e9)
    return msg


def truth(t: float, x: float, y: float, yaw: float) -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = "map"
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), round((t - int(t)) * 1e9)
    msg.pose.position.x, msg.pose.position.y = x, y
    _, _, msg.pose.orientation.z, msg.pose.orientation.w = yaw_to_quaternion(yaw)
    return msg


def odom(x: float, y: float, yaw: float) -> Odometry:
    msg = Odometry()
    msg.pose.pose.position.x, msg.pose.pose.position.y = x, y
    _, _, msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = yaw_to_quaternion(yaw)
    return msg


def sonar(r: float) -> Range:
    msg = Range()
    msg.range = r
    return msg


def marks(values: dict[str, str], final: bool = False) -> DiagnosticStatus:
    msg = DiagnosticStatus()
    msg.message = "final" if final else "running"
    msg.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    return msg


def lite_scene() -> String:
    return String(data=json.dumps(describe_scene(load_scene("lite1"), load_robot("rob1a"))))


def test_the_task_line_of_a_repeat_names_it_and_its_round_and_inner_task():
    """The lite scenario's task 0 is a repeat named 'corners' (the summary says 'repeat'):
    the line says both, and which round and inner task runs now; its state is the inner one."""
    from rob1a_control.observation import Observation
    from rob1a_control.runner import ScenarioRunner
    from rob1a_control.scenario import load_scenario
    from rob1a_interfaces.config import resolve_config

    runner = ScenarioRunner(load_scenario(resolve_config("scenarios", "lite")), load_robot("rob1a"))
    free = {"front": 1.0, "back": math.inf, "left": math.inf, "right": math.inf}
    published = runner.step(Observation(0.0, free, 90.0, 0, 0, None, None)).state_text   # what control/state carries
    s = ViewState()
    s.fold("control/state", String(data=published), wall=0.0)
    f = s.frame(ClientCursor(), now=0.0)
    assert (f["task"], f["state"]) == ("0 corners (repeat), round 1: move", "approaching")
    for text, line, state in [
        ("0 repeat round 2 turn_side turning", "0 repeat, round 2: turn_side", "turning"),   # an unnamed repeat
        ("0 outer round 2 inner round 5 move ", "0 outer (repeat), round 2: inner (repeat), round 5: move", ""),
        ("0 corners starting", "0 corners", "starting"),
        ("1 stop succeeded", "1 stop", "succeeded"),
    ]:
        s.fold("control/state", String(data=text), wall=0.0)
        f = s.frame(ClientCursor(), now=0.0)
        assert (f["task"], f["state"]) == (line, state), text


def test_true_pose_sonars_marks_state_and_log_reach_the_frame():
    s = ViewState()
    s.fold("/clock", clock(2.5), wall=0.0)
    s.fold("ground_truth", truth(2.5, 1.0, 2.0, 0.5), wall=0.0)
    s.fold("sonar/front", sonar(0.42), wall=0.0)
    s.fold("/sonar/left", sonar(math.inf), wall=0.0)   # bag names have the leading slash
    s.fold("sim/marks", marks({"wp1": "0.8200", "wp2": "0.0000", "total": "0.8200", "points": "8",
                               "score": "3.2800"}), wall=0.0)
    s.fold("control/state", String(data="1 wall_follow following"), wall=0.0)
    s.fold("sim/events", String(data="t=2.40 s: entered waypoint 1, mark 0.82"), wall=0.0)
    f = s.frame(ClientCursor(), now=0.0)
    assert f["sim_time"] == 2.5
    assert f["pose"] == {"x": 1.0, "y": 2.0, "yaw": 0.5}
    assert f["sonars"] == {"front": 0.42, "left": None}   # +inf: no detection
    assert f["marks"]["wp1"] == "0.8200" and f["marks_final"] is False
    assert (f["task"], f["state"]) == ("1 wall_follow", "following")
    assert f["log"] == ["t=2.50 s: control: 1 wall_follow following", "t=2.40 s: entered waypoint 1, mark 0.82"]
    json.dumps(f, allow_nan=False)   # what the websocket sends


def test_odometry_is_drawn_from_the_scene_start_pose():
    s = ViewState()
    s.fold("sim/scene", lite_scene(), wall=0.0)   # lite1 starts at (0, 0) heading West (yaw pi)
    s.fold("odom", odom(1.0, 0.5, 0.25), wall=0.0)
    p = s.frame(ClientCursor(), now=0.0)["odom_pose"]
    assert (p["x"], p["y"]) == pytest.approx((-1.0, -0.5), abs=1e-4)
    assert abs(math.remainder(p["yaw"] - (math.pi + 0.25), math.tau)) < 1e-3


def test_odometry_without_a_scene_starts_at_the_first_true_pose():
    s = ViewState()
    s.fold("ground_truth", truth(0.0, 2.0, 1.0, math.pi / 2), wall=0.0)
    s.fold("odom", odom(1.0, 0.0, 0.0), wall=0.0)
    p = s.odom_in_map()
    assert p is not None and (p.x, p.y) == pytest.approx((2.0, 2.0))


def test_each_tab_gets_the_scene_once_and_only_new_trail_points():
    s = ViewState()
    s.fold("sim/scene", lite_scene(), wall=0.0)
    for i in range(5):
        s.fold("ground_truth", truth(i * 0.1, -0.05 * i, 0.0, math.pi), wall=0.0)
    tab = ClientCursor()
    first = s.frame(tab, now=0.0)
    assert first["reset"] and first["scene"]["scene"]["name"] == "lite1" and len(first["trail"]) == 5
    s.fold("ground_truth", truth(0.5, -0.25, 0.0, math.pi), wall=0.0)
    s.fold("ground_truth", truth(0.6, -0.2501, 0.0, math.pi), wall=0.0)   # moved < 1 cm: no new point
    second = s.frame(tab, now=0.0)
    assert "scene" not in second and not second["reset"]
    assert second["trail"] == [[-0.25, 0.0]]
    other = s.frame(ClientCursor(), now=0.0)   # a second tab gets everything
    assert len(other["trail"]) == 6 and "scene" in other


def test_a_clock_that_goes_back_starts_a_new_run():
    s = ViewState()
    s.fold("clock", clock(30.0), wall=0.0)
    s.fold("ground_truth", truth(30.0, 1.0, 0.0, 0.0), wall=0.0)
    s.fold("ground_truth", truth(30.1, 1.5, 0.0, 0.0), wall=0.0)
    tab = ClientCursor()
    s.frame(tab, now=0.0)
    s.fold("ground_truth", truth(0.05, 0.0, 0.0, 0.0), wall=1.0)
    f = s.frame(tab, now=1.0)
    assert f["reset"] and f["trail"] == [[0.0, 0.0]]
    assert "a new run started" in f["log"][-1]
    s.fold("clock", clock(40.0), wall=2.0)
    s.fold("clock", clock(0.1), wall=3.0)           # the clock alone says so too
    assert s.frame(tab, now=3.0)["reset"] and s.epoch == 2


def test_real_time_factor_is_measured_over_the_last_wall_seconds():
    s = ViewState()
    for i in range(21):
        s.fold("clock", clock(i * 0.05 * 4), wall=i * 0.05)   # 4 sim seconds per wall second
    assert s.frame(ClientCursor(), now=1.0)["rtf"] == pytest.approx(4.0)
    assert s.frame(ClientCursor(), now=3.0)["rtf"] == 0.0       # the clock stopped coming


def test_control_result_and_final_marks():
    s = ViewState()
    s.fold("control/result", String(data=json.dumps({"result": "succeeded", "reason": "all 2 tasks succeeded"})),
           wall=0.0)
    s.fold("sim/marks", marks({"wp1": "1.0000", "total": "1.0000"}, final=True), wall=0.0)
    f = s.frame(ClientCursor(), now=0.0)
    assert f["result"] == {"result": "succeeded", "reason": "all 2 tasks succeeded"}
    assert f["marks_final"] is True
    assert f["log"][-1] == "result: succeeded (all 2 tasks succeeded)"


def test_what_cannot_be_read_is_skipped():
    s = ViewState()
    s.fold("sim/scene", String(data="{not json"), wall=0.0)
    s.fold("sim/scene", String(data="[1, 2]"), wall=0.0)
    s.fold("sim/scene", String(data='{"walls": [], "robot": {}}'), wall=0.0)   # no start pose
    s.fold("control/result", String(data="oops"), wall=0.0)
    s.fold("ground_truth", String(data="wrong type"), wall=0.0)
    s.fold("cmd_vel", String(data="not folded"), wall=0.0)
    f = s.frame(ClientCursor(), now=0.0)
    assert f["scene"] is None and f["pose"] is None
    assert f["result"]["result"] == "failed" and "unreadable" in f["result"]["reason"]


def test_occupancy_grid_is_sent_once_per_version():
    grid = OccupancyGrid()
    grid.info.width, grid.info.height, grid.info.resolution = 3, 2, 0.05
    grid.info.origin.position.x, grid.info.origin.position.y = -1.0, -2.0
    grid.info.origin.orientation.w = 1.0
    grid.data = [-1, 0, 100, 50, 0, -1]
    s = ViewState()
    s.fold("map", grid, wall=0.0)
    tab = ClientCursor()
    m = s.frame(tab, now=0.0)["map"]
    assert (m["width"], m["height"], m["resolution"]) == (3, 2, 0.05)
    assert m["origin"] == {"x": -1.0, "y": -2.0, "yaw": 0.0}
    assert list(base64.b64decode(m["cells"])) == [255, 0, 100, 50, 0, 255]
    assert "map" not in s.frame(tab, now=0.0)


def test_pose_composition():
    start = Pose(1.0, 1.0, math.pi / 2)
    p = start.compose(Pose(1.0, 0.0, 0.0))
    assert (p.x, p.y, p.yaw) == pytest.approx((1.0, 2.0, math.pi / 2))


def test_live_feed_lists_the_scene_sonars_and_serves_independent_tabs():
    feed = LiveFeed()
    feed.fold("sim/scene", lite_scene(), wall=0.0)
    assert sorted(feed.sonar_names()) == ["back", "front", "left", "right"]
    feed.fold("ground_truth", truth(0.0, 0.0, 0.0, 0.0), wall=0.0)
    a, b = feed.session(), feed.session()
    assert len(a.frame()["trail"]) == 1 and a.frame()["trail"] == []
    assert len(b.frame()["trail"]) == 1
    assert a.frame()["mode"] == "live"


def test_live_feed_inboxes_keep_every_true_pose_and_the_latest_of_the_rest():
    from functools import partial

    from rclpy.serialization import deserialize_message, serialize_message

    feed = LiveFeed()
    poses = feed.inbox("ground_truth", partial(deserialize_message, message_type=PoseStamped), keep_all=True)
    clocks = feed.inbox("/clock", partial(deserialize_message, message_type=Clock))
    ranges = feed.inbox("sonar/front", partial(deserialize_message, message_type=Range))
    # A fast run between two drains: 3 s of ticks wait; the clock is ahead of most poses.
    for i in range(60):
        poses.append(serialize_message(truth(i * 0.05, i * 0.02, 0.0, 0.0)))
        clocks.append(serialize_message(clock(i * 0.05)))
        ranges.append(serialize_message(sonar(1.0 - i * 0.01)))
    ranges.append(b"not a Range")   # undecodable bytes are skipped
    f = feed.session().frame()
    assert not poses and not clocks and not ranges   # drained
    assert not f["reset"] or f["epoch"] == 0
    assert f["epoch"] == 0 and len(f["trail"]) == 60
    assert f["sim_time"] == pytest.approx(2.95) and f["sonars"] == {"front": pytest.approx(0.41)}
