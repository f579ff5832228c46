"""Bad input to ``rob1a run``, ``track``, ``grade`` and ``bag repair``: one line naming what
is wrong, exit code 2, no traceback, and nothing created (issue 12).

The refusals run in this process (``rob1a_bringup.cli.main``; ``capfd``, so a line that C
code writes on the standard error counts too); whole runs and gradings run as a user
starts them, in a process of their own."""

from __future__ import annotations

import csv
import os

import pytest

from ros_helpers import CliResult, cli_main, run_cli
from synthetic_runs import make_run

pytestmark = pytest.mark.ros


def assert_one_line(proc: CliResult, *needles: str) -> None:
    """Exit 2, one line on stderr, no traceback, every needle in it."""
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert proc.code == 2, proc.stderr
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


SCENE_IN_WALL = """name: in_wall
walls:
  - points: [[0.05, -1.0], [0.05, 1.0]]
    thickness: 0.05
start: {x: 0.0, y: 0.0, heading: 90.0}
"""


@pytest.mark.parametrize(("files", "args", "needles"), [
    ({"random.yaml": os.urandom(64) + b"\xff\xfe"}, ["run", "--scene", "random.yaml"], ["random.yaml", "UTF-8"]),
    ({"in_wall.yaml": SCENE_IN_WALL.encode()}, ["run", "--scene", "in_wall.yaml"],
     ["starts inside a wall", "start (x 0, y 0, heading 90)", "walls[0]"]),
    ({"s.yaml": b"name: s\nrobot: nosuchbot\ntasks:\n  - move: {distance: 0.5}\n"}, ["run", "--scenario", "s.yaml"],
     ["unknown robot 'nosuchbot'"]),
    ({"s.yaml": b"name: s\ntasks:\n  - move: {distance: 0.5, sensors: [nosuch]}\n"}, ["run", "--scenario", "s.yaml"],
     ["no sonar 'nosuch'"]),
    ({}, ["run", "-p", "sim.no_such_param=1"], ["no parameter 'no_such_param'", "lockstep_participants", "seed"]),
    ({}, ["run", "-p", "filters.no_such=1"], ["no parameter 'no_such'", "sonar_chain"]),
    ({}, ["run", "-p", "control.participant=bob"], ["'bob'", "lockstep_participants: [control]"]),
    ({}, ["run", "-p", "sim.lockstep_participants=[]"], ["non-empty list of names", "[control]"]),
])
def test_bad_run_input_is_one_line_before_anything_is_created(tmp_path, monkeypatch, capfd, files, args, needles):
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    monkeypatch.chdir(tmp_path)
    proc = cli_main(capfd, *args, "--quiet", "-o", "out")
    assert_one_line(proc, *needles)
    assert not (tmp_path / "out").exists()
    assert "BYTE_ARRAY" not in proc.stderr


def test_unusable_output_folders_are_refused(tmp_path, monkeypatch, capfd):
    (tmp_path / "a_file").write_text("x")
    monkeypatch.chdir(tmp_path)
    assert_one_line(cli_main(capfd, "run", "-o", "a_file"), "a_file", "is a file")
    assert_one_line(cli_main(capfd, "run", "-o", "/proc/x"), "/proc/x", "cannot be created")
    assert_one_line(cli_main(capfd, "grade", "--challenge", "qualify1", "--tracks", "qualify1", "-o", "a_file"),
                    "a_file", "is a file")


@pytest.mark.parametrize("seed", ["-1", "2147483648", "99999999999999999999999"])
def test_track_seeds_outside_int32_are_refused(tmp_path, monkeypatch, capfd, seed):
    monkeypatch.chdir(tmp_path)
    assert_one_line(cli_main(capfd, "track", "lite", "--seed", seed), "--seed", seed)


@pytest.mark.parametrize(("args", "needles"), [
    (["--run", "nosuch"], ["unknown run 'nosuch'"]),
    (["--seeds", "3000000000"], ["seeds", "2147483647"]),
    (["--scenario", "nosuch"], ["nosuch"]),
])
def test_bad_grader_input_is_one_line_before_any_run(tmp_path, monkeypatch, capfd, args, needles):
    monkeypatch.chdir(tmp_path)
    proc = cli_main(capfd, "grade", "--challenge", "qualify1", "--tracks", "qualify1", "-o", "g", *args)
    assert_one_line(proc, *needles)
    assert not (tmp_path / "g" / "runs").exists()


@pytest.mark.slow
def test_regrading_into_a_used_folder_is_refused_unless_resumed(tmp_path):
    first = run_cli("grade", "--challenge", "qualify1", "--tracks", "qualify1", "--seeds", "3", "-o", "g",
                    cwd=tmp_path, timeout=300)
    assert first.code == 0, first.stderr
    marks = (tmp_path / "g" / "marks.csv").read_text()
    again = run_cli("grade", "--challenge", "qualify1", "--tracks", "qualify1", "--seeds", "3", "-o", "g",
                    cwd=tmp_path)
    assert_one_line(again, "already holds 1 run folder", "--resume")
    resumed = run_cli("grade", "--challenge", "qualify1", "--tracks", "qualify1", "--seeds", "3", "-o", "g",
                      "--resume", cwd=tmp_path)
    assert resumed.code == 0, resumed.stderr
    rows = list(csv.DictReader((tmp_path / "g" / "marks.csv").open()))
    before = list(csv.DictReader(marks.splitlines()))
    assert [(r["track"], r["seed"], r["score"], r["sim_time_s"]) for r in rows] == \
        [(r["track"], r["seed"], r["score"], r["sim_time_s"]) for r in before]


def test_repair_of_a_loose_file_writes_no_metadata_beside_other_bags(tmp_path, capfd):
    make_run(tmp_path / "run")
    loose = tmp_path / "loose"
    loose.mkdir()
    data = next((tmp_path / "run").glob("*.mcap")).read_bytes()
    (loose / "a.mcap").write_bytes(data[: len(data) // 2])   # killed: no summary, no footer
    (loose / "b.mcap").write_bytes(data)
    proc = cli_main(capfd, "bag", "repair", loose / "a.mcap")
    assert proc.code == 0, proc.stderr
    assert "no metadata.yaml written" in proc.stdout + proc.stderr
    assert not (loose / "metadata.yaml").exists()
    # Alone in its folder, the same file gets its metadata.yaml.
    (loose / "b.mcap").unlink()
    proc = cli_main(capfd, "bag", "repair", loose / "a.mcap")
    assert proc.code == 0 and (loose / "metadata.yaml").is_file(), proc.stderr


@pytest.mark.slow
def test_trajectory_csv_has_one_row_per_tick(tmp_path):
    proc = run_cli("run", "--scene", "qualify1", "--scenario", "qualify1", "--seed", "3", "--quiet", "-o", "r",
                   cwd=tmp_path, timeout=300)
    assert proc.code == 0, proc.stderr
    times = [row["t"] for row in csv.DictReader((tmp_path / "r" / "trajectory.csv").open())]
    assert len(times) == len(set(times)) and times == sorted(times, key=float)
    assert float(times[0]) == 0.0
