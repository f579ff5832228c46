"""``rob1a record`` in a subprocess, recording a sim in another one: Ctrl-C and SIGTERM give
a complete bag with nothing lost; SIGKILL leaves a bag readable up to its last flushed
chunk (at most ``flush_period`` = 0.5 s wall before the kill), which ``bag repair`` completes.

Both subprocesses inherit the session's ROS_DOMAIN_ID and localhost-only discovery.
"""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from ros_helpers import running_sim, session_env, spin_for
from rob1a_recording.bag_reader import locate_bag, read_bag_info, read_messages
from rob1a_recording.repair import repair_bag

pytestmark = [pytest.mark.ros, pytest.mark.slow]

RTF = 5.0
TICK_NS = 50_000_000
PER_TICK = ("/clock", "/wheel_ticks", "/odom", "/ground_truth", "/heading", "/lockstep/tick")

@pytest.fixture(scope="module")
def sim_process(tmp_path_factory):
    """``rob1a-sim`` in realtime mode x5 in its own process (the session's domain)."""
    with running_sim(tmp_path_factory.mktemp("sim") / "sim.log", "mode:=realtime",
                     f"real_time_factor:={RTF}") as sim:
        yield sim


@pytest.fixture
def clock_probe(ros_context, sim_process):
    """A /clock subscriber in the test process: the sim time the sim has reached."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from rob1a_interfaces.ros import qos

    node = Node("clock_probe", context=ros_context)
    latest = {"ns": None, "arrivals": {}}

    def on_clock(msg):
        latest["ns"] = msg.clock.sec * 10**9 + msg.clock.nanosec
        latest["arrivals"][latest["ns"]] = time.monotonic()
    node.create_subscription(Clock, "/clock", on_clock, qos.SENSOR)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    deadline = time.monotonic() + 20.0
    while latest["ns"] is None and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    assert latest["ns"] is not None, "the sim subprocess publishes no /clock"
    yield executor, latest
    executor.shutdown()
    node.destroy_node()


def start_recorder(bag):
    return subprocess.Popen([sys.executable, "-m", "rob1a_recording", "record", "--output", str(bag),
                             "--scene", "basic"], env=session_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def wait_recording(executor, proc, bag, seconds: float) -> None:
    """Spin the probe until the recorder has flushed /clock data, then for ``seconds`` more."""
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        spin_for(executor, 0.1)
        try:
            info = read_bag_info(bag)
        except Exception:
            continue
        if any(t.name == "/clock" and t.message_count > 10 for t in info.topics):
            break
    else:
        pytest.fail("the recorder wrote no /clock")
    spin_for(executor, seconds)


def stamps(bag) -> dict[str, list[int]]:
    """Header (or clock) stamps per per-tick topic, decoded with mcap_ros2 (not the writer)."""
    out: dict[str, list[int]] = {t: [] for t in PER_TICK}
    for m in read_messages(bag, PER_TICK):
        msg = m.message
        stamp = msg.clock if m.topic == "/clock" else (msg.stamp if m.topic == "/lockstep/tick" else msg.header.stamp)
        out[m.topic].append(stamp.sec * 10**9 + stamp.nanosec)
    return out


def assert_nothing_lost(bag) -> dict[str, list[int]]:
    """Every per-tick topic is a gap-free run of ticks; all end within one tick of /clock,
    and over the window every topic was subscribed to, each has exactly /clock's count."""
    s = stamps(bag)
    for topic, values in s.items():
        assert len(values) > 20, topic
        steps = {b - a for a, b in zip(values, values[1:])}
        assert steps == {TICK_NS}, f"{topic}: gaps or repeats {sorted(steps)[:5]}"
    last_clock = s["/clock"][-1]
    for topic, values in s.items():
        assert abs(values[-1] - last_clock) <= TICK_NS, (topic, values[-1], last_clock)
    lo = max(v[0] for v in s.values())
    hi = min(v[-1] for v in s.values())
    counts = {t: sum(lo <= x <= hi for x in v) for t, v in s.items()}
    assert len(set(counts.values())) == 1, counts
    return s


def check_intact_with_independent_readers(bag) -> int:
    info = read_bag_info(bag)
    assert info.intact, info.problem
    with open(locate_bag(bag).mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None
        n = sum(1 for _ in reader.iter_decoded_messages())
    assert n == summary.statistics.message_count == info.message_count
    from rosbags.rosbag2 import Reader

    with Reader(locate_bag(bag).folder) as r:
        assert r.message_count == n
        assert "/clock" in {c.topic for c in r.connections}
    return n


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_ctrl_c_and_sigterm_close_a_complete_bag_with_nothing_lost(clock_probe, tmp_path, sig):
    executor, _ = clock_probe
    bag = tmp_path / "run"
    proc = start_recorder(bag)
    try:
        wait_recording(executor, proc, bag, 1.5)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert f"wrote {bag}" in err
    assert (bag / "metadata.yaml").is_file()
    check_intact_with_independent_readers(bag)
    s = assert_nothing_lost(bag)
    assert (s["/clock"][-1] - s["/clock"][0]) / 1e9 > 1.0  # seconds of sim time recorded
    assert read_bag_info(bag).run_metadata["scene"] == "basic"


def test_sigkill_leaves_the_flushed_chunks_readable_and_repair_completes_the_bag(clock_probe, tmp_path):
    executor, latest = clock_probe
    bag = tmp_path / "run"
    proc = start_recorder(bag)
    try:
        # Kill at a random phase of the 0.5 s flush cycle, not just after a flush.
        wait_recording(executor, proc, bag, 4.0 + random.uniform(0.0, 0.5))
        killed_at = time.monotonic()
        proc.kill()  # SIGKILL: no handler, no close
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()
    killed = read_bag_info(bag)
    assert not killed.complete and killed.problem
    clock = stamps(bag)["/clock"]
    assert clock, "nothing readable after the kill"
    # Wall time between the last /clock in the bag reaching this process and the kill.
    lost_wall_s = killed_at - latest["arrivals"][clock[-1]]
    # Chunks are flushed every 0.5 s wall: at most about that is lost. The bound leaves a
    # loaded machine room (a late flush, a late /clock here) and still fails a recorder
    # that stopped flushing after its first chunk (it would lose the 4 s recorded since).
    assert lost_wall_s <= 2.0, f"lost {lost_wall_s:.2f} s of wall time"
    print(f"SIGKILL lost the last {lost_wall_s:.3f} s (wall) of data")

    report = repair_bag(bag)
    assert report.action == "rewritten" and report.message_count == killed.message_count
    n = check_intact_with_independent_readers(bag)
    assert n == killed.message_count
    assert_nothing_lost(bag)
    assert read_bag_info(bag).run_metadata["scene"] == "basic"
