"""Every task's transitions as tables: observations in, state / result / command out.

Rob1A numbers used below: one odometer tick is 2*pi*0.03/200 = 0.942 mm of wheel travel;
a tick pair (left +1, right -1) turns the robot 0.72 degrees clockwise, so 125 pairs make
90 degrees. Commands are wheel % (left, right).
"""

from __future__ import annotations

import math
from typing import Any

import pytest

from rob1a_control.controllers import ControllerSpec
from rob1a_control.observation import Observation
from rob1a_interfaces.robot import load_robot
from rob1a_control.tasks import (
    BackAtStart,
    CornerTurn,
    FreeDirection,
    Move,
    Stop,
    TaskResult,
    Turn,
    TurnSide,
    WallEnd,
    WallFollow,
    WallMeasurement,
    WallSensing,
    Wander,
    choose_free_direction,
)

R, OK, KO = TaskResult.RUNNING, TaskResult.SUCCEEDED, TaskResult.FAILED
INF = math.inf
MPT = 2 * math.pi * 0.03 / 200  # metres per tick (Rob1A)


@pytest.fixture(scope="module")
def rob1a(request):
    from pathlib import Path

    return load_robot(Path(__file__).resolve().parents[2] / "src" / "rob1a_config" / "robots" / "rob1a.yaml")


@pytest.fixture(scope="module")
def p3dx():
    from pathlib import Path

    return load_robot(Path(__file__).resolve().parents[2] / "src" / "rob1a_config" / "robots" / "p3dx.yaml")


def obs(t: float, tl: int = 0, tr: int = 0, heading: float | None = None, **sonars: float) -> Observation:
    return Observation(time=t, sonars=sonars, heading=heading, ticks_left=tl, ticks_right=tr)


def ticks(metres: float) -> int:
    return round(metres / MPT)


def check_command(command, expected: Any, where: str) -> None:
    left, right = command.left, command.right
    if expected == "stop":
        assert (left, right) == (0.0, 0.0), where
    elif expected == "cw":
        assert left > 0 > right and left == pytest.approx(-right), where
    elif expected == "ccw":
        assert right > 0 > left and right == pytest.approx(-left), where
    elif expected == "fwd":
        assert left > 0 and right > 0, where
    elif expected == "back":
        assert left < 0 and right < 0, where
    elif expected is not None:
        assert (left, right) == pytest.approx(expected, abs=1e-6), where


def run_table(task, rows) -> list:
    """rows: (observation, expected state, expected result, expected command or None)."""
    steps = []
    for i, (o, state, result, command) in enumerate(rows):
        step = task.step(o)
        where = f"row {i} (t={o.time}): got {step}"
        if state is not None:
            assert step.state == state, where
        assert step.result is result, where
        check_command(step.command, command, where)
        steps.append(step)
    return steps


# --- turn --------------------------------------------------------------------------------
def test_turn_by_odometry_clockwise(rob1a):
    task = Turn(rob1a, by_deg=90, speed=40, min_speed=8, slow_down_deg=30, settle_time=0.15)
    steps = run_table(task, [
        (obs(0.00, 0, 0), "turning", R, (40, -40)),          # far: cruise speed, right turn
        (obs(0.05, 50, -50), "turning", R, (40, -40)),       # 36 deg done
        (obs(0.10, 104, -104), "turning", R, (20.16, -20.16)),  # 15.12 deg left: P ramp
        (obs(0.15, 124, -124), "settling", R, "stop"),       # 0.72 deg left <= 1 deg tolerance
        (obs(0.20, 125, -125), "settling", R, "stop"),       # still coasting: wait
        (obs(0.30, 125, -125), "settling", R, "stop"),
        (obs(0.35, 125, -125), "settling", OK, "stop"),      # still 0.15 s and within tolerance
    ])
    assert "error +0.00 deg" in steps[-1].reason
    assert task.step(obs(0.40, 125, -125)).result is OK      # finished tasks stay finished


