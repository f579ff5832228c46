"""``rob1a run --foxglove``: a real run served to a client of the Foxglove protocol.

The client is the test's own (aiohttp, from the protocol's specification); the messages are
decoded twice, by rclpy's deserializer and by mcap_ros2's decoder built from the advertised
``ros2msg`` schema text alone (as Foxglove decodes them). A client that subscribes to
everything and stops reading must not hold the run up.
"""

from __future__ import annotations

import asyncio
import json
import math

import pytest
from foxglove_client import FoxgloveClient, LineReader, StalledClient, address_in, stop
from ros_helpers import start_cli

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SONARS = {f"/sonar/{name}" for name in ("front", "back", "left", "right")}
WANTED = {"/ground_truth", "/sim/scene", "/clock", "/wheel_ticks", *SONARS}
"""Waited for before subscribing: foxglove-sdk may refuse a subscription sent the instant a
channel's advertisement arrived; /wheel_ticks and the sonars come after the two subscribed."""


def schema_decoder(channel: dict):
    """A decoder of the channel's CDR messages made from its advertised schema text only."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    schema = Schema(id=1, name=channel["schemaName"], encoding=channel["schemaEncoding"],
                    data=channel["schema"].encode())
    return DecoderFactory().decoder_for(channel["encoding"], schema)


def independent_log_times(bag, topic: str) -> dict[bytes, int]:
    """Each message's log time in the bag, by its bytes, read with mcap's own reader."""
    from mcap.reader import make_reader

    (mcap,) = bag.glob("*.mcap")
    with open(mcap, "rb") as f:
        return {m.data: m.log_time for _, _, m in make_reader(f).iter_messages(topics=[topic])}


def test_a_live_run_is_served_with_every_topic_as_on_the_wire(tmp_path):
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    proc = start_cli("run", "--foxglove", "--foxglove-port", "0", "--scene", "basic", "--scenario", "square",
                     "--mode", "realtime", "--rtf", "3", "--quiet", "-o", tmp_path / "run")
    reader = LineReader(proc)
    try:
        url = address_in(reader.wait_for("foxglove: ws://", 120, proc))
        assert url.startswith("ws://127.0.0.1:")

        async def watch():
            async with FoxgloveClient(url) as client:
                assert client.got.protocol == "foxglove.sdk.v1"
                assert client.got.server_info["op"] == "serverInfo" and "time" in client.got.server_info["capabilities"]
                assert await client.until(lambda got: WANTED <= set(got.channels), 120), sorted(client.got.channels)
                await client.subscribe("/ground_truth", "/sim/scene", "/markers/world")
                assert await client.until(lambda got: len(got.of("/ground_truth")) >= 60 and got.of("/sim/scene")
                                          and got.of("/markers/world"), 120)
                return client.got
        got = asyncio.run(watch())
        assert reader.wait_for("run folder:", 300, proc)
        assert proc.wait(timeout=60) == 0
    finally:
        stop(proc)

    for topic, channel in got.channels.items():
        assert (channel["encoding"], channel["schemaEncoding"]) == ("cdr", "ros2msg"), topic
    truth = got.channels["/ground_truth"]
    assert truth["schemaName"] == "geometry_msgs/msg/PoseStamped"
    assert "\n" + "=" * 80 + "\nMSG: geometry_msgs/Pose\n" in truth["schema"]   # with its dependencies
    # Every topic the bag holds was advertised (the bag is the run's own list of its topics).
    from rob1a_recording import read_bag_info

    recorded = {t.name for t in read_bag_info(tmp_path / "run" / "bag").topics}
    assert recorded <= set(got.channels), recorded - set(got.channels)

    bag_log_times = independent_log_times(tmp_path / "run" / "bag", "/ground_truth")
    decode = schema_decoder(truth)
    poses = []
    for log_time, data in got.of("/ground_truth"):
        msg = deserialize_message(data, PoseStamped)
        other = decode(data)
        assert (other.pose.position.x, other.pose.position.y) == (msg.pose.position.x, msg.pose.position.y)
        assert log_time == bag_log_times[data]   # sim time, as the bag logs the same bytes
        poses.append((msg.pose.position.x, msg.pose.position.y))
    assert math.dist(poses[0], poses[-1]) > 0.2 or max(math.dist(poses[0], p) for p in poses) > 0.5, poses[::20]
    scene = json.loads(deserialize_message(got.of("/sim/scene")[0][1], String).data)
    assert scene["walls"]
    # The world's markers, in frame map, draw the scene's walls: one cube centred on each wall.
    from visualization_msgs.msg import Marker, MarkerArray

    markers = deserialize_message(got.of("/markers/world")[0][1], MarkerArray).markers
    assert markers and all(m.header.frame_id == "map" for m in markers if m.action != Marker.DELETEALL)
    cubes = [m for m in markers if m.ns == "walls" and m.type == Marker.CUBE]
    centres = [(sum(x for x, _ in w) / len(w), sum(y for _, y in w) / len(w)) for w in scene["walls"]]
    assert len(cubes) == len(centres)
    for cube, centre in zip(cubes, centres):
        assert math.dist((cube.pose.position.x, cube.pose.position.y), centre) < 0.01, (cube.id, centre)


def test_a_client_that_subscribes_to_everything_and_stalls_does_not_stall_the_run(tmp_path):
    proc = start_cli("run", "--foxglove", "--foxglove-port", "0", "--scene", "basic", "--scenario", "square",
                     "--quiet", "-o", tmp_path / "run")
    reader = LineReader(proc)
    client = None
    try:
        client = StalledClient(address_in(reader.wait_for("foxglove: ws://", 120, proc)))
        client.read_until_advertised(WANTED)
        client.subscribe_all_and_stall()   # from here on, nothing is read
        assert proc.wait(timeout=300) == 0
        reader.wait_for("run folder:", 30)
        assert any(line.startswith("result") and "succeeded" in line for line in reader.lines), reader.lines
    finally:
        if client is not None:
            client.close()
        stop(proc)
