"""CoppeliaSim child scripts in embedded Lua over SimulationLink."""

from __future__ import annotations

from pathlib import Path

import pytest

from rob1a_vrep import ObjectModel
from rob1a_vrep.lua_host import ChildScript, LuaScriptError
from test_vrep_programs import PROGRAMS, TracedLink, assert_followed_the_walls


def test_report_001_style_child_script_follows_walls_and_draws_hits() -> None:
    link = TracedLink("p3dx", "basic", 4, time_limit=60.0)
    model = ObjectModel(link)
    lines: list[str] = []
    script = ChildScript.from_file(model, PROGRAMS / "child_script_wall_follow.lua", log=lines.append)
    script.run()
    assert_followed_the_walls(link)
    assert lines[0] == "child script started"
    assert "state\tfollow" in lines and "state\tavoid" in lines
    assert lines[-1].startswith("child script done at\t60.0")
    (points,) = model.drawing_points().values()
    assert len(points) > 1000
    assert max(abs(p[0]) for p in points) == pytest.approx(3.0, abs=0.1)  # hits lie on the arena's walls


def test_script_errors_name_the_script_the_phase_and_the_object(tmp_path: Path) -> None:
    model = ObjectModel(TracedLink("p3dx", "basic", 1, time_limit=1.0))
    script = ChildScript(model, "function sysCall_init() h = sim.getObjectHandle('Pioneer_p3dx_leg') end",
                         name="bad.lua")
    with pytest.raises(LuaScriptError, match=r"bad.lua: sysCall_init: .*Pioneer_p3dx_leg"):
        script.init()
    with pytest.raises(LuaScriptError, match="missing.lua"):
        ChildScript.from_file(model, tmp_path / "missing.lua")


def test_ticks_are_actuation_step_sensing() -> None:
    model = ObjectModel(TracedLink("p3dx", "basic", 1, time_limit=0.5))
    lines: list[str] = []
    script = ChildScript(model, """
function sysCall_actuation() print('a', sim.getSimulationTime()) end
function sysCall_sensing() print('s', sim.getSimulationTime()) end
""", log=lines.append)
    script.run()
    assert lines[:4] == ["a\t0.0", "s\t0.05", "a\t0.05", "s\t0.1"]
    assert len(lines) == 20
