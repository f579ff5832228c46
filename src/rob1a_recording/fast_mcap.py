"""An ``mcap.writer.Writer`` whose ``add_message`` costs a few microseconds, not twenty.

The stock writer builds a ``Message`` record object and writes it field by field through
six ``struct.pack`` calls and a seek-back for the length, per message; at the stack's rate
(every message of a fast lockstep run) that was a third of the recorder's cost. This
subclass writes the same bytes (opcode, length, channel, sequence, log and publish
times, data) with one ``pack`` and keeps the chunk builder's index and statistics exactly
as the stock ``add_message`` does. ``add_messages`` does the same for a batch (the bag
writer's queue) and ``add_grouped`` for messages of one log time (what the recorder hands
over at each ``/clock``); each chunk's message index is written with one ``pack`` rather
than two calls per message. It relies on mcap 1.6.0's private attributes (the
version is pinned); ``test_recording_fast_mcap.py`` checks the files are byte-identical.

Why a private API (measured, issue 11): 15 messages a tick cost 60 us here against 250 us
through the stock writer's public ``add_message`` (:class:`StockWriter`, the same bytes),
the difference being about 40 % of a whole-stack tick at 114x real time; ``bench/stack.py
--ab`` switches it off (``ROB1A_WITHOUT=fast_writer``) to measure it again.
"""

from __future__ import annotations

import itertools
import struct

from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import Writer

from dataclasses import dataclass, field

__all__ = ["FastWriter", "StockWriter", "WriterStatistics"]

_MESSAGE_OPCODE = 0x05
_HEAD = struct.Struct("<BQHIQQ")   # opcode, record length, channel id, sequence, log time, publish time
_FIELDS = 2 + 4 + 8 + 8


class _FastMessageIndex(MessageIndex):
    """A ``MessageIndex`` that writes its (time, offset) records with one ``pack``."""

    def write(self, stream) -> None:
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write2(self.channel_id)
        stream.write4(len(self.records) * 16)
        stream.write(struct.pack(f"<{2 * len(self.records)}Q", *itertools.chain.from_iterable(self.records)))
        stream.finish_record()