def test_turn_by_odometry_counter_clockwise_and_overshoot_correction(rob1a):
    task = Turn(rob1a, by_deg=-36, speed=40, min_speed=8, slow_down_deg=30, settle_time=0.1)
    run_table(task, [
        (obs(0.00, 0, 0), "turning", R, (-40, 40)),          # negative = counter-clockwise
        (obs(0.05, -55, 55), "settling", R, "stop"),         # 39.6 deg: overshot by 3.6
        (obs(0.10, -55, 55), "settling", R, "stop"),
        (obs(0.15, -55, 55), "turning", R, (8, -8)),         # correction back at the minimum speed
        (obs(0.20, -51, 51), "settling", R, "stop"),         # 36.72 deg: within 1 deg
        (obs(0.30, -51, 51), "settling", OK, "stop"),
    ])


def test_turn_by_zero_succeeds_at_once(rob1a):
    task = Turn(rob1a, by_deg=0, settle_time=0.0)
    run_table(task, [(obs(0.0), "settling", OK, "stop")])


def test_turn_by_compass_averages_before_and_after_and_corrects_by_odometry(rob1a):
    task = Turn(rob1a, by_deg=90, using="compass", samples=3, settle_time=0.1, tolerance_deg=1.0)
    run_table(task, [
        (obs(0.00, heading=10), "sampling_start", R, "stop"),
        (obs(0.05, heading=11), "sampling_start", R, "stop"),
        (obs(0.10, heading=9), "sampling_start", R, "stop"),   # still 0.1 s: first sample
        (obs(0.15, heading=10), "sampling_start", R, "stop"),
        (obs(0.20, heading=11), "turning", R, (40, -40)),      # mean 10 -> goal 100; 89 to go
        (obs(0.25, 60, -60, heading=60), "turning", R, (40, -40)),
        (obs(0.30, 110, -110, heading=95), "turning", R, (8, -8)),  # 5 deg: min speed
        (obs(0.35, 118, -118, heading=99.5), "sampling_end", R, "stop"),
        (obs(0.40, 118, -118, heading=98), "sampling_end", R, "stop"),
        (obs(0.45, 118, -118, heading=98), "sampling_end", R, "stop"),  # still: sample 1
        (obs(0.50, 118, -118, heading=97), "sampling_end", R, "stop"),
        (obs(0.55, 118, -118, heading=99), "correcting", R, (8, -8)),   # mean 98: 2 deg short
        (obs(0.60, 121, -121, heading=100), "sampling_end", R, "stop"),  # +2.16 deg by odometry
        (obs(0.65, 121, -121, heading=100), "sampling_end", R, "stop"),
        (obs(0.70, 121, -121, heading=100), "sampling_end", R, "stop"),
        (obs(0.75, 121, -121, heading=100), "sampling_end", R, "stop"),
        (obs(0.80, 121, -121, heading=100.4), "sampling_end", OK, "stop"),
    ])
    assert task.final is not None and "1 correction" in task.final.reason


def test_turn_by_compass_across_north_follows_the_requested_direction(rob1a):
    """350 + 30 -> 20 deg: the error is measured through North, not the long way round."""
    task = Turn(rob1a, by_deg=30, using="compass", samples=1, settle_time=0.0)
    run_table(task, [
        (obs(0.00, heading=350), "turning", R, (40, -40)),
        (obs(0.05, 20, -20, heading=5), "turning", R, (20.0, -20.0)),   # 15 to go
        (obs(0.10, 40, -40, heading=19.5), "sampling_end", OK, "stop"),   # one sample, no settle time
    ])


def test_turn_to_heading_takes_the_shortest_way(rob1a):
    task = Turn(rob1a, to_heading=270, using="compass", samples=1, settle_time=0.0)
    run_table(task, [(obs(0.0, heading=10), "turning", R, (-40, 40))])   # 100 deg left, not 260 right
    task = Turn(rob1a, to_heading=10, using="compass", samples=1, settle_time=0.0)
    run_table(task, [(obs(0.0, heading=270), "turning", R, (40, -40))])


def test_turn_by_compass_waits_for_a_reading_then_times_out(rob1a):
    task = Turn(rob1a, by_deg=90, using="compass", timeout=0.2)
    run_table(task, [
        (obs(0.0), "sampling_start", R, "stop"),
        (obs(0.1), "sampling_start", R, "stop"),
        (obs(0.2), "sampling_start", KO, "stop"),
    ])
    assert "timeout after 0.2 s in state 'sampling_start'" in task.final.reason


