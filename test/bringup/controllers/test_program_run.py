"""rob1a run --program: a student's program as the controller, in lockstep, marked, with program.log."""

from __future__ import annotations

import json
import os
import shutil
import textwrap
from pathlib import Path

import pytest

from rob1a_bringup.cli import main as rob1a

pytestmark = pytest.mark.ros

PROGRAMS = Path(__file__).resolve().parents[2] / "vrep_programs"

# Written from the handout's section 3 only (set_speed, stop, get_odometers, get_sonar,
# get_multiple_sonars, get_heading) and time.time / time.sleep in the timed loop of 1.3.
QUALIFY1 = '''
"""Qualify 1: find the free direction with the 4 sonars, turn by odometry, go, stop at the finish."""

import time

import rob1a_v02 as rob1a
from settings import STOP_AT, TICKS_QUARTER_TURN

rb = rob1a.Rob1A()
loopIterationTime = 0.05


def wait_rest(t0):
    execTime = time.time() - t0
    deltaTime = loopIterationTime - execTime
    if deltaTime > 0:
        time.sleep(deltaTime)


time.sleep(0.2)  # a first sonar reading
names = ["front", "left", "right", "back"]
dists = rb.get_multiple_sonars(names)
free = max(names, key=lambda n: 10.0 if dists[names.index(n)] == 0 else dists[names.index(n)])
print("sonars", [round(d, 2) for d in dists], "free:", free, "heading", round(rb.get_heading()))
sign, ticks = {"front": (0, 0), "left": (-1, TICKS_QUARTER_TURN), "right": (1, TICKS_QUARTER_TURN),
               "back": (1, 2 * TICKS_QUARTER_TURN)}[free]
odoLeft0, odoRight0 = rb.get_odometers()
while ticks > 0:
    t0 = time.time()
    odoLeft, odoRight = rb.get_odometers()
    done = (abs(odoLeft - odoLeft0) + abs(odoRight - odoRight0)) / 2
    if done >= ticks:
        break
    speed = 40 if ticks - done > 30 else 15
    rb.set_speed(sign * speed, -sign * speed)
    wait_rest(t0)
rb.stop()
time.sleep(0.3)
while True:
    t0 = time.time()
    distFront = rb.get_sonar("front")
    if distFront != 0 and distFront < STOP_AT:
        break
    if distFront != 0 and distFront < 0.6:
        rb.set_speed(30, 30)
    else:
        rb.set_speed(70, 70)
    wait_rest(t0)
rb.stop()
time.sleep(1.0)
odoLeft, odoRight = rb.get_odometers()
print("stopped, front", round(rb.get_sonar("front"), 3), "odometers", odoLeft, odoRight,
      "t", round(time.monotonic(), 2))
'''

LITE = '''
"""Lite: to each corner with the front sonar, turn to the free side, until the dead end."""

import time

import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
loopIterationTime = 0.05
TICKS_QUARTER_TURN = 125
STOP_AT = 0.31


def wait_rest(t0):
    deltaTime = loopIterationTime - (time.time() - t0)
    if deltaTime > 0:
        time.sleep(deltaTime)


def median(values):
    return sorted(values)[len(values) // 2]


def look(n=5):
    seen = {"front": [], "left": [], "right": [], "back": []}
    for _ in range(n):
        for name, d in zip(seen, rb.get_multiple_sonars(list(seen))):
            seen[name].append(d)
        time.sleep(0.1)
    return {name: median(v) for name, v in seen.items()}


def free(d):
    return d == 0 or d > 0.48


def turn(sign, ticks):
    l0, r0 = rb.get_odometers()
    while True:
        t0 = time.time()
        l, r = rb.get_odometers()
        done = (abs(l - l0) + abs(r - r0)) / 2
        if done >= ticks:
            break
        speed = 40 if ticks - done > 30 else 15
        rb.set_speed(sign * speed, -sign * speed)
        wait_rest(t0)
    rb.stop()
    time.sleep(0.3)


def drive_to_wall():
    fronts = []
    while True:
        t0 = time.time()
        front, left, right = rb.get_multiple_sonars(["front", "left", "right"])
        fronts = (fronts + [front if front != 0 else 9.0])[-3:]
        f = median(fronts)
        if f < STOP_AT:
            break
        base = 70 if f > 0.6 else 30
        corr = 0.0
        if left != 0 and right != 0 and left < 0.6 and right < 0.6:
            corr = max(-8.0, min(8.0, 40.0 * (left - right)))
        rb.set_speed(base - corr, base + corr)
        wait_rest(t0)
    rb.stop()
    time.sleep(0.3)


d = look()
start = max(["front", "left", "right", "back"], key=lambda n: 9.0 if d[n] == 0 else d[n])
print("start", d, "->", start)
sign, ticks = {"front": (0, 0), "left": (-1, TICKS_QUARTER_TURN), "right": (1, TICKS_QUARTER_TURN),
               "back": (1, 2 * TICKS_QUARTER_TURN)}[start]
if ticks:
    turn(sign, ticks)
for corner in range(12):
    drive_to_wall()
    d = look()
    print("corner", corner, d)
    if not free(d["left"]) and not free(d["right"]):
        break
    side = "left" if (d["left"] == 0 or (d["right"] != 0 and d["left"] > d["right"])) else "right"
    turn(-1 if side == "left" else 1, TICKS_QUARTER_TURN)
rb.stop()
time.sleep(1.0)
print("done at", round(time.monotonic(), 2))
'''

