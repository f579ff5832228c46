"""Shared pytest set-up: ROS isolation and an in-process rclpy context per test.

Every test session gets a private ROS domain id and localhost-only discovery before rclpy
is imported anywhere, so parallel test runs (and anything else on the machine) never hear
each other.
"""

from __future__ import annotations

import os
import random
import sys
from pathlib import Path

# Isolation must happen before the first rclpy import.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100)))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "1")

import pytest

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
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)
