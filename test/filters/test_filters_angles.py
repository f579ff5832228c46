"""Angle mode: the compass wraps at 360, so 359 and 1 must filter to 0, never 180."""

from __future__ import annotations

import math
import random

import pytest

from rob1a_filters import (
    BiasEstimator,
    FIRFilter,
    FilterChain,
    FirstOrderIIR,
    MedianFilter,
    MovingAverage,
    compass_from_yaw,
    parse_chain_spec,
    quaternion_from_yaw,
    wrap_degrees,
    wrap_degrees_signed,
    yaw_from_compass,
    yaw_from_quaternion,
)


def circular_error(a: float, b: float) -> float:
    return abs(wrap_degrees_signed(a - b))


STAGES = {
    "fir": lambda: FIRFilter([0.5, 0.5]),
    "ma": lambda: MovingAverage(3),
    "iir": lambda: FirstOrderIIR(0.3),
    "median": lambda: MedianFilter(3),
    "bias-report": lambda: BiasEstimator(4, angular=True),
    "bias-correct": lambda: BiasEstimator(4, reference=0.0, angular=True),
}


@pytest.mark.parametrize("kind", sorted(STAGES))
def test_every_stage_filters_359_and_1_to_0(kind):
    chain = FilterChain([STAGES[kind]()], angular=True)
    out = [chain.update(x) for x in [359.0, 1.0] * 20]
    for y in out:
        assert 0.0 <= y < 360.0
        assert circular_error(y, 0.0) <= 1.0 + 1e-9  # never near 180
    stage = chain.stages[0]
    if isinstance(stage, BiasEstimator):
        # the mean of 359 and 1 is 0, so the bias against a reference of 0 is 0
        assert circular_error(stage.mean, 0.0) < 1e-9
        assert abs(stage.bias) < 1e-9
    elif isinstance(stage, MedianFilter):
        # a median is one of the readings, 359 or 1 (0 while the window fills), never 180
        assert {round(y) for y in out} <= {359, 0, 1}
        assert {round(y) for y in out[3:]} <= {359, 1}
    else:
        # a low-pass of 359, 1, 359, 1... is about 0
        assert circular_error(out[-1], 0.0) < 0.5
        # while without the angle mode it is about 180
        plain = STAGES[kind]()
        assert abs([plain.update(x) for x in [359.0, 1.0] * 20][-1] - 180.0) < 90.0


def test_chain_of_every_kind_through_north():
    rng = random.Random(5)
    chain = parse_chain_spec(["bias:20:0", "median:3", "fir:0.5,0.5", "ma:2", "iir:0.5"], angular=True).build()
    bias = 3.0
    out = [chain.update(wrap_degrees(bias + rng.gauss(0.0, 1.5))) for _ in range(200)]
    assert all(0.0 <= y < 360.0 for y in out)
    assert max(circular_error(y, 0.0) for y in out[30:]) < 2.5
    estimate = chain.bias_estimators[0]
    assert estimate.bias == pytest.approx(bias, abs=1.0)
    assert 0.0 <= estimate.mean < 360.0


def test_turning_through_north_is_followed_without_jump():
    chain = FilterChain([MovingAverage(2)], angular=True)
    headings = [wrap_degrees(350.0 + 2.0 * n) for n in range(15)]  # 350, 352, ... 18
    out = [chain.update(h) for h in headings]
    # a moving average of a ramp lags it by N/2 = 1 sample (2 degrees), also across North
    for h, y in list(zip(headings, out))[3:]:
        assert circular_error(y, h - 2.0) < 1e-9


def test_compass_bias_at_standstill_with_known_heading():
    rng = random.Random(9)
    true_heading, bias = 358.0, 6.0  # the compass reads around 4 degrees
    chain = parse_chain_spec(["bias:50:358", "iir:0.22"], angular=True).build()
    out = [chain.update(wrap_degrees(true_heading + bias + rng.gauss(0, 2.0))) for _ in range(150)]
    assert chain.bias_estimators[0].bias == pytest.approx(6.0, abs=1.0)
    assert circular_error(out[-1], true_heading) < 1.5


def test_median_works_on_unwrapped_values():
    chain = FilterChain([MedianFilter(5)], angular=True)
    out = [chain.update(x) for x in [358.0, 359.0, 1.0, 2.0, 0.0]]
    assert circular_error(out[-1], 0.0) < 1e-9


def test_wrap_helpers():
    assert wrap_degrees(360.0) == 0.0
    assert wrap_degrees(-1.0) == 359.0
    assert wrap_degrees(-1e-17) == 0.0
    assert wrap_degrees(725.0) == 5.0
    assert wrap_degrees_signed(190.0) == -170.0
    assert wrap_degrees_signed(180.0) == -180.0


@pytest.mark.parametrize(
    ("compass", "yaw"),
    [(0.0, math.pi / 2), (90.0, 0.0), (180.0, -math.pi / 2), (270.0, math.pi), (45.0, math.pi / 4)],
)
def test_compass_yaw_conversion(compass, yaw):
    assert yaw_from_compass(compass) == pytest.approx(yaw)
    assert compass_from_yaw(yaw) == pytest.approx(compass)
    q = quaternion_from_yaw(yaw)
    assert yaw_from_quaternion(*q) == pytest.approx(yaw) or abs(abs(yaw) - math.pi) < 1e-9
    assert compass_from_yaw(yaw_from_quaternion(*q)) == pytest.approx(compass)
