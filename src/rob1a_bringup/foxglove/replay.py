"""BagReplay: a recorded run through the Foxglove server (``rob1a foxglove BAG``).

Each topic of the bag is advertised with its type's ``ros2msg`` schema and the messages go
out as recorded (CDR bytes), in the bag's order, each with its log time, paced by the wall
clock at ``speed`` times the bag's pace, or as fast as they can be sent. Playing starts
once a client has subscribed and its subscriptions have settled (Foxglove subscribes to
what its panels show all at once), so nothing is played to nobody; latched topics
(``sim/scene``, ``markers/world``) are kept for clients that come later. No rclpy here.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import yaml

from rob1a_bringup.foxglove.errors import FoxgloveError
from rob1a_bringup.foxglove.schemas import topic_schema
from rob1a_bringup.foxglove.server import FoxgloveServer
from rob1a_recording import BagError, TopicInfo, read_bag_info, read_messages

__all__ = ["SETTLE_S", "BagReplay"]

SETTLE_S = 0.3
"""Wall seconds without a new subscription before playing starts."""


class BagReplay:
    """A bag, checked and ready to be played (raises FoxgloveError for what is no readable bag)."""

    def __init__(self, bag: str | Path) -> None:
        try:
            info = read_bag_info(bag)
        except BagError as exc:
            raise FoxgloveError(str(exc)) from None
        if not info.message_count:
            raise FoxgloveError(f"{bag}: the bag holds no message")
        self.bag = Path(bag)
        self.topics: list[TopicInfo] = list(info.topics)
        self.duration_s = info.duration_ns / 1e9
        self.message_count = info.message_count

    def serve(self, server: FoxgloveServer, *, speed: float | None = 1.0,
              on_end: Callable[[int], None] | None = None, wait: bool = True) -> int:
        """Advertise the topics, wait for a client (``wait``), play the bag once (``speed``
        None: as fast as it goes), tell ``on_end`` the number of messages sent, then keep
        serving until KeyboardInterrupt (``wait``); returns the number of messages sent."""
        served = {t.name: server.advertise(t.name, topic_schema(t.type), latched=_latched_depth(t))
                  for t in self.topics}
        if wait:
            _wait_for_client(server)
        count = 0
        started: tuple[float, int] | None = None
        for msg in read_messages(self.bag, decode=False):
            if started is None:
                started = (time.monotonic(), msg.log_time)
            elif speed is not None:
                delay = started[0] + (msg.log_time - started[1]) / 1e9 / speed - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            served[msg.topic].log(msg.data, msg.log_time)
            server.broadcast_time(msg.log_time)
            count += 1
        if on_end is not None:
            on_end(count)
        while wait:
            time.sleep(0.5)   # the last latched messages stay available until Ctrl-C
        return count


def _wait_for_client(server: FoxgloveServer) -> None:
    """Until a client subscribed and no subscription changed for SETTLE_S wall seconds."""
    while not server.subscribed():
        server.wait_for_subscriptions(1.0)
    while server.wait_for_subscriptions(SETTLE_S):
        pass


def _latched_depth(topic: TopicInfo) -> int:
    """The transient-local depth of a recorded topic's offered QoS profiles (0: volatile)."""
    try:
        profiles = yaml.safe_load(topic.offered_qos_profiles or "[]") or []
    except yaml.YAMLError as exc:
        raise FoxgloveError(f"topic {topic.name}: unreadable offered_qos_profiles ({exc})") from None
    if not profiles or any(str(p.get("durability")) != "transient_local" for p in profiles):
        return 0
    return max(int(p.get("depth") or 1) for p in profiles)
