"""A RecordingTap on a real RecorderNode sees what the bag gets: the same bytes, the same log
times, the same definitions, when the bag gets them; a tap that fails costs the bag nothing.

The bag is read back with the ``mcap`` package only.
"""

from __future__ import annotations

import pytest
from mcap.reader import make_reader
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from ros_helpers import spin_until
from rob1a_recording.bag_reader import locate_bag
from rob1a_recording.recorder_node import RecorderNode, RecorderOptions
from rob1a_recording.recorder_qos import LATCHED_DEPTH
from rob1a_sim.node import SimNode

pytestmark = pytest.mark.ros


class ListTap:
    """Keeps everything it is told."""

    def __init__(self) -> None:
        self.topics: dict[int, tuple[str, str, str, int]] = {}
        self.received: list[tuple[str, int, bytes]] = []

    def topic_added(self, channel, topic, msgtype, msgdef, *, latched):
        self.topics[channel] = (topic, msgtype, msgdef, latched)

    def messages(self, log_time_ns, groups):
        for channel, items in groups:
            self.received.extend((self.topics[channel][0], log_time_ns, data) for data in items)


class BrokenTap:
    def topic_added(self, *args, **kwargs):
        raise RuntimeError("a bug in a tap")

    def messages(self, *args):
        raise RuntimeError("a bug in a tap")


def record(ros_context, folder, taps):
    sim = SimNode(context=ros_context, parameter_overrides=[Parameter("mode", value="fast"),
                                                            Parameter("duration", value=2.0)])
    recorder = RecorderNode(RecorderOptions(output=folder), taps=taps, context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (sim, recorder):
        executor.add_node(node)
    try:
        assert spin_until(executor, lambda: sim.finished, timeout=60.0)
        # No start gate here (a run's recorder is subscribed before the sim starts): wait until
        # the recorder has found the topics the tests look for, the latched scene among them.
        spin_until(executor, lambda: recorder.counts().get("/clock", 0) >= 40
                   and all(recorder.counts().get(t) for t in ("/ground_truth", "/sim/scene", "/wheel_ticks")),
                   timeout=60.0)
        recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
        sim.destroy_node()
    with open(locate_bag(folder).mcap, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        return schemas, [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(log_time_order=False)]


def by_topic(messages):
    out: dict[str, list] = {}
    for topic, log_time, data in messages:
        out.setdefault(topic, []).append((log_time, data))
    return out


def test_a_tap_sees_every_message_the_bag_gets_with_its_log_time_and_definition(ros_context, tmp_path):
    tap = ListTap()
    schemas, recorded = record(ros_context, tmp_path / "bag", [tap])
    assert by_topic(tap.received) == by_topic(recorded)   # per topic: same bytes, same log times, same order
    added = {topic: (msgtype, msgdef, latched) for topic, msgtype, msgdef, latched in tap.topics.values()}
    assert set(added) == set(schemas)
    for topic, (msgtype, msgdef, _) in added.items():
        assert (msgtype, msgdef.encode()) == (schemas[topic].name, schemas[topic].data), topic
    assert added["/ground_truth"][2] == 0            # volatile
    # Transient local: a late subscriber gets a history (discovery does not carry its depth).
    assert added["/sim/scene"][2] == added["/sim/events"][2] == LATCHED_DEPTH


def test_a_tap_that_raises_costs_the_bag_nothing(ros_context, tmp_path):
    _, with_broken = record(ros_context, tmp_path / "broken", [BrokenTap()])
    assert len([m for m in with_broken if m[0] == "/clock"]) >= 40
    assert {"/ground_truth", "/sim/scene", "/wheel_ticks"} <= {m[0] for m in with_broken}