class FastWriter(Writer):
    """Drop-in ``mcap.writer.Writer`` with a fast chunked ``add_message``."""

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        builder = self._Writer__chunk_builder  # type: ignore[attr-defined]
        if builder is None:  # unchunked files: the stock path
            super().add_message(channel_id, log_time, data, publish_time, sequence)
            return
        stats = self._Writer__statistics  # type: ignore[attr-defined]
        stats.channel_message_counts[channel_id] += 1
        self._close_part(stats, builder, log_time, log_time, 1)
        buffer = builder.record_writer._buffer
        index = builder.message_indices.get(channel_id)
        if not index:
            index = builder.message_indices[channel_id] = _FastMessageIndex(channel_id=channel_id, records=[])
        index.records.append((log_time, buffer.tell()))
        buffer.write(_HEAD.pack(_MESSAGE_OPCODE, _FIELDS + len(data), channel_id, sequence, log_time, publish_time))
        buffer.write(data)
        if buffer.tell() > self._Writer__chunk_size:  # type: ignore[attr-defined]
            self._Writer__finalize_chunk()  # type: ignore[attr-defined]

    def add_messages(self, messages) -> None:
        """``add_message`` for each ``(channel_id, log_time, data, publish_time)`` in order
        (sequence 0): the same bytes, index and statistics, each chunk's share written
        with one ``join`` and its bookkeeping done a pass at a time."""
        builder = self._Writer__chunk_builder  # type: ignore[attr-defined]
        if builder is None:
            for channel_id, log_time, data, publish_time in messages:
                super().add_message(channel_id, log_time, data, publish_time, 0)
            return
        stats = self._Writer__statistics  # type: ignore[attr-defined]
        chunk_size = self._Writer__chunk_size  # type: ignore[attr-defined]
        pack, head = _HEAD.pack, _HEAD.size
        total, i = len(messages), 0
        while i < total:
            buffer = builder.record_writer._buffer
            # The stock writer closes the chunk right after the message that takes it past
            # chunk_size: find that message first.
            position = buffer.tell()
            offsets = []
            j = i
            while j < total:
                offsets.append(position)
                position += head + len(messages[j][2])
                j += 1
                if position > chunk_size:
                    break
            part = messages[i:j] if i or j < total else messages
            buffer.write(b"".join([piece for channel_id, log_time, data, publish_time in part for piece in
                                   (pack(_MESSAGE_OPCODE, _FIELDS + len(data), channel_id, 0, log_time, publish_time),
                                    data)]))
            indices = builder.message_indices
            counts = stats.channel_message_counts
            for (channel_id, log_time, _, _), offset in zip(part, offsets):
                index = indices.get(channel_id)
                if not index:
                    index = indices[channel_id] = _FastMessageIndex(channel_id=channel_id, records=[])
                index.records.append((log_time, offset))
                counts[channel_id] += 1
            times = [row[1] for row in part]
            self._close_part(stats, builder, min(times), max(times), len(part))
            if position > chunk_size:
                self._Writer__finalize_chunk()  # type: ignore[attr-defined]
                builder = self._Writer__chunk_builder  # type: ignore[attr-defined]
            i = j

    @property
    def statistics(self):
        """The statistics the summary will hold (message count and times, per channel counts)."""
        return self._Writer__statistics  # type: ignore[attr-defined]

    def add_grouped(self, log_time: int, groups) -> int:
        """Messages that share one log (and publish) time, as ``(channel_id, [data, ...])``
        pairs, written channel after channel in order; the bytes ``add_message`` would
        write for each. Returns how many were written."""
        builder = self._Writer__chunk_builder  # type: ignore[attr-defined]
        if builder is None:
            count = 0
            for channel_id, items in groups:
                for data in items:
                    super().add_message(channel_id, log_time, data, log_time, 0)
                    count += 1
            return count
        stats = self._Writer__statistics  # type: ignore[attr-defined]
        chunk_size = self._Writer__chunk_size  # type: ignore[attr-defined]
        pack, head = _HEAD.pack, _HEAD.size
        counts = stats.channel_message_counts
        buffer = builder.record_writer._buffer
        position = buffer.tell()
        parts: list[bytes] = []
        in_chunk = 0   # messages of this call in the current chunk
        total = 0
        for channel_id, items in groups:
            index = builder.message_indices.get(channel_id)
            if not index:
                index = builder.message_indices[channel_id] = _FastMessageIndex(channel_id=channel_id, records=[])
            records = index.records
            for data in items:
                size = len(data)
                if records is None:  # the first of this channel's messages in a new chunk
                    index = builder.message_indices[channel_id] = _FastMessageIndex(channel_id=channel_id,
                                                                                     records=[])
                    records = index.records
                records.append((log_time, position))
                parts += (pack(_MESSAGE_OPCODE, _FIELDS + size, channel_id, 0, log_time, log_time), data)
                position += head + size
                in_chunk += 1
                if position > chunk_size:  # the stock writer closes the chunk right after this one
                    buffer.write(b"".join(parts))
                    parts.clear()
                    self._close_part(stats, builder, log_time, log_time, in_chunk)
                    total += in_chunk
                    in_chunk = 0
                    self._Writer__finalize_chunk()  # type: ignore[attr-defined]
                    builder = self._Writer__chunk_builder  # type: ignore[attr-defined]
                    buffer = builder.record_writer._buffer
                    position = buffer.tell()
                    records = None
            counts[channel_id] += len(items)
        if in_chunk:
            buffer.write(b"".join(parts))
            self._close_part(stats, builder, log_time, log_time, in_chunk)
            total += in_chunk
        return total

    @staticmethod
    def _close_part(stats, builder, first: int, last: int, count: int) -> None:
        """The file's and the chunk's times and counts after ``count`` messages logged
        from ``first`` to ``last`` went into the chunk (as ``add_message`` keeps them)."""
        if stats.message_count == 0 or first < stats.message_start_time:
            stats.message_start_time = first
        if last > stats.message_end_time:
            stats.message_end_time = last
        stats.message_count += count
        if builder.num_messages == 0 or first < builder.message_start_time:
            builder.message_start_time = first
        if last > builder.message_end_time:
            builder.message_end_time = last
        builder.num_messages += count


@dataclass
class WriterStatistics:
    """What :class:`StockWriter` counts itself (the names of the MCAP summary's statistics)."""

    message_count: int = 0
    message_start_time: int = 0
    message_end_time: int = 0
    channel_message_counts: dict[int, int] = field(default_factory=dict)


class StockWriter(Writer):
    """The stock ``mcap.writer.Writer`` with the batch calls of :class:`FastWriter` done
    through its public ``add_message``, one message at a time (the public-API path of the
    speed layer "fast_writer"); it counts what the bag writer reads itself."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.statistics = WriterStatistics()

    def _count(self, channel_id: int, log_time: int) -> None:
        stats = self.statistics
        if stats.message_count == 0 or log_time < stats.message_start_time:
            stats.message_start_time = log_time
        stats.message_end_time = max(stats.message_end_time, log_time)
        stats.message_count += 1
        stats.channel_message_counts[channel_id] = stats.channel_message_counts.get(channel_id, 0) + 1

    def add_messages(self, messages) -> None:
        """``add_message`` for each ``(channel_id, log_time, data, publish_time)``."""
        for channel_id, log_time, data, publish_time in messages:
            self.add_message(channel_id, log_time, data, publish_time)
            self._count(channel_id, log_time)

    def add_grouped(self, log_time: int, groups) -> int:
        """``add_message`` for each message of ``(channel_id, [data, ...])`` groups."""
        count = 0
        for channel_id, items in groups:
            for data in items:
                self.add_message(channel_id, log_time, data, log_time)
                self._count(channel_id, log_time)
                count += 1
        return count
