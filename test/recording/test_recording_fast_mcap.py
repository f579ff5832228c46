"""FastWriter writes the very bytes the stock mcap Writer writes."""

from __future__ import annotations

import io
import random

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from rob1a_recording.fast_mcap import FastWriter


def write(cls, messages, chunk_size, *, batches=0, sequences=True):
    """The file ``cls`` writes; ``batches``: through ``add_messages`` in that many slices."""
    stream = io.BytesIO()
    w = cls(stream, chunk_size=chunk_size, compression=CompressionType.NONE)
    w.start(profile="ros2", library="test")
    schema = w.register_schema(name="std_msgs/msg/String", encoding="ros2msg", data=b"string data")
    channels = [w.register_channel(topic=f"/t{i}", message_encoding="cdr", schema_id=schema) for i in range(3)]
    if batches:
        rows = [(channels[ch], t, data, t + 1) for ch, t, data in messages]
        half = len(rows) // 2 + 1
        step = max(1, len(rows) // batches)
        for part in (rows[:half], rows[half:]):
            for i in range(0, len(part), step):
                w.add_messages(part[i:i + step])
            if part is not rows[half:]:
                w.flush()
    else:
        for k, (ch, t, data) in enumerate(messages):
            w.add_message(channel_id=channels[ch], log_time=t, data=data, publish_time=t + 1,
                          sequence=k if sequences else 0)
            if k == len(messages) // 2:
                w.flush()
    w.finish()
    return stream.getvalue()


def test_fast_writer_output_is_byte_identical_to_the_stock_writer():
    rng = random.Random(4)
    messages = [(rng.randrange(3), rng.randrange(0, 10**10), bytes(rng.randrange(256) for _ in range(rng.randrange(0, 90))))
                for _ in range(3000)]
    for chunk_size in (1 << 20, 4096):
        stock = write(Writer, messages, chunk_size)
        fast = write(FastWriter, messages, chunk_size)
        assert fast == stock
    reader = make_reader(io.BytesIO(fast))
    got = [(m.log_time, m.data) for _, _, m in reader.iter_messages(log_time_order=False)]
    assert got == [(t, d) for _, t, d in messages]


def test_batches_write_the_bytes_of_one_message_at_a_time():
    rng = random.Random(5)
    messages = [(rng.randrange(3), rng.randrange(0, 10**10), bytes(rng.randrange(256) for _ in range(rng.randrange(0, 90))))
                for _ in range(3000)]
    for chunk_size in (1 << 20, 4096, 100):
        stock = write(Writer, messages, chunk_size, sequences=False)   # the bag writer's sequence is 0
        for batches in (1, 7, 3000):
            assert write(FastWriter, messages, chunk_size, batches=batches) == stock


def test_groups_of_one_log_time_write_the_bytes_of_one_message_at_a_time():
    rng = random.Random(6)
    ticks = []
    for k in range(400):  # a tick: some channels with one or more messages, one log time
        groups = [(ch, [bytes(rng.randrange(256) for _ in range(rng.randrange(0, 60)))
                        for _ in range(rng.randrange(1, 3))]) for ch in range(3) if rng.random() < 0.7]
        ticks.append((k * 50_000_000, groups))
    flat = [(ch, t, data) for t, groups in ticks for ch, items in groups for data in items]
    for chunk_size in (1 << 20, 4096, 100):
        stream = io.BytesIO()
        w = FastWriter(stream, chunk_size=chunk_size, compression=CompressionType.NONE)
        w.start(profile="ros2", library="test")
        schema = w.register_schema(name="std_msgs/msg/String", encoding="ros2msg", data=b"string data")
        channels = [w.register_channel(topic=f"/t{i}", message_encoding="cdr", schema_id=schema) for i in range(3)]
        for t, groups in ticks:
            assert w.add_grouped(t, [(channels[ch], items) for ch, items in groups]) == sum(len(i) for _, i in groups)
        w.finish()
        stock = io.BytesIO()
        s = Writer(stock, chunk_size=chunk_size, compression=CompressionType.NONE)
        s.start(profile="ros2", library="test")
        schema = s.register_schema(name="std_msgs/msg/String", encoding="ros2msg", data=b"string data")
        channels = [s.register_channel(topic=f"/t{i}", message_encoding="cdr", schema_id=schema) for i in range(3)]
        for ch, t, data in flat:
            s.add_message(channel_id=channels[ch], log_time=t, data=data, publish_time=t, sequence=0)
        s.finish()
        assert stream.getvalue() == stock.getvalue()
