"""The ``--processes`` layout: each node of a run description in its own ``python -m`` process.

Each child gets the run's claimed domain (its lock handed down), localhost discovery, its
parameters in a ``params/<node>.yaml`` file, its output in ``logs/<node>.log``, and dies
with the runner whatever kills it (:mod:`rob1a_interfaces.children`).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from rob1a_bringup.run.description import RunDescription
from rob1a_interfaces.children import ParentPipe, start_child
from rob1a_interfaces.ros.domain import DomainClaim

__all__ = ["KILL_AFTER_S", "NodeProcess", "last_line", "start_node_processes", "stop_node_processes", "stop_process"]

KILL_AFTER_S = 2.0
"""Default wall seconds a process has after SIGTERM before SIGKILL."""

NodeProcess = tuple[str, subprocess.Popen, Path]
"""A node's name, its process and its log file."""


def _raise_priority() -> None:
    """In a realtime node process: ask for a higher priority (allowed for root or with
    CAP_SYS_NICE); without the right the process simply keeps the normal one."""
    try:
        os.nice(-5)
    except OSError:
        pass


def start_node_processes(children: list[NodeProcess], description: RunDescription, out_dir: Path, claim: DomainClaim,
                    pipe: ParentPipe, verbose: bool, realtime: bool = False) -> None:
    """Start each node in its own process, appending it to ``children`` at once (so a
    Ctrl-C half-way still stops those already started). Each dies with this process."""
    params_dir = out_dir / "params"
    logs_dir = out_dir / "logs"
    params_dir.mkdir(parents=True, exist_ok=True)
    logs_dir.mkdir(parents=True, exist_ok=True)
    env = claim.pass_to(dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", PYTHONUNBUFFERED="1"))
    lock_fds = () if claim.fd is None else (claim.fd,)
    for node in description.nodes:
        log_args = [] if verbose else ["--log-level", "warn"]
        params_file = params_dir / f"{node.name}.yaml"
        params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": dict(node.parameters)}}, sort_keys=False))
        log = logs_dir / f"{node.name}.log"
        with open(log, "w") as handle:
            proc = start_child(
                [sys.executable, "-m", node.module, "--ros-args", "-r", f"__node:={node.name}",
                 "--params-file", str(params_file), *log_args],
                pipe=pipe, pass_fds=lock_fds, env=env, then=_raise_priority if realtime else None,
                stdout=handle, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                start_new_session=True,  # Ctrl-C reaches the runner, which stops them in order
            )
        children.append((node.name, proc, log))


def stop_node_processes(children: list[NodeProcess]) -> None:
    """SIGINT each child, wait up to 5 s in all, then SIGKILL those left."""
    for _, proc, _ in children:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + 5.0
    for _, proc, _ in children:
        try:
            proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def last_line(log: Path) -> str:
    try:
        lines = [line for line in log.read_text(errors="replace").splitlines() if line.strip()]
    except OSError:
        return "(no output)"
    return lines[-1] if lines else "(no output)"


def stop_process(proc: subprocess.Popen, grace: float = KILL_AFTER_S, *, group: bool = False) -> None:
    """The one way rob1a stops a process it started: SIGTERM, then SIGKILL if it still runs
    ``grace`` seconds later; reaped. With ``group`` (a process that leads its own session)
    the signals go to its whole process group, and whatever of the group is left is killed
    once it ended. A process with piped output has its pipes read to the end meanwhile (a
    chatty process never blocks on a full pipe); read what it wrote with ``proc.communicate()``
    afterwards only if it had none."""
    def signal_(sig: int) -> None:
        try:
            if group:
                os.killpg(proc.pid, sig)
            else:
                proc.send_signal(sig)
        except ProcessLookupError:
            pass

    piped = proc.stdout is not None or proc.stderr is not None
    if proc.poll() is None:
        signal_(signal.SIGTERM)
        try:
            proc.communicate(timeout=grace) if piped else proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            signal_(signal.SIGKILL)
            proc.communicate() if piped else proc.wait()
    elif piped:
        proc.communicate()
    if group:
        try:
            os.killpg(proc.pid, signal.SIGKILL)   # its children, if any outlived it
        except (ProcessLookupError, PermissionError):
            pass
