"""Controller responses on known error sequences."""

from __future__ import annotations

import pytest

from rob1a_control.controllers import PD, PID, BangBang, ControllerSpec, Proportional, make_controller

DT = 0.1


def respond(controller, errors):
    return [controller.update(e, DT) for e in errors]


def test_bang_bang_is_a_constant_correction_whose_sign_flips_with_the_error():
    out = respond(BangBang(10.0), [0.2, 0.01, -0.01, -0.5, 0.3])
    assert out == [10.0, 10.0, -10.0, -10.0, 10.0]


def test_bang_bang_deadband_and_limit():
    assert respond(BangBang(10.0, deadband=0.02), [0.01, -0.015, 0.05]) == [0.0, 0.0, 10.0]
    assert respond(BangBang(10.0, delta_max=4.0), [1.0, -1.0]) == [4.0, -4.0]


def test_p_is_proportional_and_limited_to_delta_max():
    out = respond(Proportional(100.0, delta_max=20.0), [0.05, 0.1, -0.1, 0.5, -0.3])
    assert out == pytest.approx([5.0, 10.0, -10.0, 20.0, -20.0])


def test_pd_skips_the_derivative_on_the_first_pass_then_adds_kd_times_the_slope():
    pd = PD(kp=100.0, kd=10.0)
    out = respond(pd, [0.1, 0.1, 0.2, 0.15])
    assert out[0] == pytest.approx(10.0)                    # derivOk is False: P only
    assert out[1] == pytest.approx(10.0)                    # flat error: no derivative
    assert out[2] == pytest.approx(20.0 + 10.0 * 1.0)       # slope +0.1 per 0.1 s = 1 /s
    assert out[3] == pytest.approx(15.0 - 10.0 * 0.5)
    pd.reset()
    assert pd.update(0.5, DT) == pytest.approx(50.0)        # first pass again after reset


def test_pd_parallel_to_the_wall_at_any_distance_gives_a_small_derivative():
    pd = PD(kp=0.0, kd=10.0)
    assert respond(pd, [0.3, 0.3, 0.3]) == [0.0, 0.0, 0.0]


def test_pd_correction_is_limited():
    assert respond(PD(100.0, 50.0, delta_max=15.0), [0.0, 1.0])[1] == 15.0


def test_pid_integrates_the_error_and_the_integral_stays_bounded():
    pid = PID(kp=0.0, ki=10.0, kd=0.0, integral_max=0.5)
    out = respond(pid, [1.0] * 20)
    assert out[:3] == pytest.approx([1.0, 2.0, 3.0])        # ki * sum(error * dt)
    assert max(out) == pytest.approx(5.0)                    # ki * integral_max
    assert pid.integral == pytest.approx(0.5)
    out = respond(pid, [-1.0] * 3)                           # unwinds at once: no windup beyond the clamp
    assert out == pytest.approx([4.0, 3.0, 2.0])


def test_pid_does_not_wind_up_while_saturated():
    pid = PID(kp=10.0, ki=10.0, kd=0.0, delta_max=12.0)
    respond(pid, [2.0] * 50)                                 # saturated the whole time (kp * e = 20)
    assert pid.integral == pytest.approx(0.0)
    assert pid.update(0.0, DT) == pytest.approx(0.0)         # so no overshoot once the error is gone


def test_pid_reset_clears_integral_and_derivative_memory():
    pid = PID(kp=1.0, ki=1.0, kd=1.0)
    respond(pid, [1.0, 2.0])
    pid.reset()
    assert pid.integral == 0.0
    assert pid.update(1.0, DT) == pytest.approx(1.0 + 0.1)   # P + I, derivative skipped


@pytest.mark.parametrize(
    "spec, cls",
    [
        (ControllerSpec(type="bang_bang", delta=5.0), BangBang),
        (ControllerSpec(type="p", kp=1.0), Proportional),
        (ControllerSpec(type="pd", kp=1.0, kd=1.0), PD),
        ({"type": "pid", "kp": 1.0, "ki": 1.0, "kd": 0.0, "integral_max": 2.0}, PID),
    ],
)
def test_make_controller(spec, cls):
    assert type(make_controller(spec)) is cls


def test_bad_controller_settings():
    with pytest.raises(ValueError, match="unknown controller type"):
        make_controller(ControllerSpec(type="fuzzy"))
    with pytest.raises(ValueError, match="delta_max"):
        Proportional(1.0, delta_max=-1.0)
