"""Replay of a bag in the view (pure parts): the timeline, play/pause/speed/seek, the scene."""

from __future__ import annotations

import json
import math

import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from rob1a_bringup.view import ReplayError, ReplaySession, ReplayTimeline
from rob1a_interfaces.heading import yaw_to_quaternion
from rob1a_recording import BagWriter
from rob1a_recording.msgdefs import message_definition
from rob1a_sim import describe_scene, load_robot, load_scene

NS = 10**9


class FakeWall:
    """The player's wall clock, moved by the test."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def write_bag(path, *, with_scene: bool, metadata: dict[str, str]) -> None:
    """10 s of a robot driving along x at 0.1 m/s, at 10 Hz, with /clock."""
    writer = BagWriter(path, run_metadata=metadata)
    channels = {}
    for topic, msgtype in (("/clock", "rosgraph_msgs/msg/Clock"), ("/ground_truth", "geometry_msgs/msg/PoseStamped"),
                           ("/sim/scene", "std_msgs/msg/String"), ("/cmd_vel", "geometry_msgs/msg/Twist")):
        text, type_hash = message_definition(msgtype)
        channels[topic] = writer.add_topic(topic, msgtype, msgdef=text, type_hash=type_hash)
    if with_scene:
        scene = describe_scene(load_scene("basic"), load_robot("rob1a"))
        writer.write(channels["/sim/scene"], 0, serialize_message(String(data=json.dumps(scene))))
    for i in range(101):
        t_ns = i * NS // 10
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(t_ns, NS)
        writer.write(channels["/clock"], t_ns, serialize_message(clock))
        pose = PoseStamped()
        pose.header.stamp.sec, pose.header.stamp.nanosec = divmod(t_ns, NS)
        pose.pose.position.x = 0.01 * i
        _, _, pose.pose.orientation.z, pose.pose.orientation.w = yaw_to_quaternion(0.0)
        writer.write(channels["/ground_truth"], t_ns, serialize_message(pose))
    writer.close()


@pytest.fixture
def bag(tmp_path):
    path = tmp_path / "bag"
    write_bag(path, with_scene=True, metadata={"scene": "basic", "robot": "rob1a"})
    return path


def test_playback_follows_the_wall_clock_times_the_speed(bag):
    timeline = ReplayTimeline(bag)
    assert timeline.duration == pytest.approx(10.0)
    wall = FakeWall()
    player = ReplaySession(timeline, clock=wall)
    f = player.frame()
    assert f["mode"] == "replay" and f["scene"]["scene"]["name"] == "basic"
    assert f["pose"]["x"] == 0.0 and f["replay"]["playing"]
    wall.now += 2.0
    f = player.frame()
    assert f["replay"]["position"] == pytest.approx(2.0) and f["pose"]["x"] == pytest.approx(0.2)
    assert f["sim_time"] == pytest.approx(2.0) and f["rtf"] == 1.0
    player.command({"cmd": "speed", "value": 4})
    wall.now += 1.0
    assert player.frame()["replay"]["position"] == pytest.approx(6.0)
    player.command({"cmd": "pause"})
    wall.now += 5.0
    f = player.frame()
    assert f["replay"]["position"] == pytest.approx(6.0) and not f["replay"]["playing"] and f["rtf"] == 0.0


def test_seeking_back_replays_from_the_start_and_the_tab_starts_afresh(bag):
    wall = FakeWall()
    player = ReplaySession(ReplayTimeline(bag), clock=wall)
    player.command({"cmd": "seek", "t": 8.0})
    f = player.frame()
    assert f["pose"]["x"] == pytest.approx(0.8) and len(f["trail"]) > 50
    player.command({"cmd": "seek", "t": 3.0})
    f = player.frame()
    assert f["reset"] and f["pose"]["x"] == pytest.approx(0.3)
    assert [p[0] for p in f["trail"]][-1] == pytest.approx(0.3)
    player.command({"cmd": "seek", "t": 1e9})       # clamped to the end
    wall.now += 1.0
    f = player.frame()
    assert f["replay"]["position"] == pytest.approx(10.0) and not f["replay"]["playing"]
    player.command({"cmd": "play"})                 # play at the end starts over
    assert player.frame()["replay"]["position"] == pytest.approx(0.0)
    player.command({"cmd": "seek", "t": "nonsense"})
    player.command({"cmd": "seek", "t": math.nan})
    player.command({"cmd": "warp"})


def test_tabs_play_independently(bag):
    timeline = ReplayTimeline(bag)
    wall = FakeWall()
    a, b = ReplaySession(timeline, clock=wall), ReplaySession(timeline, clock=wall)
    a.command({"cmd": "pause"})
    wall.now += 3.0
    assert a.frame()["replay"]["position"] == 0.0
    assert b.frame()["replay"]["position"] == pytest.approx(3.0)


def test_without_a_recorded_scene_the_run_metadata_names_it(tmp_path):
    write_bag(tmp_path / "old", with_scene=False, metadata={"scene": "lite1", "robot": "rob1a"})
    f = ReplaySession(ReplayTimeline(tmp_path / "old")).frame()
    assert f["scene"]["scene"]["name"] == "lite1" and f["replay"]["note"] == ""
    write_bag(tmp_path / "none", with_scene=False, metadata={})
    f = ReplaySession(ReplayTimeline(tmp_path / "none")).frame()
    assert f["scene"] is None and "no walls drawn" in f["replay"]["note"]


def test_a_missing_bag_is_a_replay_error(tmp_path):
    with pytest.raises(ReplayError, match="no such bag"):
        ReplayTimeline(tmp_path / "missing")
