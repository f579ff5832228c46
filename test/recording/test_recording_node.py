"""RecorderNode in process with a real SimNode: what is published is what is in the bag.

The bag is read back with the ``mcap`` package and the ``mcap_ros2`` decoder only.
"""

from __future__ import annotations

import math
import time

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from ros_helpers import LockstepDriver, MessageCounter, spin_until, spin_until_matched, unmatched
from rob1a_recording.bag_reader import locate_bag
from rob1a_recording.recorder_node import LockstepOptions, RecorderNode, RecorderOptions, subscription_qos
from rob1a_recording.run_summary import load_run, summarize_run, write_trajectory_csv
from rob1a_interfaces.ros.params import ParameterError
from rob1a_sim.node import SimNode

pytestmark = pytest.mark.ros

PER_TICK = ("/clock", "/wheel_ticks", "/odom", "/ground_truth", "/heading", "/lockstep/tick")


def params(**values):
    return [Parameter(k, value=v) for k, v in values.items()]


def wait_matched(recorder: RecorderNode, timeout: float = 60.0, others=()) -> None:
    """Block (without spinning, so the sim does not step) until every subscription matched,
    and with ``others`` (the sim, probes) until all their endpoints matched both ways."""
    deadline = time.monotonic() + timeout
    subs = list(recorder._subscriptions_by_topic.values())
    nodes = [recorder, *others]

    def pending() -> list[str]:
        return [s.topic_name for s in subs if s.get_publisher_count() == 0] + (unmatched(nodes) if others else [])

    while time.monotonic() < deadline and pending():
        time.sleep(0.005)
    assert not pending(), f"not matched after {timeout:g} s: {pending()}"


class RawProbe:
    """An independent subscriber that keeps the raw bytes of every message per topic."""

    def __init__(self, ctx, topics_and_types, qos_for) -> None:
        self.node = Node("probe", context=ctx)
        self.got: dict[str, list[bytes]] = {t: [] for t, _ in topics_and_types}
        for topic, cls in topics_and_types:
            self.node.create_subscription(cls, topic, self.got[topic].append, qos_for(topic), raw=True)


