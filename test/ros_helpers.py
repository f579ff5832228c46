"""Helpers shared by the tests: spin real rclpy nodes until a condition holds, run the
``rob1a`` command (in a process of its own or in this one), start a sim in its own process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator, Mapping, NamedTuple, Sequence


def spin_until(executor, condition: Callable[[], bool], timeout: float = 10.0, step: float = 0.01) -> bool:
    """Spin ``executor`` until ``condition()`` is true or ``timeout`` wall seconds pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        executor.spin_once(timeout_sec=step)
    return condition()


def spin_for(executor, seconds: float, step: float = 0.01) -> None:
    """Spin ``executor`` for ``seconds`` wall seconds."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=step)


_GRAPH_TOPICS = ("/rosout", "/parameter_events")
"""Topics every node has; matches on them say nothing about a test's own endpoints."""


def unmatched(nodes) -> list[str]:
    """What is not matched yet between ``nodes``: for each publisher and subscription of one
    of them, a line when it has matched fewer endpoints than the others have on its topic
    (both directions: a message goes out only to readers its writer has matched, and is
    taken only from writers its reader has matched)."""
    publishers: dict[str, list] = {}
    subscriptions: dict[str, list] = {}
    for node in nodes:
        for pub in node.publishers:
            if pub.topic_name not in _GRAPH_TOPICS:
                publishers.setdefault(pub.topic_name, []).append((node, pub))
        for sub in node.subscriptions:
            if sub.topic_name not in _GRAPH_TOPICS:
                subscriptions.setdefault(sub.topic_name, []).append((node, sub))
    missing = []
    for topic, pubs in publishers.items():
        subs = subscriptions.get(topic, [])
        for node, pub in pubs:
            want = sum(other is not node for other, _ in subs)
            if pub.get_subscription_count() < want:
                missing.append(f"{node.get_name()} publishes {topic}: {pub.get_subscription_count()} of {want} "
                               "subscriptions matched")
        for node, sub in subs:
            want = sum(other is not node for other, _ in pubs)
            if sub.get_publisher_count() < want:
                missing.append(f"{node.get_name()} subscribes {topic}: {sub.get_publisher_count()} of {want} "
                               "publishers matched")
    return missing


def spin_until_matched(executor, nodes, timeout: float = 30.0) -> None:
    """Spin ``executor`` until every publisher of ``nodes`` matched the subscriptions the
    others have on its topic and every subscription the publishers (see :func:`unmatched`),
    in place of a fixed wait "for discovery"; fails naming what is unmatched after
    ``timeout`` wall seconds."""
    nodes = list(nodes)
    if not spin_until(executor, lambda: not unmatched(nodes), timeout=timeout):
        raise AssertionError(f"not matched after {timeout:g} s: " + "; ".join(unmatched(nodes)))


class MessageCounter:
    """A node that counts the messages of one topic (an independent witness of what is sent)."""

    def __init__(self, context, msg_type, topic: str, qos_profile, node_name: str = "message_counter") -> None:
        from rclpy.node import Node

        self.node = Node(node_name, context=context)
        self.count = 0
        self.last = None
        self.subscription = self.node.create_subscription(msg_type, topic, self._on_message, qos_profile)

    def _on_message(self, msg) -> None:
        self.count += 1
        self.last = msg


