"""``rob1a bag info``: the text ``ros2 bag info`` prints, plus the bag's state."""

from __future__ import annotations

import datetime as _dt

from rob1a_recording.bag_reader import BagInfo

__all__ = ["format_bag_info"]

_EPOCH_2000_NS = 946_684_800 * 10**9  # earlier stamps are sim time, not dates


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def _time(ns: int) -> str:
    secs = f"{ns // 10**9}.{ns % 10**9:09d}"
    if ns >= _EPOCH_2000_NS:
        date = _dt.datetime.fromtimestamp(ns / 1e9).strftime("%b %d %Y %H:%M:%S")
        return f"{date}.{ns % 10**9:09d} ({secs})"
    return f"{secs} s (sim time)"


def format_bag_info(info: BagInfo) -> str:
    """Multi-line description of a bag, like ``ros2 bag info``."""
    loc = info.location
    lines = [
        f"Files:             {loc.mcap.name}",
        f"Bag size:          {_size(info.file_size)}",
        "Storage id:        mcap",
    ]
    if info.intact:
        lines.append("State:             complete")
    else:
        missing = []
        if not info.complete:
            missing.append("MCAP summary and footer")
        if not info.has_metadata_yaml:
            missing.append("metadata.yaml")
        lines.append(f"State:             INCOMPLETE: no {' and no '.join(missing)} (recorder stopped without "
                     f"closing the bag)")
        if not info.complete:
            lines.append(f"                   readable: {info.readable_bytes} of {info.file_size} bytes; "
                         f"{info.problem}")
        lines.append(f"                   repair with: rob1a bag repair {loc.folder}")
    lines += [
        f"Duration:          {info.duration_ns // 10**9}.{info.duration_ns % 10**9:09d}s",
        f"Start:             {_time(info.start_ns)}",
        f"End:               {_time(info.end_ns)}",
        f"Messages:          {info.message_count}",
        f"Chunks:            {info.chunk_count}" + (f" ({info.compression})" if info.compression else ""),
    ]
    topics = sorted(info.topics, key=lambda t: t.name)
    width = max((len(t.name) for t in topics), default=0)
    twidth = max((len(t.type) for t in topics), default=0)
    for i, t in enumerate(topics):
        head = "Topic information: " if i == 0 else " " * 19
        lines.append(f"{head}Topic: {t.name:<{width}} | Type: {t.type:<{twidth}} | Count: {t.message_count} | "
                     f"Serialization Format: {t.serialization_format}")
    if not topics:
        lines.append("Topic information: (none)")
    if info.run_metadata:
        for i, (k, v) in enumerate(sorted(info.run_metadata.items())):
            head = "Run metadata:      " if i == 0 else " " * 19
            lines.append(f"{head}{k}: {v}")
    return "\n".join(lines)