def test_turn_on_the_odometry_grid_makes_up_for_earlier_errors(rob1a):
    """grid_deg: the goal is the nearest multiple of the grid in the run's odometry heading
    (cumulative ticks since the start); 3 tick pairs = 2.16 deg clockwise already."""
    task = Turn(rob1a, by_deg=90, grid_deg=90, speed=40, settle_time=0.0)
    run_table(task, [(obs(0.0, 3, -3), "turning", R, (40, -40))])
    assert task.goal_deg == pytest.approx(90 - 2.16)
    task = Turn(rob1a, by_deg=-90, grid_deg=90, speed=40, settle_time=0.0)
    run_table(task, [(obs(0.0, 3, -3), "turning", R, (-40, 40))])
    assert task.goal_deg == pytest.approx(-90 - 2.16)
    task = Turn(rob1a, by_deg=90, grid_deg=90, tolerance_deg=0.5, settle_time=0.0)
    run_table(task, [
        (obs(0.0, 3, -3), "turning", R, "cw"),
        (obs(0.5, 125, -125), "settling", OK, "stop"),    # 90 deg in the run's frame: 122 pairs turned
    ])
    assert "turned 87.8 deg" in task.final.reason
    with pytest.raises(ValueError, match="grid_deg"):
        Turn(rob1a, by_deg=90, using="compass", grid_deg=90)


def test_turn_side_passes_its_tolerance_and_grid_to_the_turn(rob1a):
    task = TurnSide(rob1a, settle_time=0.0, grid_deg=90, tolerance_deg=0.5)
    run_table(task, [(obs(0.0, 3, -3, left=0.3, right=INF), "turning", R, "cw")])
    assert task._inner.grid_deg == 90 and task._inner.tolerance == 0.5
    assert task._inner.goal_deg == pytest.approx(90 - 2.16)


def test_turn_arguments_are_checked(rob1a):
    with pytest.raises(ValueError, match="exactly one"):
        Turn(rob1a)
    with pytest.raises(ValueError, match="compass"):
        Turn(rob1a, to_heading=10)


# --- move --------------------------------------------------------------------------------
def test_move_distance_by_odometry_with_straight_line_correction(rob1a):
    task = Move(rob1a, distance=0.1, speed=50, min_speed=8, slow_down=0.1, straight_gain=3.0, settle_time=0.15)
    rows = [
        (obs(0.00, 0, 0), "moving", R, (50, 50)),
        (obs(0.05, 53, 53), "moving", R, (50 * (0.1 - 53 * MPT) / 0.1,) * 2),
        # left ran 2 ticks ahead: drifted 0.72 deg right -> steer left by 3 %/deg
        (obs(0.10, 100, 98), "moving", R, (8 - 2.16, 8 + 2.16)),
        (obs(0.15, 105, 105), "settling", R, "stop"),   # 1.0 mm to go <= 2 mm
        (obs(0.20, 105, 105), "settling", R, "stop"),
        (obs(0.30, 105, 105), "settling", OK, "stop"),
    ]
    steps = run_table(task, rows)
    assert "moved 0.099 m" in steps[-1].reason


def test_move_backwards(rob1a):
    task = Move(rob1a, distance=-0.2, speed=40, slow_down=0.0, settle_time=0.0)
    run_table(task, [
        (obs(0.0, 0, 0), "moving", R, (-40, -40)),
        (obs(0.1, -ticks(0.2), -ticks(0.2)), "settling", OK, "stop"),
    ])


@pytest.mark.parametrize(
    "distance, sonars, reason",
    [
        (1.0, {"front": 0.08}, "safety stop: obstacle ahead at 0.080 m (< 0.1 m)"),
        (1.0, {"front": -INF}, "safety stop: obstacle ahead at closer than the sonar minimum"),
        (-1.0, {"back": 0.05}, "safety stop: obstacle behind at 0.050 m"),
    ],
)
def test_move_safety_stop(rob1a, distance, sonars, reason):
    sign = 1 if distance > 0 else -1
    task = Move(rob1a, distance=distance)
    run_table(task, [
        (obs(0.0, 0, 0, front=0.5, back=0.5), "moving", R, "fwd" if sign > 0 else "back"),
        (obs(0.05, sign * 10, sign * 10, **{"front": 0.5, "back": 0.5, **sonars}), "moving", KO, "stop"),
    ])
    assert reason in task.final.reason


