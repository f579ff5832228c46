"""BagWriter: a rosbag2 bag (folder, ``metadata.yaml``, one chunked MCAP file) that
survives its writer being stopped.

- Messages are the serialized CDR bytes as published, on channels with message encoding
  ``cdr``, schemas ``ros2msg`` with the full definition, channel metadata
  ``offered_qos_profiles`` and ``topic_type_hash`` as rosbag2's MCAP plugin writes them.
- The current chunk is closed and handed to the operating system at least every
  ``flush_period`` wall seconds (0.5 s by default; on each write and from
  :meth:`flush_if_due`, which a recorder calls from a timer): after a SIGKILL everything
  but the last ``flush_period`` can still be read, and ``rob1a bag repair`` completes it.
- :meth:`close` writes the summary, the footer and then ``metadata.yaml``; a writer left
  open at interpreter exit is closed by an ``atexit`` hook.
- Run metadata (scene, robot, seed...) goes into an MCAP metadata record named
  ``rob1a_run`` as soon as the bag opens (so a killed bag keeps it) and into
  ``custom_data`` of ``metadata.yaml``.
"""

from __future__ import annotations

import atexit
import os
import time
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from mcap.writer import CompressionType

from rob1a_recording.errors import RecordingError
from rob1a_recording.fast_mcap import FastWriter, StockWriter
from rob1a_interfaces.speed_layers import enabled
from rob1a_recording.rosbag2_metadata import (
    METADATA_FILE, ROS_DISTRO, TopicRecord, bagfile_information, dump_information, dump_qos_profiles,
    write_metadata_yaml,
)

__all__ = ["BagWriter", "RUN_METADATA", "COMPRESSIONS"]

RUN_METADATA = "rob1a_run"
"""Name of the MCAP metadata record holding the run's description."""

COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}

_open_writers: "weakref.WeakSet[BagWriter]" = weakref.WeakSet()
_BATCH = 256  # messages queued before they go into the chunk (a flush writes them at once)


@atexit.register
def _close_open_writers() -> None:
    for writer in list(_open_writers):
        try:
            writer.close()
        except Exception:  # pragma: no cover - best effort at exit
            pass


@dataclass
class _Channel:
    id: int
    record: TopicRecord


