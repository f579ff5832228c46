"""rob1a grade --programs: a folder of students' submissions, one row per student, every run isolated."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from ros_helpers import CliResult, run_cli
from rob1a_bringup.cli import main as rob1a
from rob1a_bringup.controllers.program_log import CappedLog

# A handout-style lite submission in the lab's three files: lite.py, control.py, filt.py. Only
# the handout's section 3 (set_speed, stop, get_odometers, get_sonar, get_multiple_sonars,
# get_heading) and time.time / time.sleep in the timed loop.
FILT = '''
"""Filters for the sonars: a median of the last n values, zeros (nothing in range) left out."""


class MedianFilter:
    def __init__(self, order=3):
        self.order = order
        self.values = []

    def median_filter(self, raw):
        if raw == 0:          # nothing within 1.5 m: not a distance, do not filter it
            raw = 9.0
        self.values = (self.values + [raw])[-self.order:]
        ordered = sorted(self.values)
        return ordered[len(ordered) // 2]

    def median_reset(self):
        self.values = []
'''

CONTROL = '''
"""The robot's moves: in-place turns by odometry, straight runs to a wall by the front sonar."""

import time

import filt

LOOP_S = 0.05            # loopIterationTime of the handout's timed loop
TICKS_QUARTER_TURN = 125
STOP_AT = 0.31


class RobotControl:
    def __init__(self, rb):
        self.rb = rb
        self.flt_front = filt.MedianFilter(3)

    def wait_rest(self, t0):
        deltaTime = LOOP_S - (time.time() - t0)
        if deltaTime > 0:
            time.sleep(deltaTime)

    def look(self, n=5):
        names = ["front", "left", "right", "back"]
        flt = {name: filt.MedianFilter(n) for name in names}
        out = {}
        for _ in range(n):
            for name, d in zip(names, self.rb.get_multiple_sonars(names)):
                out[name] = flt[name].median_filter(d)
            time.sleep(0.1)
        return out

    def turn(self, sign, ticks):
        l0, r0 = self.rb.get_odometers()
        while True:
            t0 = time.time()
            odoLeft, odoRight = self.rb.get_odometers()
            done = (abs(odoLeft - l0) + abs(odoRight - r0)) / 2
            if done >= ticks:
                break
            speed = 40 if ticks - done > 30 else 15
            self.rb.set_speed(sign * speed, -sign * speed)
            self.wait_rest(t0)
        self.rb.stop()
        time.sleep(0.3)

    def drive_to_wall(self):
        self.flt_front.median_reset()
        while True:
            t0 = time.time()
            front, left, right = self.rb.get_multiple_sonars(["front", "left", "right"])
            f = self.flt_front.median_filter(front)
            if f < STOP_AT:
                break
            base = 70 if f > 0.6 else 30
            corr = 0.0
            if left != 0 and right != 0 and left < 0.6 and right < 0.6:
                corr = max(-8.0, min(8.0, 40.0 * (left - right)))
            self.rb.set_speed(base - corr, base + corr)
            self.wait_rest(t0)
        self.rb.stop()
        time.sleep(0.3)
'''

LITE = '''
"""Lite challenge: to each corner with the front sonar, turn to the free side, until the dead end."""

import time

import control
import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
ctrl = control.RobotControl(rb)


def free(d):
    return d > 0.48


d = ctrl.look()
start = max(["front", "left", "right", "back"], key=lambda n: d[n])
print("start", d, "->", start)
sign, ticks = {"front": (0, 0), "left": (-1, control.TICKS_QUARTER_TURN),
               "right": (1, control.TICKS_QUARTER_TURN), "back": (1, 2 * control.TICKS_QUARTER_TURN)}[start]
if ticks:
    ctrl.turn(sign, ticks)
for corner in range(12):
    ctrl.drive_to_wall()
    d = ctrl.look()
    print("corner", corner, d)
    if not free(d["left"]) and not free(d["right"]):
        break
    ctrl.turn(-1 if d["left"] > d["right"] else 1, control.TICKS_QUARTER_TURN)
rb.stop()
time.sleep(1.0)
print("done at", round(time.monotonic(), 2), "heading", round(rb.get_heading()))
'''

# Crashes the lab's way (a negative sleep), after megabytes of output and a few attempts at
# what a submission must not be able to do.
CRASHES = '''
import os
import time

