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
    for name in parents:
        obj = getattr(obj, name)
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


class MessageTemplate:
    """A serialized message whose chosen number fields can be rewritten in place.

    ``message`` is a complete example (its strings and sequence lengths fixed: they set
    the layout); ``fields`` are paths such as ``"header.stamp.sec"``, ``"pose.position.x"``
    or ``"orientation_covariance[0]"``. Fields next to each other in the bytes and in the
    list are written with one ``struct`` call.
    """

    def __init__(self, message: Any, fields: Sequence[str]) -> None:
        self.message_type = type(message)
        self.fields = tuple(fields)
        spots = []
        for path in self.fields:
            obj, attribute, index, fmt = _field_format(message, path)
            original = getattr(obj, attribute)[index] if index is not None else getattr(obj, attribute)
            found = []
            patterns = []
            for fill in (0x11, 0x22):
                value = _sentinel(fmt, fill)
                _set(obj, attribute, index, value)
                patterns.append((serialize_message(message), struct.pack("<" + fmt, value)))
            _set(obj, attribute, index, original)
            (data_a, pat_a), (data_b, pat_b) = patterns
            start = data_a.find(pat_a)
            while start != -1:
                if data_b[start:start + len(pat_b)] == pat_b:
                    found.append(start)
                start = data_a.find(pat_a, start + 1)
            if len(found) != 1:
                raise ValueError(f"{self.message_type.__name__}.{path}: could not locate the field "
                                 f"in the serialized message ({len(found)} candidates)")
            spots.append((found[0], fmt))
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
