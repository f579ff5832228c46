"""What ends a run (RunWatch, no ROS): the result first, then a stop, the program, foreign
traffic, the wall limit, the sim's time limit, a dead node process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from types import SimpleNamespace

from rob1a_bringup.run.interrupts import StopRequests
from rob1a_bringup.run.watch import RunEnd, RunWatch


def monitor(**values):
    return SimpleNamespace(**{"result": None, "sim_finished_at": None, "sim_time": 0.0, **values})


def watch(mon, stop=None, **options):
    return RunWatch(monitor=mon, stop=stop or StopRequests(), started=100.0, max_wall=60.0,
                    find_foreign=options.pop("find_foreign", lambda: None), **options)


def test_the_controllers_result_wins_over_everything_else():
    stop = StopRequests()
    with stop:
        os.kill(os.getpid(), signal.SIGINT)
    w = watch(monitor(result={"result": "succeeded", "reason": "all tasks done"}), stop)
    assert w.end(1000.0) == RunEnd("succeeded", "all tasks done")
    assert watch(monitor(), stop).end(101.0) == RunEnd("interrupted", "stopped by the user (SIGINT)")


def test_foreign_traffic_is_looked_for_once_per_period_and_makes_the_run_void():
    looks = []

    def find():
        looks.append(1)
        return "node /intruder publishes cmd_vel in this run's domain"
    w = watch(monitor(), find_foreign=find, foreign_check_period=1.0)
    assert w.end(100.5) is None and looks == []
    assert w.end(101.0) == RunEnd("void", "node /intruder publishes cmd_vel in this run's domain")


def test_wall_limit_then_the_sims_own_time_limit():
    assert watch(monitor()).end(160.5) == RunEnd("timeout", "no result within 60 wall seconds")
    late = monitor(sim_finished_at=110.0, sim_time=30.0)
    assert watch(late).end(110.5) is None  # the result may still be in flight
    assert watch(late).end(111.5) == RunEnd("timeout", "no result within the run's sim time limit (30 s)")


def test_an_outside_controllers_end_is_told_then_returned():
    told = []
    program = SimpleNamespace(check=lambda: SimpleNamespace(result="crashed", reason="ZeroDivisionError: x"))
    node = SimpleNamespace(check=lambda: None)
    w = watch(monitor(), controllers=[(node, told.append), (program, told.append)])
    assert w.end(101.0) == RunEnd("crashed", "ZeroDivisionError: x") and [e.result for e in told] == ["crashed"]


def test_a_dead_node_process_crashes_the_run_with_its_last_log_line(tmp_path):
    log = tmp_path / "control.log"
    log.write_text("starting\nparameter 'scenario': unknown scenario 'nope'\n\n")
    proc = subprocess.Popen([sys.executable, "-c", "raise SystemExit(2)"])
    proc.wait()
    w = watch(monitor(), children=[("control", proc, log)])
    assert w.end(101.0) == RunEnd("crashed", "node control exited with code 2: parameter 'scenario': "
                                             "unknown scenario 'nope'")