def read_back(folder):
    """(schemas by topic, [(topic, log_time, data, decoded)]) through mcap + mcap_ros2 only."""
    with open(locate_bag(folder).mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        schemas = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        messages = [(c.topic, m.log_time, m.data, d)
                    for _, c, m, d in reader.iter_decoded_messages(log_time_order=False)]
    return schemas, messages


def test_round_trip_every_published_message_is_in_the_bag_as_published(ros_context, tmp_path):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState, Range
    from std_msgs.msg import Header

    sim = SimNode(context=ros_context, parameter_overrides=params(mode="fast", duration=5.0))
    recorder = RecorderNode(RecorderOptions(output=tmp_path / "run", run_metadata={"scene": "basic"}),
                            context=ros_context)
    # Constructed after the sim in the same context, the recorder found its topics at once.
    assert {"/clock", "/wheel_ticks", "/sonar/front", "/sim/status"} <= set(recorder.recorded_topics)
    kinds = {"/clock": Clock, "/wheel_ticks": JointState, "/odom": Odometry, "/ground_truth": PoseStamped,
             "/heading": Imu, "/lockstep/tick": Header, "/sonar/front": Range, "/sonar/left": Range}
    probe = RawProbe(ros_context, kinds.items(),
                     lambda t: subscription_qos([p.qos_profile for p in sim.get_publishers_info_by_topic(t)]))
    wait_matched(recorder, others=(sim, probe.node))
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        # Matched is not delivered: DDS hands a transient-local writer's history to a late reader on
        # its own threads, so spin the recorder alone until tick 0's status is in; a sim stepping
        # meanwhile could replace it in its one-deep history first (seen in CI: tick 20 came).
        executor.add_node(recorder)
        assert spin_until(executor, lambda: recorder.counts().get("/sim/status", 0) >= 1, timeout=30.0)
        for node in (sim, probe.node):
            executor.add_node(node)
        assert spin_until(executor, lambda: sim.finished, timeout=30.0)
        spin_until(executor, lambda: all(recorder.counts()[t] >= 100 for t in PER_TICK)
                   and all(len(probe.got[t]) >= recorder.counts()[t] for t in kinds), timeout=60.0)
        ticks = sim.sim.readings.tick
        assert ticks == 100
        counts = recorder.counts()
        info = recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
    assert info["message_count"] == sum(counts.values())

    schemas, messages = read_back(tmp_path / "run")
    by_topic: dict[str, list] = {}
    for topic, log_time, data, decoded in messages:
        by_topic.setdefault(topic, []).append((log_time, data, decoded))
    # Tick 0 was published in the sim's constructor, before the recorder existed: ticks 1..100.
    for topic in PER_TICK:
        assert len(by_topic[topic]) == ticks, topic
    for topic in kinds:
        assert [d for _, d, _ in by_topic[topic]] == probe.got[topic], topic  # the CDR bytes as published
    assert len(by_topic["/sonar/front"]) == 50  # a reading every 100 ms
    # Types, full definitions, and decoding.
    assert schemas["/odom"].name == "nav_msgs/msg/Odometry" and schemas["/odom"].encoding == "ros2msg"
    assert b"MSG: geometry_msgs/PoseWithCovariance" in schemas["/odom"].data
    assert schemas["/clock"].name == "rosgraph_msgs/msg/Clock"
    stamps = [d.clock.sec * 10**9 + d.clock.nanosec for _, _, d in by_topic["/clock"]]
    assert stamps == [i * 50_000_000 for i in range(1, 101)]
    # Log time = the latest /clock received: /clock itself at its own value, and never decreasing.
    assert [t for t, _, _ in by_topic["/clock"]] == stamps
    log_times = [t for _, t, _, _ in messages]
    assert log_times == sorted(log_times)
    truth = by_topic["/ground_truth"][-1][2]
    assert math.isclose(truth.header.stamp.sec + truth.header.stamp.nanosec * 1e-9, 5.0)
    # The latched sim/status (transient local) came with its history: tick 0's status too.
    status = [d for _, _, d in by_topic["/sim/status"]]
    assert {kv.key: kv.value for kv in status[0].values}["tick"] == "0"


def test_recorded_run_summary_csv_and_plot_with_a_collision(ros_context, tmp_path):
    """Drive east into the basic scene's wall: the summary, CSV and plot show the contact."""
    sim = SimNode(context=ros_context, parameter_overrides=params(mode="fast", lockstep=True, seed=1))
    driver = LockstepDriver(ros_context, lambda i: (0.35, 0.0) if i < 240 else (0.0, 0.0))
    recorder = RecorderNode(RecorderOptions(output=tmp_path / "crash",
                                            run_metadata={"scene": "basic", "robot": "rob1a", "seed": 1}),
                            context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (sim, driver.node, recorder):
        executor.add_node(node)
    try:
        assert spin_until(executor, lambda: sim.sim.readings.tick >= 260, timeout=40.0)
        assert sim.sim.readings.collisions >= 1
        recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
    run = load_run(tmp_path / "crash")
    summary = summarize_run(run)
    assert summary["complete"] and summary["scene"] == "basic" and summary["seed"] == "1"
    assert summary["collisions"] == sim.sim.readings.collisions
    assert len(summary["collision_times_s"]) >= 1
    assert summary["distance_m"] > 2.5 and summary["end"]["x"] > 2.8  # at the wall at x = 3 m
    assert 12.0 < summary["sim_duration_s"] <= 13.05
    csv_path = write_trajectory_csv(run, tmp_path / "crash.csv")
    lines = csv_path.read_text().splitlines()
    assert lines[0] == "t,x,y,yaw,odom_x,odom_y,odom_yaw,task_index,task,state"
    assert len(lines) - 1 == len(run.truth)
    from rob1a_recording.plot import plot_run

    png = plot_run(run, tmp_path / "crash.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def test_a_bag_without_run_metadata_takes_its_scene_from_the_sims_description(ros_context, tmp_path):
    """Recorded by hand next to a sim (no ``scene`` metadata): the sim's latched ``sim/scene``
    names the scene, and the plot finds its walls from it."""
    # In a namespace of its own: a latched sim/scene left in the domain by an earlier test's
    # sim cannot reach this bag.
    sim = SimNode(context=ros_context, namespace="by_hand",
                  parameter_overrides=params(mode="fast", scene="lite1", duration=1.0))
    recorder = RecorderNode(RecorderOptions(output=tmp_path / "by_hand",
                                            topics=["sim/scene", "ground_truth", "/clock"]),
                            context=ros_context, namespace="by_hand")
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (sim, recorder):
        executor.add_node(node)
    try:
        assert spin_until(executor, lambda: sim.finished, timeout=20.0)
        # Latched: the recorder gets it whenever its discovery finds the topic.
        assert spin_until(executor, lambda: recorder.counts().get("/by_hand/sim/scene", 0) >= 1, timeout=20.0)
        recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
    run = load_run(tmp_path / "by_hand", namespace="by_hand")
    assert "scene" not in run.run_metadata
    assert summarize_run(run)["scene"] == "lite1"
    from rob1a_recording.plot import load_run_scene

    scene, note = load_run_scene(run)
    assert note == "" and scene is not None and scene.name == "lite1" and len(scene.walls) > 4


def test_records_only_the_given_topics(ros_context, tmp_path):
    sim = SimNode(context=ros_context, parameter_overrides=params(mode="fast", duration=1.0))
    recorder = RecorderNode(RecorderOptions(output=tmp_path / "some", topics=["wheel_ticks", "/clock"]),
                            context=ros_context)
    wait_matched(recorder)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(recorder)
    try:
        assert spin_until(executor, lambda: sim.finished, timeout=20.0)
        spin_until(executor, lambda: recorder.counts().get("/wheel_ticks", 0) >= 20, timeout=60.0)
        recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
    _, messages = read_back(tmp_path / "some")
    assert {t for t, _, _, _ in messages} == {"/wheel_ticks", "/clock"}
    assert sum(t == "/wheel_ticks" for t, _, _, _ in messages) == 20


def gated_run(ros_context, folder):
    """A fast lockstep sim whose recorder holds the first tick until a node named
    late_controller is in the graph with all it publishes recorded."""
    sim = SimNode(context=ros_context, parameter_overrides=params(
        mode="fast", duration=0.5, lockstep=True, lockstep_participants=["recorder"], lockstep_resend=0.02))
    lockstep = LockstepOptions("recorder", wait_for_nodes=["late_controller"])
    recorder = RecorderNode(RecorderOptions(output=folder, lockstep=lockstep), context=ros_context,
                            parameter_overrides=params(lockstep_start_only=False, discovery_period=0.02))
    return sim, recorder


def tick_counter(ros_context, executor) -> MessageCounter:
    """An independent /lockstep/tick subscriber, spun by ``executor``: it sees each tick the sim
    sends, re-sent ones too."""
    from std_msgs.msg import Header

    from rob1a_interfaces.ros import qos

    counter = MessageCounter(ros_context, Header, "/lockstep/tick", qos.LOCKSTEP, node_name="tick_counter")
    executor.add_node(counter.node)
    return counter


def spin_while_held(executor, sim, ticks: MessageCounter, resends: int = 10) -> None:
    """Spin until the sim has sent ``resends`` more ticks (as ``ticks`` counts them) or has
    started: while the run is held, each is tick 0 again, one more chance for the recorder
    to let it start. A wait on what the sim does, not on the wall clock."""
    target = ticks.count + resends
    assert spin_until(executor, lambda: ticks.count >= target or sim.sim.time_ns > 0, timeout=30.0), \
        f"the sim sent {ticks.count - target + resends} of {resends} ticks in 30 s"


def add_late_controller(ros_context, executor) -> Node:
    """The node gated_run's recorder waits for, publishing late/status, spun by ``executor``."""
    from std_msgs.msg import String

    late = Node("late_controller", context=ros_context)
    late.create_publisher(String, "late/status", 10)
    executor.add_node(late)
    return late


def test_a_publisher_that_left_before_the_start_does_not_hold_the_run(ros_context, tmp_path):
    # A node of the domain that publishes, is subscribed to, then goes (a killed run's, say)
    # must not keep the recorder waiting for its match for ever.
    from std_msgs.msg import String

    sim, recorder = gated_run(ros_context, tmp_path / "gone")
    stray = Node("stray_publisher", context=ros_context)
    stray.create_publisher(String, "stray/status", 10)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (sim, recorder, stray):
        executor.add_node(node)
    ticks = tick_counter(ros_context, executor)
    late = None
    try:
        assert spin_until(executor, lambda: "/stray/status" in recorder.recorded_topics, timeout=60.0)
        executor.remove_node(stray)
        stray.destroy_node()
        spin_until_matched(executor, [sim, recorder, ticks.node])
        spin_while_held(executor, sim, ticks)
        assert sim.sim.time_ns == 0   # still held: the awaited node is not there yet
        late = add_late_controller(ros_context, executor)
        assert spin_until(executor, lambda: sim.finished, timeout=20.0)
        recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
        if late is not None:
            late.destroy_node()


def test_a_start_that_waits_long_says_what_it_waits_for(ros_context, tmp_path, monkeypatch, capfd):
    from rob1a_interfaces.lockstep import parse_manifest
    from rob1a_recording import recorder as recorder_module

    # No report until the recorder waits for the awaited node alone (every announced topic
    # recorded, its subscriptions settled): then one is due 0.3 s after it was created.
    monkeypatch.setattr(recorder_module, "START_REPORT_AFTER", 3600.0)
    sim, recorder = gated_run(ros_context, tmp_path / "slow")
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(recorder)
    ticks = tick_counter(ros_context, executor)
    line = "the run has not started after 0.3 s: the recorder waits for node late_controller not discovered"
    said: list[str] = []

    def all_recorded() -> bool:
        announced = parse_manifest(ticks.last.frame_id).topics if ticks.last is not None else ()
        return bool(announced) and all(recorder.counts().get(t, 0) >= 1 for t in announced)

    def reported() -> bool:
        said.append(capfd.readouterr().err)
        return line in "".join(said)

    try:
        assert spin_until(executor, all_recorded, timeout=30.0), recorder.counts()
        spin_while_held(executor, sim, ticks)   # 10 resends, 0.02 s apart: settled (SETTLE_TIME 0.1 s)
        monkeypatch.setattr(recorder_module, "START_REPORT_AFTER", 0.3)
        assert spin_until(executor, reported, timeout=30.0), "".join(said)
        spin_while_held(executor, sim, ticks)   # ten more held ticks: ten chances to say it again
        assert sim.sim.time_ns == 0
    finally:
        executor.shutdown()
        recorder.close()
        recorder.destroy_node()
        sim.destroy_node()
    err = "".join(said) + capfd.readouterr().err
    assert err.count(line) == 1, err   # said once


def test_lockstep_recorder_starts_the_run_only_once_the_awaited_nodes_are_recorded(ros_context, tmp_path):
    # Across processes a controller may be discovered after the sim: the recorder holds
    # the first tick until every node it waits for is there, with all it publishes.

    sim, recorder = gated_run(ros_context, tmp_path / "gate")
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(sim)
    executor.add_node(recorder)
    ticks = tick_counter(ros_context, executor)
    late = None
    try:
        spin_until_matched(executor, [sim, recorder, ticks.node])
        spin_while_held(executor, sim, ticks)
        assert sim.sim.time_ns == 0  # tick 0 held: the awaited node is not there yet
        late = add_late_controller(ros_context, executor)
        assert spin_until(executor, lambda: sim.finished, timeout=20.0)
        assert "/late/status" in recorder.recorded_topics
        recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
        if late is not None:
            late.destroy_node()


@pytest.mark.parametrize("values, message", [
    ({"wait_for_nodes": ["two words"]}, "parameter 'wait_for_nodes': must be node names (letters, digits, _), "
                                         "got 'two words'"),
    ({"flush_period": 5.0}, "parameter 'flush_period': must be a number in [0.01, 1], got 5.0"),
    ({"compression": "gzip"}, "parameter 'compression': must be one of zstd, lz4, none, got 'gzip'"),
    ({"topics": ["/a"], "all": True}, "parameters 'all' and 'topics'"),
    ({"all": False}, "all:=false needs the list of topics"),
    ({"run_metadata": ["scene"]}, "parameter 'run_metadata': entries must be key=value, got 'scene'"),
])
def test_bad_parameters_are_one_clear_error(ros_context, tmp_path, values, message):
    with pytest.raises(ParameterError) as err:
        RecorderNode(context=ros_context, parameter_overrides=params(output=str(tmp_path / "x"), **values))
    assert message in str(err.value)


def test_a_sim_started_by_hand_waits_for_its_recorder_so_the_bag_starts_at_tick_0(ros_context, tmp_path):
    """A realtime sim without lockstep, told to wait for a recorder (lockstep_start_participants),
    holds tick 0 until ``rob1a record``'s recorder listens: the bag's first true pose is t = 0."""
    from rob1a_recording import load_run
    from rob1a_recording.recorder_node import RecorderNode
    from rob1a_sim.node import SimNode
    from rclpy.parameter import Parameter
    from rob1a_interfaces.ros.entry import events_executor

    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("mode", value="realtime"), Parameter("real_time_factor", value=4.0),
        Parameter("lockstep_start_participants", value=["recorder"]), Parameter("lockstep_resend", value=0.05)])
    executor = events_executor(context=ros_context)
    executor.add_node(sim)
    # Five realtime ticks due and not taken (or the start that should not have happened).
    assert spin_until(executor, lambda: sim.stalls >= 5 or sim.sim.time > 0.0, timeout=30.0)
    assert sim.sim.time == 0.0 and sim.stalls > 0            # held at tick 0: nobody records yet
    recorder = RecorderNode(RecorderOptions(output=tmp_path / "bag", lockstep=LockstepOptions("recorder")),
                            context=ros_context)
    executor.add_node(recorder)
    try:
        assert spin_until(executor, lambda: sim.sim.time >= 1.0, timeout=20.0)
    finally:
        recorder.close()
        executor.shutdown()
        recorder.destroy_node()
        sim.destroy_node()
    run = load_run(tmp_path / "bag")
    assert run.truth and run.truth[0].t == 0.0 and run.truth[0].x == 0.0
