"""The filter library against the handout's numbers (chapter 5), at 10 Hz sampling."""

from __future__ import annotations

import math
import random
import statistics
import subprocess
import sys

import numpy as np
import pytest

from rob1a_interfaces.errors import Rob1aError
from rob1a_filters import (
    BiasEstimator,
    FIRFilter,
    FilterChain,
    FilterConfigError,
    FilterInputError,
    FirstOrderIIR,
    IIRFilter,
    MedianFilter,
    MovingAverage,
    cutoff_frequency,
    dc_gain,
    frequency_response,
)

FS = 10.0  # Hz: a new sonar reading every 100 ms


def run(filt, xs):
    return [filt.update(x) for x in xs]


# ---------------------------------------------------------------- cutoffs (fig. 5.1, 5.2)

@pytest.mark.parametrize(
    ("filt", "expected_hz"),
    [
        (MovingAverage(2), 1.55),
        (MovingAverage(10), 0.40),
        (FirstOrderIIR(0.6), 1.55),
        (FirstOrderIIR(0.22), 0.40),
    ],
    ids=["ma2", "ma10", "iir0.6", "iir0.22"],
)
def test_cutoff_frequencies_match_the_handout(filt, expected_hz):
    fc = filt.cutoff_frequency(FS)
    assert fc == pytest.approx(expected_hz, abs=0.05)
    # it is the half-power point: |H(fc)|^2 = 1/2, and the gain is higher just below it
    h = filt.frequency_response([fc, 0.95 * fc], FS)
    assert abs(h[0]) ** 2 == pytest.approx(0.5, abs=1e-6)
    assert abs(h[1]) ** 2 > 0.5


def test_cutoffs_to_three_decimals():
    # exact values of the models, so that a change of formula or grid shows up
    assert MovingAverage(2).cutoff_frequency(FS) == pytest.approx(1.5527, abs=1e-3)
    assert MovingAverage(10).cutoff_frequency(FS) == pytest.approx(0.4041, abs=1e-3)
    # first-order IIR in closed form: cos(w) = 1 - b0^2 / (2 a1)
    for b0 in (0.6, 0.22):
        a1 = 1 - b0
        closed = math.acos(1 - b0 * b0 / (2 * a1)) * FS / (2 * math.pi)
        assert FirstOrderIIR(b0).cutoff_frequency(FS) == pytest.approx(closed, abs=1e-6)


def test_frequency_response_formulas():
    f = np.linspace(0, FS / 2, 7)
    w = 2 * np.pi * f / FS
    # eq. 5.3, MA of order 2
    h_ma = frequency_response([1 / 3] * 3, freqs_hz=f, fs=FS)
    assert np.allclose(h_ma, sum(np.exp(-1j * w * k) for k in range(3)) / 3)
    # eq. 5.8
    h_iir = frequency_response([0.6], [0.4], freqs_hz=f, fs=FS)
    assert np.allclose(h_iir, 0.6 / (1 - 0.4 * np.exp(-1j * w)))
    # the MA of order 2 has a zero at Fs / 3
    assert abs(frequency_response([1 / 3] * 3, freqs_hz=[FS / 3], fs=FS)[0]) < 1e-12


def test_cutoff_scales_with_sampling_rate_and_none_for_pass_through():
    assert MovingAverage(2).cutoff_frequency(20.0) == pytest.approx(2 * MovingAverage(2).cutoff_frequency(FS))
    assert MovingAverage(0).cutoff_frequency(FS) is None
    assert FirstOrderIIR(1.0).cutoff_frequency(FS) is None
    assert cutoff_frequency([1.0, -1.0], fs=FS) is None  # high-pass: no DC gain


def test_lower_b0_and_higher_order_filter_more():
    assert MovingAverage(10).cutoff_frequency(FS) < MovingAverage(4).cutoff_frequency(FS) < MovingAverage(2).cutoff_frequency(FS)
    assert FirstOrderIIR(0.22).cutoff_frequency(FS) < FirstOrderIIR(0.4).cutoff_frequency(FS) < FirstOrderIIR(0.6).cutoff_frequency(FS)


# ---------------------------------------------------------------- time domain

def test_moving_average_is_the_mean_of_the_last_n_plus_1():
    ma = MovingAverage(2)
    out = run(ma, [3.0, 6.0, 9.0, 12.0])
    # primed with the first reading: (3+3+3)/3, (3+3+6)/3, (3+6+9)/3, (6+9+12)/3
    assert out == pytest.approx([3.0, 4.0, 6.0, 9.0])
    assert ma.warmed_up
    assert MovingAverage(2).b == pytest.approx((1 / 3, 1 / 3, 1 / 3))


def test_first_order_iir_recursion():
    iir = FirstOrderIIR(0.6)
    assert iir.a == pytest.approx((0.4,))
    out = run(iir, [1.0, 2.0, 2.0])
    assert out == pytest.approx([1.0, 0.4 * 1.0 + 0.6 * 2.0, 0.4 * 1.6 + 0.6 * 2.0])


