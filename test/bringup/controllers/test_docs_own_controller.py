"""docs/own_controller.md's node: the page shows the file's own lines (imports, LockstepController,
the Jazzy main()), and that file, run as a script, ends quietly on Ctrl-C."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rclpy.node import Node

from ros_helpers import own_domain

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[3]
PAGE = REPO / "docs" / "own_controller.md"
NODE_FILE = REPO / "docs" / "examples" / "lite_node.py"


def documented_block() -> list[str]:
    """The python block under '## A complete node', without its elisions (``...`` lines)."""
    section = PAGE.read_text().split("## A complete node", 1)[1]
    block = re.search(r"```python\n(.*?)```", section, re.S)
    assert block is not None, "no python block under '## A complete node'"
    return [line for line in block.group(1).splitlines() if line.strip() and not line.strip().startswith("...")]


def test_the_page_shows_the_files_own_lines_with_the_import_and_the_jazzy_main():
    shown = documented_block()
    assert "from rob1a_interfaces.ros.controller import LockstepController" in shown
    assert "    except (KeyboardInterrupt, ExternalShutdownException):" in shown
    assert "        rclpy.try_shutdown()" in shown
    # Every shown line is the file's, in the file's order: the page cannot drift from what runs.
    lines = iter(NODE_FILE.read_text().splitlines())
    missing = [line for line in shown if not any(line == other for other in lines)]
    assert missing == [], f"lines on the page that {NODE_FILE.name} does not have (in this order): {missing}"


def wait_for_node(probe: Node, name: str, proc: subprocess.Popen, timeout: float = 60.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if name in probe.get_node_names():
            return True
        time.sleep(0.05)
    return False


def test_the_documented_node_ends_on_ctrl_c_with_no_traceback():
    """SIGINT once it is in the graph, spinning (waiting for ticks), as Ctrl-C in its terminal.
    On a domain of its own: a node of that name left by another test must not be taken for it."""
    with own_domain() as (claim, context):
        proc = subprocess.Popen([sys.executable, str(NODE_FILE), "--ros-args", "-p", "use_sim_time:=true"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=claim.pass_to(dict(os.environ)))
        probe = Node("probe", context=context)
        err = interrupt_when_up(proc, probe)
    assert proc.returncode in (0, 130), (proc.returncode, err)
    assert "Traceback" not in err and "Exception" not in err, err


def interrupt_when_up(proc: subprocess.Popen, probe: Node) -> str:
    """Ctrl-C to ``proc`` once its node is in the graph; its standard error."""
    try:
        assert wait_for_node(probe, "lite_controller", proc), proc.communicate(timeout=10)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        return err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        probe.destroy_node()