def test_move_safety_ignores_obstacles_on_the_other_side(rob1a):
    task = Move(rob1a, distance=-1.0)
    run_table(task, [
        (obs(0.0, 0, 0, front=0.02), "moving", R, "back"),
        (obs(0.05, -10, -10, front=0.02), "moving", R, "back"),
    ])


def test_move_until_front_reads_the_set_distance(rob1a):
    task = Move(rob1a, until_front=0.5, speed=50, min_speed=8, slow_down=0.1, tolerance=0.01, samples=2,
                settle_time=0.1)
    run_table(task, [
        (obs(0.00, 0, 0, front=INF), "approaching", R, (50, 50)),     # nothing ahead: cruise
        (obs(0.05, 20, 20, front=1.0), "approaching", R, (50, 50)),
        (obs(0.10, 40, 40, front=0.55), "approaching", R, (25, 25)),  # 5 cm to go
        (obs(0.15, 50, 50, front=0.505), "settling", R, "stop"),
        (obs(0.20, 50, 50, front=0.505), "settling", R, "stop"),
        (obs(0.25, 50, 50, front=0.503), "settling", R, "stop"),     # still: sample 1
        (obs(0.30, 50, 50, front=0.507), "settling", OK, "stop"),    # mean 0.505: within 1 cm
    ])


def test_move_until_front_backs_up_when_too_close_and_rechecks(rob1a):
    task = Move(rob1a, until_front=0.5, speed=50, slow_down=0.1, tolerance=0.01, samples=1, settle_time=0.0)
    steps = run_table(task, [
        (obs(0.00, 0, 0, front=0.40), "approaching", R, (-50, -50)),
        (obs(0.05, -10, -10, front=0.49), "approaching", R, (-8, -8)),
        # overshot: the settled reading is 2 cm too far; that error is driven by odometry
        (obs(0.10, -20, -20, front=0.52), "correcting", R, "stop"),
        (obs(0.15, -20, -20, front=0.52), "correcting", R, (10.0, 10.0)),    # 2 cm to go: P ramp
        (obs(0.20, -20 + ticks(0.019), -20 + ticks(0.019), front=0.50), "settling", R, "stop"),  # within 2 mm
        (obs(0.25, -20 + ticks(0.019), -20 + ticks(0.019), front=0.503), "settling", OK, "stop"),
    ])
    assert "1 correction(s)" in steps[-1].reason
    assert task.metrics()["corrections"] == 1


def test_move_until_front_corrects_by_the_averaged_error_not_the_live_reading(rob1a):
    """A noisy live reading inside the tolerance must not make the robot stand still settling
    again and again (the marks are lost after 5 s still): the averaged error is driven."""
    task = Move(rob1a, until_front=0.5, speed=50, slow_down=0.1, tolerance=0.01, samples=2, settle_time=0.0)
    run_table(task, [
        (obs(0.00, 0, 0, front=0.505), "settling", R, "stop"),      # within tolerance: settle, sample 1
        (obs(0.05, 0, 0, front=0.535), "correcting", R, "stop"),    # mean 0.52: 2 cm to go
        (obs(0.10, 0, 0, front=0.505), "correcting", R, "fwd"),     # live reading "in tolerance": still moves
    ])


def test_move_until_front_gives_up_after_max_distance(rob1a):
    task = Move(rob1a, until_front=0.5, max_distance=0.05)
    run_table(task, [
        (obs(0.0, 0, 0), "approaching", R, "fwd"),
        (obs(0.1, ticks(0.06), ticks(0.06)), "approaching", KO, "stop"),
    ])
    assert "no wall at 0.5 m within 0.05 m" in task.final.reason


# --- stop --------------------------------------------------------------------------------
def test_stop_for_a_duration_and_until_still(rob1a):
    task = Stop(rob1a, duration=0.2, settle_time=0.1)
    run_table(task, [
        (obs(0.0, 0, 0), "stopping", R, "stop"),
        (obs(0.1, 3, 3), "stopping", R, "stop"),     # still coasting
        (obs(0.2, 3, 3), "stopping", OK, "stop"),    # 0.2 s and still for 0.1 s
    ])
    task = Stop(rob1a, duration=0.0, wait_still=False)
    run_table(task, [(obs(0.0, 0, 0), "stopping", OK, "stop")])