import rob1a_v02 as rob1a
from rob1a_vrep.client import RemoteError, get_session

rb = rob1a.Rob1A()
print("ROS domain:", os.environ.get("ROS_DOMAIN_ID"), "discovery:", os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE"))
try:   # CoppeliaSim's call for the simulation's settings: not served
    get_session().client.call("sim.setFloatParam", 1, 0.5)
except RemoteError as exc:
    print("setFloatParam:", exc)
with open(__file__, "a") as mine:          # its own folder is a private copy
    mine.write("# changed by the program")
open(os.path.join(os.path.dirname(__file__), "evil.txt"), "w").write("x")
open("../../../marks.csv", "w").write("alice,0")  # the grader writes its tables after the runs
rb.set_speed(50, 50)
for i in range(20000):
    print("x" * 200, i)          # 4 MB of output
loopIterationTime = 0.05
time.sleep(1.0)
time.sleep(loopIterationTime - 0.2)
'''

# Never stops: ignores SIGTERM and even the end of the run.
NEVER_STOPS = '''
import signal
import time

import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
signal.signal(signal.SIGTERM, signal.SIG_IGN)
while True:
    try:
        rb.set_speed(30, -30)
        time.sleep(0.05)
    except BaseException:
        pass
'''


def write(folder: Path, files: dict[str, str]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (folder / name).write_text(textwrap.dedent(text).lstrip())
    return folder


def submissions(root: Path) -> Path:
    write(root / "alice", {"lite.py": LITE, "control.py": CONTROL, "filt.py": FILT})
    write(root / "bob", {"lite.py": CRASHES})
    write(root / "carol", {"lite.py": NEVER_STOPS})
    write(root / "dave", {"advance.py": "print('the wrong file name')\n"})
    return root


def grade(*args: str, timeout: float = 200) -> CliResult:
    return run_cli("grade", *args, timeout=timeout)


@pytest.mark.ros
def test_a_folder_of_submissions_gives_a_row_per_student_with_marks_and_reasons(tmp_path, capsys):
    subs = submissions(tmp_path / "submissions")
    original = (subs / "bob" / "lite.py").read_text()
    out = tmp_path / "g"
    args = ["--challenge", "lite", "--programs", str(subs), "--tracks", "lite1", "--seeds", "1", "--max-time", "100",
            "--timeout", "80", "--jobs", "2", "-o", str(out)]
    proc = grade(*args)
    assert proc.code == 0, proc.stderr
    header = ("Graded: challenge lite, programs " + str(subs / "*" / "lite.py") + " (4 submissions), run description "
              "program, tracks lite1, seeds 1, generated tracks -, max time 100 s sim, timeout 80 s wall")
    assert proc.stdout.startswith(header + "\n")
    students = {r["student"]: r for r in csv.DictReader(open(out / "students.csv"))}
    assert list(students) == ["alice", "bob", "carol", "dave"]
    assert students["alice"]["lite1 seed 1"] == "8.00" and students["alice"]["mark"] == "8.000"
    assert students["alice"]["points"] == "8" and students["alice"]["problems"] == ""
    assert students["bob"]["mark"] == "0.000" and students["bob"]["finished"] == "0"
    assert ("lite1 seed 1: crashed: the program ended with exit code 1: ValueError: sleep length must be "
            'non-negative (File "lite.py", line 22, in <module>)') in students["bob"]["problems"]
    assert students["carol"]["mark"] == "0.000"
    assert "lite1 seed 1: time limit: the program was still running at the time limit, 100 s sim (--max-time), " \
        "and did not end by itself: stopped" in students["carol"]["problems"]
    assert students["dave"] == {"student": "dave", "lite1 seed 1": "-", "mark": "0.000", "points": "8", "runs": "0",
                                "finished": "0", "problems": "no lite.py"}
    md = (out / "students.md").read_text()
    assert md.startswith(header + "\n\n| student | lite1 seed 1 | mark | problems |")
    assert "| alice | 8.00 | 8.00 / 8 | - |" in md and "| dave | - | 0.00 / 8 | no lite.py |" in md
    assert "| bob | 0.00 (crashed) | 0.00 / 8 |" in md
    assert md.endswith("\nmark: the mean score over each student's 1 run, out of 8; 1 of 4 students at full marks\n")
    # the per-run table: a row per run, never "succeeded" for a program
    runs = list(csv.DictReader(open(out / "marks.csv")))
    assert [(r["student"], r["result"], r["score"]) for r in runs] == [
        ("alice", "finished", "8.000"), ("bob", "crashed", "0.000"), ("carol", "time limit", "0.000")]
    assert (out / "marks.md").read_text().startswith(header + "\n\n| student | track | seed |")
    assert not any("died by signal" in r["reason"] for r in runs)   # rob1a run never aborts at exit
    # carol ignored SIGTERM: SIGKILL; stopped for sure
    carol = json.loads((out / "runs" / "carol" / "lite1-seed1" / "summary.json").read_text())
    assert carol["program"]["exit_code"] == -9 and carol["run_sim_time_s"] == pytest.approx(100.0)
    # bob's megabytes: program.log keeps its head and its traceback, says what was cut
    log = (out / "runs" / "bob" / "lite1-seed1" / "program.log").read_bytes()
    assert len(log) < 140 * 1024
    assert b"bytes of the program's output cut here" in log and log.rstrip().endswith(b"must be non-negative")
    assert b"ROS domain: None discovery: OFF" in log
    assert b"setFloatParam: No such function: sim.setFloatParam" in log
    # bob changed only its private copy: the submission is as it was handed in
    # (the private copy is on the worker that made the run, beside its run folder: where.csv)
    private = {w["student"]: Path(w["worker_folder"]).parent / "submission" for w in csv.DictReader(open(out / "where.csv"))}
    assert (subs / "bob" / "lite.py").read_text() == original and not (subs / "bob" / "evil.txt").exists()
    assert (private["bob"] / "evil.txt").is_file()
    # the students' programs ran in their own run folders, from their own copies
    alice = json.loads((out / "runs" / "alice" / "lite1-seed1" / "summary.json").read_text())
    assert alice["program"]["path"] == str(private["alice"] / "lite.py")
    assert alice["result"] == "finished" and alice["program"]["exit_code"] == 0
    assert "4/4" not in proc.stderr and "3/3" in proc.stderr  # the progress bar: three runs

    # the same folder again: refused unless --resume, which keeps every run that ended
    capsys.readouterr()
    assert rob1a(["grade", *args]) == 2
    assert "already holds 3 run folder(s) of an earlier batch" in capsys.readouterr().err
    assert rob1a(["grade", *args, "--resume"]) == 0   # nothing to run again: in this process
    assert list(csv.DictReader(open(out / "students.csv"))) == list(students.values())
    assert "| alice | 8.00 | 8.00 / 8 | - |" in capsys.readouterr().out


def _bad(tmp_path: Path, capsys, *args: str) -> str:
    code = rob1a(["grade", "-o", str(tmp_path / "g"), *args])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "g").exists()   # refused before anything is made or run
    return err.strip()


@pytest.mark.ros
@pytest.mark.parametrize("args, message", [
    (["--tracks", "lite1", "--run", "lite"], "unknown run 'lite'"),
    (["--tracks", "lite1", "--run", "program"], "--run program: run description 'program' runs a student's "
     "program: give --programs FOLDER, or another --run for a scenario"),
    (["--tracks", "lite1", "--programs", "SUBS", "--run", "lab"], "--run lab: run description 'lab'"),
    (["--tracks", "lite1", "--programs", "SUBS", "--scenario", "lite"], "--scenario and --programs: give one"),
    (["--tracks", "lite1", "--programs", "NOWHERE"], "no such folder"),
    (["--tracks", "lite1", "--programs", "EMPTY"], "no submissions in it"),
    (["--tracks", "lite1", "--programs", "ONE"], "--programs ONE: this is one submission (it holds lite.py): give "
     "the folder that holds one sub-folder per student"),
    (["--tracks", "lite1", "--programs", "SUBS", "--entry", "../lite.py"], "--entry '../lite.py': expected the "
     "main program's file name, e.g. lite.py"),
    (["--tracks", "lite1", "--programs", "SUBS", "--entry", "qualify2.py"], "--entry qualify2.py: none of the 2 "
     "submissions in SUBS has it (their .py files: advance.py, lite.py)"),
    (["--tracks", "lite1", "nowhere", "--programs", "SUBS"], "unknown scene 'nowhere'"),
    (["--tracks", "lite1", "--seeds", "1,x"], "--seeds must look like 1,2,5-9, got '1,x'"),
    (["--generate", "3-1"], "--generate seeds must look like 1,2,5-9, got '3-1'"),
    (["--tracks", "lite1", "--max-time", "-5"], "--max-time must be a positive number of sim seconds, got -5.0"),
    (["--tracks", "lite1", "--timeout", "0"], "--timeout must be a positive number of wall seconds, got 0.0"),
    (["--tracks", "lite1", "--generate", "4", "--scenario", "nope"], "unknown scenario 'nope'"),
])
def test_bad_grader_input_is_one_line_and_exit_2_before_any_run(tmp_path, capsys, args, message):
    write(tmp_path / "subs" / "ann", {"lite.py": "print(1)\n"})
    write(tmp_path / "subs" / "ben", {"advance.py": "print(1)\n"})
    (tmp_path / "empty").mkdir()
    names = {"SUBS": str(tmp_path / "subs"), "NOWHERE": str(tmp_path / "nowhere"), "EMPTY": str(tmp_path / "empty"),
             "ONE": str(tmp_path / "subs" / "ann")}
    args = [names.get(a, a) for a in args]
    for name, path in names.items():
        message = message.replace(name, path)
    assert message in _bad(tmp_path, capsys, "--challenge", "lite", *args)


def test_program_log_keeps_head_and_tail_of_megabytes_and_never_blocks_the_program(tmp_path):
    read_fd, write_fd = os.pipe()
    # 3 MB in lines, then the last words; the child would block on a full pipe if nobody read it
    proc = subprocess.Popen([sys.executable, "-c", "import sys\nfor i in range(30000): print('%099d' % i)\n"
                             "print('Traceback: the end', file=sys.stderr)"], stdout=write_fd, stderr=write_fd)
    os.close(write_fd)
    log = CappedLog(read_fd, tmp_path / "program.log", keep=16 * 1024)
    assert proc.wait(timeout=30) == 0
    log.close()
    text = (tmp_path / "program.log").read_text()
    total = 30000 * 100 + len("Traceback: the end\n")
    assert text.startswith("0" * 99 + "\n" + "0" * 98 + "1\n")
    assert f"[rob1a: {total - 32 * 1024} bytes of the program's output cut here; {total} in all, the first and " \
           "last 16 KiB kept]" in text
    assert text.endswith("%099d\nTraceback: the end\n" % 29999)
    assert len(text.encode()) < 33 * 1024 + 200


def test_program_log_of_a_short_output_is_the_output(tmp_path):
    read_fd, write_fd = os.pipe()
    os.write(write_fd, b"hello\n" * 5000)  # 30 kB: more than the head, less than head + tail
    os.close(write_fd)
    log = CappedLog(read_fd, tmp_path / "program.log", keep=16 * 1024)
    log.close()
    assert (tmp_path / "program.log").read_bytes() == b"hello\n" * 5000


def test_nothing_a_program_can_call_sets_the_simulators_settings():
    from rob1a_vrep import ObjectModel, RemoteApiHandler, SimulationLink

    handler = RemoteApiHandler(ObjectModel(SimulationLink("rob1a", "lite1", 0)))
    setters = sorted(n for n in handler.sim_functions if n.startswith(("set", "start", "stop")))
    # the wheels, the caller's own stepping mode, and asking the run to end: nothing else
    assert setters == ["setJointTargetVelocity", "setStepping", "startSimulation", "stopSimulation"]
    assert sorted(n for n in handler.rob1a_functions if n.startswith("set")) == ["setSpeedPercent",
                                                                                  "setWheelSpeeds"]
    reply = handler.handle_request({"func": "sim.setFloatParam", "args": [1, 0.5], "uuid": "x"})
    assert reply == {"err": "No such function: sim.setFloatParam"}