class LockstepDriver:
    """A test participant in the sim's lockstep: on each tick it publishes the command
    ``command(tick_index)`` returns (a (linear, angular) pair, or None to send nothing),
    then its ack. It records ground truth and ticks as they arrive."""

    def __init__(self, context, command, participant: str = "control", node_name: str = "test_driver"):
        from geometry_msgs.msg import PoseStamped, Twist
        from rclpy.node import Node
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Header

        from rob1a_interfaces import topics
        from rob1a_interfaces.lockstep import format_ack, parse_manifest
        from rob1a_interfaces.ros import qos

        self._Twist = Twist
        self._Header = Header
        self._format_ack = format_ack
        self._parse_manifest = parse_manifest
        self.node = Node(node_name, context=context)
        self.command = command
        self.participant = participant
        self.sent = 0
        self.ticks: list[int] = []
        self.truth: dict[int, tuple[float, float]] = {}
        self.wheel_ticks: dict[int, tuple[float, float]] = {}
        self._cmd_pub = self.node.create_publisher(Twist, topics.CMD_VEL, qos.COMMAND)
        self._ack_pub = self.node.create_publisher(Header, topics.LOCKSTEP_ACK, qos.LOCKSTEP)
        self.node.create_subscription(Header, topics.LOCKSTEP_TICK, self._on_tick, qos.LOCKSTEP)
        self.node.create_subscription(PoseStamped, topics.GROUND_TRUTH, self._on_truth, qos.SENSOR)
        self.node.create_subscription(JointState, topics.WHEEL_TICKS, self._on_ticks, qos.SENSOR)
        self._acked: set[int] = set()

    def _on_truth(self, msg) -> None:
        ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        self.truth[ns] = (msg.pose.position.x, msg.pose.position.y)

    def _on_ticks(self, msg) -> None:
        ns = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        self.wheel_ticks[ns] = (msg.position[0], msg.position[1])

    def _on_tick(self, msg) -> None:
        manifest = self._parse_manifest(msg.frame_id)
        index = manifest.index
        if index not in self._acked:
            self._acked.add(index)
            self.ticks.append(index)
            cmd = self.command(index)
            if cmd is not None:
                twist = self._Twist()
                twist.linear.x, twist.angular.z = float(cmd[0]), float(cmd[1])
                self._cmd_pub.publish(twist)
                self.sent += 1
        ack = self._Header()
        ack.stamp = msg.stamp
        ack.frame_id = self._format_ack(manifest.run, self.participant, self.sent)
        self._ack_pub.publish(ack)


class RosoutLines:
    """Every ``/rosout`` line that ``node``'s context hears, as (level, node name, text):
    what a user sees in the nodes' terminals, read from the topic that carries it.

    rcl sends a logger's lines through the rosout publisher of the first node of that name
    the process made: while a node of an earlier test named ``sim`` lingers, a new ``sim``
    logs through it, into that test's domain. Name the node under test uniquely
    (``SimNode(node_name="sim_flood", ...)``)."""

    LEVELS = {10: "debug", 20: "info", 30: "warning", 40: "error", 50: "fatal"}

    def __init__(self, node) -> None:
        from rcl_interfaces.msg import Log
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        self.lines: list[tuple[str, str, str]] = []
        profile = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(Log, "/rosout", self._on_log, profile)

    def _on_log(self, msg) -> None:
        self.lines.append((self.LEVELS.get(int(msg.level), str(msg.level)), msg.name, msg.msg))

    def of(self, node_name: str, level: str | None = None) -> list[str]:
        """The texts ``node_name`` logged (at ``level``, if given)."""
        return [text for lv, name, text in self.lines if name == node_name and level in (None, lv)]

    def has(self, node_name: str, fragment: str, level: str | None = None) -> bool:
        """True once ``node_name`` logged a line containing ``fragment``."""
        return any(fragment in text for text in self.of(node_name, level))


@contextmanager
def own_domain() -> Iterator[tuple]:
    """A ROS domain of the caller's own, claimed, and an initialised Context in it: for tests
    that read the graph or latched topics, since in-process nodes of earlier tests may
    linger in the session's domain. Subprocesses join it with ``claim.pass_to(env)``."""
    import rclpy
    from rclpy.context import Context

    from rob1a_interfaces.ros.domain import claim_domain

    claim = claim_domain(use_exported=False)
    context = Context()
    rclpy.init(context=context, domain_id=claim.domain_id)
    try:
        yield claim, context
    finally:
        rclpy.try_shutdown(context=context)
        claim.release()


# ---------------------------------------------------------------- the rob1a command

ROB1A_CLI = (sys.executable, "-m", "rob1a_bringup.cli")
"""``rob1a`` as this interpreter runs it (the console script's own entry point)."""


class CliResult(NamedTuple):
    """What one ``rob1a`` command left: its exit code and what it printed."""

    code: int
    stdout: str
    stderr: str


