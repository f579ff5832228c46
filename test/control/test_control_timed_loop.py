"""TimedLoop: fixed period, measured execution time, never a negative sleep, overruns counted."""

from __future__ import annotations

import pytest

from rob1a_control.timed_loop import TimedLoop


class FakeClock:
    """A clock that only moves when the test (or the loop's sleep) moves it."""

    def __init__(self) -> None:
        self.now = 100.0
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += seconds


def run_iterations(loop: TimedLoop, clock: FakeClock, work_times: list[float]):
    reports = []
    for work in work_times:
        loop.begin()
        clock.now += work
        reports.append(loop.end())
    return reports


def test_waits_for_the_rest_of_the_period():
    clock = FakeClock()
    loop = TimedLoop(0.05, clock=clock, sleep=clock.sleep)
    reports = run_iterations(loop, clock, [0.01, 0.02, 0.0])
    assert clock.sleeps == pytest.approx([0.04, 0.03, 0.05])
    assert [r.exec_time for r in reports] == pytest.approx([0.01, 0.02, 0.0])
    assert loop.stats.overruns == 0
    assert clock.now == pytest.approx(100.15)  # exactly three periods


def test_never_sleeps_negative_and_counts_overruns_with_their_size():
    clock = FakeClock()
    loop = TimedLoop(0.05, clock=clock, sleep=clock.sleep)
    reports = run_iterations(loop, clock, [0.01, 0.08, 0.06, 0.2, 0.02])
    assert all(s > 0 for s in clock.sleeps)           # nothing negative, no zero sleeps either
    assert len(clock.sleeps) == 2                     # only the on-time iterations slept
    assert [r.overflow for r in reports] == [False, True, True, True, False]
    assert reports[1].overrun == pytest.approx(0.03)
    assert reports[2].overrun == pytest.approx(0.01)
    assert reports[3].overrun == pytest.approx(0.15)
    stats = loop.stats
    assert stats.iterations == 5
    assert stats.overruns == 3
    assert stats.max_overrun == pytest.approx(0.15)
    assert stats.max_exec_time == pytest.approx(0.2)


def test_exactly_one_period_of_work_is_an_overrun_of_zero_size_not_a_sleep():
    clock = FakeClock()
    loop = TimedLoop(0.05, clock=clock, sleep=clock.sleep)
    report = run_iterations(loop, clock, [0.05])[0]
    assert clock.sleeps == []
    assert report.wait == 0.0


def test_grid_is_kept_when_sleep_oversleeps_a_little():
    """Small sleep errors do not accumulate: the next period ends on the original grid."""
    clock = FakeClock()

    def sloppy_sleep(seconds: float) -> None:
        clock.sleeps.append(seconds)
        clock.now += seconds + 0.002

    loop = TimedLoop(0.05, clock=clock, sleep=sloppy_sleep)
    run_iterations(loop, clock, [0.01, 0.01, 0.01])
    assert clock.sleeps[1] == pytest.approx(0.038)   # 0.002 late start made up
    assert clock.now == pytest.approx(100.15 + 0.002)


def test_after_an_overrun_the_grid_restarts_without_a_burst():
    clock = FakeClock()
    loop = TimedLoop(0.05, clock=clock, sleep=clock.sleep)
    run_iterations(loop, clock, [0.12, 0.01])
    assert clock.sleeps == pytest.approx([0.04])  # a full period after the late iteration, not 0


def test_unpaced_mode_measures_but_never_sleeps():
    """Lockstep: sim ticks drive the iterations; execution time is compared with the period."""
    clock = FakeClock()
    loop = TimedLoop(0.05, clock=clock, sleep=clock.sleep, pace=False)
    reports = run_iterations(loop, clock, [0.01, 0.07, 0.02])
    assert clock.sleeps == []
    assert [r.overflow for r in reports] == [False, True, False]
    assert reports[1].overrun == pytest.approx(0.02)
    assert loop.stats.overruns == 1


def test_overrun_callback_and_run_helper():
    clock = FakeClock()
    seen = []
    loop = TimedLoop(0.05, clock=clock, sleep=clock.sleep, on_overrun=seen.append)
    works = iter([0.01, 0.09, 0.01])

    def body() -> bool:
        clock.now += next(works)
        return loop.stats.iterations < 2

    stats = loop.run(body)
    assert stats.iterations == 3
    assert len(seen) == 1 and seen[0].index == 1


def test_rejects_bad_period_and_end_without_begin():
    with pytest.raises(ValueError, match="period"):
        TimedLoop(0.0)
    with pytest.raises(RuntimeError):
        TimedLoop(0.05).end()


def test_period_errors_measure_how_regular_the_loop_ran():
    from rob1a_control.timed_loop import TimedLoop

    starts = iter([0.0, 0.001, 0.050, 0.051, 0.103, 0.104, 0.150, 0.151])
    loop = TimedLoop(0.05, clock=lambda: next(starts), pace=False)
    for _ in range(4):
        loop.begin()
        loop.end()
    # Starts at 0, 0.050, 0.103, 0.150: errors 0, 3 ms, 3 ms.
    errors = loop.stats.period_errors
    assert [round(e, 6) for e in errors] == [0.0, 0.003, 0.003]
    assert loop.stats.as_dict()["period_error_max_s"] == pytest.approx(0.003)
    assert loop.stats.period_error_percentile(50) == pytest.approx(0.003)


def test_restart_leaves_the_pause_out_of_the_period_errors():
    clock = FakeClock()
    loop = TimedLoop(0.05, clock=clock, sleep=clock.sleep, pace=False)
    loop.begin()
    loop.end()
    clock.now += 3.0            # start-up: the next tick waited for every node to join
    loop.restart()
    for _ in range(3):
        loop.begin()
        loop.end()
        clock.now += 0.05
    assert loop.stats.iterations == 4
    assert loop.stats.period_errors == pytest.approx([0.0, 0.0])