def test_general_fir_and_iir():
    fir = FIRFilter([0.5, 0.25, 0.25])
    assert run(fir, [4.0, 8.0, 0.0]) == pytest.approx([4.0, 6.0, 3.0])
    iir = IIRFilter(b=[0.25, 0.25], a=[0.5])
    assert iir.dc_gain == pytest.approx(1.0)
    out = run(iir, [2.0, 2.0, 6.0])
    # y = 0.5 y[n-1] + 0.25 x[n] + 0.25 x[n-1], primed at 2
    assert out == pytest.approx([2.0, 2.0, 0.5 * 2 + 0.25 * 6 + 0.25 * 2])


@pytest.mark.parametrize(
    "filt",
    [MovingAverage(2), MovingAverage(10), FirstOrderIIR(0.6), FirstOrderIIR(0.22),
     FIRFilter([0.2, 0.3, 0.5]), IIRFilter([0.1, 0.1], [1.2, -0.4])],
    ids=repr,
)
def test_dc_gain_is_one(filt):
    assert filt.dc_gain == pytest.approx(1.0)
    assert abs(filt.frequency_response([0.0], FS)[0]) == pytest.approx(1.0)
    out = run(filt, [0.0] * 3 + [0.87] * 200)
    assert out[-1] == pytest.approx(0.87, abs=1e-9)


def step_half_rise_index(filt, steps=40):
    """Samples after a 0 -> 1 step until the output reaches 0.5."""
    run(filt, [0.0] * 30)
    out = run(filt, [1.0] * steps)
    return next(i for i, y in enumerate(out) if y >= 0.5 - 1e-12)


def test_moving_average_delay_grows_with_order():
    delays = {n: step_half_rise_index(MovingAverage(n)) for n in (0, 2, 4, 10)}
    assert delays == {0: 0, 2: 1, 4: 2, 10: 5}  # N / 2 samples
    # same from the phase: group delay N/2 samples at low frequency
    for n in (2, 10):
        f = np.array([0.01, 0.02])
        phase = np.unwrap(np.angle(MovingAverage(n).frequency_response(f, FS)))
        group_delay_samples = -(phase[1] - phase[0]) / (2 * np.pi * (f[1] - f[0]) / FS)
        assert group_delay_samples == pytest.approx(n / 2, abs=1e-6)


def test_noise_variance_drops_as_the_theory_says():
    rng = random.Random(4)
    xs = [1.0 + rng.gauss(0.0, 0.05) for _ in range(6000)]
    raw_var = statistics.pvariance(xs)
    ma = run(MovingAverage(4), xs)[20:]
    iir = run(FirstOrderIIR(0.22), xs)[50:]
    assert statistics.pvariance(ma) / raw_var == pytest.approx(1 / 5, rel=0.1)
    assert statistics.pvariance(iir) / raw_var == pytest.approx(0.22 / (2 - 0.22), rel=0.1)


def test_warm_up():
    ma = MovingAverage(3)
    states = [ma.warmed_up]
    for x in range(4):
        ma.update(x)
        states.append(ma.warmed_up)
    assert states == [False, False, False, False, True]
    iir = FirstOrderIIR(0.22)
    # 0.78^n < 5 % from n = 13
    assert iir.settle_samples == 13
    run(iir, [1.0] * 12)
    assert not iir.warmed_up
    iir.update(1.0)
    assert iir.warmed_up
    assert FirstOrderIIR(1.0).settle_samples == 1


def test_reset_forgets_the_past():
    for filt in (MovingAverage(4), FirstOrderIIR(0.3), MedianFilter(5)):
        run(filt, [10.0] * 20)
        filt.reset()
        assert not filt.warmed_up
        assert filt.update(1.0) == pytest.approx(1.0)


def test_filters_refuse_non_finite_readings():
    for filt in (MovingAverage(2), FirstOrderIIR(0.5), MedianFilter(3), BiasEstimator(3), FilterChain([MovingAverage(1)])):
        with pytest.raises(FilterInputError, match="NoDetectionGate"):
            filt.update(math.nan)


# ---------------------------------------------------------------- median (section 5.3)

def test_median_of_the_handout_set():
    med = MedianFilter(5)
    out = run(med, [0.87, 0.91, 0.89, 2.51, 0.92])
    assert out[-1] == 0.91
    assert med.half_width == 2 and med.warmed_up


def test_median_removes_isolated_spikes_that_a_moving_average_passes():
    rng = random.Random(7)
    truth = 0.9
    xs = [truth + rng.gauss(0.0, 0.01) for _ in range(200)]
    spikes = range(10, 200, 17)
    for i in spikes:
        xs[i] = 2.51
    ma_only = run(MovingAverage(2), xs)
    median_then_ma = run(FilterChain([MedianFilter(3), MovingAverage(2)]), xs)
    ma_error = max(abs(y - truth) for y in ma_only)
    median_error = max(abs(y - truth) for y in median_then_ma)
    assert ma_error > 0.5  # a spike of 1.6 m, divided by 3, still reaches the output
    assert median_error < 0.05


def test_median_window_two_spikes():
    # a 5-window rejects two spikes in a row, a 3-window does not
    xs = [1.0] * 5 + [9.0, 9.0] + [1.0] * 5
    assert max(run(MedianFilter(5), xs)) == 1.0
    assert max(run(MedianFilter(3), xs)) == 9.0


