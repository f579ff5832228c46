"""Chain specs as the node parameters give them: ["median:5", "iir:0.6"]."""

from __future__ import annotations

import pytest

from rob1a_filters import (
    BiasEstimator,
    FIRFilter,
    FilterConfigError,
    FirstOrderIIR,
    MedianFilter,
    MovingAverage,
    parse_chain_spec,
)


def test_parse_and_build():
    spec = parse_chain_spec([" median:5 ", "IIR:0.6"])
    assert spec.items == ["median:5", "iir:0.6"]
    chain = spec.build()
    assert isinstance(chain.stages[0], MedianFilter) and chain.stages[0].window == 5
    assert isinstance(chain.stages[1], FirstOrderIIR) and chain.stages[1].b0 == 0.6
    assert str(spec) == "['median:5', 'iir:0.6']"


def test_every_kind():
    chain = parse_chain_spec(["ma:2", "fir:0.25,0.5,0.25", "bias:50", "bias:50:90.5"]).build()
    ma, fir, report, correct = chain.stages
    assert isinstance(ma, MovingAverage) and ma.order == 2
    assert isinstance(fir, FIRFilter) and fir.b == (0.25, 0.5, 0.25)
    assert isinstance(report, BiasEstimator) and report.samples == 50 and report.reference is None
    assert isinstance(correct, BiasEstimator) and correct.reference == 90.5


def test_each_build_is_a_new_independent_chain():
    spec = parse_chain_spec(["ma:2"])
    front, left = spec.build(), spec.build()
    assert front.stages[0] is not left.stages[0]
    front.update(1.0)
    assert left.update(5.0) == 5.0


@pytest.mark.parametrize(
    ("items", "message"),
    [
        ([], r"chain spec \[\]: empty; give at least one stage, e.g. \['ma:0'\]"),
        ("median:3", r"chain spec 'median:3': must be a list of strings"),
        (["median:4"], r"chain spec \['median:4'\] item 'median:4': median window=4: must be odd"),
        (["median:0"], r"item 'median:0': median window=0: must be an integer >= 1"),
        (["ma:-1"], r"item 'ma:-1': moving average order=-1: must be an integer >= 0"),
        (["ma:two"], r"item 'ma:two': order 'two' is not an integer"),
        (["ma"], r"item 'ma': expected 'ma:<order>'"),
        (["iir:1.5"], r"chain spec \['iir:1.5'\] item 'iir:1.5': first-order IIR b0=1.5: must be in \]0, 1\]"),
        (["iir:0"], r"item 'iir:0': first-order IIR b0=0.0: must be in \]0, 1\]"),
        (["median:3", "kalman:1"], r"chain spec \['median:3', 'kalman:1'\] item 'kalman:1': unknown filter kind 'kalman' \(known: bias, fir, iir, ma, median\)"),
        (["fir:0.5,x"], r"item 'fir:0.5,x': coefficient 'x' is not a number"),
        (["bias:0"], r"item 'bias:0': bias samples=0: must be an integer >= 1"),
        (["bias:10:1:2"], r"item 'bias:10:1:2': expected 'bias:<samples>\[:<reference>\]'"),
        ([3], r"item 3: must be a string"),
    ],
)
def test_bad_specs_name_the_spec_and_the_bad_part(items, message):
    with pytest.raises(FilterConfigError, match=message):
        parse_chain_spec(items)
