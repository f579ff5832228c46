"""``rob1a bag repair``: make a bag whose recorder was killed complete again.

A killed recorder leaves an MCAP file without summary and footer, and no
``metadata.yaml``. Repair reads every complete record of the file (all chunks that reached
the disk), writes them, unchanged (same bytes, log and publish times, order), into a new
MCAP file with summary and footer, replaces the old file with it only once the new one is
written, and writes ``metadata.yaml``. A bag that only lacks ``metadata.yaml`` gets one
from its MCAP summary.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Channel, Message, Metadata, Schema

from rob1a_recording.bag_reader import ScanState, locate_bag, read_bag_info, scan_records
from rob1a_recording.bag_writer import BagWriter
from rob1a_recording.errors import BagError
from rob1a_recording.rosbag2_metadata import (
    TopicRecord, bagfile_information, load_qos_profiles, write_metadata_yaml,
)

__all__ = ["RepairReport", "repair_bag"]


@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair_bag` did."""

    folder: Path
    mcap: Path
    action: str  # "none" (already complete), "metadata" (wrote metadata.yaml), "rewritten"
    message_count: int
    dropped_bytes: int
    problem: str | None
    metadata_skipped: str | None = None   # why metadata.yaml was not written, if it was not

    def describe(self) -> str:
        text = self._what()
        if self.metadata_skipped:
            text = text.replace("; wrote metadata.yaml", "") + f"; no metadata.yaml written ({self.metadata_skipped})"
        return text

    def _what(self) -> str:
        if self.action == "none":
            return f"{self.folder}: complete already ({self.message_count} messages), nothing to repair"
        if self.action == "metadata":
            return f"{self.folder}: wrote metadata.yaml from the MCAP summary ({self.message_count} messages)"
        return (f"{self.folder}: repaired {self.mcap.name}: kept {self.message_count} messages, "
                f"dropped an unreadable tail of {self.dropped_bytes} bytes ({self.problem}); wrote metadata.yaml")


def repair_bag(path: str | os.PathLike[str]) -> RepairReport:
    """Repair the bag at ``path`` (folder or .mcap file); raises BagError if it is no bag."""
    loc = locate_bag(path)
    info = read_bag_info(path)
    skip = _metadata_not_ours(loc.folder, loc.mcap)
    if info.complete:
        if info.has_metadata_yaml or skip:
            return RepairReport(loc.folder, loc.mcap, "none", info.message_count, 0, None, skip)
        topics = [TopicRecord(t.name, t.type, t.type_hash, load_qos_profiles(t.offered_qos_profiles),
                              t.serialization_format, t.message_count) for t in info.topics]
        write_metadata_yaml(loc.folder, bagfile_information(
            relative_file=loc.mcap.name, topics=topics, start_ns=info.start_ns, end_ns=info.end_ns,
            custom_data=info.run_metadata))
        return RepairReport(loc.folder, loc.mcap, "metadata", info.message_count, 0, None)

    tmp = loc.mcap.with_name(loc.mcap.name + ".repairing")
    if tmp.exists():
        tmp.unlink()
    state = ScanState()
    writer = BagWriter(loc.folder, storage_file=tmp, relative_file=loc.mcap.name,
                       flush_period=3600.0, library="rob1a bag repair")
    try:
        schemas: dict[int, Schema] = {}
        channel_ids: dict[int, int] = {}
        for rec in scan_records(loc.mcap, state):
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                if rec.id in channel_ids:
                    continue
                schema = schemas.get(rec.schema_id)
                if schema is None:
                    raise BagError(f"{loc.mcap}: channel {rec.topic} refers to a missing schema {rec.schema_id}")
                channel_ids[rec.id] = writer.add_topic(
                    rec.topic, schema.name, msgdef=schema.data.decode(),
                    type_hash=rec.metadata.get("topic_type_hash", ""),
                    offered_qos_profiles=load_qos_profiles(rec.metadata.get("offered_qos_profiles", "")),
                    serialization_format=rec.message_encoding)
            elif isinstance(rec, Message):
                channel = channel_ids.get(rec.channel_id)
                if channel is not None:
                    writer.write(channel, rec.log_time, rec.data, publish_time_ns=rec.publish_time)
            elif isinstance(rec, Metadata) and rec.name != "rosbag2":
                writer.add_metadata(rec.name, rec.metadata)
        info_out = writer.close(write_metadata=False)
    except BaseException:
        writer.close(write_metadata=False)
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, loc.mcap)
    assert info_out is not None
    if not skip:
        write_metadata_yaml(loc.folder, info_out)
    dropped = info.file_size - state.readable_bytes
    return RepairReport(loc.folder, loc.mcap, "rewritten", writer.message_count, dropped, state.problem, skip)


def _metadata_not_ours(folder: Path, mcap: Path) -> str | None:
    """Why ``folder/metadata.yaml`` must not describe ``mcap`` (a loose file among other
    bags' files), or None when the folder is this file's bag."""
    others = sorted(p.name for p in folder.glob("*.mcap") if p.name != mcap.name)
    if not others:
        return None
    try:
        if locate_bag(folder).mcap.resolve() == mcap.resolve():
            return None  # the folder's metadata.yaml names this file
    except BagError:
        pass
    return f"{folder} also holds {', '.join(others[:3])}{' ...' if len(others) > 3 else ''}"
