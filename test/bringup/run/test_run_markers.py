"""A recorded run's bag holds the marker topics (rob1a_sim.ros_markers), read back with the
independent reader (``mcap`` + ``mcap_ros2``'s decoder, from the schemas the bag carries);
``rob1a run --no-markers`` leaves them out."""

from __future__ import annotations

import collections
import math
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from rob1a_bringup.cli import main as rob1a
from rob1a_sim import load_robot, load_scene

pytestmark = pytest.mark.ros

MARKER_TOPICS = ("/markers/world", "/markers/robot")


def read_bag(bag: Path):
    """(schema names by topic, [(topic, decoded message)]) with the mcap reader alone."""
    with open(next(bag.glob("*.mcap")), "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None
        schemas = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        messages = [(c.topic, d) for _, c, _, d in reader.iter_decoded_messages(log_time_order=False)]
    return schemas, messages


def test_a_recorded_run_holds_both_marker_topics_with_the_scenes_walls(tmp_path):
    out = tmp_path / "run"
    assert rob1a(["run", "--quiet", "-o", str(out), "--scene", "qualify1", "--scenario", "qualify1",
                  "--seed", "3"]) == 0
    schemas, messages = read_bag(out / "bag")
    for topic in MARKER_TOPICS:
        assert schemas[topic].name == "visualization_msgs/msg/MarkerArray"
        assert schemas[topic].encoding == "ros2msg" and b"MSG: visualization_msgs/Marker" in schemas[topic].data
    counts = collections.Counter(topic for topic, _ in messages)
    # The robot's arrays go with their ticks and the ticks' manifests name them: every one
    # published is in the bag, from the first tick on: 10 per sim second (every 2nd tick).
    manifests = [m.frame_id.split() for t, m in messages if t == "/lockstep/tick"]
    assert counts["/markers/robot"] == sum(f.count("/markers/robot") for f in manifests)
    ticks = {int(f[1]): (m.stamp.sec, m.stamp.nanosec) for f, m in
             zip(manifests, (m for t, m in messages if t == "/lockstep/tick"))}
    robot_stamps = {(m.markers[0].header.stamp.sec, m.markers[0].header.stamp.nanosec)
                    for t, m in messages if t == "/markers/robot"}
    assert robot_stamps == {stamp for index, stamp in ticks.items() if index % 2 == 0}
    # The world at the start and when a drawn mark changed (qualify1's finish: at the end).
    assert 2 <= counts["/markers/world"] <= 25
    scene = load_scene("qualify1")
    worlds = [m for t, m in messages if t == "/markers/world"]
    for world in worlds:
        assert world.markers[0].action == 3   # DELETEALL first: a viewer clears an old scene
        walls = [m for m in world.markers if m.ns == "walls"]
        assert [(round(c.pose.position.x, 6), round(c.pose.position.y, 6)) for c in walls] == [
            (round((w.a[0] + w.b[0]) / 2, 6), round((w.a[1] + w.b[1]) / 2, 6)) for w in scene.walls]
    # The finish ended full (score 2.00): its disk is drawn green at the end, red at the start.
    first, last = (next(m for m in w.markers if m.ns == "waypoints/green") for w in (worlds[0], worlds[-1]))
    assert first.color.r > first.color.g and last.color.g > last.color.r
    robot = load_robot("rob1a")
    truth = {(m.header.stamp.sec, m.header.stamp.nanosec): m.pose.position for t, m in messages
             if t == "/ground_truth"}
    arrays = [m for t, m in messages if t == "/markers/robot"]
    for array in arrays:
        cones = [m for m in array.markers if m.ns == "sonars"]
        assert [c.text for c in cones] == list(robot.sonar_names)
        p = truth[(array.markers[0].header.stamp.sec, array.markers[0].header.stamp.nanosec)]
        assert (array.markers[0].pose.position.x, array.markers[0].pose.position.y) == (p.x, p.y)
    # The run drives to 0.31 m of the wall ahead: the front cone ends up that short.
    front = next(m for m in arrays[-1].markers if m.text == "front")
    reach = max(math.hypot(q.x - robot.sonar("front").x, q.y) for q in front.points)
    assert reach == pytest.approx(0.31, abs=0.03)


def test_no_markers_leaves_both_topics_out_of_the_run(tmp_path):
    out = tmp_path / "run"
    assert rob1a(["run", "--quiet", "--no-markers", "-o", str(out), "--scene", "qualify1", "--scenario", "qualify1",
                  "--seed", "3"]) == 0
    schemas, messages = read_bag(out / "bag")
    assert not set(MARKER_TOPICS) & set(schemas)
    assert "/ground_truth" in schemas and any(t == "/ground_truth" for t, _ in messages)
