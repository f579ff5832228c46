"""Stale Fast DDS shared-memory files of dead processes are cleaned at start-up, live ones
never touched (issue 12)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rob1a_interfaces.ros.domain import CLAIMED_ENV
from ros_helpers import run_cli
from rob1a_interfaces.ros.shm_cleanup import SHM_DIR, clean_stale_shm, lock_is_held

pytestmark = pytest.mark.ros

NODE = """
import sys, time, rclpy
from rclpy.node import Node
from std_msgs.msg import String
rclpy.init()
node = Node("shm_owner")
pub = node.create_publisher(String, "shm_probe", 10)
node.create_subscription(String, "shm_probe", lambda m: None, 10)
print("up", flush=True)
time.sleep(600)
"""


def lock_files() -> set[str]:
    return {p.name for p in SHM_DIR.iterdir() if p.name.startswith("fastrtps_") and p.name.endswith(("_el", "_sl"))}


def own_shm_files() -> set[str]:
    """The /dev/shm files this process has open (its own participant's), from /proc/self/fd."""
    names = set()
    for fd in Path("/proc/self/fd").iterdir():
        try:
            target = Path(fd.readlink())
        except OSError:
            continue
        if target.parent == SHM_DIR:
            names.add(target.name)
    return names


def inodes(names: set[str]) -> dict[str, int]:
    found = {}
    for name in names:
        try:
            found[name] = (SHM_DIR / name).stat().st_ino
        except OSError:
            pass
    return found


def still_there(stale: dict[str, int]) -> set[str]:
    """Those of ``stale`` that are still the same files (not made again since by a new
    process: port files are named by port number, and ports are reused)."""
    now = inodes(set(stale))
    return {name for name, ino in stale.items() if now.get(name) == ino}


def killed_node_files() -> dict[str, int]:
    """The shared-memory lock files (and their inodes) of a node process that was SIGKILLed
    (so left behind)."""
    before = lock_files()
    proc = subprocess.Popen([sys.executable, "-c", NODE], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "up"
        deadline = time.monotonic() + 10
        while not (lock_files() - before) and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(0.5)
        mine = lock_files() - before
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    # (Other processes on the machine may have made files meanwhile: only those unheld now.)
    mine = {n for n in mine if not lock_is_held(SHM_DIR / n)}
    assert mine, "the node made no shared-memory files"
    return inodes(mine)


@pytest.mark.skipif(not SHM_DIR.is_dir(), reason="no /dev/shm")
def test_files_of_a_killed_process_are_removed_and_live_ones_kept(ros_context):
    from rclpy.node import Node
    from std_msgs.msg import String

    live = Node("shm_live", context=ros_context)
    live.create_publisher(String, "shm_probe", 10)
    live.create_subscription(String, "shm_probe", lambda m: None, 10)
    # This process's files exist (a condition with a deadline, not a fixed delay).
    deadline = time.monotonic() + 30
    while not (own_shm_files() & lock_files()) and time.monotonic() < deadline:
        time.sleep(0.05)
    stale = killed_node_files()
    held_before = own_shm_files() & lock_files()
    assert held_before and all(lock_is_held(SHM_DIR / n) for n in held_before)
    report = clean_stale_shm()
    after = lock_files()
    assert not still_there(stale), sorted(still_there(stale))
    for name in stale:
        if name.startswith("fastrtps_") and name not in after and not name.startswith("fastrtps_port"):
            assert not (SHM_DIR / name[:-3]).exists()   # the segment went with its lock
    assert report.segments + report.ports >= len(stale)
    # Every file this live process holds is still there.
    assert held_before <= after
    assert all((SHM_DIR / n[:-3]).exists() for n in held_before)
    live.destroy_node()


@pytest.mark.slow
@pytest.mark.skipif(not SHM_DIR.is_dir(), reason="no /dev/shm")
def test_rob1a_run_cleans_stale_files_at_start(tmp_path: Path):
    stale = killed_node_files()
    # A domain of its own, not this session's, where an earlier test's nodes may still be
    # leaving the graph (however long that takes, they would make the run void).
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_DOMAIN_ID", CLAIMED_ENV)}
    proc = run_cli("run", "--max-time", "1", "--quiet", "-o", tmp_path / "run", timeout=300, env=env)
    assert proc.code in (0, 1), proc.stderr
    assert not still_there(stale), sorted(still_there(stale))
