"""BagWriter, the independent reader, kill survival and repair, without ROS nodes.

Messages are real CDR (serialized with rclpy's serializer); everything is read back with
the ``mcap`` package + ``mcap_ros2`` decoder and with rosbags' Reader, never with the
writer's code.
"""

from __future__ import annotations

import shutil

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from rob1a_recording.bag_reader import locate_bag, read_bag_info, read_messages
from rob1a_recording.bag_writer import BagWriter
from rob1a_recording.errors import BagError, RecordingError
from rob1a_recording.msgdefs import definition_from_class, message_definition
from rob1a_recording.repair import repair_bag

QOS = [{"history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile",
        "deadline": {"sec": 9223372036, "nsec": 854775807}, "lifespan": {"sec": 9223372036, "nsec": 854775807},
        "liveliness": "automatic", "liveliness_lease_duration": {"sec": 9223372036, "nsec": 854775807},
        "avoid_ros_namespace_conventions": False}]


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def clock_msg(ns: int) -> bytes:
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(ns, 10**9)
    return serialize_message(msg)


def write_run(path, n=200, wall_step=0.01, clock=None):
    """n ticks of /clock and /chatter; returns (writer, [(topic, log_ns, bytes)])."""
    clock = clock or FakeClock()
    writer = BagWriter(path, run_metadata={"scene": "basic", "seed": 3}, clock=clock, flush_period=0.5)
    defs = {t: message_definition(t) for t in ("rosgraph_msgs/msg/Clock", "std_msgs/msg/String")}
    c = writer.add_topic("/clock", "rosgraph_msgs/msg/Clock", msgdef=defs["rosgraph_msgs/msg/Clock"][0],
                         type_hash=defs["rosgraph_msgs/msg/Clock"][1], offered_qos_profiles=QOS)
    s = writer.add_topic("/chatter", "std_msgs/msg/String", msgdef=defs["std_msgs/msg/String"][0],
                         type_hash=defs["std_msgs/msg/String"][1], offered_qos_profiles=QOS)
    written = []
    for i in range(n):
        clock.now = i * wall_step
        ns = i * 50_000_000
        for channel, topic, data in ((s, "/chatter", serialize_message(String(data=f"hello {i}"))),
                                     (c, "/clock", clock_msg(ns))):
            writer.write(channel, ns, data)
            written.append((topic, ns, data))
    return writer, written


