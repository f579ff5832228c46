"""rob1a run --lua: a CoppeliaSim child script as the controller, over the ROS program bridge."""

from __future__ import annotations

import json
import math
import shutil
import textwrap
from pathlib import Path

import pytest

from rob1a_bringup.cli import main as rob1a
from rob1a_recording import load_run

pytestmark = pytest.mark.ros

PROGRAMS = Path(__file__).resolve().parents[2] / "vrep_programs"


def run_lua(tmp_path: Path, script: Path, *args: str, name: str = "run") -> tuple[int, Path, dict]:
    out = tmp_path / name
    code = rob1a(["run", "--quiet", "-o", str(out), "--lua", str(script), *args])
    summary = json.loads((out / "summary.json").read_text()) if (out / "summary.json").is_file() else {}
    return code, out, summary


def write_script(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text).lstrip())
    return path


def distance_to_walls(x: float, y: float) -> float:
    """Distance from (x, y) to the nearest wall segment of p3dx_arena."""
    from rob1a_sim import load_scene

    best = math.inf
    for wall in load_scene("p3dx_arena").walls:
        (ax, ay), (bx, by) = wall.a, wall.b
        dx, dy = bx - ax, by - ay
        t = max(0.0, min(1.0, ((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy)))
        best = min(best, math.hypot(x - ax - t * dx, y - ay - t * dy))
    return best


def test_report_001_style_child_script_runs_unchanged_and_maps_the_arena(tmp_path):
    script = Path(shutil.copy(PROGRAMS / "child_script_pid_edge_map.lua", tmp_path / "pid_edge_map.lua"))
    code, out, summary = run_lua(tmp_path, script, "--scene", "p3dx_arena", "--seed", "4", "--max-time", "40")
    # it runs until the run is over, as in CoppeliaSim; the arena's lab (report 003) then
    # judges the run: 40 s close no loop
    assert code == 1 and summary["lab"]["ended"] == "time limit" and summary["result"] == "failed"
    assert summary["robot"] == "p3dx" and summary["collisions"] == 0 and summary["distance_m"] > 6.0
    for name in ("bag/metadata.yaml", "run.log", "trajectory.csv", "summary.json", "plot.png", "program.log"):
        assert (out / name).is_file(), name
    # print -> the run log and program.log; sysCall_cleanup ran at the end
    run_log = (out / "run.log").read_text()
    assert "lua: behaviour\tfollow" in run_log and "lua: behaviour\tavoid" in run_log
    program_log = (out / "program.log").read_text()
    assert "mapped\t" in program_log.splitlines()[-1]
    # its io.open("sonar_map.csv") wrote into the run folder
    rows = (out / "sonar_map.csv").read_text().splitlines()
    assert rows[0] == "x,y" and len(rows) > 1000
    run = load_run(out / "bag")
    xs = [p.x for p in run.truth]
    ys = [p.y for p in run.truth]
    assert max(xs) - min(xs) > 2.5 and max(ys) - min(ys) > 1.5  # around the room, not on the spot
    # the drawn points were published on vrep/drawing, recorded, and lie on the walls
    assert run.counts["/vrep/drawing"] > 500
    assert len(run.drawing) == len(rows) - 1 == summary["program"]["drawing_points"]
    near = sum(distance_to_walls(x, y) < 0.25 for x, y in run.drawing[::20])
    assert near >= 0.9 * len(run.drawing[::20])


def test_stop_simulation_finishes_the_run_after_cleanup(tmp_path):
    script = write_script(tmp_path, "stop.lua", """
        function sysCall_init()
            left = sim.getObject("/PioneerP3DX/leftMotor")
            right = sim.getObject("/PioneerP3DX/rightMotor")
            front = sim.getObject("/PioneerP3DX/ultrasonicSensor[3]")
        end
        function sysCall_actuation()
            sim.setJointTargetVelocity(left, 4)
            sim.setJointTargetVelocity(right, 4)
        end
        function sysCall_sensing()
            local res, dist = sim.readProximitySensor(front)
            if res > 0 and dist < 0.5 then
                print("wall at", string.format("%.2f", dist))
                sim.stopSimulation()
            end
        end
        function sysCall_cleanup() print("cleanup at", sim.getSimulationTime()) end
    """)
    code, out, summary = run_lua(tmp_path, script, "--scene", "p3dx_arena", "--seed", "1", "--max-time", "20")
    # the script ended the run; on the arena the lab's verdict follows (no loop driven)
    assert summary["lab"]["ended"] == "finished", summary["reason"]
    assert code == 1 and summary["result"] == "failed" and "no lap driven" in summary["reason"]
    assert 1.0 < summary["sim_time_s"] < 20.0 and summary["collisions"] == 0
    lines = (out / "run.log").read_text()
    assert "lua: wall at\t0.4" in lines and "lua: cleanup at\t" in lines


@pytest.mark.parametrize(("text", "where", "message"), [
    ("function sysCall_init()\n  x = = 1\nend\n", "bad.lua:2:", "unexpected symbol near '='"),
    ("function sysCall_actuation()\n  if sim.getSimulationTime() > 0.5 then\n    local t = nil\n"
     "    t.speed = 1\n  end\nend\n", "bad.lua:4:", "attempt to index a nil value (local 't')"),
    ("function sysCall_init()\n  sim.getObject('/PioneerP3DX/camera')\nend\n", "bad.lua:2:",
     "object does not exist: '/PioneerP3DX/camera' (in function 'sim.getObject')"),
])
def test_lua_errors_end_the_run_crashed_with_the_message_and_line(tmp_path, text, where, message):
    script = write_script(tmp_path, "bad.lua", text)
    code, out, summary = run_lua(tmp_path, script, "--scene", "p3dx_arena", "--seed", "1", "--max-time", "10")
    assert code == 1 and summary["result"] == "crashed"
    assert where in summary["reason"] and message in summary["reason"]
    assert "lua: error: bad.lua: " in (out / "run.log").read_text()
    assert where in (out / "program.log").read_text()
    assert (out / "bag/metadata.yaml").is_file()


@pytest.mark.parametrize("name", ["missing.lua", "notes.txt"])
def test_a_script_that_cannot_be_run_is_one_line_and_exit_2(tmp_path, capsys, name):
    (tmp_path / "notes.txt").write_text("not a script")
    out = tmp_path / "run"
    code = rob1a(["run", "--quiet", "-o", str(out), "--lua", str(tmp_path / name)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("rob1a run: error: --lua ")
    assert not out.exists()
