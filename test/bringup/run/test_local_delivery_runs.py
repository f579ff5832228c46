"""Speed layer ``local_delivery``: a run is the same run with it on, off, and across processes.

With the layer on, the in-process nodes hand their per-tick messages to each other (and to
the recorder) through in-process queues; the same seed must still give the same
trajectory bit for bit and a bag with the same messages, in one process with the layer on
or off and with every node in its own process. Bags are read back with the independent
mcap reader and each message decoded by rclpy: the CDR padding bytes are not part of a
message (rclpy's serializer leaves whatever was in memory there, so they differ from one
process to another with or without the layer)."""

from __future__ import annotations

import collections
import importlib
import json
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message

from rob1a_bringup.cli import main as rob1a
from rob1a_interfaces import speed_layers

pytestmark = pytest.mark.ros

GRAPH = {"/rosout", "/parameter_events"}
LOCKSTEP = ("/lockstep/tick", "/lockstep/ack", "/filters/tick")


def message_class(name: str):
    package, _, type_name = name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), type_name)


def bag_messages(bag: Path) -> tuple[dict[str, list], dict[str, list[int]]]:
    """Per topic, its decoded messages in the bag's order (each run's random run id replaced
    by the same word; a tick re-sent before the recorder started kept once) and the log
    times its messages were written at."""
    pairs: dict[str, list[tuple[Any, int]]] = collections.defaultdict(list)   # (message, log time)
    with open(next(bag.glob("*.mcap")), "rb") as handle:
        for schema, channel, message in make_reader(handle).iter_messages(log_time_order=False):
            if channel.topic not in GRAPH:
                assert schema is not None
                pairs[channel.topic].append((deserialize_message(message.data, message_class(schema.name)),
                                             message.log_time))
    run_id = pairs["/lockstep/tick"][0][0].frame_id.split()[0]
    for topic in LOCKSTEP:
        for msg, _ in pairs.get(topic, ()):   # a program run has no filters/tick
            msg.frame_id = msg.frame_id.replace(run_id, "RUN")
    # Two participants ack (control, and the recorder the first tick): DDS orders one
    # publisher's messages only, so the acks compare in the order of their stamps.
    pairs["/lockstep/ack"].sort(key=lambda p: (p[0].stamp.sec, p[0].stamp.nanosec, p[0].frame_id))
    kept = {topic: _without_resends(found) for topic, found in pairs.items()}
    return ({topic: [msg for msg, _ in found] for topic, found in kept.items()},
            {topic: sorted({at for _, at in found}) for topic, found in kept.items()})


def _without_resends(found: list[tuple[Any, int]]) -> list[tuple[Any, int]]:
    """A stamped message (a tick's data, tick, ack, clock) equal to an earlier one is that
    one re-sent (lockstep_resend: how many, and where among the others, depends on how soon
    the nodes answered, with or without the layer); any other repeats only right after
    itself (a latched state heard again, a tick's markers/robot re-sent). A re-sent copy's
    log time goes with it (the recorder stamps it with the /clock then, and when a re-send
    comes depends on the wall clock: a program run on a busy machine)."""
    kept: list[tuple[Any, int]] = []
    seen: set[str] = set()
    for msg, at in found:
        if hasattr(msg, "header") or hasattr(msg, "clock") or hasattr(msg, "frame_id"):
            key = repr(msg)
            if key in seen:
                continue
            seen.add(key)
        elif kept and kept[-1][0] == msg:
            continue
        kept.append((msg, at))
    return kept


PROGRAMS = Path(__file__).resolve().parents[2] / "vrep_programs"


def run(capsys, out: Path, scene: str, scenario: str, *extra: str, without: tuple[str, ...] = ()) -> Path:
    """``rob1a run`` for 8 sim seconds; ``scenario`` may be ``--program FILE`` instead."""
    speed_layers.DISABLED.clear()
    speed_layers.DISABLED.update(without)
    controller = scenario.split(" ", 1) if scenario.startswith("--") else ["--scenario", scenario]
    try:
        code = rob1a(["run", "--quiet", "-o", str(out), "--scene", scene, *controller, "--seed", "2",
                      "--max-time", "8", *extra])
    finally:
        speed_layers.DISABLED.clear()
    printed = capsys.readouterr()
    assert (out / "trajectory.csv").is_file(), f"rob1a run {' '.join(extra)} exited {code}: {printed.out[-600:]} {printed.err[-600:]}"
    return out