def test_round_trip_is_a_rosbag2_mcap_bag_readable_by_mcap_ros2_and_rosbags(tmp_path):
    writer, written = write_run(tmp_path / "run")
    writer.close()
    folder = tmp_path / "run"
    meta = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["run_0.mcap"] and (folder / "run_0.mcap").is_file()
    assert meta["message_count"] == len(written)
    assert meta["custom_data"] == {"scene": "basic", "seed": "3"}
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert topics["/clock"]["message_count"] == 200
    assert topics["/clock"]["topic_metadata"]["offered_qos_profiles"] == QOS
    assert topics["/clock"]["topic_metadata"]["type_description_hash"].startswith("RIHS01_")

    with open(folder / "run_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == len(written)
        assert reader.get_header().profile == "ros2"
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            assert yaml.safe_load(channel.metadata["offered_qos_profiles"]) == QOS
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg"
        got = [(c.topic, m.log_time, m.data, d) for _, c, m, d in reader.iter_decoded_messages(log_time_order=False)]
        assert {m.name for m in reader.iter_metadata()} >= {"rob1a_run", "rosbag2"}
    assert [(t, ns, data) for t, ns, data, _ in got] == written  # same bytes, same order
    assert got[1][3].clock.sec == 0 and got[-2][3].data == "hello 199"
    assert got[-1][3].clock.sec * 10**9 + got[-1][3].clock.nanosec == 199 * 50_000_000

    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(folder) as bag:
        assert bag.message_count == len(written)
        assert {c.topic: c.msgtype for c in bag.connections} == {
            "/clock": "rosgraph_msgs/msg/Clock", "/chatter": "std_msgs/msg/String"}
        msgs = [(c.topic, t, store.deserialize_cdr(raw, c.msgtype)) for c, t, raw in bag.messages()]
    assert len(msgs) == len(written) and msgs[-2][2].data == "hello 199"


def test_some_topics_read_through_the_message_indexes_come_as_mcaps_reader_gives_them(tmp_path):
    """read_messages with topics reads only their records (found by each chunk's message
    indexes): the same messages, bytes, times, order and decoding as mcap's own reader."""
    writer, written = write_run(tmp_path / "run", n=300)
    writer.close()
    assert read_bag_info(tmp_path / "run").chunk_count >= 3
    mcap = locate_bag(tmp_path / "run").mcap
    for topics in (["/clock"], ["chatter"], ["/chatter", "/clock"], ["/nothing"]):
        names = {t if t.startswith("/") else "/" + t for t in topics}
        with open(mcap, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            expected = [(c.topic, m.log_time, m.publish_time, m.data, str(d))
                        for _, c, m, d in reader.iter_decoded_messages(topics=names, log_time_order=False)]
        got = [(m.topic, m.log_time, m.publish_time, m.data, str(m.message)) for m in read_messages(mcap, topics)]
        assert got == expected
        assert [(topic, log_time, data) for topic, log_time, _, data, _ in got] == [w for w in written if w[0] in names]
        raw = [(m.topic, m.log_time, m.data, m.message) for m in read_messages(mcap, topics, decode=False)]
        assert raw == [(t, ns, data, None) for t, ns, data in written if t in names]


def test_a_killed_writer_leaves_every_flushed_chunk_readable_and_repair_completes_it(tmp_path):
    clock = FakeClock()
    writer, written = write_run(tmp_path / "run", n=250, wall_step=0.01, clock=clock)  # 2.49 s of wall time
    # SIGKILL = the file as it is now, on disk, with no close.
    shutil.copytree(tmp_path / "run", tmp_path / "killed")
    writer.close()
    killed = tmp_path / "killed"
    assert not (killed / "metadata.yaml").exists()
    info = read_bag_info(killed)
    assert not info.complete and not info.intact and info.problem
    # Flushed every 0.5 s of (fake) wall time: at most the last 0.5 s is missing.
    lost = len(written) - info.message_count
    assert 0 < lost <= 2 * 51
    assert info.run_metadata == {"scene": "basic", "seed": "3"}
    readable = [(m.topic, m.log_time, m.data) for m in read_messages(killed)]
    assert readable == written[:info.message_count]  # a prefix, in order, bytes intact

    report = repair_bag(killed)
    assert report.action == "rewritten" and report.message_count == info.message_count
    repaired = read_bag_info(killed)
    assert repaired.intact and repaired.message_count == info.message_count
    with open(locate_bag(killed).mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_summary().statistics.message_count == info.message_count
        assert [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(log_time_order=False)] == readable
    from rosbags.rosbag2 import Reader

    with Reader(killed) as bag:
        assert bag.message_count == info.message_count
    assert repair_bag(killed).action == "none"


@pytest.mark.parametrize("cut", [9, 100, 1000, 3000, 7000, -40, -1])
def test_repair_of_a_file_cut_anywhere_keeps_a_prefix(tmp_path, cut):
    writer, written = write_run(tmp_path / "run", n=120, wall_step=0.02)
    writer.close()
    mcap = tmp_path / "run" / "run_0.mcap"
    (tmp_path / "run" / "metadata.yaml").unlink()
    data = mcap.read_bytes()
    mcap.write_bytes(data[:cut])
    info = read_bag_info(tmp_path / "run")
    report = repair_bag(tmp_path / "run")
    after = [(m.topic, m.log_time, m.data) for m in read_messages(tmp_path / "run")]
    assert after == written[:len(after)]
    assert read_bag_info(tmp_path / "run").intact
    assert report.message_count == info.message_count == len(after)


def test_only_metadata_yaml_missing_is_rebuilt_from_the_summary(tmp_path):
    writer, written = write_run(tmp_path / "run", n=10)
    writer.close()
    original = yaml.safe_load((tmp_path / "run" / "metadata.yaml").read_text())
    (tmp_path / "run" / "metadata.yaml").unlink()
    assert not read_bag_info(tmp_path / "run").intact
    assert repair_bag(tmp_path / "run").action == "metadata"
    rebuilt = yaml.safe_load((tmp_path / "run" / "metadata.yaml").read_text())
    assert rebuilt == original


def test_flush_period_bounds_what_a_kill_can_lose(tmp_path):
    clock = FakeClock()
    writer = BagWriter(tmp_path / "run", clock=clock, flush_period=0.5)
    d, h = message_definition("rosgraph_msgs/msg/Clock")
    c = writer.add_topic("/clock", "rosgraph_msgs/msg/Clock", msgdef=d, type_hash=h)
    for i in range(10):
        clock.now = i * 0.1
        writer.write(c, i, clock_msg(i))
    assert read_bag_info(tmp_path / "run").message_count == 6  # flushed when 0.5 s had passed
    clock.now = 1.2
    assert writer.flush_if_due()  # a timer flushes even when no message comes
    assert read_bag_info(tmp_path / "run").message_count == 10
    writer.close()


def test_output_folder_that_holds_a_bag_is_refused(tmp_path):
    write_run(tmp_path / "run", n=1)[0].close()
    with pytest.raises(RecordingError, match="holds a bag already"):
        BagWriter(tmp_path / "run")
    (tmp_path / "empty").mkdir()
    BagWriter(tmp_path / "empty").close()  # an empty folder is fine
    (tmp_path / "file").write_text("x")
    with pytest.raises(RecordingError, match="not a folder"):
        BagWriter(tmp_path / "file")


def test_locate_bag_names_what_is_wrong(tmp_path):
    with pytest.raises(BagError, match="no such bag"):
        locate_bag(tmp_path / "missing")
    with pytest.raises(BagError, match="not a bag"):
        locate_bag(tmp_path)
    (tmp_path / "x.txt").write_text("hello")
    with pytest.raises(BagError, match="not a bag"):
        locate_bag(tmp_path / "x.txt")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "bad.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match="not an MCAP file"):
        read_bag_info(tmp_path / "bad")
    (tmp_path / "sq").mkdir()
    (tmp_path / "sq" / "metadata.yaml").write_text(
        "rosbag2_bagfile_information: {storage_identifier: sqlite3, relative_file_paths: [a.db3]}")
    with pytest.raises(BagError, match="sqlite3"):
        locate_bag(tmp_path / "sq")


def test_definitions_from_python_classes_match_rosbag2s():
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState

    for cls, name in ((Odometry, "nav_msgs/msg/Odometry"), (JointState, "sensor_msgs/msg/JointState")):
        assert definition_from_class(cls) == message_definition(name)[0]
    text, digest = message_definition("sensor_msgs/msg/Range")
    assert text.startswith("uint8 ULTRASOUND=0") and "MSG: std_msgs/Header" in text
    assert digest.startswith("RIHS01_")
