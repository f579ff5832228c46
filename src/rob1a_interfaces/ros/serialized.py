"""Per-tick messages as CDR bytes, without rclpy's field-by-field Python conversion.

rclpy turns a Python message into C and back one field at a time. For the small
messages the stack exchanges every tick that conversion costs as much as the delivery
itself (measured here: a ``sensor_msgs/Imu`` delivered to a typed subscription 34 us, to
a raw one 14 us; publishing a ``nav_msgs/Odometry`` 9.3 us typed, 1.5 us as bytes). So
the stack's own nodes publish and read their per-tick messages as serialized bytes; on
the wire nothing changes (same types, same CDR), and any ROS tool or learner's node
still sees ordinary messages.

- :class:`MessageTemplate`: a message serialized once by rclpy, with the byte offsets of
  chosen fields found by serializing sentinel values into them; :meth:`~MessageTemplate.encode`
  writes new values into a copy, :meth:`~MessageTemplate.decode` reads them.
- :class:`MessageLayout`: templates for received messages whose size varies only with
  ``header.frame_id`` (``sensor_msgs/Range``, ``sensor_msgs/Imu``), one per length, cached.
- :func:`encode_header` / :func:`decode_header`: ``std_msgs/Header`` itself (the lockstep
  tick and ack): a stamp and one string.

Every offset comes from rclpy's own serializer, never from hand-written alignment rules;
the tests compare each against ``serialize_message`` / ``deserialize_message``.
"""

from __future__ import annotations

import operator
import struct
from typing import Any, Iterable, Sequence

from rclpy.serialization import serialize_message

__all__ = ["MessageLayout", "MessageTemplate", "decode_header", "encode_header", "header_stamp_ns"]

NS_PER_S = 1_000_000_000
_CDR_LE = b"\x00\x01\x00\x00"        # encapsulation: plain CDR, little endian
_HEADER_PREFIX = struct.Struct("<iII")  # stamp.sec, stamp.nanosec, frame_id length (with its NUL)
_STAMP = struct.Struct("<iI")
_STAMP_BE = struct.Struct(">iI")
_FORMATS = {"double": "d", "float": "f", "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q",
            "uint8": "B", "int8": "b", "octet": "B", "byte": "B"}


def encode_header(stamp_ns: int, frame_id: str) -> bytes:
    """A serialized ``std_msgs/Header``."""
    sec, nanosec = divmod(stamp_ns, NS_PER_S)
    text = frame_id.encode()
    return _CDR_LE + _HEADER_PREFIX.pack(sec, nanosec, len(text) + 1) + text + b"\x00"


def decode_header(data: bytes) -> tuple[int, str]:
    """(stamp in ns, frame_id) of a serialized ``std_msgs/Header``."""
    sec, nanosec, length = _HEADER_PREFIX.unpack_from(data, 4)
    return sec * NS_PER_S + nanosec, data[16:15 + length].decode()


def header_stamp_ns(data: bytes) -> int:
    """The time (ns) a serialized message starts with: the stamp of any message with a
    ``std_msgs/Header`` first, the time of a ``rosgraph_msgs/Clock``; either byte order."""
    sec, nanosec = (_STAMP if data[1] == 1 else _STAMP_BE).unpack_from(data, 4)
    return sec * NS_PER_S + nanosec


def _field_format(msg: Any, path: str) -> tuple[Any, str, int | None, str]:
    """(object holding the field, attribute, array index or None, struct format) of ``path``."""
    *parents, last = path.split(".")
    obj = msg
    for name in parents:  # "markers[3]": an element of a sequence of messages
        name, bracket, rest = name.partition("[")
        obj = getattr(obj, name)[int(rest[:-1])] if bracket else getattr(obj, name)
    index = None
    if last.endswith("]"):
        last, _, rest = last.partition("[")
        index = int(rest[:-1])
    ros_type = obj.get_fields_and_field_types()[last]
    base = ros_type.split("[")[0]
    if base.startswith("sequence<"):
        base = base[len("sequence<"):].rstrip(">")
    if base not in _FORMATS:
        raise TypeError(f"{type(msg).__name__}.{path}: type {ros_type} is not a plain number")
    if (index is None) != (ros_type == base):
        raise TypeError(f"{type(msg).__name__}.{path}: give an index for an array ({ros_type}) and only then")
    return obj, last, index, _FORMATS[base]


