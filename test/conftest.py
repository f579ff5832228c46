"""Shared pytest set-up.

The ROS isolation and the per-test rclpy context come from rob1a's own pytest plugin
(:mod:`rob1a.pytest_plugin`, docs/testing.md), so every ROS test of the suite exercises
it: every pytest process (every pytest-xdist worker) claims a free ROS domain id of its
own (never the caller's exported ``ROS_DOMAIN_ID``) and uses localhost-only discovery
before any test module imports rclpy; subprocesses of the tests inherit the claimed
domain and do not claim another; the ``ros_context`` fixture is a fresh, initialised
Context per test in that domain.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from rob1a_interfaces.ros.domain import process_domain

SESSION_DOMAIN = process_domain(use_exported=False)
"""This process's claim: the same one the plugin claims and exports (one per process)."""
os.environ.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "1")

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "src" / "rob1a_config"
sys.path.insert(0, str(REPO / "test"))


@pytest.fixture
def config_dir() -> Path:
    """The repository's config/ folder."""
    return CONFIG


TIMING_MODULES = frozenset({
    "test_control_realtime_pacing.py",   # the wall-clock period of a realtime control loop
    "test_rob1a_v02_by_hand.py",         # a handout program on the wall clock
    "test_vrep_by_hand.py",              # V-REP programs by hand against a realtime sim
    "test_recording_signals.py",         # how much of a realtime run a killed recorder keeps
    "test_ros_tools_commands.py",        # `rob1a topic hz` against a realtime sim
    "test_interfaces_spinning.py",       # wall-time bounds of the executor's slices
    "test_vrep_stream_transport.py",     # timeouts of the transport
})
"""Test files that measure the wall clock: under pytest-xdist (``--dist loadgroup``) they
run one after the other on one worker (the group ``timing``), never beside each other."""


ONE_WORKER_MODULES = {"test_installed_layout.py": "installed"}
"""Test files whose module-scoped fixture must be made once: the pip install of this checkout
(two at a time would share its build/ folder)."""


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    # Before xdist's own hook, which turns the group into the test's scheduling key.
    for item in items:
        if item.path.name in TIMING_MODULES:
            item.add_marker(pytest.mark.xdist_group("timing"))
        elif item.path.name in ONE_WORKER_MODULES:
            item.add_marker(pytest.mark.xdist_group(ONE_WORKER_MODULES[item.path.name]))
