"""The receive-rate statistics of ``rob1a topic hz``, printed as ``ros2 topic hz`` prints them."""

from __future__ import annotations

import pytest

from rob1a_bringup.tools.rate import RateWindow


def test_periods_of_49_and_51_ms_print_20_hz_like_ros2():
    window = RateWindow()
    t = 0
    for i in range(21):
        window.add(t)
        t += 49_000_000 if i % 2 else 51_000_000
    assert window.stats().text() == "average rate: 20.000\n\tmin: 0.049s max: 0.051s std dev: 0.00100s window: 20"
    assert window.count == 21


def test_the_window_keeps_the_last_periods_and_a_clock_going_back_starts_again():
    window = RateWindow(size=5)
    assert window.stats() is None
    for t in [0, 100, 200, 300, 400, 500, 550, 600, 650, 700, 750]:
        window.add(t * 1_000_000)
    stats = window.stats()
    assert stats.window == 5 and stats.rate == pytest.approx(20.0) and stats.max == pytest.approx(0.05)
    window.add(0)  # e.g. a sim restarted
    assert window.stats() is None
    with pytest.raises(ValueError):
        RateWindow(size=0)
