"""ROS messages to YAML and YAML to ROS messages, as ``ros2 topic echo`` and ``ros2 topic pub``
do it (ros2cli uses ``rosidl_runtime_py``, which has no wheel on PyPI).

Pure: it reads the generated message classes' own introspection
(``get_fields_and_field_types()`` and ``SLOT_TYPES``, the ``rosidl_parser`` types) and
imports no rclpy. Every refused input raises :class:`MessageYamlError` with one line that
names the field, the type it wants and the value it got.
"""

from __future__ import annotations

import array
import importlib
import math
import re
import sys
from typing import Any

import numpy
import yaml
from rosidl_parser.definition import (
    AbstractGenericString, AbstractNestedType, Array, BasicType, BoundedSequence,
    BoundedString, BoundedWString, NamespacedType,
)

from rob1a_interfaces.config import parse_yaml
from rob1a_interfaces.errors import Rob1aError

__all__ = [
    "DEFAULT_TRUNCATE_LENGTH", "MessageYamlError", "field_value", "message_from_values", "message_from_yaml",
    "message_to_dict", "message_to_yaml", "message_type", "message_type_name", "value_to_yaml",
]

DEFAULT_TRUNCATE_LENGTH = 128
"""Sequences and strings longer than this are cut, with ``'...'`` (as ``ros2 topic echo``)."""


class MessageYamlError(Rob1aError):
    """A message type, a field or a value that cannot be converted."""


# The .msg names of the IDL basic types, for messages a learner recognises.
_MSG_NAMES = {"double": "float64", "float": "float32", "long double": "float128", "boolean": "bool",
              "octet": "byte", "short": "int16", "unsigned short": "uint16", "long": "int32",
              "unsigned long": "uint32", "long long": "int64", "unsigned long long": "uint64"}
_INT_BITS = {"int8": 8, "int16": 16, "int32": 32, "int64": 64, "short": 16, "long": 32, "long long": 64}
_UINT_BITS = {"uint8": 8, "uint16": 16, "uint32": 32, "uint64": 64, "unsigned short": 16,
              "unsigned long": 32, "unsigned long long": 64, "char": 8}
_IDL_NAME = re.compile(r"\b(" + "|".join(sorted(map(re.escape, _MSG_NAMES), key=len, reverse=True)) + r")\b")
_FLOATS = ("float", "double", "long double")
_FLOAT32_MAX = 3.4028234663852886e38


def message_type(name: str) -> type:
    """The message class of ``pkg/msg/Name`` (or ``pkg/Name``), e.g. ``geometry_msgs/msg/Twist``."""
    parts = name.strip("/").split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] != "msg":
        raise MessageYamlError(f"message type {name!r}: expected package/msg/Name, e.g. geometry_msgs/msg/Twist")
    try:
        module = importlib.import_module(f"{parts[0]}.msg")
        cls = getattr(module, parts[2])
    except (ImportError, AttributeError):
        raise MessageYamlError(f"unknown message type {name!r} (no {parts[2]} in the installed "
                               f"{parts[0]} package)" if _importable(parts[0]) else
                               f"unknown message type {name!r} (no message package {parts[0]!r} installed)") from None
    if not hasattr(cls, "get_fields_and_field_types"):
        raise MessageYamlError(f"unknown message type {name!r}: not a ROS message")
    return cls


def _importable(package: str) -> bool:
    try:
        importlib.import_module(f"{package}.msg")
    except ImportError:
        return False
    return True


def message_type_name(cls_or_msg: Any) -> str:
    """``geometry_msgs/msg/Twist`` for the class or an instance."""
    cls = cls_or_msg if isinstance(cls_or_msg, type) else type(cls_or_msg)
    package = cls.__module__.split(".")[0]
    return f"{package}/msg/{cls.__name__}"


def _fields(cls_or_msg: Any) -> list[tuple[str, str, Any]]:
    """(name, IDL type text, rosidl_parser type) of each field, in .msg order."""
    fields = cls_or_msg.get_fields_and_field_types()
    return [(name, text, slot) for (name, text), slot in zip(fields.items(), cls_or_msg.SLOT_TYPES)]


def _nested_class(slot: NamespacedType) -> type:
    return getattr(importlib.import_module(".".join(slot.namespaces)), slot.name)


# -- message -> YAML ---------------------------------------------------------------------