@pytest.mark.parametrize("scene, scenario", [("p3dx_arena", "p3dx_wall_follow"), ("lite1", "lite")])
def test_the_same_run_with_local_delivery_on_off_and_across_processes(tmp_path, capsys, scene, scenario):
    on = run(capsys, tmp_path / "on", scene, scenario)
    off = run(capsys, tmp_path / "off", scene, scenario, without=("local_delivery",))
    processes = run(capsys, tmp_path / "processes", scene, scenario, "--processes")
    trajectory = (on / "trajectory.csv").read_bytes()
    assert trajectory.count(b"\n") > 150
    assert (off / "trajectory.csv").read_bytes() == trajectory
    assert (processes / "trajectory.csv").read_bytes() == trajectory
    (a, a_times), (b, b_times), (c, _) = bag_messages(on / "bag"), bag_messages(off / "bag"), bag_messages(
        processes / "bag")
    per_tick = {name for tick in a["/lockstep/tick"] + a["/filters/tick"] for name in tick.frame_id.split()[2:]}
    per_tick |= {"/clock", "/cmd_vel", *LOCKSTEP}
    assert len(per_tick) > 8 and per_tick <= set(a)
    assert sorted(a) == sorted(b)
    for topic in a:
        # The recorder joins a latched state topic (control/state) when it discovers it, in
        # any layout: it may have missed a first value there, so those compare by their ends.
        n = len(a[topic]) if topic in per_tick else min(len(a[topic]), len(b[topic]))
        assert n > 0 and a[topic][-n:] == b[topic][-n:], topic
        # The recorder (and so its taps) stamps every message with the same sim time, whether
        # it came from the in-process queue or over DDS (sim/status, latched, always does).
        n = len(a_times[topic]) if topic in per_tick else min(len(a_times[topic]), len(b_times[topic]))
        assert a_times[topic][-n:] == b_times[topic][-n:], topic
    for topic in per_tick:  # across processes: the same messages on every per-tick topic
        assert a[topic] == c[topic], topic


def test_a_program_run_is_the_same_run_with_local_delivery_on_and_off(tmp_path, capsys):
    # A program run is closed (the program reaches the run through the bridge only): every
    # message of a tick goes round in-process, the sim's cmd_vel and acks and the latched
    # sim/status too, which the recorder must still stamp with the /clock of its tick.
    program = f"--program {PROGRAMS / 'legacy_wall_follow.py'}"
    on = run(capsys, tmp_path / "on", "p3dx_arena", program)
    off = run(capsys, tmp_path / "off", "p3dx_arena", program, without=("local_delivery",))
    trajectory = (on / "trajectory.csv").read_bytes()
    assert trajectory.count(b"\n") > 150
    assert (off / "trajectory.csv").read_bytes() == trajectory
    (a, a_times), (b, b_times) = bag_messages(on / "bag"), bag_messages(off / "bag")
    assert sorted(a) == sorted(b) and {"/cmd_vel", "/sim/status", "/lockstep/ack"} <= set(a)
    for topic in a:
        assert a[topic] == b[topic], topic
        assert a_times[topic] == b_times[topic], topic
    # sim/status comes every sim second, logged at the tick it was published with.
    assert a_times["/sim/status"][:4] == [0, 1_000_000_000, 2_000_000_000, 3_000_000_000]


def test_a_zmq_program_run_is_the_same_run_with_its_reads_answered_in_its_process_or_by_the_server(tmp_path, capsys):
    # zmq_read_ahead (rob1a_vrep.req_wire): the official client's reads from the values its
    # steps brought back; the same trajectory and bag as every read a round trip.
    program = f"--program {PROGRAMS / 'zmq_wall_follow.py'}"
    ahead = run(capsys, tmp_path / "ahead", "p3dx_arena", program)
    served = run(capsys, tmp_path / "served", "p3dx_arena", program, without=("zmq_read_ahead",))
    trajectory = (ahead / "trajectory.csv").read_bytes()
    assert trajectory.count(b"\n") > 150 and (served / "trajectory.csv").read_bytes() == trajectory
    (a, a_times), (b, b_times) = bag_messages(ahead / "bag"), bag_messages(served / "bag")
    assert sorted(a) == sorted(b)
    for topic in a:
        assert a[topic] == b[topic] and a_times[topic] == b_times[topic], topic
    requests = [json.loads((folder / "summary.json").read_text())["program"]["requests"] for folder in (ahead, served)]
    assert requests[0] * 3 < requests[1]   # its 16 sonar and position reads a tick stayed in its process
