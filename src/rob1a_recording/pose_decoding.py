"""Fixed-layout CDR decoding of the three topics a run summary reads by the thousand.

A run's summary (:func:`rob1a_recording.run_summary.load_run`) reads ~1.5k messages of each
of ``ground_truth`` (``geometry_msgs/msg/PoseStamped``), ``odom`` (``nav_msgs/msg/Odometry``)
and ``/clock`` (``rosgraph_msgs/msg/Clock``) per lite run, and needs only a stamp and a pose
(or the clock) from each. ``mcap_ros2``'s dynamic decoder walks every field of the schema,
Odometry's 72 covariance doubles included: most of the summary's time. These types have a
fixed layout in ROS 2 (plain little-endian CDR: a stamp, one or two strings, then float64s
aligned to 8), so one ``struct.unpack_from`` at a computed offset reads what is needed.

:class:`SummaryDecoders` is an ``mcap`` decoder factory (its public ``DecoderFactory``
interface), tried before ``mcap_ros2``'s. A message whose bytes do not have exactly the
expected length (big-endian CDR, another writer's padding, a type of the same name with
another layout) is decoded by ``mcap_ros2`` and converted, so the result never depends on
which path read it. The records are still read by the ``mcap`` reader, not by our writer's
code. A test checks both paths agree value for value on a real bag.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Any, Callable

from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

__all__ = ["CLOCK", "ODOMETRY", "POSE_STAMPED", "Pose", "SummaryDecoders", "decode_fixed", "yaw_of"]

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
ODOMETRY = "nav_msgs/msg/Odometry"
CLOCK = "rosgraph_msgs/msg/Clock"

_CDR_LE = b"\x00\x01"  # encapsulation kind CDR_LE (the options bytes after it are not read)
_STAMP = struct.Struct("<iII")  # sec, nanosec, the frame_id's length (terminating NUL included)
_U32 = struct.Struct("<I")
_POSE = struct.Struct("<7d")  # position x, y, z; orientation x, y, z, w
_CLOCK = struct.Struct("<iI")
_ODOM_TAIL = 85 * 8  # after the header strings: pose 7, its covariance 36, twist 6, its covariance 36


@dataclass(frozen=True)
class Pose:
    """A stamped planar pose: what the summary keeps of a ground-truth or odometry message."""

    t: float  # sim seconds (header stamp)
    x: float
    y: float
    yaw: float  # rad, ROS convention (0 = +x East, counter-clockwise)


def yaw_of(qx: float, qy: float, qz: float, qw: float) -> float:
    """The rotation about z of a quaternion (rad)."""
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def _pose_of(stamp: Any, pose: Any) -> Pose:
    p, q = pose.position, pose.orientation
    return Pose(stamp.sec + stamp.nanosec * 1e-9, p.x, p.y, yaw_of(q.x, q.y, q.z, q.w))


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) & -size


def _pose_at(data: bytes, body: int, sec: int, nanosec: int) -> Pose:
    """The pose at CDR body offset ``body`` (aligned to 8 here), stamped."""
    x, y, _z, qx, qy, qz, qw = _POSE.unpack_from(data, 4 + body)
    return Pose(sec + nanosec * 1e-9, x, y, yaw_of(qx, qy, qz, qw))


def _fixed_pose_stamped(data: bytes) -> Pose | None:
    if data[:2] != _CDR_LE or len(data) < 16:
        return None
    sec, nanosec, n = _STAMP.unpack_from(data, 4)
    body = _align(12 + n, 8)
    if len(data) != 4 + body + _POSE.size:
        return None
    return _pose_at(data, body, sec, nanosec)


def _fixed_odometry(data: bytes) -> Pose | None:
    if data[:2] != _CDR_LE or len(data) < 16:
        return None
    sec, nanosec, n = _STAMP.unpack_from(data, 4)
    child = _align(12 + n, 4)
    if len(data) < 4 + child + 4:
        return None
    (m,) = _U32.unpack_from(data, 4 + child)
    body = _align(child + 4 + m, 8)
    if len(data) != 4 + body + _ODOM_TAIL:
        return None
    return _pose_at(data, body, sec, nanosec)


def _fixed_clock(data: bytes) -> float | None:
    if data[:2] != _CDR_LE or len(data) != 4 + _CLOCK.size:
        return None
    sec, nanosec = _CLOCK.unpack_from(data, 4)
    return sec + nanosec * 1e-9


_CONVERT: dict[str, tuple[Callable[[bytes], Any], Callable[[Any], Any]]] = {
    # type: (fixed-layout reader, conversion of mcap_ros2's full message to the same value)
    POSE_STAMPED: (_fixed_pose_stamped, lambda msg: _pose_of(msg.header.stamp, msg.pose)),
    ODOMETRY: (_fixed_odometry, lambda msg: _pose_of(msg.header.stamp, msg.pose.pose)),
    CLOCK: (_fixed_clock, lambda msg: msg.clock.sec + msg.clock.nanosec * 1e-9),
}


def decode_fixed(type_name: str, data: bytes) -> Any:
    """What :class:`SummaryDecoders` makes of ``data`` (a ``type_name`` message's CDR bytes)
    by its fixed layout; None when the type has none here or the bytes do not fit it."""
    entry = _CONVERT.get(type_name)
    return None if entry is None else entry[0](data)


class SummaryDecoders(McapDecoderFactory):
    """Decoders for the summary's three hot types: PoseStamped and Odometry to a
    :class:`Pose`, Clock to sim seconds; any other schema is left to the next factory.

    ``fixed=False`` decodes every message with ``mcap_ros2`` (the reference the test compares to)."""

    def __init__(self, *, fixed: bool = True) -> None:
        self._fixed = fixed
        self._ros2 = Ros2DecoderFactory()

    def decoder_for(self, message_encoding: str, schema: Schema | None) -> Callable[[bytes], Any] | None:
        if message_encoding != "cdr" or schema is None or schema.encoding != "ros2msg":
            return None
        entry = _CONVERT.get(schema.name)
        full = self._ros2.decoder_for(message_encoding, schema) if entry else None
        if entry is None or full is None:
            return None
        fixed, convert = entry
        if not self._fixed:
            return lambda data: convert(full(data))

        def decode(data: bytes) -> Any:
            value = fixed(data)
            return convert(full(data)) if value is None else value
        return decode
