"""rob1a grade: a batch of runs on a local Dask cluster, its tables, hung runs marked 0."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from ros_helpers import run_cli

pytestmark = pytest.mark.ros


def grade(tmp_path, *args, timeout=300):
    return run_cli("grade", "-o", tmp_path / "g", *args, timeout=timeout)


def test_grade_runs_tracks_times_seeds_and_writes_the_marks_tables(tmp_path):
    proc = grade(tmp_path, "--challenge", "qualify1", "--tracks", "qualify1", "--seeds", "0,1", "--generate", "7",
                 "--jobs", "2", "--plots", "--keep-runs")
    assert proc.code == 0, proc.stderr
    assert "3 of 3 runs at full marks (100 %), mean score 2.00" in proc.stdout
    rows = list(csv.DictReader(open(tmp_path / "g" / "marks.csv")))
    assert [(r["track"], r["seed"], r["result"], r["score"]) for r in rows] == [
        ("qualify1", "0", "succeeded", "2.000"), ("qualify1", "1", "succeeded", "2.000"),
        ("qualify1_seed7", "7", "succeeded", "2.000")]
    marks_md = (tmp_path / "g" / "marks.md").read_text()
    # the header says what was graded, then the table
    assert marks_md.startswith("Graded: challenge qualify1, scenario qualify1, run description lab, tracks qualify1, "
                               "seeds 0,1, generated tracks 7, max time 600 s sim, timeout 300 s wall\n\n"
                               "| track | seed | marks per waypoint |")
    assert proc.stdout.startswith("Graded: challenge qualify1, scenario qualify1,")
    assert (tmp_path / "g" / "tracks" / "qualify1_seed7.yaml").is_file()
    assert list(rows[0]) == ["track", "seed", "wp1", "score", "points", "sim_time_s", "result", "reason"]
    where = list(csv.DictReader(open(tmp_path / "g" / "where.csv")))
    for r, w in zip(rows, where):  # --keep-runs --plots: every run's folder came back with its bag and plot
        folder = tmp_path / "g" / "runs" / f"{r['track']}-seed{r['seed']}"
        assert (folder / "plot.png").is_file() and (folder / "bag" / "metadata.yaml").is_file()
        assert (folder / "summary.json").is_file() and (folder / "trajectory.csv").is_file()
        assert (w["track"], w["seed"], w["run_folder"]) == (r["track"], r["seed"], str(folder))
        assert float(w["wall_time_s"]) > 0 and w["host"]
    assert "3/3" in proc.stderr  # the progress


def test_without_keep_runs_the_bag_stays_on_the_worker_and_no_plot_is_drawn(tmp_path):
    proc = grade(tmp_path, "--challenge", "lite", "--generate", "3", "--max-time", "5", "--jobs", "1")
    assert proc.code == 0, proc.stderr
    folder = tmp_path / "g" / "runs" / "lite_seed3-seed3"
    assert sorted(p.name for p in folder.iterdir()) == ["run.log", "summary.json", "trajectory.csv"]
    (where,) = csv.DictReader(open(tmp_path / "g" / "where.csv"))
    kept = Path(where["worker_folder"])   # this machine is the worker: the bag is there, no plot
    assert (kept / "bag" / "metadata.yaml").is_file() and not (kept / "plot.png").exists()
    assert (kept / "summary.json").read_text() == (folder / "summary.json").read_text()


def test_graded_runs_publish_the_sims_markers_only_with_markers_and_mark_the_same(tmp_path):
    from rob1a_recording import read_bag_info

    topics, marks = {}, {}
    for name, extra in (("plain", ()), ("markers", ("--markers",))):
        proc = run_cli("grade", "-o", tmp_path / name, "--challenge", "lite", "--generate", "3", "--max-time", "5",
                       "--jobs", "1", *extra, timeout=300)
        assert proc.code == 0, proc.stderr
        (where,) = csv.DictReader(open(tmp_path / name / "where.csv"))
        topics[name] = {t.name for t in read_bag_info(Path(where["worker_folder"]) / "bag").topics}
        marks[name] = (tmp_path / name / "marks.csv").read_text()
    assert {"/markers/world", "/markers/robot"} <= topics["markers"]
    assert topics["plain"] == topics["markers"] - {"/markers/world", "/markers/robot"}
    assert marks["plain"] == marks["markers"]


def test_a_run_that_hangs_is_marked_zero_and_the_batch_goes_on(tmp_path):
    proc = grade(tmp_path, "--challenge", "qualify1", "--tracks", "qualify1", "--seeds", "0,1", "--timeout", "1")
    assert proc.code == 0
    rows = list(csv.DictReader(open(tmp_path / "g" / "marks.csv")))
    assert len(rows) == 2
    assert all(r["result"] == "hung" and r["score"] == "0.000" and "no result within 1 s wall" in r["reason"]
               for r in rows)
    assert "0 of 2 runs at full marks" in proc.stdout


@pytest.mark.parametrize("args, message", [
    (["--challenge", "lite", "--tracks", "nowhere"], "rob1a grade: error: unknown scene 'nowhere'"),
    (["--challenge", "lite", "--generate", "5-1"], "rob1a grade: error: --generate seeds must look like 1,2,5-9, got '5-1'"),
    (["--challenge", "lite"], "rob1a grade: error: nothing to grade: give --tracks and/or --generate"),
    (["--challenge", "lite", "--tracks", "lite1", "--scenario", "nope"], "rob1a grade: error: unknown scenario 'nope'"),
    (["--challenge", "lite", "--tracks", "lite1", "--jobs", "0"], "rob1a grade: error: --jobs must be >= 1, got 0"),
])
def test_bad_grader_input_gives_one_line_and_exit_code_2(tmp_path, args, message):
    proc = grade(tmp_path, *args, timeout=60)
    assert proc.code == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_a_grade_request_is_checked_when_built_and_fills_in_the_challenges_defaults(tmp_path):
    from dataclasses import FrozenInstanceError

    from rob1a_bringup.grade import GradeError, GradeRequest

    request = GradeRequest(challenge="maze", tracks=["maze1"], seeds="0,2-3", out=str(tmp_path))
    assert (request.tracks, request.out, request.seed_list(), request.generated_seeds()) == \
        (("maze1",), tmp_path, [0, 2, 3], [])
    assert (request.scenario_name, request.entry_name, request.run_time_limit) == ("maze_explorer", "maze.py", 600.0)
    assert GradeRequest(challenge="lite", nodes="subs", generate="4").entry_name == ""
    with pytest.raises(FrozenInstanceError):
        request.entry = "other.py"  # type: ignore[misc]
    for kwargs, message in [
        ({"challenge": "nope", "tracks": ["lite1"]}, "--challenge must be one of qualify1, qualify2, lite, advanced, "
                                                     "maze, got 'nope'"),
        ({"tracks": ["lite1"], "jobs": 0}, "--jobs must be >= 1, got 0"),
        ({"tracks": ["lite1"], "programs": "a", "nodes": "b"}, "--programs and --nodes: give one kind of submission"),
        ({"tracks": ["lite1"], "jobs": 2, "scheduler": "tcp://127.0.0.1:8786"}, "--jobs and --scheduler: give one"),
        ({"tracks": ["lite1"], "nodes": "b", "scenario": "lite"}, "--scenario and --nodes: give one"),
        ({"tracks": ["lite1"], "seeds": "2-1"}, "--seeds must look like 1,2,5-9, got '2-1'"),
        ({}, "nothing to grade: give --tracks and/or --generate"),
        ({"generate": "1", "timeout": float("nan")}, "--timeout must be a positive number of wall seconds, got nan"),
        ({"generate": "1", "max_time": 0.0}, "--max-time must be a positive number of sim seconds, got 0.0"),
    ]:
        with pytest.raises(GradeError) as caught:
            GradeRequest(**{"challenge": "lite", **kwargs})
        assert str(caught.value).startswith(message)
