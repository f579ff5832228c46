"""Reading rosbag2 MCAP bags, complete or cut short by a kill, independently of the writer.

Complete files are read through ``mcap``'s seeking reader (summary, chunk indexes); a file
without footer (its recorder was killed) is read linearly, record by record, up to the last
complete record: every chunk that reached the disk is readable. Messages are decoded with
``mcap_ros2``'s decoder from the schema text stored in the file.
"""

from __future__ import annotations

import io
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

import yaml
from mcap.data_stream import ReadDataStream
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Header, Message, MessageIndex, Metadata, Schema
from mcap.stream_reader import breakup_chunk, get_chunk_data_stream
from mcap.summary import Summary
from mcap_ros2.decoder import DecoderFactory

from rob1a_recording.errors import BagError
from rob1a_recording.rosbag2_metadata import SAFE_LOADER

__all__ = [
    "BagInfo", "BagLocation", "BagMessage", "TopicInfo", "locate_bag", "read_bag_info", "read_messages",
    "scan_records",
]

MAGIC = b"\x89MCAP0\r\n"
RUN_METADATA = "rob1a_run"  # same name as the writer's record (kept apart on purpose)


@dataclass(frozen=True)
class BagLocation:
    """Where a bag's files are."""

    folder: Path
    mcap: Path
    metadata_yaml: Path | None  # None when the folder has no metadata.yaml (killed run)


@dataclass
class TopicInfo:
    """One topic (MCAP channel) of a bag."""

    name: str
    type: str
    message_count: int
    channel_id: int
    offered_qos_profiles: str = ""
    type_hash: str = ""
    serialization_format: str = "cdr"


@dataclass
class BagInfo:
    """What ``rob1a bag info`` shows."""

    location: BagLocation
    complete: bool  # MCAP summary and footer present
    file_size: int
    readable_bytes: int
    problem: str | None
    start_ns: int
    end_ns: int
    message_count: int
    chunk_count: int
    topics: list[TopicInfo] = field(default_factory=list)
    run_metadata: dict[str, str] = field(default_factory=dict)
    library: str = ""
    compression: str = ""

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns) if self.message_count else 0

    @property
    def has_metadata_yaml(self) -> bool:
        return self.location.metadata_yaml is not None

    @property
    def intact(self) -> bool:
        """A finished bag: MCAP footer and summary, and metadata.yaml."""
        return self.complete and self.has_metadata_yaml


@dataclass
class BagMessage:
    """One recorded message: raw CDR bytes, and the decoded message when asked for."""

    topic: str
    msgtype: str
    log_time: int
    publish_time: int
    data: bytes
    message: Any = None


def locate_bag(path: str | os.PathLike[str]) -> BagLocation:
    """Find the MCAP file of a bag folder (or of an ``.mcap`` path); raises BagError."""
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p}: no such bag (folder or .mcap file)")
    if p.is_file():
        if p.suffix != ".mcap":
            raise BagError(f"{p}: not a bag (give the bag folder or its .mcap file)")
        folder = p.parent
        meta = folder / "metadata.yaml"
        return BagLocation(folder, p, meta if meta.is_file() else None)
    meta = p / "metadata.yaml"
    if meta.is_file():
        info = _load_metadata_yaml(meta)
        storage = info.get("storage_identifier", "")
        if storage and storage != "mcap":
            raise BagError(f"{meta}: storage {storage!r} is not supported (only mcap bags)")
        files = info.get("relative_file_paths") or []
        if len(files) > 1:
            raise BagError(f"{meta}: split bags ({len(files)} files) are not supported")
        if files:
            mcap = p / str(files[0])
            if not mcap.is_file():
                raise BagError(f"{meta}: lists {files[0]!r}, which is not in {p}")
            return BagLocation(p, mcap, meta)
    mcaps = sorted(p.glob("*.mcap"))
    if not mcaps:
        raise BagError(f"{p}: not a bag (no metadata.yaml and no .mcap file in it)")
    if len(mcaps) > 1:
        raise BagError(f"{p}: holds {len(mcaps)} .mcap files and no metadata.yaml naming one")
    return BagLocation(p, mcaps[0], meta if meta.is_file() else None)


