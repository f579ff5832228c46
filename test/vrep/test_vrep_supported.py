"""The documented list of supported calls is the implemented one, and every other call is
answered as CoppeliaSim answers an unknown function, naming it, in all three front ends."""

from __future__ import annotations

import subprocess
import sys
import threading
from pathlib import Path
from typing import Iterator

import pytest
from coppeliasim_zmqremoteapi_client import RemoteAPIClient

from rob1a_vrep import ObjectModel, RemoteApiHandler, SimulationLink, ZmqServer
from rob1a_vrep.launch import legacy_folder
from rob1a_vrep.lua_host import ChildScript, LuaScriptError
from rob1a_vrep.supported import BEGIN, END, markdown, supported_calls

DOC = Path(__file__).resolve().parents[2] / "docs" / "vrep.md"


def test_the_doc_lists_exactly_the_implemented_calls() -> None:
    text = DOC.read_text()
    block = BEGIN + text.split(BEGIN, 1)[1].split(END, 1)[0] + END
    assert block == markdown(), "docs/vrep.md is out of date: run python -m rob1a_vrep.supported --write docs/vrep.md"
    calls = supported_calls()
    for name in ("sim.readProximitySensor", "sim.setJointTargetVelocity", "sim.getObjectPosition", "sim.step"):
        assert name in calls["zmq sim"] and f"`{name}`" in block
    assert "simxReadProximitySensor" in calls["legacy"] and "sim.addDrawingObjectItem" in calls["lua"]


def test_the_legacy_modules_export_exactly_the_listed_functions() -> None:
    folder = str(legacy_folder())
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import vrep, sim; "
            "print(sorted(n for n in dir(vrep) if n.startswith('simx') and callable(getattr(vrep, n)))); "
            "print(sorted(n for n in dir(sim) if n.startswith('simx') and callable(getattr(sim, n))))")
    out = subprocess.run([sys.executable, "-c", code, folder], capture_output=True, text=True, check=True).stdout
    listed = str(supported_calls()["legacy"])
    assert out.splitlines() == [listed, listed]


@pytest.fixture()
def served() -> Iterator[int]:
    server = ZmqServer(RemoteApiHandler(ObjectModel(SimulationLink("p3dx", "basic", seed=2))), "tcp://127.0.0.1:0")
    stop = threading.Event()
    thread = threading.Thread(target=server.serve, kwargs={"until": stop.is_set, "poll_ms": 10}, daemon=True)
    thread.start()
    try:
        yield int(server.endpoint.rsplit(":", 1)[1])
    finally:
        stop.set()
        thread.join(5)
        server.close()


def test_zmq_unknown_functions_are_no_such_function(served: int) -> None:
    client = RemoteAPIClient("localhost", served)
    sim = client.require("sim")
    for name in ("sim.getVisionSensorImg", "sim.setObjectPosition", "simIK.solve", "rob1a.teleport"):
        with pytest.raises(Exception, match=rf"^No such function: {name}$"):
            client.call(name, [1])
    # the official client builds sim from zmqRemoteApi.info: what is not served is not there
    info = set(client.call("zmqRemoteApi.info", ["sim"]))
    assert {n.split(".", 1)[1] for n in supported_calls()["zmq sim"]} <= info
    with pytest.raises(AttributeError, match="getVisionSensorImg"):
        sim.getVisionSensorImg(1)


def test_legacy_unknown_functions_raise_naming_them(tmp_path: Path) -> None:
    program = tmp_path / "lab.py"
    program.write_text("import vrep\nrc = vrep.simxGetVisionSensorImage(0, 1, 0, vrep.simx_opmode_blocking)\n")
    result = subprocess.run([sys.executable, str(program)], capture_output=True, text=True,
                            env={"PYTHONPATH": str(legacy_folder()), "PATH": ""})
    assert result.returncode == 1
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("AttributeError: No such function: vrep.simxGetVisionSensorImage (")
    assert 'lab.py", line 2' in result.stderr
    import sim as legacy_sim  # noqa: F401 - the shipped module, on sys.path below
    with pytest.raises(AttributeError, match=r"^module 'sim' has no attribute 'foo'$"):
        legacy_sim.foo  # noqa: B018 - not a simx name: Python's own message


@pytest.fixture(autouse=True)
def _legacy_on_path(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(legacy_folder()))


def test_lua_unknown_functions_fail_at_the_line_naming_them() -> None:
    model = ObjectModel(SimulationLink("p3dx", "basic", 1, time_limit=1.0))
    script = ChildScript(model, "function sysCall_init()\n  local ok = 1\n  sim.getVisionSensorImage(1)\nend\n",
                         name="cam.lua")
    with pytest.raises(LuaScriptError) as failure:
        script.init()
    message = str(failure.value)
    assert message.startswith("cam.lua: sysCall_init: cam.lua:3: attempt to call a nil value "
                              "(field 'getVisionSensorImage')")
    assert "no function 'getVisionSensorImage' in rob1a's sim table" in message
