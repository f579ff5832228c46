"""rosbag2's ``metadata.yaml`` (version 9, as rosbags and ROS 2 Jazzy write it) and the
per-channel QoS text of rosbag2's MCAP storage plugin.

Shared by the writer and by ``bag repair``; plain data in, YAML out, no rclpy.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

__all__ = [
    "METADATA_FILE", "ROSBAG2_VERSION", "ROS_DISTRO", "SAFE_DUMPER", "SAFE_LOADER", "TopicRecord",
    "bagfile_information",
    "dump_qos_profiles", "load_qos_profiles", "write_metadata_yaml",
]

METADATA_FILE = "metadata.yaml"
ROSBAG2_VERSION = 9
ROS_DISTRO = "jazzy"

SAFE_LOADER: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""PyYAML's safe loader, libyaml's when PyYAML has it: the same constructor, so the same
values, and a run's 23 kB metadata.yaml read in 17 ms instead of 147 (a run folder reads it
several times)."""
SAFE_DUMPER: Any = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
"""The same for writing: the same representer, text identical to ``yaml.safe_dump``'s here
(checked on a run's metadata and QoS texts), 28 ms instead of 218 for that metadata, and
0.4 ms instead of 1.5 for each topic's QoS text as the recorder subscribes."""


@dataclass
class TopicRecord:
    """One topic of a bag: what ``topics_with_message_count`` lists."""

    name: str
    type: str
    type_description_hash: str = ""
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    serialization_format: str = "cdr"
    message_count: int = 0


def dump_qos_profiles(profiles: Iterable[Mapping[str, Any]]) -> str:
    """The ``offered_qos_profiles`` channel metadata text (a YAML list, block style)."""
    items = [dict(p) for p in profiles]
    if not items:
        return ""
    return yaml.dump(items, Dumper=SAFE_DUMPER, default_flow_style=False, sort_keys=False).strip()


def load_qos_profiles(text: str) -> list[dict[str, Any]]:
    """Inverse of :func:`dump_qos_profiles`; bad or empty text gives an empty list."""
    if not text:
        return []
    try:
        data = yaml.load(text, Loader=SAFE_LOADER)  # noqa: S506 - a safe loader
    except yaml.YAMLError:
        return []
    return [dict(d) for d in data if isinstance(d, dict)] if isinstance(data, list) else []


def bagfile_information(
    *,
    relative_file: str,
    topics: Iterable[TopicRecord],
    start_ns: int,
    end_ns: int,
    custom_data: Mapping[str, str] | None = None,
) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a single-file MCAP bag."""
    topics = list(topics)
    count = sum(t.message_count for t in topics)
    if count == 0:
        start_ns = end_ns = 0
    duration = max(0, end_ns - start_ns)
    return {
        "version": ROSBAG2_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start_ns},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": [dict(p) for p in t.offered_qos_profiles],
                    "type_description_hash": t.type_description_hash,
                },
                "message_count": t.message_count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [relative_file],
        "files": [
            {
                "path": relative_file,
                "starting_time": {"nanoseconds_since_epoch": start_ns},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }
        ],
        "custom_data": {str(k): str(v) for k, v in (custom_data or {}).items()},
        "ros_distro": ROS_DISTRO,
    }


def dump_information(info: Mapping[str, Any]) -> str:
    """YAML text of the bagfile information alone (the MCAP ``rosbag2`` metadata record)."""
    return yaml.dump(dict(info), Dumper=SAFE_DUMPER, default_flow_style=False, sort_keys=False)


def write_metadata_yaml(bag_dir: str | os.PathLike[str], info: Mapping[str, Any]) -> Path:
    """Write ``metadata.yaml`` atomically (temporary file, then rename)."""
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_name(METADATA_FILE + ".tmp")
    text = yaml.dump({"rosbag2_bagfile_information": dict(info)}, Dumper=SAFE_DUMPER, default_flow_style=False,
                     sort_keys=False)
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path
