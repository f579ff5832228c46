"""RecorderRelay: a run's recorder feeds the Foxglove server (``rob1a run --foxglove``).

The in-process recorder already receives every topic of the run as CDR bytes; hung on it
as a :class:`~rob1a_recording.recorder_tap.RecordingTap`, this relays them with the log
time the bag gets (sim time), with no second DDS subscription per topic. Topics the
recorder finds later are advertised when it finds them. No rclpy here.
"""

from __future__ import annotations

from typing import Sequence

from rob1a_bringup.foxglove.schemas import TopicSchema
from rob1a_bringup.foxglove.server import FoxgloveServer, ServedTopic

__all__ = ["RecorderRelay"]


class RecorderRelay:
    """Relays what the recorder writes to ``server`` (a RecordingTap)."""

    def __init__(self, server: FoxgloveServer) -> None:
        self._server = server
        self._by_channel: dict[int, ServedTopic] = {}

    def topic_added(self, channel: int, topic: str, msgtype: str, msgdef: str, *, latched: int) -> None:
        self._by_channel[channel] = self._server.advertise(topic, TopicSchema(msgtype, msgdef), latched=latched)

    def messages(self, log_time_ns: int, groups: Sequence[tuple[int, Sequence[bytes]]]) -> None:
        by_channel = self._by_channel
        for channel, items in groups:
            served = by_channel.get(channel)
            if served is not None:
                served.log_all(items, log_time_ns)
        self._server.send_due()
        self._server.broadcast_time(log_time_ns)
