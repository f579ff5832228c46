"""FoxgloveServer on its own (the real foxglove-sdk server, the test's own protocol client):
topics advertised once clients are there, latched history to late subscribers only, a live
server's thinning of fast topics and its batches."""

from __future__ import annotations

import asyncio

from foxglove_client import FoxgloveClient

from rob1a_bringup.foxglove.schemas import topic_schema
from rob1a_bringup.foxglove.server import LIVE_RATE, FoxgloveServer


def string_cdr(text: str) -> bytes:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    return serialize_message(String(data=text))


def test_a_topic_that_appears_later_is_advertised_to_connected_clients_and_latched_ones_reach_late_subscribers():
    server = FoxgloveServer(port=0)
    try:
        scene = server.advertise("/sim/scene", topic_schema("std_msgs/msg/String"), latched=1)
        scene.log(string_cdr("old"), 1)
        scene.log(string_cdr("the scene"), 2)   # depth 1: only the last is kept

        async def watch():
            async with FoxgloveClient(server.url) as early, FoxgloveClient(server.url) as late:
                assert await early.until(lambda got: "/sim/scene" in got.channels, 10)
                await early.subscribe("/sim/scene")
                assert await early.until(lambda got: got.messages, 10)
                server.advertise("/map", topic_schema("nav_msgs/msg/OccupancyGrid"))   # appears later
                assert await late.until(lambda got: "/map" in got.channels, 10)
                await late.subscribe("/sim/scene")
                assert await late.until(lambda got: got.messages, 10)
                await early.until(lambda got: len(got.messages) > 1, 1.0)   # nothing more should come
                return early.got, late.got
        early, late = asyncio.run(watch())
    finally:
        server.stop()
    assert early.messages == late.messages == [("/sim/scene", 2, string_cdr("the scene"))]
    assert late.channels["/map"]["schemaName"] == "nav_msgs/msg/OccupancyGrid"
    assert "MSG: geometry_msgs/Pose" in late.channels["/map"]["schema"]


def test_a_live_server_thins_a_burst_to_its_rate_and_sends_the_rest_in_order():
    server = FoxgloveServer(port=0)
    try:
        fast = server.advertise("/ground_truth", topic_schema("std_msgs/msg/String"))

        async def watch():
            async with FoxgloveClient(server.url) as client:
                assert await client.until(lambda got: "/ground_truth" in got.channels, 10)
                await client.subscribe("/ground_truth")
                for _ in range(1000):   # until the server has the subscription (10 s at most)
                    if server.subscribed():
                        break
                    await asyncio.sleep(0.01)
                for k in range(300):   # far faster than LIVE_RATE per second
                    fast.log(string_cdr(str(k)), k)
                server.send_due(force=True)
                await client.until(lambda got: len(got.messages) >= 300, 3.0)
                return client.got
        got = asyncio.run(watch())
    finally:
        server.stop()
    times = [t for _, t, _ in got.messages]
    assert 1 <= len(times) <= LIVE_RATE + 1, len(times)   # a burst of at most LIVE_RATE passes
    assert times == sorted(times) and times[0] == 0
