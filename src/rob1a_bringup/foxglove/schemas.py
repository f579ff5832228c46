"""The ``ros2msg`` schema of a ROS 2 type, as foxglove_bridge and ``ros2 bag`` write it.

The text (the type's ``.msg`` definition, then each type it depends on after a line of 80
``=`` and ``MSG: pkg/Name``) comes from :mod:`rob1a_recording.msgdefs`, the recorder's own
source, so a live channel and a recorded one carry the same schema. Schema name
``pkg/msg/Name``, encoding ``ros2msg``; messages are ``cdr``, the bytes on the wire.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from rob1a_bringup.foxglove.errors import FoxgloveError

__all__ = ["MESSAGE_ENCODING", "SCHEMA_ENCODING", "TopicSchema", "message_class", "topic_schema"]

MESSAGE_ENCODING = "cdr"
SCHEMA_ENCODING = "ros2msg"


@dataclass(frozen=True)
class TopicSchema:
    """A ROS 2 type as a Foxglove channel describes it."""

    name: str        # pkg/msg/Name
    definition: str  # ros2msg text with its dependencies


@lru_cache(maxsize=256)
def topic_schema(msgtype: str) -> TopicSchema:
    """The schema of ``pkg/msg/Name``; a type the type store lacks is read from its generated
    Python class. Raises FoxgloveError when neither knows it."""
    from rob1a_recording.msgdefs import message_definition

    try:
        text, _ = message_definition(msgtype, message_class(msgtype))
    except (KeyError, ValueError, ImportError, AttributeError) as exc:
        raise FoxgloveError(f"type {msgtype}: no message definition ({exc})") from None
    return TopicSchema(msgtype, text)


def message_class(msgtype: str) -> Any:
    """The generated class of ``pkg/msg/Name``, None when it is not installed (the type store may still know it)."""
    try:
        pkg, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
        return None
