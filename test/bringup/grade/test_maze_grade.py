"""rob1a grade --challenge maze: per maze run the exit reached, the time to the exit and the
collisions, and the total of mazes exited (report 002)."""

from __future__ import annotations

import csv
import json

import pytest
from ros_helpers import run_cli

from rob1a_bringup.grade import GradeRow, TrackJob, student_rows, students_markdown
from rob1a_bringup.grade.maze import (MAZE_MARK_RULE, MazeRow, exit_time, maze_exit, maze_mark, maze_markdown,
                                      maze_rows, maze_scored)


def grade(tmp_path, *args, timeout=300):
    return run_cli("grade", "-o", tmp_path / "g", *args, timeout=timeout)


def test_exit_time_is_the_first_sample_inside_the_exit_green_disk(tmp_path):
    path = tmp_path / "trajectory.csv"
    path.write_text("t,x,y,yaw\n0.0,0.6,0.6,0\n10.0,4.9,0.6,0\n10.5,5.05,0.6,0\n11.0,5.4,0.6,0\n")
    x, y, green = maze_exit(_scene("maze1"))
    assert (x, y, green) == (5.4, 0.6, 0.4)
    assert exit_time(path, (x, y, green)) == 10.5       # 0.35 m from the exit: inside the 0.4 m disk
    assert exit_time(path, (x, y, 0.01)) == 11.0
    assert exit_time(path, (0.0, 9.0, 0.4)) is None      # never there
    assert exit_time(tmp_path / "missing.csv", (x, y, green)) is None


def _scene(name):
    from rob1a_interfaces.config import resolve_config
    return resolve_config("scenes", name)


def test_the_total_counts_mazes_exited_out_of_runs_and_names_collisions():
    rows = [MazeRow("maze1", 0, True, 57.2, 0, "succeeded", "all 2 tasks succeeded", 59.3, 6.0, "a"),
            MazeRow("maze2", 0, True, 80.0, 2, "failed", "all 2 tasks succeeded, but 2 collisions", 82.0, 7.0, "b"),
            MazeRow("maze3", 0, False, None, None, "hung", "no result within 1 s wall", None, 1.0, "c")]
    table = maze_markdown(rows)
    assert "| maze3 | 0 | no | - | - | hung: no result within 1 s wall |" in table
    assert "| maze2 | 0 | yes | 80.0 | 2 | failed: all 2 tasks succeeded, but 2 collisions |" in table
    assert table.splitlines()[-1] == ("2 of 3 mazes exited (67 %), 1 of them without a collision; "
                                      "time to the exit 57.2-80.0 s")
    # each run's maze mark closes its row, the mean mark comes before the total
    assert "| maze1 | 0 | yes | 57.2 | 0 | succeeded | 10.00 / 10 |" in table
    assert "| 2 | failed: all 2 tasks succeeded, but 2 collisions | 6.00 / 10 |" in table
    assert "| hung: no result within 1 s wall | 0.00 / 10 |" in table
    assert table.splitlines()[-2] == "mean mark 5.33 / 10"


def test_the_maze_mark_is_full_for_a_clean_exit_less_per_collision_and_zero_without_the_exit():
    assert maze_mark(True, 0) == 10.0
    assert [maze_mark(True, n) for n in (1, 2, 3, 4, 10)] == [8.0, 6.0, 4.0, 4.0, 4.0]  # out counts: at least 4
    assert maze_mark(False, 0) == 0.0
    assert maze_mark(True, 0, counted=False) == 0.0      # e.g. a program that crashed once out
    assert maze_mark(True, None) == 0.0                  # no summary: collisions unknown
    # the rule the tables' header line states is the one applied
    assert MAZE_MARK_RULE.startswith("maze mark per run out of 10: 10 for the exit reached within the time limit "
                                     "without a collision, 2 less per collision (at least 4 with the exit reached)")


def _maze_run(folder, *, out_at, collisions, result="finished"):
    folder.mkdir(parents=True)
    steps = "0.0,0.6,0.6,0\n" + (f"{out_at},5.4,0.6,0\n" if out_at is not None else "20.0,0.6,1.8,0\n")
    (folder / "trajectory.csv").write_text("t,x,y,yaw\n" + steps)
    (folder / "summary.json").write_text(json.dumps({"result": result, "collisions": collisions}))
    return str(folder)


def test_a_students_maze_mark_is_the_mean_of_their_runs_marks_out_of_10(tmp_path):
    scene = _scene("maze1")
    jobs = [TrackJob("maze1", scene, 0), TrackJob("maze1", scene, 1)]
    runs = tmp_path / "runs"
    rows = [GradeRow("maze1", 0, "finished", "", run_folder=_maze_run(runs / "ann0", out_at=40.0, collisions=0),
                     student="ann"),
            GradeRow("maze1", 1, "finished", "", run_folder=_maze_run(runs / "ann1", out_at=45.0, collisions=1),
                     student="ann"),
            GradeRow("maze1", 0, "finished", "", run_folder=_maze_run(runs / "bob0", out_at=None, collisions=0),
                     student="bob"),
            GradeRow("maze1", 1, "crashed", "boom", counted=False, student="bob",
                     run_folder=_maze_run(runs / "bob1", out_at=30.0, collisions=0, result="crashed"))]
    mazes = maze_rows(rows, [scene] * 4)
    assert [m.mark for m in mazes] == [10.0, 8.0, 0.0, 0.0]   # bob's crashed run was out: not counted
    assert all(m.student for m in mazes)
    table = maze_markdown(mazes)
    assert table.startswith("| student | maze | seed | exit reached |")
    assert "| ann | maze1 | 1 | yes | 45.0 | 1 | finished | 8.00 / 10 |" in table

    class Sub:
        def __init__(self, student):
            self.student = student

        def missing(self):
            return "" if self.student != "cy" else "no maze.py"

    students = student_rows(maze_scored(rows, mazes), [Sub("ann"), Sub("bob"), Sub("cy")], 10.0)
    assert [(s.student, s.mark, s.points) for s in students] == [("ann", 9.0, 10.0), ("bob", 0.0, 10.0),
                                                                 ("cy", 0.0, 10.0)]
    md = students_markdown(students, jobs)
    assert "| ann | 10.00 | 8.00 | 9.00 / 10 | - |" in md
    assert "| bob | 0.00 | 0.00 (crashed) | 0.00 / 10 | maze1 seed 1: crashed: boom |" in md
    assert md.endswith("mark: the mean score over each student's 2 runs, out of 10; 0 of 3 students at full marks")