# --- wall follow -------------------------------------------------------------------------
P100 = ControllerSpec(type="p", kp=100.0, delta_max=20.0)


def test_wall_follow_left_turns_away_when_close_and_back_when_far(rob1a):
    task = WallFollow(rob1a, side="left", set_point=0.3, speed=40, controller=P100, until=WallEnd(front_below=0.25))
    run_table(task, [
        (obs(0.00, left=0.30, front=INF), "following", R, (40, 40)),
        (obs(0.05, left=0.25, front=INF), "following", R, (45, 35)),    # too close: veer right
        (obs(0.10, left=0.25, front=INF), "following", R, (45, 35)),    # same reading: held
        (obs(0.15, left=0.40, front=INF), "following", R, (30, 50)),    # too far: veer left
        (obs(0.20, left=INF, front=INF), "wall_lost", R, (20, 60)),     # max range: full correction
        (obs(0.25, left=0.35, front=0.9), "following", R, (35, 45)),
        (obs(0.30, left=0.35, front=0.2), "following", OK, "stop"),     # obstacle ahead
    ])
    assert "obstacle ahead at 0.200 m" in task.final.reason
    assert task.metrics()["max_abs_error_m"] == pytest.approx(1.2)


def test_wall_follow_right_mirrors_the_correction(rob1a):
    task = WallFollow(rob1a, side="right", set_point=0.3, speed=40, controller=P100, until=WallEnd(duration=10))
    run_table(task, [
        (obs(0.00, right=0.25), "following", R, (35, 45)),     # too close to the right wall: veer left
        (obs(0.05, right=0.40), "following", R, (50, 30)),
    ])


def test_wall_follow_pd_skips_the_derivative_first_then_damps(rob1a):
    spec = ControllerSpec(type="pd", kp=100.0, kd=10.0, delta_max=50.0)
    task = WallFollow(rob1a, side="left", set_point=0.3, speed=40, controller=spec, until=WallEnd(duration=10))
    run_table(task, [
        (obs(0.0, left=0.28), "following", R, (42, 38)),       # P only on the first pass
        (obs(0.1, left=0.28), "following", R, (42, 38)),       # same reading: not a new measurement
        (obs(0.2, left=0.26), "following", R, (45, 35)),   # P 4 + D 10 x (0.02 / 0.2 s)
    ])


def test_wall_follow_corner_spins_away_until_the_front_clears(rob1a):
    task = WallFollow(rob1a, side="right", set_point=0.3, speed=40, controller=P100,
                      corner=CornerTurn(0.35, speed=30), until=WallEnd(duration=10))
    run_table(task, [
        (obs(0.0, right=0.3, front=0.6), "following", R, (40, 40)),
        (obs(0.1, right=0.3, front=0.34), "corner", R, (-30, 30)),    # right wall: spin left
        (obs(0.2, right=0.5, front=0.38), "corner", R, (-30, 30)),    # hysteresis: needs > 0.40
        (obs(0.3, right=0.3, front=0.8), "following", R, (40, 40)),
    ])


def test_wall_follow_front_hold_ignores_a_short_outlier(rob1a):
    """front_hold: the front must read below corner_turn (or until.front_below) that long."""
    task = WallFollow(rob1a, side="left", set_point=0.3, speed=40, controller=P100, corner=CornerTurn(0.35),
                      sensing=WallSensing(front_hold=0.2), until=WallEnd(front_below=0.1))
    run_table(task, [
        (obs(0.0, left=0.3, front=0.12), "following", R, (40, 40)),   # an outlier: not yet
        (obs(0.1, left=0.3, front=0.9), "following", R, (40, 40)),    # gone: the hold restarts
        (obs(0.2, left=0.3, front=0.3), "following", R, (40, 40)),
        (obs(0.3, left=0.3, front=0.3), "following", R, (40, 40)),
        (obs(0.4, left=0.3, front=0.3), "corner", R, (30, -30)),      # 0.2 s below 0.35: spin right
    ])
    task = WallFollow(rob1a, side="left", set_point=0.3, controller=P100, sensing=WallSensing(front_hold=0.1),
                      until=WallEnd(front_below=0.5))
    run_table(task, [
        (obs(0.0, left=0.3, front=0.4), "following", R, "fwd"),
        (obs(0.1, left=0.3, front=0.4), "following", OK, "stop"),
    ])
    assert task.final.reason == "obstacle ahead at 0.400 m (< 0.5 m for 0.1 s)"


