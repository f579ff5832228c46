"""rob1a grade --nodes: a folder of students' rclpy controller nodes, a row per student."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest
from ros_helpers import CliResult, run_cli

ROOT = Path(__file__).resolve().parents[3]

CRASHING_NODE = '''
from rclpy.node import Node


class Crasher(Node):
    def __init__(self):
        super().__init__("crasher")
        raise RuntimeError("my node is not finished yet")
'''


def grade(*args: str, timeout: float = 300) -> CliResult:
    return run_cli("grade", *args, timeout=timeout)


@pytest.mark.ros
def test_a_folder_of_nodes_gives_a_row_per_student(tmp_path):
    subs = tmp_path / "nodes"
    (subs / "alice").mkdir(parents=True)
    shutil.copy(ROOT / "docs" / "examples" / "lite_node.py", subs / "alice" / "my_controller.py")
    (subs / "bob").mkdir()
    (subs / "bob" / "node.py").write_text(CRASHING_NODE)
    (subs / "carol").mkdir()
    (subs / "carol" / "notes.py").write_text("print('no node here')\n")
    out = tmp_path / "g"
    proc = grade("--challenge", "lite", "--nodes", str(subs), "--tracks", "lite1", "--seeds", "1",
                 "--max-time", "100", "--timeout", "120", "--jobs", "2", "-o", str(out))
    assert proc.code == 0, proc.stderr
    assert proc.stdout.startswith(f"Graded: challenge lite, nodes {subs / '*' / '(its Node class)'} (3 submissions), "
                                  "run description node, tracks lite1, seeds 1")
    students = {r["student"]: r for r in csv.DictReader(open(out / "students.csv"))}
    assert students["alice"]["lite1 seed 1"] == "8.00" and students["alice"]["problems"] == ""
    assert students["bob"]["mark"] == "0.000"
    assert "my node is not finished yet" in students["bob"]["problems"]
    assert students["carol"]["runs"] == "0" and "expected one rclpy Node class" in students["carol"]["problems"]
    runs = {r["student"]: r for r in csv.DictReader(open(out / "marks.csv"))}
    assert runs["alice"]["result"] == "succeeded" and set(runs) == {"alice", "bob"}
    # alice's node ran from the grader's private copy of her folder, on the worker beside the run (where.csv)
    where = {w["student"]: Path(w["worker_folder"]) for w in csv.DictReader(open(out / "where.csv"))}
    assert (where["alice"].parent / "submission" / "my_controller.py").is_file()


@pytest.mark.parametrize("args, message", [
    (["--programs", "SUBS", "--nodes", "SUBS"], "--programs and --nodes: give one kind of submission"),
    (["--nodes", "SUBS", "--scenario", "lite"], "--scenario and --nodes: give one"),
    (["--nodes", "SUBS", "--run", "program"], "--run program: run description 'program' runs a student's program"),
    (["--nodes", "SUBS", "--entry", "../x.py"], "--entry '../x.py': expected the main program's file name"),
])
def test_bad_node_grading_input_is_one_line_and_exit_2(tmp_path, args, message):
    (tmp_path / "subs" / "ann").mkdir(parents=True)
    shutil.copy(ROOT / "docs" / "examples" / "lite_node.py", tmp_path / "subs" / "ann" / "lite_node.py")
    args = [str(tmp_path / "subs") if a == "SUBS" else a for a in args]
    proc = grade("--challenge", "lite", "--tracks", "lite1", *args, "-o", str(tmp_path / "g"), timeout=120)
    assert proc.code == 2 and message in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and not (tmp_path / "g").exists()