def session_env() -> dict[str, str]:
    """This environment for a child of the test session: the session's claimed ROS domain
    (the child claims no other) and localhost-only discovery."""
    from rob1a_interfaces.ros.domain import process_domain

    env = dict(os.environ)
    process_domain(use_exported=False).pass_to(env)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def start_cli(*args: str | Path, cwd: Path | None = None, env: Mapping[str, str] | None = None,
              stdout=subprocess.PIPE, stderr=subprocess.PIPE) -> subprocess.Popen:
    """``rob1a ARGS`` started in a process of its own, text mode, stdin closed; ``env`` is its
    whole environment (default :func:`session_env`)."""
    return subprocess.Popen([*ROB1A_CLI, *map(str, args)], cwd=cwd, env=session_env() if env is None else dict(env),
                            stdout=stdout, stderr=stderr, stdin=subprocess.DEVNULL, text=True)


def run_cli(*args: str | Path, cwd: Path | None = None, env: Mapping[str, str] | None = None,
            timeout: float = 120.0) -> CliResult:
    """``rob1a ARGS`` in a process of its own, to its end: for what only a real process
    shows (its exit code, signals, what reaches its stderr, its stdout alone); killed and
    ``subprocess.TimeoutExpired`` after ``timeout`` wall seconds."""
    proc = start_cli(*args, cwd=cwd, env=env)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise
    return CliResult(proc.returncode, out, err)


def cli_main(capture, *args: str | Path) -> CliResult:
    """``rob1a ARGS`` in this process (``rob1a_bringup.cli.main``), what it printed read from
    ``capture`` (pytest's ``capsys`` or ``capfd``; what was printed before is dropped). A
    usage error of argparse ends in SystemExit: its code is the result's."""
    from rob1a_bringup.cli import main

    capture.readouterr()
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:  # as the interpreter maps it: None is 0, a message is 1
        code = 0 if exc.code is None else exc.code if isinstance(exc.code, int) else 1
    out, err = capture.readouterr()
    return CliResult(code, out, err)


# ---------------------------------------------------------------- a sim process

SIM_COMMAND = (sys.executable, "-m", "rob1a_sim.node")
"""``rob1a-sim`` as this interpreter runs it."""


class SimProcess:
    """A sim in a process of its own, started as a learner starts ``rob1a-sim``; everything it
    prints goes to ``log`` (a file: a full pipe would block the sim)."""

    def __init__(self, proc: subprocess.Popen, log: Path) -> None:
        self.proc = proc
        self.log = log

    def log_text(self) -> str:
        return self.log.read_text(errors="replace")

    def wait_for_line(self, text: str, timeout: float = 60.0) -> None:
        """Until ``text`` is in the log; fails with the log when the sim ended first or after
        ``timeout`` wall seconds."""
        deadline = time.monotonic() + timeout
        while text not in self.log_text():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise AssertionError(f"the sim never logged {text!r} (exit code {self.proc.poll()}):\n"
                                     + self.log_text())
            time.sleep(0.05)

    def stop(self, grace: float = 10.0) -> int:
        """Ctrl-C (a node's clean shutdown), SIGKILL if it still runs ``grace`` s later; the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        return self.proc.wait()


@contextmanager
def running_sim(log: Path, *params: str, env: Mapping[str, str] | None = None,
                command: Sequence[str | Path] = SIM_COMMAND, ready: str | None = "; mode ",
                timeout: float = 60.0) -> Iterator[SimProcess]:
    """A sim started with ``--ros-args -p P`` for each ``name:=value`` of ``params``, in
    ``env`` (default :func:`session_env`), its output in ``log``; yielded once it logged
    ``ready`` (its start line, written after its publishers, /clock's among them, exist;
    None: at once), and always stopped on the way out."""
    with open(log, "w") as out:
        proc = subprocess.Popen([*map(str, command), "--ros-args", *[w for p in params for w in ("-p", p)]],
                                env=session_env() if env is None else dict(env), stdout=out,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    sim = SimProcess(proc, log)
    try:
        if ready is not None:
            sim.wait_for_line(ready, timeout)
        yield sim
    finally:
        sim.stop()
