"""``rob1a foxglove``: a bag's replay through the server, a stack started by hand served
live, the shipped layout written to a file, and bad input (ports, paths, bags)."""

from __future__ import annotations

import asyncio
import json
import socket
import time

import pytest
from foxglove_client import FoxgloveClient, LineReader, address_in, stop
from ros_helpers import cli_main, run_cli, running_sim, start_cli

TOPICS = ("/ground_truth", "/sim/scene", "/clock")


@pytest.fixture(scope="module")
def recorded_bag(tmp_path_factory):
    """A recorded run's bag (basic, square, fast)."""
    out = tmp_path_factory.mktemp("fox") / "run"
    r = run_cli("run", "--scene", "basic", "--scenario", "square", "--quiet", "-o", out, timeout=300)
    assert r.code == 0, r.stderr
    return out / "bag"


def bag_messages(bag, topics) -> list[tuple[str, int, bytes]]:
    """(topic, log time, bytes) of ``topics`` in the bag's order, read with mcap's own reader."""
    from mcap.reader import make_reader

    (mcap,) = bag.glob("*.mcap")
    with open(mcap, "rb") as f:
        return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages(
            topics=None if topics is None else list(topics), log_time_order=False)]


def replay(bag, *options: str, topics=TOPICS):
    """``rob1a foxglove BAG OPTIONS``, a client subscribed to ``topics`` until the replay is done:
    (what the client got, wall seconds from its first message to its last)."""
    expected = len(bag_messages(bag, topics))
    all_topics = {topic for topic, _, _ in bag_messages(bag, None)}
    proc = start_cli("foxglove", bag, "--port", "0", *options)
    reader = LineReader(proc)
    try:
        url = address_in(reader.wait_for("ws://", 60, proc))

        async def watch():
            async with FoxgloveClient(url) as client:
                # Every topic advertised before subscribing: foxglove-sdk may refuse a
                # subscription sent the instant a channel's advertisement arrived.
                assert await client.until(lambda got: all_topics <= set(got.channels), 30)
                await client.subscribe(*topics)
                first = None
                while len(client.got.messages) < expected:
                    await client.receive_one(120)
                    first = first or time.monotonic()
                return client.got, time.monotonic() - first
        got, wall = asyncio.run(watch())
        reader.wait_for("replay done", 60, proc)
    finally:
        assert stop(proc) == 0
    return got, wall


@pytest.mark.ros
def test_a_bag_replayed_as_fast_arrives_whole_in_order_with_its_log_times(recorded_bag):
    got, _ = replay(recorded_bag, "--as-fast")
    recorded = bag_messages(recorded_bag, TOPICS)
    assert got.messages == recorded   # every message, the bag's order, its log times, its bytes
    assert [t for _, t, _ in got.messages] == sorted(t for _, t, _ in got.messages)
    assert got.channels["/ground_truth"]["schemaName"] == "geometry_msgs/msg/PoseStamped"


@pytest.mark.ros
def test_a_replay_keeps_the_bags_pace_at_the_speed_asked(recorded_bag):
    topics = ("/ground_truth",)
    recorded = bag_messages(recorded_bag, topics)
    span = (recorded[-1][1] - recorded[0][1]) / 1e9
    got, wall = replay(recorded_bag, "--speed", "10", topics=topics)
    assert [t for _, t, _ in got.messages] == [t for _, t, _ in recorded]
    # Paced, never ahead of the bag's clock (a slow machine is only later: no upper bound).
    assert wall >= 0.95 * span / 10, (wall, span)


@pytest.mark.ros
def test_a_stack_started_by_hand_is_served_live(tmp_path):
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import deserialize_message

    with running_sim(tmp_path / "sim.log", "scene:=basic", "mode:=realtime"):
        proc = start_cli("foxglove", "--port", "0")
        reader = LineReader(proc)
        try:
            url = address_in(reader.wait_for("ws://", 60, proc))

            async def watch():
                async with FoxgloveClient(url) as client:
                    # /wheel_ticks comes last (topics are found in name order): the two wanted are settled.
                    assert await client.until(lambda got: {"/ground_truth", "/sim/scene", "/wheel_ticks"}
                                              <= set(got.channels), 60)
                    await client.subscribe("/ground_truth", "/sim/scene")
                    assert await client.until(lambda got: len(got.of("/ground_truth")) > 20 and got.of("/sim/scene"),
                                              60)
                    return client.got
            got = asyncio.run(watch())
        finally:
            assert stop(proc) == 0
    stamps = [deserialize_message(data, PoseStamped).header.stamp for _, data in got.of("/ground_truth")]
    assert [s.sec * 10**9 + s.nanosec for s in stamps] == sorted(s.sec * 10**9 + s.nanosec for s in stamps)
    assert got.channels["/sim/scene"]["schemaName"] == "std_msgs/msg/String"
    assert reader.lines[0].startswith("rob1a foxglove: every topic of ROS domain ")


