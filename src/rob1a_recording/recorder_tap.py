"""What a program can hang on the recorder to see every recorded message as it is written.

A tap gets the same serialized CDR bytes the bag gets, when the bag gets them (in sim time:
at each ``/clock``, everything received since the one before), so a second consumer of a
run (a live viewer server) needs no second DDS subscription per topic. A tap is called on
the recorder's executor thread and must not block; what it raises is logged by the
recorder (once per few seconds) and the recording goes on. No rclpy here.
"""

from __future__ import annotations

from typing import Protocol, Sequence

__all__ = ["RecordingTap"]


class RecordingTap(Protocol):
    """A listener on the recorder's writes (:class:`~rob1a_recording.recorder.RecorderNode`'s ``taps``)."""

    def topic_added(self, channel: int, topic: str, msgtype: str, msgdef: str, *, latched: int) -> None:
        """A topic is recorded from now on, on ``channel``: its ``pkg/msg/Name`` type, its
        ``ros2msg`` definition (with dependencies, as stored in the bag), and how many of its
        last messages a late subscriber gets (``latched``: the publishers' transient-local
        depth, 0 when the topic is volatile; :func:`~rob1a_recording.recorder_qos.latched_depth`)."""

    def messages(self, log_time_ns: int, groups: Sequence[tuple[int, Sequence[bytes]]]) -> None:
        """Messages written at ``log_time_ns``: per channel, its CDR bytes in the order received.
        The sequences are reused once the call returns: take what you keep out of them."""