SETTINGS = "TICKS_QUARTER_TURN = 125   # measured: a 90 degree in-place turn\nSTOP_AT = 0.31\n"

NEGATIVE_SLEEP = '''
import time
import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
rb.set_speed(50, 50)
time.sleep(1.0)
print("about to sleep a negative time")
time.sleep(0.05 - 0.2)   # the handout's warning: this stopped the lab's grader
'''

NEVER_ENDS = '''
import os
import signal
import time
import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
signal.signal(signal.SIGTERM, signal.SIG_IGN)   # only SIGKILL stops it
print("pid", os.getpid(), flush=True)
while True:
    try:
        rb.set_speed(20, -20)
        time.sleep(0.05)
    except BaseException:   # even the end of the run
        pass
'''

NEVER_SLEEPS = '''
print("computing", flush=True)
n = 0
while True:   # no sleep, no read, no request at all: the sim waits for it, its clock stands still
    n += 1
'''

SLEEPS_FOR_EVER = '''
import time
import rob1a_v02 as rob1a

rb = rob1a.Rob1A()
while True:
    rb.set_speed(30, 30)
    time.sleep(0.05)
'''


def write_program(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(textwrap.dedent(text).lstrip())
    return path


def run_program(tmp_path: Path, program: Path, *args: str, name: str = "run") -> tuple[int, Path, dict]:
    out = tmp_path / name
    code = rob1a(["run", "--quiet", "-o", str(out), "--program", str(program), *args])
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").is_file() else {}
    return code, out, summary


def test_handout_program_gets_its_marks_in_lockstep_the_same_on_every_run(tmp_path, capsys):
    folder = tmp_path / "student"
    program = write_program(folder, "advance.py", QUALIFY1)
    write_program(folder, "settings.py", SETTINGS)  # its own module, next to it
    runs = [run_program(tmp_path, program, "--scene", "qualify1", "--seed", "1", "--max-time", "60", name=f"run{i}")
            for i in range(2)]
    printed = capsys.readouterr().out
    assert "result                  finished" in printed and "marks                   2.00 / 2" in printed
    for code, out, summary in runs:
        assert code == 0
        assert summary["result"] == "finished" and summary["score"] == 2.0 and summary["collisions"] == 0
        assert summary["scenario"] == "advance.py" and summary["program"]["exit_code"] == 0
        for name in ("bag/metadata.yaml", "run.log", "trajectory.csv", "summary.json", "plot.png", "program.log"):
            assert (out / name).is_file(), name
        log = (out / "program.log").read_text()
        assert "free: left" in log and "stopped, front 0.3" in log
        # the program ran in the run folder; its own module came from its folder
        assert summary["program"]["path"] == str(program.resolve())
    (_, out1, first), (_, out2, second) = runs
    assert first["bag"]["end"] == second["bag"]["end"]
    assert first["marks"] == second["marks"] and first["sim_time_s"] == second["sim_time_s"]
    assert (out1 / "program.log").read_text() == (out2 / "program.log").read_text()
    assert (out1 / "trajectory.csv").read_text() == (out2 / "trajectory.csv").read_text()
    rtf = [s["real_time_factor"] for _, _, s in runs]
    print(f"\nreal-time factor of the handout program on qualify1 (running): {rtf}")
    # Speed is bench/vrep_api.py's business (a threshold here failed on a loaded machine: 1.68x).
    assert all(f is not None and f > 0 for f in rtf)


def test_handout_program_gets_marks_on_a_lite_track(tmp_path):
    program = write_program(tmp_path / "student", "advance.py", LITE)
    code, out, summary = run_program(tmp_path, program, "--scene", "lite1", "--seed", "1", "--max-time", "200")
    assert code == 0 and summary["result"] == "finished" and summary["collisions"] == 0
    assert summary["score"] >= 4.0 and summary["points"] == 8.0  # 8.00 / 8 today (seed 1)
    assert summary["marks_final"] and "corner 0" in (out / "program.log").read_text()
    print(f"\nlite1 seed 1: {summary['score']:.2f} / 8 in {summary['sim_time_s']} s sim, "
          f"real-time factor {summary['real_time_factor']} running")


def test_a_crashing_program_is_marked_crashed_with_its_exception(tmp_path):
    program = write_program(tmp_path / "student", "advance.py", NEGATIVE_SLEEP)
    code, out, summary = run_program(tmp_path, program, "--scene", "lite1", "--seed", "2", "--max-time", "30")
    assert code == 1
    assert summary["result"] == "crashed"
    assert "ValueError: sleep length must be non-negative" in summary["reason"]
    assert "advance.py" in summary["reason"] and "line 8" in summary["reason"]
    assert summary["program"]["exit_code"] == 1 and summary["marks_final"]
    run_log = (out / "run.log").read_text()
    assert "program: ValueError: sleep length must be non-negative" in run_log
    assert "end of run: crashed" in run_log
    assert "about to sleep a negative time" in (out / "program.log").read_text()
    assert summary["sim_time_s"] == pytest.approx(1.0, abs=0.06)  # it crashed at its second sleep


def test_a_program_that_never_ends_is_stopped_at_the_time_limit(tmp_path):
    program = write_program(tmp_path / "student", "advance.py", NEVER_ENDS)
    code, out, summary = run_program(tmp_path, program, "--scene", "lite1", "--max-time", "3")
    assert code == 1
    assert summary["result"] == "time limit", summary["reason"]
    assert summary["reason"] == ("the program was still running at the time limit, 3 s sim (--max-time), "
                                 "and did not end by itself: stopped")
    assert summary["run_sim_time_s"] == pytest.approx(3.0)
    assert summary["program"]["exit_code"] == -9  # SIGTERM ignored: SIGKILL 2 s later
    pid = int((out / "program.log").read_text().split()[1])
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
    assert (out / "trajectory.csv").is_file() and (out / "plot.png").is_file()


def test_an_endless_sleeping_loop_is_said_to_be_stopped_at_the_time_limit(tmp_path):
    program = write_program(tmp_path / "student", "advance.py", SLEEPS_FOR_EVER)
    code, out, summary = run_program(tmp_path, program, "--scene", "lite1", "--max-time", "2")
    assert code == 1 and summary["result"] == "time limit"
    # its next sleep ended it (exit code 0): that is the time limit's doing, not the program's end
    assert summary["program"]["exit_code"] == 0
    assert summary["reason"] == "the program was stopped at the time limit, 2 s sim (--max-time)"
    assert "exit code" not in (out / "run.log").read_text()
    assert summary["run_sim_time_s"] == pytest.approx(2.0) and summary["distance_m"] > 0.1


def test_a_program_that_never_sleeps_is_told_at_once_and_ends_stalled(tmp_path, capfd):
    program = write_program(tmp_path / "student", "advance.py", NEVER_SLEEPS)
    # Small limits through the bridge's parameters (defaults 10 and 60 wall seconds).
    code, out, summary = run_program(tmp_path, program, "--scene", "lite1", "--max-time", "600",
                                     "-p", "control.stall_notice=0.5", "-p", "control.stall_limit=4")
    err = capfd.readouterr().err
    assert code == 1 and summary["result"] == "stalled", summary["reason"]
    notice = ("the program has computed for 0.5 wall seconds without sleeping or reading a sensor: sim time "
              "stands still at t = 0.00 s while a program computes (the run ends as stalled after 4 wall seconds)")
    assert notice in err   # on the run's stderr while it waits, not only at the end
    run_log = (out / "run.log").read_text()
    assert notice in run_log
    assert summary["reason"] == ("the program computed for 4 wall seconds without sleeping or reading a sensor, "
                                 "sim time standing still at t = 0.00 s: stopped")
    assert "end of run: stalled" in run_log
    # stopped (SIGTERM) by the stall limit, not at the run's wall limit (twice --max-time plus a minute)
    assert summary["program"]["exit_code"] == -15 and summary["sim_time_s"] == 0.0
    assert "computing" in (out / "program.log").read_text()   # it ran (its start-up is well within 4 s)


def test_a_legacy_vrep_program_runs_on_a_p3dx_scene(tmp_path):
    folder = tmp_path / "report002"
    folder.mkdir()
    program = Path(shutil.copy(PROGRAMS / "legacy_wall_follow.py", folder / "wall_follow.py"))
    code, out, summary = run_program(tmp_path, program, "--scene", "p3dx_arena", "--seed", "4", "--max-time", "15")
    assert summary["robot"] == "p3dx"
    # it loops while connected: the end of the run ends it (exit 0, the next sleep); the arena
    # is report 003's lab, whose rule is a closed loop: 15 s is not enough for one
    assert summary["lab"]["ended"] == "time limit" and code == 1
    assert summary["result"] == "failed" and "the loop is not closed within 7 cm" in summary["reason"]
    assert summary["run_sim_time_s"] == pytest.approx(15.0)
    assert summary["distance_m"] > 2.0 and summary["collisions"] == 0
    for name in ("bag/metadata.yaml", "run.log", "trajectory.csv", "summary.json", "plot.png", "program.log"):
        assert (out / name).is_file(), name
    assert summary["program"]["exit_code"] == 0  # ended by itself when the run was over
    assert summary["lab"]["ended_reason"] == "the program was stopped at the time limit, 15 s sim (--max-time)"
    # the legacy module reached the run over rob1a's own transport, the faster one
    assert summary["program"]["stream_endpoint"].startswith("rob1a://127.0.0.1:")
    assert summary["program"]["requests_by_transport"]["zmq"] == 0
    assert summary["program"]["requests_by_transport"]["rob1a"] >= 15 / 0.05


def test_a_program_on_a_p3dx_lab_scene_is_judged_by_the_labs_rules(tmp_path):
    """Report 003's arena: a program that ends up circling in a corner closes no loop of the
    arena, and one that drives into a wall fails on the contact, whatever each says of itself
    (a loop along the walls passing: test/bringup/run/test_lab_rules.py)."""
    program = Path(shutil.copy(PROGRAMS / "legacy_wall_follow.py", tmp_path / "wall_follow.py"))
    code, out, summary = run_program(tmp_path, program, "--scene", "p3dx_arena", "--seed", "4", "--max-time", "120")
    assert code == 1 and summary["result"] == "failed" and summary["collisions"] == 0
    assert summary["reason"].startswith("the robot went round a small lap ("), summary["reason"]
    assert summary["lab"] == {"lab": "wall_follow", "ended": "time limit",
                              "ended_reason": "the program was stopped at the time limit, 120 s sim (--max-time)"}
    crash = tmp_path / "into_the_wall.py"
    crash.write_text(textwrap.dedent("""
        import time
        import sim
        client = sim.simxStart("127.0.0.1", 19997, True, True, 5000, 5)
        _, left = sim.simxGetObjectHandle(client, "Pioneer_p3dx_leftMotor", sim.simx_opmode_blocking)
        _, right = sim.simxGetObjectHandle(client, "Pioneer_p3dx_rightMotor", sim.simx_opmode_blocking)
        for motor in (left, right):
            sim.simxSetJointTargetVelocity(client, motor, 3.0, sim.simx_opmode_oneshot)
        time.sleep(8.0)
        sim.simxFinish(client)
    """))
    code, _, summary = run_program(tmp_path, crash, "--scene", "p3dx_arena", "--seed", "4", "--max-time", "30",
                                   name="crash")
    assert code == 1 and summary["result"] == "failed" and summary["collisions"] > 0
    assert "wall contact(s): the wall_follow lab allows none (finished: the program ended at t = " in summary["reason"]


def test_a_report_003_style_legacy_task_list_follows_the_walls_round_an_arena(tmp_path):
    program = Path(shutil.copy(PROGRAMS / "legacy_task_list.py", tmp_path / "task_list.py"))
    code, out, summary = run_program(tmp_path, program, "--scene", "basic", "--robot", "p3dx", "--seed", "4",
                                     "--max-time", "120")
    assert code == 0 and summary["result"] == "finished"   # its simxStopSimulation after the task list
    assert summary["robot"] == "p3dx" and summary["collisions"] == 0 and summary["distance_m"] > 10.0
    done = [line.split()[0] for line in (out / "program.log").read_text().splitlines() if " done at " in line]
    assert done == ["task_turn", "task_move", "task_wall_follow", "task_stop"]
    from rob1a_recording import load_run

    truth = load_run(out / "bag").truth
    xs, ys = [p.x for p in truth], [p.y for p in truth]
    assert max(ys) > 2.0 and min(xs) < -2.0 and min(ys) < -2.0   # north, west and south walls followed
    assert (out / "plot.png").is_file() and (out / "trajectory.csv").is_file()


def test_an_official_zmq_client_program_runs_unchanged(tmp_path):
    program = Path(shutil.copy(PROGRAMS / "zmq_wall_follow.py", tmp_path / "zmq_wall_follow.py"))
    code, out, summary = run_program(tmp_path, program, "--scene", "p3dx_arena", "--seed", "4", "--max-time", "10")
    assert summary["lab"]["ended"] == "time limit" and summary["program"]["exit_code"] == 0
    assert "stopped at 10.0" in (out / "program.log").read_text()
    assert summary["distance_m"] > 1.0 and (out / "plot.png").is_file()
    # the official client's default address reached the run: over rob1a://, as the sim-time
    # patch of its sleeps does (--zmq-over-stream), the ZMQ server unused
    assert summary["program"]["requests_by_transport"] == {"zmq": 0, "rob1a": summary["program"]["requests"]}
    assert summary["program"]["requests"] >= 10 / 0.05


def test_without_the_zmq_over_stream_layer_the_official_client_speaks_zmq_and_makes_the_same_run(tmp_path,
                                                                                               monkeypatch):
    from rob1a_interfaces import speed_layers

    program = Path(shutil.copy(PROGRAMS / "zmq_wall_follow.py", tmp_path / "zmq_wall_follow.py"))
    args = ("--scene", "p3dx_arena", "--seed", "4", "--max-time", "5")
    _, over_stream, with_layer = run_program(tmp_path, program, *args, name="over_stream")
    monkeypatch.setattr(speed_layers, "DISABLED", {"zmq_over_stream"})
    _, over_zmq, without_layer = run_program(tmp_path, program, *args, name="over_zmq")
    for summary in (with_layer, without_layer):
        assert summary["lab"]["ended"] == "time limit" and summary["program"]["exit_code"] == 0
    by_transport = without_layer["program"]["requests_by_transport"]
    assert by_transport["zmq"] >= 5 / 0.05 and with_layer["program"]["requests_by_transport"]["zmq"] == 0
    assert (over_zmq / "trajectory.csv").read_text() == (over_stream / "trajectory.csv").read_text()


@pytest.mark.parametrize("name", ["missing.py", "notes.txt", "."])
def test_a_program_that_cannot_be_run_is_one_line_and_exit_2(tmp_path, capsys, name):
    (tmp_path / "notes.txt").write_text("not a program")
    out = tmp_path / "run"
    code = rob1a(["run", "--quiet", "-o", str(out), "--program", str(tmp_path / name)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("rob1a run: error: --program ")
    assert not out.exists()
