"""NodeLog on rclpy's real logger: any severity in any order, throttling per key, text rcutils refuses."""

from __future__ import annotations

import pytest
from rclpy.logging import LoggingSeverity, get_logger

from rob1a_interfaces.ros.node_log import LEVELS, NodeLog, clean_text


@pytest.fixture
def logger():
    logger = get_logger("test_node_log")
    logger.set_level(LoggingSeverity.DEBUG)
    return logger


def test_rclpy_refuses_two_severities_from_one_call_site(logger):
    """The failure NodeLog exists for: one line that logs at two severities raises."""
    def log(level: str) -> None:
        (logger.warning if level == "warning" else logger.info)("x")

    log("warning")
    with pytest.raises(ValueError, match="severity cannot be changed"):
        log("info")


def test_every_severity_in_any_order_goes_out(logger):
    log = NodeLog(logger)
    for level in [*LEVELS, *reversed(LEVELS), "info", "error", "warning", "debug"]:
        assert log.at(level, f"a {level} line")
    assert log.at("no such level", "an unknown level is logged as a warning")


def test_throttling_is_per_key_and_says_how_many_it_held_back(logger):
    now = [0.0]
    lines: list[str] = []

    class Recorder:
        """rclpy's logger, keeping what went out."""
        def warning(self, text):
            lines.append(text)
            return logger.warning(text)

    log = NodeLog(Recorder(), clock=lambda: now[0])
    for i in range(100):
        log.warning(f"ignored value {i}", every=5.0, key="values")
        log.warning("another kind", every=5.0, key="other")
        now[0] += 0.01
    assert lines == ["ignored value 0", "another kind"]
    now[0] = 5.0
    assert log.warning("ignored value 100", every=5.0, key="values")
    assert lines[-1] == "ignored value 100 (and 99 more like it since the last one)"
    assert not log.warning("ignored value 101", every=5.0, key="values")


def test_a_flood_of_distinct_keys_is_forgotten_oldest_first(logger):
    """Memory stays bounded: past 1024 throttled keys the oldest are dropped (and may log again)."""
    log = NodeLog(logger, clock=lambda: 0.0)
    for i in range(5000):
        log.debug(f"line {i}", every=60.0)
    assert not log.debug("line 4999", every=60.0)   # recent: still throttled
    assert log.debug("line 0", every=60.0)          # long forgotten


def test_text_rcutils_cannot_take_is_cleaned_not_raised(logger):
    with pytest.raises(TypeError):
        logger.info("lone surrogate \udcff")   # rclpy's own logger raises on it
    log = NodeLog(logger)
    assert log.info("lone surrogate \udcff from a program")
    assert clean_text("a\0b") == "a\\0b"
    assert clean_text("\udcff") == "\\udcff"
