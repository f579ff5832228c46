"""rob1a grade --challenge maze: per maze run the exit reached, the time to the exit and the
collisions, and the total of mazes exited (report 002)."""

from __future__ import annotations

import csv
import subprocess
import sys

import pytest

from rob1a_bringup.grade.maze import MazeRow, exit_time, maze_exit, maze_markdown


def grade(tmp_path, *args, timeout=300):
    return subprocess.run([sys.executable, "-m", "rob1a_bringup.cli", "grade", "-o", str(tmp_path / "g"), *args],
                          capture_output=True, text=True, timeout=timeout)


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


@pytest.mark.ros
def test_grading_a_maze_gives_exit_time_and_collisions(tmp_path):
    proc = grade(tmp_path, "--challenge", "maze", "--tracks", "maze1", "--jobs", "1")
    assert proc.returncode == 0, proc.stderr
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


@pytest.mark.parametrize("args, message", [
    (["--challenge", "maze", "--tracks", "lite1"],
     "rob1a grade: error: scene 'lite1' ("),
    (["--challenge", "maze", "--generate", "3-1"],
     "rob1a grade: error: --generate seeds must look like 1,2,5-9, got '3-1'"),
])
def test_bad_maze_grade_input_gives_one_line_and_exit_code_2(tmp_path, args, message):
    proc = grade(tmp_path, *args, timeout=60)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    if "lite1" in args:
        assert "has no waypoint named 'exit': not a maze" in proc.stderr
    assert not (tmp_path / "g" / "runs").exists()
