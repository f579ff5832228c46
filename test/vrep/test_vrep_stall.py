"""StallWatch: when a program that holds sim time still is told, and when its run ends.
Wall times are given, not waited for: the rule is checked at any machine speed."""

from __future__ import annotations

import pytest

from rob1a_vrep.stall import STALL_LIMIT_S, STALL_NOTICE_S, StallWatch


def watch_kinds(watch: StallWatch, looks: list[tuple[float, int, int]], waiting: bool = True) -> list[str]:
    """The events of a sequence of looks (wall time, steps, requests), as 'kind@time'."""
    said = []
    for now, steps, requests in looks:
        event = watch.observe(now, steps=steps, requests=requests, sim_time=3.25, waiting=waiting)
        if event is not None:
            said.append(f"{event.kind}@{now:g}")
    return said


def test_a_program_that_only_computes_is_told_once_then_stopped_at_the_limit():
    watch = StallWatch(notice_s=10, limit_s=60)
    looks = [(t, 5, 7) for t in (0, 5, 9.9, 10, 11, 30, 59.9, 60)]
    assert watch_kinds(watch, looks) == ["notice@10", "limit@60"]
    event = StallWatch(10, 60)
    event.observe(0, steps=5, requests=7, sim_time=3.25, waiting=True)
    notice = event.observe(10, steps=5, requests=7, sim_time=3.25, waiting=True)
    assert notice is not None and notice.text == (
        "the program has computed for 10 wall seconds without sleeping or reading a sensor: sim time stands still "
        "at t = 3.25 s while a program computes (the run ends as stalled after 60 wall seconds)")


def test_a_program_that_steps_is_never_told():
    watch = StallWatch(notice_s=10, limit_s=60)
    # a step every 8 wall seconds (a slow machine, a heavy program): never 10 s without one
    assert watch_kinds(watch, [(t, t // 8, 0) for t in range(0, 200, 2)]) == []


def test_the_clock_counts_only_while_the_sim_waits_for_the_program():
    watch = StallWatch(notice_s=10, limit_s=60)
    assert watch_kinds(watch, [(t, 0, 0) for t in range(0, 100, 5)], waiting=False) == []
    # the sim begins to wait at 100: the wall seconds count from there
    assert watch_kinds(watch, [(t, 0, 0) for t in (100, 105, 109, 110)]) == ["notice@110"]


def test_a_program_that_steps_again_after_the_notice_is_said_to_and_its_clock_restarts():
    watch = StallWatch(notice_s=10, limit_s=60)
    looks = [(0, 1, 0), (10, 1, 0), (12.5, 2, 1), (20, 2, 1), (22.5, 2, 1), (70, 2, 1), (72.5, 2, 1)]
    assert watch_kinds(watch, looks) == ["notice@10", "resumed@12.5", "notice@22.5", "limit@72.5"]


def test_requests_that_never_step_are_named_as_such():
    watch = StallWatch(notice_s=10, limit_s=60)
    watch.observe(0, steps=0, requests=0, sim_time=0.0, waiting=True)
    watch.observe(5, steps=0, requests=40, sim_time=0.0, waiting=True)
    event = watch.observe(10, steps=0, requests=80, sim_time=0.0, waiting=True)
    assert event is not None and "without sleeping or stepping (its requests still come, none that steps)" in event.text


def test_a_notice_later_than_the_limit_is_said_with_the_limit_and_bad_limits_are_refused():
    assert watch_kinds(StallWatch(notice_s=90, limit_s=30), [(0, 0, 0), (30, 0, 0)]) == ["limit@30"]
    assert STALL_NOTICE_S < STALL_LIMIT_S
    with pytest.raises(ValueError, match="positive wall seconds"):
        StallWatch(notice_s=0, limit_s=30)
