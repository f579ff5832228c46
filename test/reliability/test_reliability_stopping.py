"""Stopping cleanly (issue 12): node processes die with their runner whatever kills it,
and Ctrl-C / SIGTERM of ``rob1a run`` at any moment give one line, exit 130 and every file
that can be written from what was recorded, never a traceback or a downgraded result."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from rob1a_interfaces.ros.domain import CLAIMED_ENV
from ros_helpers import start_cli

pytestmark = [pytest.mark.ros, pytest.mark.slow]

FILES = ("run.log", "summary.json", "trajectory.csv", "plot.png", "bag/metadata.yaml")


def start_run(out: Path, *args: str) -> subprocess.Popen:
    """``rob1a run`` as a user starts it: it claims a domain of its own, not this session's
    (where an earlier test's nodes may still be leaving the graph)."""
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_DOMAIN_ID", CLAIMED_ENV)}
    return start_cli("run", "--quiet", "-o", out, *args, env=env)


def node_processes(out: Path) -> list[int]:
    """Pids of the processes started with a parameter file of this run folder (from /proc)."""
    marker = f"{out}/params/".encode()
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes()
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if marker in cmdline and state != "Z":
            pids.append(int(entry.name))
    return pids


def wait_for(condition, timeout: float, step: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(step)
    return condition()


def send_later(proc: subprocess.Popen, sig: int, *, once) -> None:
    """Send ``sig`` once ``once()`` is true (a state of the run's shutdown seen in its
    folder), unless the run ended first: the moment follows the run, not a fixed delay."""
    wait_for(lambda: once() or proc.poll() is not None, 120, step=0.002)
    if proc.poll() is None:
        proc.send_signal(sig)


def read_line(stream, timeout: float) -> str:
    """The next line of ``stream``, or "" when none came within ``timeout`` s (a child that
    died before it printed must fail the test, not hang it)."""
    got: list[str] = []
    reader = threading.Thread(target=lambda: got.append(stream.readline()), daemon=True)
    reader.start()
    reader.join(timeout)
    return got[0] if got else ""


def bag_bytes(out: Path) -> int:
    return sum(f.stat().st_size for f in (out / "bag").glob("*.mcap")) if (out / "bag").is_dir() else 0


def assert_interrupted(proc: subprocess.Popen, out: Path, *, files=FILES) -> str:
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "FATAL" not in err and "BagError" not in err, err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("[WARN]")]
    assert len(lines) == 1 and "interrupted" in lines[0], err   # (a busy machine may add overrun warnings)
    for name in files:
        assert (out / name).is_file(), name
    return lines[0]


def test_sigkill_of_a_run_with_node_processes_leaves_no_node_process(tmp_path):
    out = tmp_path / "killed"
    proc = start_run(out, "--scenario", "wall_follow_basic", "--processes", "--mode", "realtime")
    try:
        started = wait_for(lambda: len(node_processes(out)) == 3, 120)
        children = node_processes(out)
        under_way = started and wait_for(lambda: bag_bytes(out) > 10_000 or proc.poll() is not None, 120)
        ended = proc.poll()
    finally:
        proc.kill()
        _, err = proc.communicate()
    assert started, (children, err)
    assert under_way and ended is None, (bag_bytes(out), ended, err)   # the run is under way
    assert wait_for(lambda: not node_processes(out), 10), node_processes(out)


@pytest.mark.parametrize("children_before_ctrl_c", [1, 2, 3])
def test_ctrl_c_during_start_up_with_node_processes_leaves_none(tmp_path, children_before_ctrl_c):
    out = tmp_path / "startup"
    proc = start_run(out, "--processes")
    try:
        assert wait_for(lambda: len(node_processes(out)) >= children_before_ctrl_c, 120, step=0.005)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert "Traceback" not in err, err
    assert wait_for(lambda: not node_processes(out), 10), node_processes(out)


def test_ctrl_c_of_a_realtime_run_then_a_second_one_keeps_every_file(tmp_path):
    out = tmp_path / "twice"
    proc = start_run(out, "--scene", "qualify1", "--scenario", "qualify1", "--mode", "realtime", "--rtf", "2")
    assert wait_for(lambda: bag_bytes(out) > 20_000, 180)
    proc.send_signal(signal.SIGINT)
    send_later(proc, signal.SIGINT, once=lambda: (out / "bag" / "metadata.yaml").is_file())   # bag closed
    line = assert_interrupted(proc, out)
    assert line.startswith("interrupted at t = ") and ", bag closed" in line
    t = float(line.split("t = ")[1].split(" s")[0])
    assert t > 0
    assert json.loads((out / "summary.json").read_text())["result"] == "interrupted"
    assert "end of run: interrupted" in (out / "run.log").read_text()


def test_sigint_then_sigterm_still_ends_as_interrupted(tmp_path):
    out = tmp_path / "int_term"
    proc = start_run(out, "--scene", "qualify1", "--scenario", "qualify1", "--mode", "realtime", "--rtf", "2")
    assert wait_for(lambda: bag_bytes(out) > 20_000, 180)
    proc.send_signal(signal.SIGINT)
    send_later(proc, signal.SIGTERM, once=lambda: (out / "bag" / "metadata.yaml").is_file())
    assert_interrupted(proc, out)


def test_ctrl_c_after_the_result_never_downgrades_it(tmp_path):
    out = tmp_path / "finished"
    proc = start_run(out, "--scene", "qualify1", "--scenario", "qualify1", "--seed", "3")
    # summary.json is written once the result is in: Ctrl-C while the rest is written.
    assert wait_for(lambda: (out / "summary.json").is_file(), 180, step=0.005)
    proc.send_signal(signal.SIGINT)
    send_later(proc, signal.SIGINT, once=lambda: (out / "trajectory.csv").is_file())   # while the plot is drawn
    stdout, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert json.loads((out / "summary.json").read_text())["result"] == "succeeded"
    assert "result                  succeeded" in stdout
    for name in FILES:
        assert (out / name).is_file(), name


@pytest.mark.parametrize("delay", [0.15, 0.4, 0.8, 1.5])
def test_ctrl_c_during_imports_and_right_after_start_gives_no_traceback(tmp_path, delay):
    out = tmp_path / "early"
    # Paced by the wall clock: qualify1 takes several sim seconds, so the run cannot have
    # ended within ``delay`` wall seconds of its start however fast the machine (a fast run
    # had already finished at 1.5 s: exit 0). A slow machine only moves the signal earlier
    # into the start-up, which is what the smaller delays test anyway.
    proc = start_run(out, "--scene", "qualify1", "--scenario", "qualify1", "--mode", "realtime")
    time.sleep(delay)   # where in the start-up the signal lands: any moment must do
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    frames = [line for line in err.splitlines() if line.strip().startswith("File ")]
    if "KeyboardInterrupt" in err and frames and all("<frozen " in line for line in frames):
        # The signal came while Python looked the module up (runpy, every frame Python's
        # own), before any rob1a code ran: out of rob1a's reach (seen in CI on a busy machine).
        return
    if proc.returncode == -signal.SIGINT:
        # The signal came before Python had started: its default action ended the process.
        assert err == ""
        return
    if "init_import_site" in err:
        # The signal came while Python itself started (the venv's .pth files), before any
        # rob1a code could run: out of rob1a's reach (Python prints its own fatal error).
        return
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "BagError" not in err and "FATAL" not in err, err
    assert len([line for line in err.splitlines() if line.strip() and not line.startswith("[WARN]")]) == 1, err
    if (out / "summary.json").exists():
        assert json.loads((out / "summary.json").read_text())["result"] == "interrupted"


PARENT = """
import subprocess, sys, time
from rob1a_interfaces.children import ParentPipe, start_child
pipe = ParentPipe()
child = start_child([sys.executable, "-c", sys.argv[1]], pipe=pipe)
print(child.pid, flush=True)
time.sleep(600)
"""
CHILD_WITHOUT_PDEATHSIG = """
import ctypes, time
ctypes.CDLL(None).prctl(1, 0, 0, 0, 0)   # PR_SET_PDEATHSIG 0: only the pipe is left
from rob1a_interfaces.children import watch_parent
watch_parent()
print("watching", flush=True)
time.sleep(600)
"""


def test_the_parent_pipe_alone_ends_a_child_whose_parent_was_killed():
    parent = subprocess.Popen([sys.executable, "-c", PARENT, CHILD_WITHOUT_PDEATHSIG], stdout=subprocess.PIPE,
                              text=True)
    child = int(parent.stdout.readline())
    # The child says when it watches (it shares the parent's stdout): only then is the pipe
    # alone what can end it (before, its start-up's PR_SET_PDEATHSIG still could).
    assert read_line(parent.stdout, 60).strip() == "watching"
    assert Path(f"/proc/{child}").exists()
    parent.kill()
    parent.wait()

    def gone() -> bool:
        try:
            state = Path(f"/proc/{child}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return True
        return state == "Z"
    assert wait_for(gone, 10)
