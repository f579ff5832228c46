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
