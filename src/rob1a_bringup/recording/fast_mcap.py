"""An ``mcap.writer.Writer`` whose ``add_message`` costs a few microseconds, not twenty.

The stock writer builds a ``Message`` record object and writes it field by field through
six ``struct.pack`` calls and a seek-back for the length, per message; at the stack's rate
(every message of a fast lockstep run) that was a third of the recorder's cost. This
subclass writes the same bytes (opcode, length, channel, sequence, log and publish
times, data) with one ``pack`` and keeps the chunk builder's index and statistics exactly
as the stock ``add_message`` does. It relies on mcap 1.6.0's private attributes (the
version is pinned); ``test_recording_fast_mcap.py`` checks the files are byte-identical.
"""

from __future__ import annotations

import struct

from mcap.records import MessageIndex
from mcap.writer import Writer

__all__ = ["FastWriter"]

_MESSAGE_OPCODE = 0x05
_HEAD = struct.Struct("<BQHIQQ")   # opcode, record length, channel id, sequence, log time, publish time
_FIELDS = 2 + 4 + 8 + 8


class FastWriter(Writer):
    """Drop-in ``mcap.writer.Writer`` with a fast chunked ``add_message``."""

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        builder = self._Writer__chunk_builder  # type: ignore[attr-defined]
        if builder is None:  # unchunked files: the stock path
            super().add_message(channel_id, log_time, data, publish_time, sequence)
            return
        stats = self._Writer__statistics  # type: ignore[attr-defined]
        if stats.message_count == 0:
            stats.message_start_time = log_time
        elif log_time < stats.message_start_time:
            stats.message_start_time = log_time
        if log_time > stats.message_end_time:
            stats.message_end_time = log_time
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1

        if builder.num_messages == 0:
            builder.message_start_time = log_time
        elif log_time < builder.message_start_time:
            builder.message_start_time = log_time
        if log_time > builder.message_end_time:
            builder.message_end_time = log_time
        buffer = builder.record_writer._buffer
        index = builder.message_indices.get(channel_id)
        if not index:
            index = builder.message_indices[channel_id] = MessageIndex(channel_id=channel_id, records=[])
        index.records.append((log_time, buffer.tell()))
        builder.num_messages += 1
        buffer.write(_HEAD.pack(_MESSAGE_OPCODE, _FIELDS + len(data), channel_id, sequence, log_time, publish_time))
        buffer.write(data)
        if buffer.tell() > self._Writer__chunk_size:  # type: ignore[attr-defined]
            self._Writer__finalize_chunk()  # type: ignore[attr-defined]

    def add_messages(self, messages) -> None:
        """``add_message`` for each ``(channel_id, log_time, data, publish_time)`` in order:
        the same bytes, index and statistics, with the per-message work in one loop."""
        builder = self._Writer__chunk_builder  # type: ignore[attr-defined]
        if builder is None:
            for channel_id, log_time, data, publish_time in messages:
                super().add_message(channel_id, log_time, data, publish_time, 0)
            return
        stats = self._Writer__statistics  # type: ignore[attr-defined]
        chunk_size = self._Writer__chunk_size  # type: ignore[attr-defined]
        counts = stats.channel_message_counts
        pack, head_len = _HEAD.pack, _HEAD.size
        buffer = builder.record_writer._buffer
        indices = builder.message_indices
        for channel_id, log_time, data, publish_time in messages:
            if stats.message_count == 0 or log_time < stats.message_start_time:
                stats.message_start_time = log_time
            if log_time > stats.message_end_time:
                stats.message_end_time = log_time
            counts[channel_id] += 1
            stats.message_count += 1
            if builder.num_messages == 0 or log_time < builder.message_start_time:
                builder.message_start_time = log_time
            if log_time > builder.message_end_time:
                builder.message_end_time = log_time
            index = indices.get(channel_id)
            if not index:
                index = indices[channel_id] = MessageIndex(channel_id=channel_id, records=[])
            offset = buffer.tell()
            index.records.append((log_time, offset))
            builder.num_messages += 1
            buffer.write(pack(_MESSAGE_OPCODE, _FIELDS + len(data), channel_id, 0, log_time, publish_time))
            buffer.write(data)
            if offset + head_len + len(data) > chunk_size:
                self._Writer__finalize_chunk()  # type: ignore[attr-defined]
                builder = self._Writer__chunk_builder  # type: ignore[attr-defined]
                buffer = builder.record_writer._buffer
                indices = builder.message_indices