def test_wall_follow_far_limit_steadies_the_correction_at_an_inside_corner(rob1a):
    """Beyond far_limit, and with the wall lost, the measurement is far_limit: a far reading
    and no detection give the same command (no derivative kick between them)."""
    spec = ControllerSpec(type="pd", kp=100.0, kd=10.0, delta_max=50.0)
    task = WallFollow(rob1a, side="left", set_point=0.3, speed=40, controller=spec, sensing=WallSensing(far_limit=0.5),
                      until=WallEnd(duration=9))
    run_table(task, [
        (obs(0.0, left=0.9), "following", R, (20, 60)),     # 0.9 -> 0.5: P -20, veer left
        (obs(0.1, left=INF), "wall_lost", R, (20, 60)),     # lost -> 0.5 as well: same command
        (obs(0.2, left=1.2), "following", R, (20, 60)),
    ])
    assert task.metrics()["wall_lost_ticks"] == 1


def test_wall_follow_lost_hold_bridges_a_dropout(rob1a):
    task = WallFollow(rob1a, side="left", set_point=0.3, speed=40, controller=P100, sensing=WallSensing(lost_hold=0.15),
                      corner=CornerTurn(0.3), until=WallEnd(duration=9))
    run_table(task, [
        (obs(0.00, left=0.25, front=0.8), "following", R, (45, 35)),
        (obs(0.10, left=INF, front=INF), "following", R, (45, 35)),     # dropouts: last readings kept
        (obs(0.20, left=0.25, front=0.8), "following", R, (45, 35)),
        (obs(0.30, left=INF, front=0.8), "following", R, (45, 35)),
        (obs(0.50, left=INF, front=0.8), "wall_lost", R, (20, 60)),     # 0.2 s without: the wall is lost
    ])


def test_wall_follow_dead_end_spin(rob1a):
    """A corner spin that turns dead_end_spin degrees without the front reading more than
    corner_clear is a dead end; a front that clears goes back to following."""
    task = WallFollow(rob1a, side="left", set_point=0.3, speed=40, controller=P100,
                      corner=CornerTurn(0.4, clear=0.75, speed=30), until=WallEnd(dead_end_spin=120))
    pairs = round(120 / 0.72)
    steps = run_table(task, [
        (obs(0.0, 0, 0, left=0.3, front=0.38), "corner", R, (30, -30)),
        (obs(0.5, 60, -60, left=0.3, front=0.6), "corner", R, (30, -30)),      # 0.6 < 0.75: not clear
        (obs(1.0, pairs - 1, -(pairs - 1), left=0.3, front=0.6), "corner", R, (30, -30)),
        (obs(1.1, pairs, -pairs, left=0.3, front=0.6), "corner", OK, "stop"),  # 120 deg: dead end
    ])
    assert steps[-1].reason.startswith("dead end: the corner spin turned 120 deg")
    task = WallFollow(rob1a, side="left", set_point=0.3, speed=40, controller=P100,
                      corner=CornerTurn(0.4, clear=0.75), until=WallEnd(dead_end_spin=120))
    run_table(task, [
        (obs(0.0, 0, 0, left=0.3, front=0.38), "corner", R, (30, -30)),
        (obs(0.5, 80, -80, left=0.3, front=0.8), "following", R, (40, 40)),   # the way on: follow
    ])
    with pytest.raises(ValueError, match="dead_end_spin needs corner_turn"):
        WallFollow(rob1a, side="left", set_point=0.3, until=WallEnd(dead_end_spin=120))
    with pytest.raises(ValueError, match="corner_clear must be above corner_turn"):
        WallFollow(rob1a, side="left", set_point=0.3, corner=CornerTurn(0.4, clear=0.4), until=WallEnd(duration=1))