@pytest.mark.ros
def test_grading_a_maze_gives_exit_time_and_collisions(tmp_path):
    proc = grade(tmp_path, "--challenge", "maze", "--tracks", "maze1", "--jobs", "1")
    assert proc.code == 0, proc.stderr
    rows = list(csv.DictReader(open(tmp_path / "g" / "marks.csv")))
    assert len(rows) == 1
    row = rows[0]
    assert (row["track"], row["exit_reached"], row["collisions"], row["result"]) == ("maze1", "yes", "0", "succeeded")
    # out of the maze: in the exit's disk before the explorer saw no wall ahead and stopped
    assert 30.0 < float(row["exit_time_s"]) < float(row["sim_time_s"])
    assert "1 of 1 mazes exited (100 %), 1 of them without a collision" in proc.stdout
    head, _, table = (tmp_path / "g" / "marks.md").read_text().partition("\n\n")
    assert head.startswith("Graded: challenge maze, scenario maze_explorer, run description lab, tracks maze1, seeds 0")
    assert table.startswith("| maze | seed | exit reached | time to the exit (s) |")
    # out without a collision: the full maze mark, and the header says how a run is marked
    assert (row["mark"], row["points"]) == ("10.000", "10")
    assert head.endswith(", " + MAZE_MARK_RULE) and "mean mark 10.00 / 10" in proc.stdout


@pytest.mark.ros
def test_grading_maze_programs_gives_each_student_a_mark_out_of_10(tmp_path):
    subs = tmp_path / "subs"
    (subs / "ann").mkdir(parents=True)
    (subs / "ann" / "maze.py").write_text("import time\ntime.sleep(0.5)\n")   # ends at once, still in the maze
    (subs / "bob").mkdir()
    (subs / "bob" / "notes.txt").write_text("no program\n")
    proc = grade(tmp_path, "--challenge", "maze", "--tracks", "maze1", "--programs", str(subs), "--max-time", "20",
                 "--jobs", "1")
    assert proc.code == 0, proc.stderr
    students = {r["student"]: r for r in csv.DictReader(open(tmp_path / "g" / "students.csv"))}
    assert (students["ann"]["maze1 seed 0"], students["ann"]["mark"], students["ann"]["points"]) == \
        ("0.00", "0.000", "10")
    assert (students["bob"]["mark"], students["bob"]["points"], students["bob"]["problems"]) == \
        ("0.000", "10", "no maze.py")
    head, _, table = (tmp_path / "g" / "students.md").read_text().partition("\n\n")
    assert head.startswith("Graded: challenge maze, programs ") and head.endswith(MAZE_MARK_RULE)
    # the maze lab's verdict on a program that ended inside the maze: failed, and counted (0 of 10)
    assert "| ann | 0.00 (failed) | 0.00 / 10 | maze1 seed 0: failed: did not reach the maze's exit" in table
    assert "| bob | - | 0.00 / 10 | no maze.py |" in table
    assert "out of 10;" in table and "/ 0 " not in proc.stdout
    runs = list(csv.DictReader(open(tmp_path / "g" / "marks.csv")))
    assert [(r["student"], r["exit_reached"], r["result"], r["mark"], r["points"]) for r in runs] == [
        ("ann", "no", "failed", "0.000", "10")]
    assert "| ann | maze1 | 0 | no | - |" in proc.stdout
    assert "0.00/10 failed" in proc.stderr   # the progress bar tells the maze mark


def test_a_program_judged_by_a_labs_rules_keeps_its_marks_one_stopped_or_crashed_does_not(tmp_path):
    from rob1a_bringup.grade import NodeSubmission, ProgramSubmission

    program = ProgramSubmission("ann", tmp_path, "maze.py")
    # succeeded / failed: a lab's verdict on a program that finished or reached the time limit
    assert [program.counts(r) for r in ("finished", "succeeded", "failed")] == [True, True, True]
    assert not any(program.counts(r) for r in ("time limit", "crashed", "stalled", "hung", "interrupted"))
    assert NodeSubmission("ann", tmp_path, "").counts("time limit")


@pytest.mark.parametrize("args, message", [
    (["--challenge", "maze", "--tracks", "lite1"],
     "rob1a grade: error: scene 'lite1' ("),
    (["--challenge", "maze", "--generate", "3-1"],
     "rob1a grade: error: --generate seeds must look like 1,2,5-9, got '3-1'"),
])
def test_bad_maze_grade_input_gives_one_line_and_exit_code_2(tmp_path, args, message):
    proc = grade(tmp_path, *args, timeout=60)
    assert proc.code == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    if "lite1" in args:
        assert "has no waypoint named 'exit': not a maze" in proc.stderr
    assert not (tmp_path / "g" / "runs").exists()