def _set(obj: Any, attribute: str, index: int | None, value: Any) -> None:
    if index is None:
        setattr(obj, attribute, value)
    else:
        getattr(obj, attribute)[index] = value


def _sentinel(fmt: str, fill: int) -> Any:
    return struct.unpack("<" + fmt, bytes([fill]) * struct.calcsize(fmt))[0]


def _locate(message: Any, paths: Sequence[str]) -> list[tuple[int, str]]:
    """(byte offset, struct format) of each field in the serialized ``message``.

    All fields at once first: each gets its own sentinel (a marker byte pattern with the
    field's number in it), the message is serialized twice (two pattern families) and a
    field is placed where its sentinel stands, once, in both. A field that pass cannot
    place (a one- or two-byte number, a pattern seen twice) is found alone: its sentinel
    alone in the message, serialized twice. Either way the offsets are rclpy's own."""
    found = [_field_format(message, path) for path in paths]
    originals = [getattr(o, a)[i] if i is not None else getattr(o, a) for o, a, i, _ in found]
    spots: list[int | None] = [None] * len(paths)
    try:
        rounds = []
        for family in (0xA5, 0x5B):
            patterns = []
            for k, (obj, attribute, index, fmt) in enumerate(found):
                pattern = _numbered(fmt, family, k)
                if pattern is not None:
                    _set(obj, attribute, index, struct.unpack("<" + fmt, pattern)[0])
                patterns.append(pattern)
            rounds.append((serialize_message(message), patterns))
        (data_a, pats_a), (data_b, pats_b) = rounds
        for k, (pat_a, pat_b) in enumerate(zip(pats_a, pats_b)):
            if pat_a is None or pat_b is None:
                continue
            at = data_a.find(pat_a)
            if at != -1 and data_a.find(pat_a, at + 1) == -1 and data_b[at:at + len(pat_b)] == pat_b:
                spots[k] = at
    finally:
        for (obj, attribute, index, _), original in zip(found, originals):
            _set(obj, attribute, index, original)
    out = []
    for k, ((obj, attribute, index, fmt), original) in enumerate(zip(found, originals)):
        spot = spots[k]
        out.append((spot if spot is not None else _locate_alone(message, paths[k], obj, attribute, index, fmt,
                                                                original), fmt))
    return out


def _numbered(fmt: str, family: int, k: int) -> bytes | None:
    """A sentinel of field ``k``: ``family`` bytes around k's four bytes; None when the
    number is too short to carry k (one or two bytes) or k too large."""
    size = struct.calcsize(fmt)
    if size < 4 or k >= 1 << (8 * (size - 2)):
        return None
    # The first and last byte are the family's: for a float the sign and exponent, so the
    # value is an ordinary finite number (never a NaN whose bits a conversion may change).
    middle = k.to_bytes(size - 2, "little")
    return bytes([family]) + middle + bytes([family & 0x3F])


def _locate_alone(message: Any, path: str, obj: Any, attribute: str, index: int | None, fmt: str,
                  original: Any) -> int:
    """The offset of one field: its sentinel alone in the message, in two fills."""
    patterns = []
    for fill in (0x11, 0x22):
        value = _sentinel(fmt, fill)
        _set(obj, attribute, index, value)
        patterns.append((serialize_message(message), struct.pack("<" + fmt, value)))
    _set(obj, attribute, index, original)
    (data_a, pat_a), (data_b, pat_b) = patterns
    found = []
    start = data_a.find(pat_a)
    while start != -1:
        if data_b[start:start + len(pat_b)] == pat_b:
            found.append(start)
        start = data_a.find(pat_a, start + 1)
    if len(found) != 1:
        raise ValueError(f"{type(message).__name__}.{path}: could not locate the field "
                         f"in the serialized message ({len(found)} candidates)")
    return found[0]