def _load_metadata_yaml(meta: Path) -> dict[str, Any]:
    try:
        data = yaml.load(meta.read_text(encoding="utf-8"), Loader=SAFE_LOADER)  # noqa: S506 - a safe loader
    except (OSError, yaml.YAMLError) as exc:
        raise BagError(f"{meta}: unreadable metadata.yaml ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("rosbag2_bagfile_information"), dict):
        raise BagError(f"{meta}: not a rosbag2 metadata.yaml (no rosbag2_bagfile_information)")
    return data["rosbag2_bagfile_information"]


# -- linear scan (works on files cut short) ---------------------------------------------

@dataclass
class ScanState:
    """Where a linear scan stopped and why."""

    readable_bytes: int = 0
    problem: str | None = None
    data_end: bool = False
    chunks: int = 0
    header: Header | None = None


def _check_magic(f: io.BufferedIOBase, mcap: Path) -> None:
    magic = f.read(len(MAGIC))
    if magic != MAGIC:
        raise BagError(f"{mcap}: not an MCAP file (bad magic bytes)")


def scan_records(mcap: Path, state: ScanState) -> Iterator[Schema | Channel | Message | Metadata]:
    """Yield the data section's Schema, Channel, Message and Metadata records in file order
    (chunks opened), up to the first incomplete or unreadable record; ``state`` says where
    and why the scan stopped."""
    size = mcap.stat().st_size
    with open(mcap, "rb") as f:
        _check_magic(f, mcap)
        pos = len(MAGIC)
        state.readable_bytes = pos
        while True:
            head = f.read(9)
            if not head:
                state.problem = f"ends at byte {pos} without summary and footer"
                return
            if len(head) < 9:
                state.problem = f"cut short inside a record header at byte {pos}"
                return
            opcode, length = struct.unpack("<BQ", head)
            name = _opcode_name(opcode)
            if pos + 9 + length > size:
                state.problem = (f"cut short inside a {name} record at byte {pos} "
                                 f"({size - pos} of {9 + length} bytes present)")
                return
            body = f.read(length)
            stream = ReadDataStream(io.BytesIO(body))
            try:
                records: list[Any]
                if opcode == Opcode.CHUNK:
                    records = breakup_chunk(Chunk.read(stream), validate_crc=True)
                    state.chunks += 1
                elif opcode == Opcode.MESSAGE:
                    records = [Message.read(stream, length)]
                elif opcode == Opcode.SCHEMA:
                    records = [Schema.read(stream)]
                elif opcode == Opcode.CHANNEL:
                    records = [Channel.read(stream)]
                elif opcode == Opcode.METADATA:
                    records = [Metadata.read(stream)]
                elif opcode == Opcode.HEADER:
                    state.header = Header.read(stream)
                    records = []
                elif opcode in (Opcode.DATA_END, Opcode.FOOTER):
                    state.data_end = True
                    state.readable_bytes = pos + 9 + length
                    return
                else:
                    records = []
            except Exception as exc:  # corrupt content: stop at the last good record
                state.problem = f"unreadable {name} record at byte {pos} ({exc or type(exc).__name__})"
                return
            pos += 9 + length
            state.readable_bytes = pos
            yield from records


def _opcode_name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower()
    except ValueError:
        return f"unknown (opcode {opcode:#x})"


def _is_complete(mcap: Path) -> bool:
    """True when the file ends with a footer and its summary can be read."""
    try:
        with open(mcap, "rb") as f:
            f.seek(0, io.SEEK_END)
            if f.tell() < 2 * len(MAGIC) + 29:
                return False
            f.seek(-len(MAGIC), io.SEEK_END)
            if f.read(len(MAGIC)) != MAGIC:
                return False
            f.seek(0)
            reader = make_reader(f)
            return reader.get_summary() is not None
    except (McapError, OSError, struct.error, ValueError):
        return False


# -- public reading API ---------------------------------------------------------------

def read_bag_info(path: str | os.PathLike[str]) -> BagInfo:
    """Topics, counts, times and state of a bag; works on a killed, unrepaired bag."""
    loc = locate_bag(path)
    size = loc.mcap.stat().st_size
    if _is_complete(loc.mcap):
        return _info_from_summary(loc, size)
    return _info_from_scan(loc, size)


def _info_from_summary(loc: BagLocation, size: int) -> BagInfo:
    with open(loc.mcap, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        assert summary is not None
        stats = summary.statistics
        counts = dict(stats.channel_message_counts) if stats else {}
        topics = [_topic(ch, summary.schemas.get(ch.schema_id), counts.get(ch.id, 0))
                  for ch in summary.channels.values()]
        run: dict[str, str] = {}
        for meta in reader.iter_metadata():
            if meta.name == RUN_METADATA:
                run.update(meta.metadata)
        compression = ",".join(sorted({c.compression or "none" for c in summary.chunk_indexes}))
        return BagInfo(
            location=loc, complete=True, file_size=size, readable_bytes=size, problem=None,
            start_ns=stats.message_start_time if stats else 0, end_ns=stats.message_end_time if stats else 0,
            message_count=stats.message_count if stats else 0, chunk_count=len(summary.chunk_indexes),
            topics=topics, run_metadata=run, library=header.library, compression=compression,
        )


def _info_from_scan(loc: BagLocation, size: int) -> BagInfo:
    state = ScanState()
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    counts: dict[int, int] = {}
    run: dict[str, str] = {}
    start, end, total = None, None, 0
    for rec in scan_records(loc.mcap, state):
        if isinstance(rec, Message):
            counts[rec.channel_id] = counts.get(rec.channel_id, 0) + 1
            total += 1
            start = rec.log_time if start is None else min(start, rec.log_time)
            end = rec.log_time if end is None else max(end, rec.log_time)
        elif isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            channels.setdefault(rec.id, rec)
        elif isinstance(rec, Metadata) and rec.name == RUN_METADATA:
            run.update(rec.metadata)
    topics = [_topic(ch, schemas.get(ch.schema_id), counts.get(ch.id, 0)) for ch in channels.values()]
    problem = state.problem or ("has no summary and footer" if not state.data_end else "summary unreadable")
    return BagInfo(
        location=loc, complete=False, file_size=size, readable_bytes=state.readable_bytes, problem=problem,
        start_ns=start or 0, end_ns=end or 0, message_count=total, chunk_count=state.chunks, topics=topics,
        run_metadata=run, library=state.header.library if state.header else "",
    )


def _topic(ch: Channel, schema: Schema | None, count: int) -> TopicInfo:
    return TopicInfo(
        name=ch.topic, type=schema.name if schema else "", message_count=count, channel_id=ch.id,
        offered_qos_profiles=ch.metadata.get("offered_qos_profiles", ""),
        type_hash=ch.metadata.get("topic_type_hash", ""), serialization_format=ch.message_encoding,
    )


def read_messages(path: str | os.PathLike[str], topics: Iterable[str] | None = None, *,
                  decode: bool = True, decoders: Iterable[McapDecoderFactory] = ()) -> Iterator[BagMessage]:
    """The bag's messages in recorded order, decoded unless ``decode=False``.

    ``topics`` selects topic names (with or without the leading ``/``); ``decoders``: ``mcap``
    decoder factories asked before ``mcap_ros2``'s (the first with a decoder for a schema
    decodes its messages)."""
    loc = locate_bag(path)
    wanted = None if topics is None else {t if t.startswith("/") else "/" + t for t in topics}
    factories: list[McapDecoderFactory] = [*decoders, DecoderFactory()] if decode else []
    if _is_complete(loc.mcap):
        with open(loc.mcap, "rb") as f:
            reader = make_reader(f, decoder_factories=factories)
            summary = reader.get_summary()
            if wanted is not None and summary is not None and _indexed(summary):
                yield from _read_indexed(f, loc.mcap, summary, wanted, factories if decode else None)
                return
            it = (reader.iter_decoded_messages(topics=wanted, log_time_order=False) if decode
                  else ((s, c, m, None) for s, c, m in reader.iter_messages(topics=wanted, log_time_order=False)))
            for schema, channel, msg, decoded in it:
                yield BagMessage(channel.topic, schema.name if schema else "", msg.log_time, msg.publish_time,
                                 msg.data, decoded)
        return
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    by_channel: dict[int, Any] = {}
    for rec in scan_records(loc.mcap, ScanState()):
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            channels.setdefault(rec.id, rec)
        elif isinstance(rec, Message):
            channel = channels.get(rec.channel_id)
            if channel is None or (wanted is not None and channel.topic not in wanted):
                continue
            schema = schemas.get(channel.schema_id)
            decoded = None
            if decode:
                decoder = by_channel.get(channel.id)
                if decoder is None:
                    decoder = by_channel[channel.id] = _decoder(loc.mcap, channel, schema, factories)
                decoded = decoder(rec.data)
            yield BagMessage(channel.topic, schema.name if schema else "", rec.log_time, rec.publish_time,
                             rec.data, decoded)


def _indexed(summary: Summary) -> bool:
    """Every chunk of the file has its message indexes (rosbag2's and our writer's do)."""
    return bool(summary.chunk_indexes) and all(c.message_index_offsets for c in summary.chunk_indexes)


def _read_indexed(f: io.BufferedReader, mcap: Path, summary: Summary, wanted: set[str],
                  factories: list[McapDecoderFactory] | None) -> Iterator[BagMessage]:
    """The ``wanted`` topics' messages, in file order, each chunk's found through its message
    indexes: only their Message records are read (with ``mcap``'s record classes), not the
    chunk's every record as ``mcap``'s reader does. A run summary wants 3 of ~5 messages of
    a tick (ground truth, odometry, /clock): the reading is ~1/4 of it."""
    ids = {cid for cid, ch in summary.channels.items() if ch.topic in wanted}
    decoders: dict[int, Any] = {}
    for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        offsets: list[int] = []
        for cid, at in index.message_index_offsets.items():
            if cid in ids:
                offsets += [offset for _, offset in _read_record(f, at, Opcode.MESSAGE_INDEX, MessageIndex.read).records]
        if not offsets:
            continue
        chunk = _read_record(f, index.chunk_start_offset, Opcode.CHUNK, Chunk.read)
        stream, size = get_chunk_data_stream(chunk)
        data = stream.read(size)
        for offset in sorted(offsets):
            opcode, length = _RECORD_HEAD.unpack_from(data, offset)
            if opcode != Opcode.MESSAGE:
                raise BagError(f"{mcap}: a message index points at a {_opcode_name(opcode)} record")
            msg = Message.read(ReadDataStream(io.BytesIO(data[offset + 9:offset + 9 + length])), length)
            channel = summary.channels[msg.channel_id]
            schema = summary.schemas.get(channel.schema_id)
            decoded = None
            if factories is not None:
                decoder = decoders.get(channel.id)
                if decoder is None:
                    decoder = decoders[channel.id] = _decoder(mcap, channel, schema, factories)
                decoded = decoder(msg.data)
            yield BagMessage(channel.topic, schema.name if schema else "", msg.log_time, msg.publish_time,
                             msg.data, decoded)


_RECORD_HEAD = struct.Struct("<BQ")  # opcode, length


def _read_record(f: io.BufferedReader, at: int, opcode: int, read: Callable[[ReadDataStream], Any]) -> Any:
    f.seek(at)
    head = f.read(9)
    if len(head) < 9 or head[0] != opcode:
        raise BagError(f"{f.name}: no {_opcode_name(opcode)} record at byte {at}, where the summary points")
    return read(ReadDataStream(f))


def _decoder(mcap: Path, channel: Channel, schema: Schema | None,
             factories: list[McapDecoderFactory]) -> Callable[[bytes], Any]:
    for factory in factories:
        decoder = factory.decoder_for(channel.message_encoding, schema)
        if decoder is not None:
            return decoder
    raise BagError(f"{mcap}: no decoder for topic {channel.topic} "
                   f"({channel.message_encoding}, schema {schema.name if schema else None})")