def test_wall_follow_exit_on_distance_and_duration(rob1a):
    task = WallFollow(rob1a, side="left", set_point=0.3, controller=P100, until=WallEnd(distance=0.5))
    run_table(task, [
        (obs(0.0, 0, 0, left=0.3), "following", R, "fwd"),
        (obs(1.0, ticks(0.3), ticks(0.3), left=0.3), "following", R, "fwd"),
        (obs(2.0, ticks(0.51), ticks(0.51), left=0.3), "following", OK, "stop"),
    ])
    assert "travelled 0.51 m" in task.final.reason
    task = WallFollow(rob1a, side="left", set_point=0.3, controller=P100, until=WallEnd(duration=1.5))
    run_table(task, [
        (obs(10.0, left=0.3), "following", R, "fwd"),
        (obs(11.45, left=0.3), "following", R, "fwd"),
        (obs(11.5, left=0.3), "following", OK, "stop"),
    ])


def test_wall_follow_exit_back_at_start_by_odometry_after_a_minimum_time(rob1a):
    task = WallFollow(rob1a, side="left", set_point=0.3, controller=P100,
                      until=WallEnd(back_at_start=BackAtStart(radius=0.1, after=5.0)))
    out, back = ticks(0.3), ticks(0.02)
    run_table(task, [
        (obs(0.0, 0, 0, left=0.3), "following", R, "fwd"),
        (obs(1.0, 0, 0, left=0.3), "following", R, "fwd"),                # at the start, but too early
        (obs(3.0, out, out, left=0.3), "following", R, "fwd"),            # 0.3 m away
        (obs(6.0, back, back, left=0.3), "following", OK, "stop"),        # back within 0.1 m after 5 s
    ])
    assert "back at the start" in task.final.reason


def test_wall_follow_weighted_measurement_is_consistent_for_a_parallel_wall(p3dx):
    """Each detecting sonar's reading projects to the same wall distance."""
    weights = {"s0": 0.75, "s1": 0.55, "s2": 0.5, "s3": 0.25}
    measure = WallMeasurement(p3dx, "weighted", weights)
    lateral = 0.45  # wall 0.45 m left of the robot centre line
    readings = {}
    for name in weights:
        m = p3dx.sonar(name)
        angle = min(math.radians(m.angle_deg) + m.fov / 2, math.pi / 2)
        readings[name] = (lateral - m.y) / math.sin(angle)
    assert measure.measure(readings) == pytest.approx(lateral - p3dx.sonar("s0").y)
    readings["s3"] = INF                                  # a sonar without detection is left out
    assert measure.measure(readings) == pytest.approx(lateral - p3dx.sonar("s0").y)
    assert measure.measure({n: INF for n in weights}) is None   # wall lost
    minimum = WallMeasurement(p3dx, "min", weights)
    assert minimum.measure({"s0": 0.4, "s1": 0.35, "s2": INF}) == pytest.approx(0.35)
    assert minimum.measure({"s0": -INF}) == 0.0


# --- free direction / turn side / wander -------------------------------------------------
def test_choose_free_direction():
    assert choose_free_direction({"front": 0.5, "right": INF, "left": INF, "back": 0.2}) == "right"
    assert choose_free_direction({"front": INF, "right": INF}) == "front"
    assert choose_free_direction({"front": 0.5, "right": 0.7, "left": 0.9, "back": 1.2}) == "back"
    assert choose_free_direction({"front": 0.5, "right": INF, "left": 0.9}, exclude=["right"]) == "left"
    assert choose_free_direction({"back": INF}, exclude=["back"]) is None


def test_free_direction_senses_then_turns_to_the_free_side(rob1a):
    task = FreeDirection(rob1a, settle_time=0.1, speed=40)
    around = dict(front=0.5, back=0.4, left=0.8, right=INF)
    steps = run_table(task, [
        (obs(0.00, 0, 0, **around), "sensing", R, "stop"),
        (obs(0.05, 0, 0, **around), "sensing", R, "stop"),
        (obs(0.10, 0, 0, **around), "turning", R, (40, -40)),    # right is free: turn +90
        (obs(0.30, 125, -125, **around), "turning", R, "stop"),
        (obs(0.50, 125, -125, **around), "turning", OK, "stop"),
    ])
    assert "free direction right (no detection)" in steps[-1].reason