class BagWriter:
    """Write one rosbag2 MCAP bag into the folder ``path`` (created; must not hold a bag).

    Use ``add_topic`` once per topic, then ``write`` serialized messages, then ``close``
    (or use the writer as a context manager).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        flush_period: float = 0.5,
        chunk_size: int = 1 << 20,
        compression: str = "zstd",
        run_metadata: Mapping[str, Any] | None = None,
        clock: Callable[[], float] = time.monotonic,
        storage_file: str | os.PathLike[str] | None = None,
        relative_file: str | None = None,
        library: str = "rob1a recorder",
    ) -> None:
        if not flush_period > 0:
            raise RecordingError(f"flush period must be > 0 s, got {flush_period!r}")
        if compression not in COMPRESSIONS:
            raise RecordingError(f"compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}")
        self.path = Path(path)
        self.relative_file = relative_file or f"{self.path.name or 'bag'}_0.mcap"
        if storage_file is None:
            _prepare_folder(self.path)
            storage_file = self.path / self.relative_file
        self.storage_file = Path(storage_file)
        self.flush_period = float(flush_period)
        self._clock = clock
        self.run_metadata = {str(k): str(v) for k, v in (run_metadata or {}).items()}
        try:
            self._stream = open(self.storage_file, "xb")
        except FileExistsError:
            raise RecordingError(f"{self.storage_file}: exists already, not overwriting") from None
        except OSError as exc:
            raise RecordingError(f"{self.storage_file}: cannot create ({exc.strerror})") from None
        # Speed layer "fast_writer": the same bytes as the stock writer, batched.
        writer_class = FastWriter if enabled("fast_writer") else StockWriter
        self._writer = writer_class(self._stream, chunk_size=chunk_size, compression=COMPRESSIONS[compression])
        self._writer.start(profile="ros2", library=library)
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, _Channel] = {}
        self._by_id: dict[int, _Channel] = {}
        self._queue: list[tuple[int, int, bytes, int]] = []
        self._unflushed = 0
        self._last_flush = clock()
        self.closed = False
        self.flushes = 0
        if self.run_metadata:
            self._writer.add_metadata(RUN_METADATA, self.run_metadata)
        self._stream.flush()
        _open_writers.add(self)

    # -- topics and messages ------------------------------------------------------------

    def add_topic(
        self,
        topic: str,
        msgtype: str,
        *,
        msgdef: str,
        type_hash: str = "",
        offered_qos_profiles: Iterable[Mapping[str, Any]] = (),
        serialization_format: str = "cdr",
    ) -> int:
        """Register a topic (once) and return its channel id for :meth:`write`."""
        self._check_open()
        if topic in self._channels:
            raise RecordingError(f"topic {topic!r} was added already")
        schema_id = self._schemas.get(msgtype)
        if schema_id is None:
            schema_id = self._writer.register_schema(name=msgtype, encoding="ros2msg", data=msgdef.encode())
            self._schemas[msgtype] = schema_id
        profiles = [dict(p) for p in offered_qos_profiles]
        metadata = {"offered_qos_profiles": dump_qos_profiles(profiles), "topic_type_hash": type_hash}
        channel_id = self._writer.register_channel(topic=topic, message_encoding=serialization_format,
                                                   schema_id=schema_id, metadata=metadata)
        channel = _Channel(channel_id, TopicRecord(topic, msgtype, type_hash, profiles, serialization_format))
        self._channels[topic] = channel
        self._by_id[channel_id] = channel
        return channel_id

    def write(self, channel_id: int, log_time_ns: int, data: bytes, *, publish_time_ns: int | None = None) -> None:
        """Append one serialized message; closes the chunk when ``flush_period`` has passed."""
        if self.closed:
            return
        # Queued and written in batches: the recorder calls this for every message of the
        # run, and one loop over many costs less than the calls one by one. The queue goes
        # into the chunk before every flush, so what a flush guarantees is unchanged.
        self._queue.append((channel_id, log_time_ns, data, log_time_ns if publish_time_ns is None else publish_time_ns))
        self._after_queueing()

    def write_grouped(self, log_time_ns: int, groups: Iterable[tuple[int, Sequence[bytes]]]) -> None:
        """Messages received together, all logged at ``log_time_ns``: ``(channel id, the
        channel's messages in order)`` pairs; what the recorder hands over at each /clock.
        They are in the chunk when this returns (the lists may be reused then)."""
        if self.closed:
            return
        groups = [(channel_id, items) for channel_id, items in groups if items]
        if not groups:
            return
        unknown = {channel_id for channel_id, _ in groups} - self._by_id.keys()
        if unknown:
            raise RecordingError(f"bag {self.path}: no channel {sorted(unknown)} (add_topic first)")
        self._write_queued()  # what came before goes first
        self._unflushed += self._writer.add_grouped(log_time_ns, groups)
        if self._clock() - self._last_flush >= self.flush_period:
            self.flush()

    def _after_queueing(self) -> None:
        if len(self._queue) >= _BATCH:
            self._write_queued()
        if self._clock() - self._last_flush >= self.flush_period:
            self.flush()

    def _write_queued(self) -> None:
        queue, self._queue = self._queue, []
        if not queue:
            return
        by_id = self._by_id
        unknown = {row[0] for row in queue} - by_id.keys()
        if unknown:
            raise RecordingError(f"bag {self.path}: no channel {sorted(unknown)} (add_topic first)")
        self._writer.add_messages(queue)
        self._unflushed += len(queue)

    # Counts and times come from the MCAP writer's own statistics (what its summary says).

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        self._write_queued()
        return self._writer.statistics.message_count

    @property
    def start_ns(self) -> int | None:
        """Log time (ns) of the earliest message written, None before the first."""
        self._write_queued()
        stats = self._writer.statistics
        return stats.message_start_time if stats.message_count else None

    @property
    def end_ns(self) -> int | None:
        """Log time (ns) of the latest message written, None before the first."""
        self._write_queued()
        stats = self._writer.statistics
        return stats.message_end_time if stats.message_count else None

    def add_metadata(self, name: str, data: Mapping[str, Any]) -> None:
        """Write an MCAP metadata record now (kept by a killed bag)."""
        self._check_open()
        values = {str(k): str(v) for k, v in data.items()}
        if name == RUN_METADATA:
            self.run_metadata.update(values)
        self._writer.add_metadata(name, values)
        self._stream.flush()

    def flush_if_due(self) -> bool:
        """Flush when ``flush_period`` has passed since the last one; True if it did."""
        if self.closed or self._clock() - self._last_flush < self.flush_period:
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Close the current chunk and hand everything written to the operating system."""
        if self.closed:
            return
        self._write_queued()
        if self._unflushed:
            self._writer.flush()  # finalizes the chunk and flushes the stream (no fsync)
            self.flushes += 1
            self._unflushed = 0
        self._last_flush = self._clock()

    # -- state ----------------------------------------------------------------------------

    @property
    def topics(self) -> list[TopicRecord]:
        """The topics added so far, with their message counts."""
        self._write_queued()
        counts = self._writer.statistics.channel_message_counts
        for channel in self._channels.values():
            channel.record.message_count = counts.get(channel.id, 0)
        return [c.record for c in self._channels.values()]

    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return {record.name: record.message_count for record in self.topics}

    def information(self) -> dict[str, Any]:
        """The ``rosbag2_bagfile_information`` of what was written so far."""
        self._write_queued()
        return bagfile_information(relative_file=self.relative_file, topics=self.topics,
                                   start_ns=self.start_ns or 0, end_ns=self.end_ns or 0,
                                   custom_data=self.run_metadata)

    def close(self, *, write_metadata: bool = True) -> dict[str, Any] | None:
        """Finish the MCAP file (summary, footer) and write ``metadata.yaml``; idempotent.

        Returns the bagfile information (None when already closed)."""
        if self.closed:
            return None
        self._write_queued()
        self.closed = True
        _open_writers.discard(self)
        info = self.information()
        try:
            self._writer.add_metadata("rosbag2", {"serialized_metadata": dump_information(info),
                                                  "ROS_DISTRO": ROS_DISTRO})
            self._writer.finish()
        finally:
            self._stream.close()
        if write_metadata:
            write_metadata_yaml(self.path, info)
        return info

    def _check_open(self) -> None:
        if self.closed:
            raise RecordingError(f"bag {self.path} is closed")

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _prepare_folder(path: Path) -> None:
    """Create the bag folder; an existing one is fine if it holds no bag yet."""
    if path.exists() and not path.is_dir():
        raise RecordingError(f"{path}: exists and is not a folder")
    if path.is_dir():
        if (path / METADATA_FILE).exists() or any(path.glob("*.mcap")):
            raise RecordingError(f"{path}: holds a bag already, not overwriting (choose another --output)")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RecordingError(f"{path}: cannot create folder ({exc.strerror})") from None
