"""Shared pytest set-up: ROS isolation and an in-process rclpy context per test.

Every test session (every pytest-xdist worker) claims a free ROS domain id of its own
(:mod:`rob1a_interfaces.ros.domain`, never the caller's exported ``ROS_DOMAIN_ID``) and
uses localhost-only discovery, before rclpy is imported anywhere: the suite passes while
other ROS 2 processes, test runs or rob1a runs use the machine. Subprocesses of the tests
inherit the claimed domain and do not claim another.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from rob1a_interfaces.ros.domain import process_domain

# Isolation must happen before the first rclpy import.
SESSION_DOMAIN = process_domain(use_exported=False)
SESSION_DOMAIN.pass_to(os.environ)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "1")

import pytest  # noqa: E402 - after the ROS isolation above, which must precede any rclpy import

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "src" / "rob1a_config"
sys.path.insert(0, str(REPO / "test"))


@pytest.fixture
def config_dir() -> Path:
    """The repository's config/ folder."""
    return CONFIG


@pytest.fixture
def ros_context():
    """A fresh, initialised rclpy Context, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=SESSION_DOMAIN.domain_id)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)