def test_free_direction_front_free_needs_no_turn_and_waits_for_every_sonar(rob1a):
    task = FreeDirection(rob1a, settle_time=0.0)
    run_table(task, [
        (obs(0.0, front=INF, left=0.5), "sensing", R, "stop"),                 # back, right missing
        (obs(0.1, front=INF, left=0.5, right=0.3, back=0.2), "sensing", OK, "stop"),
    ])
    assert "no turn needed" in task.final.reason


def test_free_direction_all_blocked_takes_the_largest_range(rob1a):
    task = FreeDirection(rob1a, settle_time=0.0)
    run_table(task, [(obs(0.0, front=0.5, left=1.2, right=0.3, back=0.2), "turning", R, (-40, 40))])


def test_turn_side_turns_toward_the_larger_range(rob1a):
    task = TurnSide(rob1a, settle_time=0.0)
    run_table(task, [(obs(0.0, left=0.5, right=1.2), "turning", R, (40, -40))])
    task = TurnSide(rob1a, settle_time=0.0)
    run_table(task, [(obs(0.0, left=INF, right=1.2), "turning", R, (-40, 40))])
    task = TurnSide(rob1a, settle_time=0.0, prefer="left")
    run_table(task, [(obs(0.0, left=INF, right=INF), "turning", R, (-40, 40))])


def test_wander_turns_a_seeded_bearing_then_drives_to_the_wall(rob1a):
    a, b, c = Wander(rob1a, seed=7), Wander(rob1a, seed=7), Wander(rob1a, seed=8)
    assert a.bearing == b.bearing != c.bearing
    assert -180.0 <= a.bearing <= 180.0
    task = Wander(rob1a, seed=7, max_turn_deg=0.0, stop_at=0.4, speed=50)
    run_table(task, [
        (obs(0.0, 0, 0, front=INF), "turning", R, "stop"),            # bearing 0: only a settle check
        (obs(0.1, 0, 0, front=INF), "turning", R, "stop"),
        (obs(0.2, 0, 0, front=INF), "moving", R, (50, 50)),
        (obs(0.3, 50, 50, front=0.6), "moving", R, (50, 50)),
        *[(obs(0.4 + 0.05 * i, 100, 100, front=0.401), "moving", R, "stop") for i in range(8)],
        (obs(0.8, 100, 100, front=0.401), "moving", OK, "stop"),      # still, then 6 ticks averaged
    ])


# --- timeouts ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "make, state",
    [
        (lambda r: Turn(r, by_deg=90, timeout=1.0), "turning"),
        (lambda r: Turn(r, by_deg=90, using="compass", timeout=1.0), "sampling_start"),
        (lambda r: Move(r, distance=1.0, timeout=1.0), "moving"),
        (lambda r: Move(r, until_front=0.3, timeout=1.0), "approaching"),
        (lambda r: WallFollow(r, side="left", set_point=0.3, until=WallEnd(distance=5.0), timeout=1.0), "following"),
        (lambda r: FreeDirection(r, timeout=1.0), "sensing"),
        (lambda r: TurnSide(r, timeout=1.0), "sensing"),
        (lambda r: Wander(r, seed=1, timeout=1.0), "turning"),
    ],
)
def test_a_task_that_cannot_finish_fails_at_its_timeout(rob1a, make, state):
    task = make(rob1a)
    rows = [(obs(0.05 * i, left=0.3), state, R, None) for i in range(20)]
    rows.append((obs(1.0, left=0.3), state, KO, "stop"))
    run_table(task, rows)
    assert task.final.reason == f"timeout after 1 s in state '{state}'"


def test_stop_times_out_while_the_robot_keeps_moving(rob1a):
    task = Stop(rob1a, timeout=0.3)
    run_table(task, [
        (obs(0.0, 0, 0), "stopping", R, "stop"),
        (obs(0.1, 5, 5), "stopping", R, "stop"),
        (obs(0.2, 10, 10), "stopping", R, "stop"),
        (obs(0.3, 15, 15), "stopping", KO, "stop"),
    ])