# ---------------------------------------------------------------- bias

def test_bias_estimator_corrects_against_a_known_reference():
    rng = random.Random(1)
    true_heading, bias = 90.0, 7.5
    est = BiasEstimator(50, reference=true_heading)
    readings = [true_heading + bias + rng.gauss(0.0, 2.0) for _ in range(120)]
    out = run(est, readings)
    assert out[:49] == readings[:49]  # pass-through while estimating
    assert not BiasEstimator(50).warmed_up
    assert est.warmed_up and est.correcting
    assert est.bias == pytest.approx(bias, abs=1.0)
    assert statistics.fmean(out[50:]) == pytest.approx(true_heading, abs=1.0)
    assert est.mean == pytest.approx(statistics.fmean(readings[:50]))


def test_bias_estimator_reports_the_mean_offset_without_reference():
    est = BiasEstimator(4)
    out = run(est, [0.52, 0.48, 0.51, 0.49, 0.70])
    assert out == [0.52, 0.48, 0.51, 0.49, 0.70]  # unchanged
    assert est.mean == pytest.approx(0.5) and est.bias == pytest.approx(0.5)
    assert not est.correcting


def test_bias_estimate_survives_reset_but_not_restart():
    est = BiasEstimator(3, reference=1.0)
    run(est, [1.2, 1.2, 1.2])
    est.reset()
    assert est.bias == pytest.approx(0.2) and est.update(1.5) == pytest.approx(1.3)
    est.restart()
    assert est.bias is None and est.update(1.5) == 1.5
    unfinished = BiasEstimator(3, reference=0.0)
    run(unfinished, [5.0, 5.0])
    unfinished.reset()  # an unfinished estimate starts over
    run(unfinished, [1.0, 1.0, 1.0])
    assert unfinished.bias == pytest.approx(1.0)


def test_stages_after_a_bias_restart_from_corrected_readings():
    chain = FilterChain([BiasEstimator(3, reference=45.0), FirstOrderIIR(0.5)])
    out = run(chain, [50.0] * 5)
    # two uncorrected readings pass, then the IIR restarts at the corrected 45 (no slow 50 -> 45 tail)
    assert out == pytest.approx([50.0, 50.0, 45.0, 45.0, 45.0])


def test_chain_of_bias_then_low_pass():
    rng = random.Random(3)
    chain = FilterChain([BiasEstimator(30, reference=0.5), FirstOrderIIR(0.22)])
    out = run(chain, [0.5 + 0.04 + rng.gauss(0, 0.01) for _ in range(100)])
    assert out[-1] == pytest.approx(0.5, abs=0.01)
    assert chain.bias_estimators[0].bias == pytest.approx(0.04, abs=0.005)
    assert chain.warmed_up


# ---------------------------------------------------------------- bad parameters

@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: MovingAverage(-1), r"moving average order=-1: must be an integer >= 0"),
        (lambda: MovingAverage(2.5), r"moving average order=2.5: must be an integer"),
        (lambda: FirstOrderIIR(0.0), r"first-order IIR b0=0.0: must be in \]0, 1\]"),
        (lambda: FirstOrderIIR(1.5), r"first-order IIR b0=1.5: must be in \]0, 1\]"),
        (lambda: FirstOrderIIR(math.nan), r"first-order IIR b0=nan: must be a finite number"),
        (lambda: MedianFilter(4), r"median window=4: must be odd"),
        (lambda: MedianFilter(0), r"median window=0: must be an integer >= 1"),
        (lambda: FilterChain([]), r"chain stages=\[\]: a filter chain needs at least one stage"),
        (lambda: FIRFilter([]), r"FIR coefficients b=\[\]: needs at least one coefficient"),
        (lambda: IIRFilter([0.1], [1.1]), r"IIR coefficients a=\[1.1\]: unstable feedback"),
        (lambda: BiasEstimator(0), r"bias samples=0: must be an integer >= 1"),
        (lambda: BiasEstimator(5, reference=math.inf), r"bias reference=inf: must be a finite number"),
        (lambda: cutoff_frequency([1.0], fs=0.0), r"sampling frequency fs=0.0: must be a finite number > 0"),
    ],
)
def test_bad_parameters_raise_a_clear_error(build, message):
    with pytest.raises(FilterConfigError, match=message):
        build()
    assert issubclass(FilterConfigError, Rob1aError) and issubclass(FilterConfigError, ValueError)  # docs/filters.md


def test_dc_gain_function():
    assert dc_gain([0.6], [0.4]) == pytest.approx(1.0)
    assert dc_gain([0.5, 0.5]) == pytest.approx(1.0)


def test_core_never_imports_rclpy():
    code = (
        "import sys, importlib, pkgutil, rob1a_filters\n"
        "for m in pkgutil.iter_modules(rob1a_filters.__path__):\n"
        "    if m.name != 'node': importlib.import_module('rob1a_filters.' + m.name)\n"
        "bad = [m for m in sys.modules if m.startswith('rclpy')]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
