"""NoDetectionGate: "no detection" readings never enter a filter; the chain restarts after a gap."""

from __future__ import annotations

import math

import pytest

from rob1a_filters import (
    FilterChain,
    FilterConfigError,
    FirstOrderIIR,
    MedianFilter,
    MovingAverage,
    NoDetectionGate,
    SensorFilter,
    is_no_detection,
    parse_chain_spec,
)

INF = math.inf


def test_no_detection_readings():
    assert all(is_no_detection(x) for x in (INF, -INF, math.nan, 0.0, -0.3))
    assert not is_no_detection(0.42)
    assert not is_no_detection(0.0, nonpositive=False)
    assert is_no_detection(math.nan, nonpositive=False)


def test_gate_drops_no_detection_and_resets_when_the_signal_returns():
    gate = NoDetectionGate(MovingAverage(2))
    out = [gate.update(x) for x in [1.0, 1.0, 1.0, INF, math.nan, 0.0, 0.4, 0.4]]
    assert out[:3] == [1.0, 1.0, 1.0]
    assert out[3:6] == [INF, INF, INF]  # published as "nothing detected"
    # the MA was reset: 0.4 is not averaged with the old 1.0 values
    assert out[6:] == pytest.approx([0.4, 0.4])
    assert gate.resets == 1 and gate.dropped == 3 and gate.gap == 0


def test_without_reset_the_filter_would_blend_old_values():
    gate = NoDetectionGate(MovingAverage(2), reset_after=5)  # a gap of 3 does not reset
    out = [gate.update(x) for x in [1.0, 1.0, 1.0, INF, INF, INF, 0.4]]
    assert out[-1] == pytest.approx((1.0 + 1.0 + 0.4) / 3)
    assert gate.resets == 0


def test_gap_length_is_configurable():
    gate = NoDetectionGate(FirstOrderIIR(0.5), reset_after=2)
    for x in [1.0, INF, 0.5]:  # gap of 1 < 2: no reset
        y = gate.update(x)
    assert y == pytest.approx(0.75) and gate.resets == 0
    for x in [INF, INF, 0.5]:  # gap of 2: reset
        y = gate.update(x)
    assert y == pytest.approx(0.5) and gate.resets == 1


def test_too_close_is_passed_on_not_hidden():
    gate = NoDetectionGate(MovingAverage(1))
    assert gate.update(0.3) == 0.3
    assert gate.update(-INF) == -INF  # REP 117: closer than min_range
    assert gate.update(0.02) == pytest.approx(0.02)  # chain was reset after the gap


def test_gap_at_start_is_not_a_reset_and_warm_up_follows_downstream():
    gate = NoDetectionGate(FilterChain([MedianFilter(3)]))
    assert gate.update(INF) == INF
    gate.update(1.0)
    assert gate.resets == 0 and not gate.warmed_up
    gate.update(1.0)
    gate.update(1.0)
    assert gate.warmed_up


def test_bad_gate_parameters():
    with pytest.raises(FilterConfigError, match="gate reset_after=0: must be an integer >= 1"):
        NoDetectionGate(MovingAverage(1), reset_after=0)
    with pytest.raises(FilterConfigError, match="gate downstream=42"):
        NoDetectionGate(42)  # type: ignore[arg-type]


def test_sensor_filters_of_the_node():
    sonar = SensorFilter.for_range(parse_chain_spec(["median:3", "iir:0.6"]), reset_after=1)
    assert [sonar.update(x) for x in [0.8, INF]] == [0.8, INF]
    heading = SensorFilter.for_heading(parse_chain_spec(["iir:0.5"], angular=True))
    assert heading.update(0.0) == 0.0  # North is a valid reading
    assert math.isnan(heading.update(math.nan))
    assert heading.update(359.0) == 359.0  # reset after the gap
    with pytest.raises(FilterConfigError, match="angular=True"):
        SensorFilter.for_heading(parse_chain_spec(["iir:0.5"]))
    biased = SensorFilter.for_range(parse_chain_spec(["bias:2:0.5"]))
    biased.update(0.6)
    assert biased.new_bias_estimates() == []
    biased.update(0.6)
    (stage,) = biased.new_bias_estimates()
    assert stage.bias == pytest.approx(0.1)
    assert biased.new_bias_estimates() == []  # reported once