class MessageTemplate:
    """A serialized message whose chosen number fields can be rewritten in place.

    ``message`` is a complete example (its strings and sequence lengths fixed: they set
    the layout); ``fields`` are paths such as ``"header.stamp.sec"``, ``"pose.position.x"``,
    ``"orientation_covariance[0]"`` or ``"markers[2].points[0].x"``. Fields next to each
    other in the bytes and in the list are written with one ``struct`` call.
    """

    def __init__(self, message: Any, fields: Sequence[str]) -> None:
        self.message_type = type(message)
        self.fields = tuple(fields)
        spots = _locate(message, self.fields)
        for (before, _), (after, _), path in zip(spots, spots[1:], self.fields[1:]):
            if after <= before:  # encode packs the fields in one pass along the bytes
                raise ValueError(f"{self.message_type.__name__}.{path}: list the fields in the order of the "
                                 f"message's bytes (it comes before the field listed ahead of it)")
        self.offsets = tuple(offset for offset, _ in spots)
        self.base = serialize_message(message)
        # Merge runs of fields that follow each other in the bytes into one Struct each.
        groups: list[tuple[int, str, int]] = []  # (offset, format, count)
        for offset, fmt in spots:
            if groups:
                g_offset, g_fmt, g_count = groups[-1]
                if offset == g_offset + struct.calcsize("<" + g_fmt):
                    groups[-1] = (g_offset, g_fmt + fmt, g_count + 1)
                    continue
            groups.append((offset, fmt, 1))
        self._groups = tuple((offset, struct.Struct("<" + fmt), count) for offset, fmt, count in groups)
        # For encode: one Struct for the whole message, the constant bytes between the
        # fields as fixed-length byte strings, and the arguments picked in order from the
        # values followed by those constants: three C calls, whatever the layout.
        fmt, constants, order, start, value = "<", [], [], 0, 0
        for offset, packer, count in self._groups:
            if offset > start:
                fmt += f"{offset - start}s"
                order.append(len(self.fields) + len(constants))
                constants.append(self.base[start:offset])
            fmt += packer.format.lstrip("<")
            order.extend(range(value, value + count))
            value += count
            start = offset + packer.size
        if start < len(self.base):
            fmt += f"{len(self.base) - start}s"
            order.append(len(self.fields) + len(constants))
            constants.append(self.base[start:])
        self._whole = struct.Struct(fmt)
        self._constants = tuple(constants)
        self._arguments = operator.itemgetter(*order)

    def encode(self, values: Sequence[Any]) -> bytes:
        """The message with ``values`` (in the order of ``fields``) written in."""
        return self._whole.pack(*self._arguments(tuple(values) + self._constants))

    def patch(self, data: bytes, values: Sequence[Any]) -> bytes:
        """``data`` (a message of this layout) with ``values`` written in."""
        if len(self._groups) == 1:  # one field or one run of them (a filtered range): slices, no buffer
            offset, packer, _ = self._groups[0]
            return data[:offset] + packer.pack(*values) + data[offset + packer.size:]
        buffer = bytearray(data)
        i = 0
        for offset, packer, count in self._groups:
            packer.pack_into(buffer, offset, *values[i:i + count])
            i += count
        return bytes(buffer)

    def decode(self, data: bytes) -> tuple[Any, ...]:
        """The values of ``fields`` in ``data`` (a message of this layout)."""
        if len(self._groups) == 1:
            return self._groups[0][1].unpack_from(data, self._groups[0][0])
        out: list[Any] = []
        for offset, packer, _ in self._groups:
            out.extend(packer.unpack_from(data, offset))
        return tuple(out)


class MessageLayout:
    """Read and rewrite fields of received messages whose only variable-length part is
    ``header.frame_id`` (``sensor_msgs/Range``, ``sensor_msgs/Imu``): the layout is
    learnt once per frame_id length, from a template of that length."""

    def __init__(self, message_type: type, fields: Iterable[str], *, example: Any = None) -> None:
        self.message_type = message_type
        self.fields = tuple(fields)
        self._example = example if example is not None else message_type()
        if not hasattr(self._example, "header"):
            raise TypeError(f"{message_type.__name__} has no header")
        self._by_length: dict[int, MessageTemplate] = {}

    def template_for(self, data: bytes) -> MessageTemplate:
        """The template whose layout ``data`` has (built on first sight of its length)."""
        length = _HEADER_PREFIX.unpack_from(data, 4)[2]
        template = self._by_length.get(length)
        if template is None:
            self._example.header.frame_id = "x" * max(0, length - 1)
            template = MessageTemplate(self._example, self.fields)
            if len(template.base) != len(data):
                raise ValueError(f"a {self.message_type.__name__} of {len(data)} bytes does not have the "
                                 f"layout of one with a {length - 1}-character frame_id ({len(template.base)} bytes)")
            self._by_length[length] = template
        return template

    def decode(self, data: bytes) -> tuple[Any, ...]:
        """The values of ``fields`` in ``data``."""
        return self.template_for(data).decode(data)