def message_to_dict(msg: Any, truncate_length: int | None = DEFAULT_TRUNCATE_LENGTH) -> dict[str, Any]:
    """The fields of ``msg`` as plain Python values (dicts, lists, numbers, strings), in order."""
    return {name: _plain(getattr(msg, name), truncate_length) for name, _, _ in _fields(msg)}


def _plain(value: Any, truncate_length: int | None) -> Any:
    if isinstance(value, bool | int | float | str) and not isinstance(value, numpy.generic):
        if isinstance(value, str) and truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + "..."
        return value
    if isinstance(value, bytes):
        text = "".join(chr(b) for b in value)  # a byte prints as its character, like ros2
        if truncate_length is not None and len(text) > truncate_length:
            return text[:truncate_length] + "..."
        return text
    if isinstance(value, numpy.generic):
        return value.item()
    if isinstance(value, list | tuple | array.array | numpy.ndarray):
        items = list(value)
        cut = truncate_length is not None and len(items) > truncate_length
        if cut:
            items = items[:truncate_length]
        out = [_plain(v, truncate_length) for v in items]
        return out + ["..."] if cut else out
    if hasattr(value, "get_fields_and_field_types"):
        return message_to_dict(value, truncate_length)
    return str(value)


def value_to_yaml(value: Any, truncate_length: int | None = DEFAULT_TRUNCATE_LENGTH) -> str:
    """YAML of a message or of one field's value (``--field``), ending in a newline."""
    plain = _plain(value, truncate_length)
    return yaml.safe_dump(plain, sort_keys=False, allow_unicode=True, width=sys.maxsize,
                          default_flow_style=False, explicit_end=False).removesuffix("...\n")


def message_to_yaml(msg: Any, truncate_length: int | None = DEFAULT_TRUNCATE_LENGTH) -> str:
    """``msg`` as ``ros2 topic echo`` prints it (block style, fields in order), without the ``---``."""
    return value_to_yaml(msg, truncate_length)


def field_value(msg: Any, path: str) -> Any:
    """The value at ``path`` (``pose.position.x``, ``position[0]`` or ``position.0``) of ``msg``."""
    value = msg
    parts = [p for p in path.replace("[", ".").replace("]", "").split(".") if p]
    if not parts:
        raise MessageYamlError(f"--field {path!r}: empty field name")
    done: list[str] = []
    for part in parts:
        if hasattr(value, "get_fields_and_field_types"):
            names = list(value.get_fields_and_field_types())
            if part not in names:
                where = ".".join(done) or message_type_name(msg)
                raise MessageYamlError(f"--field {path!r}: {where} has no field {part!r} (fields: {', '.join(names)})")
            value = getattr(value, part)
        elif isinstance(value, list | tuple | array.array | numpy.ndarray) and part.lstrip("-").isdigit():
            index = int(part)
            if not -len(value) <= index < len(value):
                raise MessageYamlError(f"--field {path!r}: index {index} out of range ({'.'.join(done)} has "
                                       f"{len(value)} items)")
            value = value[index]
        else:
            raise MessageYamlError(f"--field {path!r}: {'.'.join(done)} is a value, it has no field {part!r}")
        done.append(part)
    return value


# -- YAML -> message ---------------------------------------------------------------------


