"""Report 001 in a ROS run: the run description ``mapping`` (rob1a-mapper beside the lab
run) records nav_msgs/OccupancyGrid in the bag, the run folder gets the hit CSV, the
scatter plot, the grid PNG and the map's score, and the view shows the recorded map;
``rob1a map`` is the same without ROS."""

from __future__ import annotations

import base64
import csv
import json

import pytest

from rob1a_recording import read_bag_info, read_messages
from ros_helpers import cli_main, run_cli

SCENARIO = """\
name: short_subsumption
robot: p3dx
max_collisions: 0
run: mapping
tasks:
  - subsumption: {duration: 20, speed: 30, avoid_below: 0.4, follow_within: 0.8, set_point: 0.5, kp: 5.0, ki: 0.015, kd: 2.5, gain: 12.0, seed: 1}
  - stop
"""


@pytest.fixture(scope="module")
def mapped_run(tmp_path_factory):
    """20 sim seconds of subsumption in the room; the scenario names its run (mapping)."""
    tmp = tmp_path_factory.mktemp("mapping")
    scenario = tmp / "short_subsumption.yaml"
    scenario.write_text(SCENARIO)
    out = tmp / "run"
    proc = run_cli("run", "--scene", "p3dx_room", "--scenario", scenario, "--seed", "1", "--quiet", "-o", out,
                   timeout=400)
    return proc, out


@pytest.mark.ros
def test_the_bag_records_the_mappers_occupancy_grid(mapped_run):
    proc, out = mapped_run
    assert proc.code == 0, proc.stderr + proc.stdout
    topics = {t.name: t for t in read_bag_info(out / "bag").topics}
    assert topics["/map"].type == "nav_msgs/msg/OccupancyGrid"
    assert topics["/map"].message_count >= 15          # a grid about every sim second
    grids = [m.message for m in read_messages(out / "bag", ["/map"])]
    last = grids[-1]
    assert last.header.frame_id == "map" and len(last.data) == last.info.width * last.info.height
    # the grid covers the room's walls (0 .. 6 m x 0 .. 5 m, 0.5 m around, 5 cm cells)
    assert (last.info.origin.position.x, last.info.origin.position.y) == (-0.5, -0.5)
    assert (last.info.width, last.info.height) == (140, 120)
    data = list(last.data)
    assert data.count(-1) < len(data) and max(data) > 90 and min(v for v in data if v >= 0) < 10


@pytest.mark.ros
def test_the_run_folder_gets_the_hits_the_grid_png_and_the_score(mapped_run):
    proc, out = mapped_run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["result"] == "succeeded" and summary["collisions"] == 0
    figures = summary["map"]
    assert figures["hits"] > 200      # measured 358: the first 20 s start in the open middle of the room
    # 20 s of the 180 s behaviour: part of the room seen, and what is seen is right
    assert 0.05 < figures["walls_found"] < 1.0 and figures["free_marked_free"] > 0.2
    rows = list(csv.DictReader(open(out / "hits.csv")))
    assert len(rows) == figures["hits"] and set(rows[0]) == {"time_s", "sonar", "x_m", "y_m", "range_m"}
    assert all(-0.2 < float(r["x_m"]) < 6.2 and -0.2 < float(r["y_m"]) < 5.2 for r in rows)   # in the room
    for png in ("hits.png", "grid.png", "plot.png"):
        assert (out / png).read_bytes()[:4] == b"\x89PNG"
    assert f"walls found {figures['walls_found']:.1%}" in proc.stdout


@pytest.mark.ros
def test_the_view_draws_the_recorded_map(mapped_run):
    from rob1a_bringup.view import ReplayTimeline

    _, out = mapped_run
    timeline = ReplayTimeline(out / "bag")
    session = timeline.session()
    session.seek(timeline.duration)
    frame = session.frame()
    grid = frame["map"]
    assert (grid["width"], grid["height"]) == (140, 120) and grid["resolution"] == pytest.approx(0.05)  # float32
    cells = base64.b64decode(grid["cells"])
    assert len(cells) == 140 * 120
    assert 0xFF in cells and any(50 < c <= 100 for c in cells)   # unknown (-1) and occupied cells


def test_rob1a_map_writes_the_hits_the_grid_and_the_score_without_ros(tmp_path):
    proc = run_cli("map", "--scene", "p3dx_room", "--max-time", "30", "-o", tmp_path / "m", timeout=200)
    # stopped by --max-time before the 180 s behaviour ended: not succeeded, files written
    assert proc.code == 1, proc.stderr
    figures = json.loads((tmp_path / "m" / "map.json").read_text())
    assert figures["scene"] == "p3dx_room" and figures["collisions"] == 0 and figures["hits"] > 500
    assert f"walls found {figures['walls_found']:.1%}" in proc.stdout
    for name in ("hits.csv", "hits.png", "grid.png"):
        assert (tmp_path / "m" / name).is_file()


@pytest.mark.parametrize("args, message", [
    (["--seed", "-1"], "rob1a map: error: --seed must be an integer in [0, 2147483647], got -1"),
    (["--every", "0"], "rob1a map: error: --every must be >= 1 (every N-th control tick), got 0"),
    (["--scene", "nowhere"], "rob1a map: error: unknown scene 'nowhere'"),
    (["--scenario", "nope"], "rob1a map: error: unknown scenario 'nope'"),
    (["--max-time", "nan"], "rob1a map: error: --max-time must be a positive number of sim seconds, got nan"),
])
def test_bad_map_input_gives_one_line_and_exit_code_2(tmp_path, capfd, args, message):
    proc = cli_main(capfd, "map", "-o", tmp_path / "m", *args)
    assert proc.code == 2
    assert proc.stderr.startswith(message)
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "m").exists()