@pytest.mark.parametrize("robot, sonars", [("rob1a", ["front", "back", "left", "right"]),
                                           ("p3dx", [f"s{i}" for i in range(16)])])
def test_the_layout_written_is_foxglove_json_naming_the_topics(capsys, tmp_path, robot, sonars):
    path = tmp_path / "layout.json"
    r = cli_main(capsys, "foxglove", "--layout", path, "--robot", robot)
    assert r.code == 0 and str(path) in r.stdout
    layout = json.loads(path.read_text())
    panels = layout["configById"]

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(panels)   # every panel placed, none missing
    (three_d,) = [cfg for key, cfg in panels.items() if key.startswith("3D!")]
    assert three_d["followTf"] == "map"
    assert {"/markers/world", "/markers/robot"} <= {t for t, v in three_d["topics"].items() if v["visible"]}
    plotted = [p["value"] for key, cfg in panels.items() if key.startswith("Plot!") for p in cfg["paths"]]
    assert [p for p in plotted if p.startswith("/sonar/")] == [f"/sonar/{name}.range" for name in sonars]
    assert {"/cmd_vel.linear.x", "/cmd_vel.angular.z"} <= set(plotted)
    assert any(p.startswith("/sim/marks.values") for p in plotted)
    assert [cfg["topicToRender"] for key, cfg in panels.items() if key.startswith("RosOut!")] == ["/rosout"]


def test_a_layout_path_that_cannot_be_written_is_one_line(capsys, tmp_path):
    r = cli_main(capsys, "foxglove", "--layout", tmp_path / "no" / "such" / "layout.json")
    assert r.code == 2
    assert r.stderr.strip().splitlines() == [f"rob1a foxglove: error: cannot write the layout to "
                                             f"{tmp_path / 'no' / 'such' / 'layout.json'}: No such file or directory"]


@pytest.mark.ros
def test_a_port_in_use_gives_the_next_free_one(recorded_bag):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        proc = start_cli("foxglove", recorded_bag, "--port", str(port))
        reader = LineReader(proc)
        try:
            url = address_in(reader.wait_for("ws://", 60, proc))
        finally:
            assert stop(proc) == 0
    served = int(url.rsplit(":", 1)[1])
    assert port < served < port + 20


@pytest.mark.parametrize("args, line", [
    (("foxglove", "--port", "70000"), "rob1a foxglove: error: port must be in 0..65535, got 70000"),
    (("foxglove", "--host", "no-such-host.invalid", "--port", "0"), "rob1a foxglove: error: cannot serve Foxglove on "
     "no-such-host.invalid:0: Failed to bind port: failed to lookup address information: Name or service not known"),
    (("run", "--foxglove", "--foxglove-port", "-1"), "rob1a run: error: port must be in 0..65535, got -1"),
])
def test_a_bad_address_is_one_line_and_exit_2(tmp_path, args, line):
    r = run_cli(*args, "-o", tmp_path / "run", timeout=120) if args[0] == "run" else run_cli(*args, timeout=120)
    assert r.code == 2, r
    assert r.stderr.strip().splitlines() == [line]


def test_a_missing_bag_is_one_line_and_exit_2(tmp_path):
    r = run_cli("foxglove", tmp_path / "nothing", timeout=60)
    assert r.code == 2
    assert r.stderr.strip().splitlines() == [f"rob1a foxglove: error: {tmp_path / 'nothing'}: no such bag "
                                             "(folder or .mcap file)"]


@pytest.mark.ros
def test_rob1a_run_with_the_view_and_foxglove_on_one_port_gives_foxglove_the_next(tmp_path):
    with socket.socket() as probe:   # a port free a moment ago; both servers ask for it
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    r = run_cli("run", "--scene", "basic", "--scenario", "square", "--quiet", "--view", "--view-port", str(port),
                "--foxglove", "--foxglove-port", str(port), "-o", tmp_path / "run", timeout=300)
    assert r.code == 0, r.stderr
    lines = r.stdout.splitlines()
    assert f"live view: http://127.0.0.1:{port}/" in lines
    (fox,) = [line for line in lines if line.startswith("foxglove: ws://")]
    assert port < int(address_in(fox).rsplit(":", 1)[1]) < port + 20