def message_from_yaml(cls: type, text: str) -> Any:
    """A ``cls`` message with the fields given in the YAML mapping ``text`` (others default).

    ``''`` or ``'{}'`` gives the default message; floats may be written ``1e-3`` as well as
    ``1.0e-3`` (:func:`rob1a_interfaces.config.parse_yaml`)."""
    try:
        values = parse_yaml(text) if text.strip() else {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise MessageYamlError(f"malformed YAML{where}: {problem}") from None
    if values is None:
        values = {}
    return message_from_values(cls, values)


def message_from_values(cls: type, values: Any, path: str = "") -> Any:
    """A ``cls`` message with the fields in the mapping ``values`` set, checked against the types."""
    type_name = message_type_name(cls)
    if not isinstance(values, dict):
        where = f"field {path!r} ({type_name})" if path else type_name
        raise MessageYamlError(f"{where} needs a mapping of its fields, got {values!r}")
    msg = cls()
    fields = {name: (text, slot) for name, text, slot in _fields(cls)}
    for key, value in values.items():
        name = str(key)
        where = f"{path}.{name}" if path else name
        if name not in fields:
            owner = f"field {path!r} ({type_name})" if path else type_name
            raise MessageYamlError(f"{owner} has no field {name!r} (fields: {', '.join(fields)})")
        text, slot = fields[name]
        converted = _convert(slot, text, value, where)
        try:
            setattr(msg, name, converted)
        except (AssertionError, TypeError, ValueError) as exc:  # the generated setters' own checks
            raise MessageYamlError(f"field {where!r} ({_type_text(text)}): cannot take {value!r}"
                                   + (f" ({exc})" if str(exc) else "")) from None
    return msg


def _type_text(text: str) -> str:
    """``sequence<double, 3>`` -> ``sequence<float64, 3>``: the .msg names of the basic types."""
    return _IDL_NAME.sub(lambda m: _MSG_NAMES[m.group(0)], text)


def _convert(slot: Any, text: str, value: Any, where: str) -> Any:
    if isinstance(slot, AbstractNestedType):
        if not isinstance(value, list):
            raise MessageYamlError(f"field {where!r} ({_type_text(text)}) needs a list, got {value!r}")
        if isinstance(slot, Array) and len(value) != slot.size:
            raise MessageYamlError(f"field {where!r} ({_type_text(text)}) needs exactly {slot.size} items, "
                                   f"got {len(value)}")
        if isinstance(slot, BoundedSequence) and len(value) > slot.maximum_size:
            raise MessageYamlError(f"field {where!r} ({_type_text(text)}) takes at most {slot.maximum_size} "
                                   f"items, got {len(value)}")
        inner = slot.value_type
        return [_convert(inner, _inner_text(inner), v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(slot, NamespacedType):
        return message_from_values(_nested_class(slot), value, where)
    if isinstance(slot, AbstractGenericString):
        if not isinstance(value, str):
            raise MessageYamlError(f"field {where!r} ({text}) needs a string, got {value!r}"
                                   + (" (quote it)" if isinstance(value, bool | int | float) else ""))
        if isinstance(slot, BoundedString | BoundedWString) and len(value) > slot.maximum_size:
            raise MessageYamlError(f"field {where!r} ({text}) takes at most {slot.maximum_size} characters, "
                                   f"got {len(value)}")
        return value
    if isinstance(slot, BasicType):
        return _basic(slot.typename, value, where)
    raise MessageYamlError(f"field {where!r}: type {_type_text(text)} is not supported")


def _inner_text(slot: Any) -> str:
    if isinstance(slot, BasicType):
        return slot.typename
    if isinstance(slot, NamespacedType):
        return "/".join([*list(slot.namespaces)[:1], slot.name])
    return "string"


def _basic(typename: str, value: Any, where: str) -> Any:
    name = _MSG_NAMES.get(typename, typename)
    if typename == "boolean":
        if not isinstance(value, bool):
            raise MessageYamlError(f"field {where!r} ({name}) needs true or false, got {value!r}")
        return value
    if typename in _FLOATS:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise MessageYamlError(f"field {where!r} ({name}) needs a number, got {value!r}")
        number = float(value)
        if typename == "float" and math.isfinite(number) and abs(number) > _FLOAT32_MAX:
            raise MessageYamlError(f"field {where!r} ({name}) is out of range, got {value!r}")
        return number
    if typename == "octet":
        if isinstance(value, bytes) and len(value) == 1:
            return value
        if isinstance(value, str) and len(value) == 1 and ord(value) < 256:
            return value.encode("latin-1")
        if isinstance(value, int) and not isinstance(value, bool) and 0 <= value < 256:
            return bytes([value])
        raise MessageYamlError(f"field {where!r} (byte) needs an integer in [0, 255] or one character, "
                               f"got {value!r}")
    if typename == "wchar":
        if not isinstance(value, str) or len(value) != 1:
            raise MessageYamlError(f"field {where!r} (wchar) needs one character, got {value!r}")
        return value
    bits, signed = (_INT_BITS[typename], True) if typename in _INT_BITS else (_UINT_BITS.get(typename), False)
    if bits is None:
        raise MessageYamlError(f"field {where!r}: type {typename} is not supported")
    if typename == "char" and isinstance(value, str) and len(value) == 1 and ord(value) < 256:
        return ord(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise MessageYamlError(f"field {where!r} ({name}) needs an integer, got {value!r}")
    lo, hi = (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed else (0, 2**bits - 1)
    if not lo <= value <= hi:
        raise MessageYamlError(f"field {where!r} ({name}) needs an integer in [{lo}, {hi}], got {value}")
    return value
