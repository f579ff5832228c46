"""ROS 2 message definitions (``ros2msg`` text with dependencies) and type hashes.

rosbag2 stores, for every message type, the full ``.msg`` definition followed by each
type it depends on, separated by a line of 80 ``=`` and a ``MSG: pkg/Name`` line; readers
(``ros2 bag``, Foxglove, PlotJuggler, ``mcap_ros2``) decode the CDR bytes from that text
alone. The definitions come from rosbags' Jazzy type store; a type it does not know (a
custom interface) is described from the generated Python class instead.
"""

from __future__ import annotations

import re
from functools import lru_cache
from typing import Any

__all__ = ["definition_from_class", "message_definition"]

SEPARATOR = "=" * 80

_IDL_PRIMITIVES = {
    "boolean": "bool", "octet": "byte", "char": "char", "float": "float32", "double": "float64",
    "long double": "float64", "int8": "int8", "uint8": "uint8", "int16": "int16", "uint16": "uint16",
    "int32": "int32", "uint32": "uint32", "int64": "int64", "uint64": "uint64", "string": "string",
    "wstring": "wstring",
}


@lru_cache(maxsize=1)
def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def message_definition(msgtype: str, msg_class: Any = None) -> tuple[str, str]:
    """(``ros2msg`` definition text, ``RIHS01_...`` hash or "") of ``pkg/msg/Name``.

    Raises KeyError when the type store does not know the type and no class is given.
    """
    store = _typestore()
    if msgtype in store.fielddefs:
        text, _ = store.generate_msgdef(msgtype, ros_version=2)
        return text, store.hash_rihs01(msgtype)
    if msg_class is None:
        raise KeyError(f"unknown message type {msgtype!r}")
    return definition_from_class(msg_class), ""


def _constants(cls: Any) -> dict[str, Any]:
    """A generated message class's constants, by the public door: rosidl's metaclass lists
    them in ``__prepare__`` (the class namespace hook), next to each field default it also
    lists as ``<FIELD>__DEFAULT``, which is left out here."""
    listed = type(cls).__prepare__(cls.__name__, ())
    fields = {name.upper() for name in cls.get_fields_and_field_types()}
    return {key: value for key, value in listed.items()
            if not (key.endswith("__DEFAULT") and key[:-len("__DEFAULT")] in fields)}


def definition_from_class(msg_class: Any) -> str:
    """The ``ros2msg`` text (with dependencies) of a generated rosidl Python message class."""
    import importlib

    seen: list[str] = []
    texts: dict[str, str] = {}

    def visit(cls: Any, name: str) -> None:
        if name in texts:
            return
        texts[name] = ""  # placeholder against cycles
        seen.append(name)  # pre-order, as rosbag2 and rosbags list dependencies
        lines = []
        nested_types = []
        constants = _constants(cls)
        for field_type, value in _constant_lines(cls, constants):
            lines.append(f"{field_type} {value}")
        for field, idl in cls.get_fields_and_field_types().items():
            msg_type, nested = _msg_type(idl)
            lines.append(f"{msg_type} {field}")
            if nested is not None:
                nested_types.append(nested)
        texts[name] = "\n".join(lines) + "\n"
        for nested in nested_types:
            pkg, base = nested.split("/")
            module = importlib.import_module(f"{pkg}.msg")
            visit(getattr(module, base), nested)

    top = msg_class.__module__.split(".")[0] + "/" + msg_class.__name__
    visit(msg_class, top)
    parts = [texts[top]]
    for name in seen:
        if name != top:
            parts.append(f"{SEPARATOR}\nMSG: {name}\n{texts[name]}")
    return "".join(parts)


def _constant_lines(cls: Any, constants: dict) -> list[tuple[str, str]]:
    """Constants of a class. The Python class keeps their values but not their declared
    types: bytes become ``byte``, integers ``int64`` (wide enough for any of them)."""
    out = []
    for key, value in constants.items():
        if isinstance(value, bool):
            out.append(("bool", f"{key}={str(value).lower()}"))
        elif isinstance(value, bytes) and len(value) == 1:
            out.append(("byte", f"{key}={value[0]}"))
        elif isinstance(value, int):
            out.append(("int64", f"{key}={value}"))
        elif isinstance(value, float):
            out.append(("float64", f"{key}={value!r}"))
        else:
            out.append(("string", f"{key}={value}"))
    return out


def _msg_type(idl: str) -> tuple[str, str | None]:
    """IDL field type as rosidl writes it (``sequence<double, 3>``) -> .msg type, nested name."""
    m = re.fullmatch(r"sequence<(.+?)(?:, (\d+))?>", idl)
    if m:
        inner, nested = _msg_type(m.group(1))
        return (f"{inner}[<={m.group(2)}]" if m.group(2) else f"{inner}[]"), nested
    m = re.fullmatch(r"(.+)\[(\d+)\]", idl)
    if m:
        inner, nested = _msg_type(m.group(1))
        return f"{inner}[{m.group(2)}]", nested
    m = re.fullmatch(r"(w?string)<=(\d+)", idl)
    if m:
        return f"{m.group(1)}<={m.group(2)}", None
    if idl in _IDL_PRIMITIVES:
        return _IDL_PRIMITIVES[idl], None
    return idl, idl  # pkg/Name
