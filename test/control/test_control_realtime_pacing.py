"""RealtimeSchedule: realtime lockstep iterations on a fixed phase of the sim's tick grid."""

from __future__ import annotations

import pytest

from rob1a_control.realtime_pacing import RealtimeSchedule
from rob1a_control.timed_loop import TimedLoop

T = 0.05  # the lab's 20 Hz


def arrivals(latencies, *, start=100.0, rtf=1.0, first=1):
    """(stamp, wall arrival) of ticks first, first+1, ... published on the sim's grid."""
    return [((first + k) * T, start + (first + k) * T / rtf + lat) for k, lat in enumerate(latencies)]


def test_alternating_latency_does_not_reach_the_loop_period():
    # Every other tick carries the sonar readings through the filter node: 3 ms later.
    schedule = RealtimeSchedule(real_time_factor=1.0, period=T, offset=0.01)
    latencies = [0.0015 if k % 2 else 0.0045 for k in range(200)]
    dues = [schedule.due(stamp, now) for stamp, now in arrivals(latencies)]
    intervals = [b - a for a, b in zip(dues, dues[1:])]
    assert max(abs(i - T) for i in intervals) < 1e-9
    assert all(due >= now for due, (_, now) in zip(dues, arrivals(latencies)))
    assert schedule.late == schedule.relocks == 0


def test_the_loop_measures_no_period_error_on_the_schedule():
    schedule = RealtimeSchedule(real_time_factor=1.0, period=T, offset=0.01)
    dues = iter([schedule.due(stamp, now) for stamp, now in arrivals([0.001, 0.004] * 50)])
    loop = TimedLoop(T, pace=False, clock=lambda: wall)
    for wall in dues:  # each iteration begins at its moment on the schedule
        loop.begin()
        loop.end()
    assert loop.stats.iterations == 100
    assert loop.stats.period_error_percentile(99) < 1e-9


def test_tick_zero_runs_at_once_and_the_grid_locks_on_tick_one():
    schedule = RealtimeSchedule(real_time_factor=1.0, period=T, offset=0.01)
    # Tick 0 is re-sent while the nodes join: its arrival says nothing about the grid.
    assert schedule.due(0.0, 7.3) == 7.3
    assert not schedule.locked
    assert schedule.due(T, 10.002) == pytest.approx(10.012)
    assert schedule.locked
    assert schedule.due(2 * T, 10.0505) == pytest.approx(10.062)


def test_late_data_run_at_once_and_move_the_grid_later():
    schedule = RealtimeSchedule(real_time_factor=1.0, period=T, offset=0.01)
    schedule.due(T, 10.0)                                     # locked: due 10.010
    assert schedule.due(2 * T, 10.065) == 10.065              # 15 ms late, 5 ms past the room: now
    assert schedule.late == 1
    assert schedule.due(3 * T, 10.101) == pytest.approx(10.115)  # the grid kept 5 ms later
    assert schedule.relocks == 0


def test_a_stall_of_the_sim_locks_the_grid_again():
    schedule = RealtimeSchedule(real_time_factor=1.0, period=T, offset=0.01)
    schedule.due(T, 10.0)
    # The sim waited one tick for an ack: tick 2 comes a whole period late.
    assert schedule.due(2 * T, 10.1005) == pytest.approx(10.1105)
    assert schedule.relocks == 1 and schedule.late == 0
    assert schedule.due(3 * T, 10.151) == pytest.approx(10.1605)


def test_real_time_factor_scales_the_wall_period_and_caps_the_offset():
    schedule = RealtimeSchedule(real_time_factor=5.0, period=T, offset=0.01)
    assert schedule.wall_period == pytest.approx(0.01)
    assert schedule.offset == pytest.approx(0.0025)           # a quarter of the wall period
    dues = [schedule.due(stamp, now) for stamp, now in arrivals([0.0005, 0.002] * 20, rtf=5.0)]
    assert all(abs((b - a) - 0.01) < 1e-9 for a, b in zip(dues, dues[1:]))


@pytest.mark.parametrize("kwargs, message", [
    ({"real_time_factor": 0.0, "period": T, "offset": 0.01}, "real_time_factor must be > 0"),
    ({"real_time_factor": 1.0, "period": 0.0, "offset": 0.01}, "period must be > 0 s"),
    ({"real_time_factor": 1.0, "period": T, "offset": -0.001}, "offset must be >= 0 s"),
])
def test_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        RealtimeSchedule(**kwargs)
