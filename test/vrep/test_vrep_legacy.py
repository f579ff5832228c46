"""The legacy remote API module: return codes and operation modes as the real one's."""

from __future__ import annotations

import importlib
import math
import sys
import threading
from types import ModuleType
from typing import Iterator

import pytest

from rob1a_vrep import ObjectModel, RemoteApiHandler, SimulationLink, ZmqServer
from rob1a_vrep.client import ENDPOINT_ENV
from rob1a_vrep.launch import legacy_folder
from rob1a_vrep.stream_transport import StreamServer


@pytest.fixture()
def vrep(served: tuple[ModuleType, ObjectModel, int, ZmqServer | StreamServer]) -> tuple[ModuleType, ObjectModel, int]:
    return served[:3]


@pytest.fixture(params=["rob1a", "zmq"])
def served(request: pytest.FixtureRequest,
           monkeypatch: pytest.MonkeyPatch) -> Iterator[tuple[ModuleType, ObjectModel, int, ZmqServer | StreamServer]]:
    """The module against a server of each transport: rob1a's own framing (what ``rob1a run``
    and the servers' legacy port give it) and ZMQ (an endpoint given as tcp://)."""
    model = ObjectModel(SimulationLink("p3dx", "basic", seed=5))
    server: ZmqServer | StreamServer
    if request.param == "rob1a":
        server = StreamServer(RemoteApiHandler(model), "rob1a://127.0.0.1:0")
    else:
        server = ZmqServer(RemoteApiHandler(model), "tcp://127.0.0.1:0")
    stop = threading.Event()
    thread = threading.Thread(target=server.serve, kwargs={"until": stop.is_set, "poll_ms": 10}, daemon=True)
    thread.start()
    monkeypatch.setenv(ENDPOINT_ENV, server.endpoint)
    monkeypatch.syspath_prepend(str(legacy_folder()))
    sys.modules.pop("vrep", None)
    module = importlib.import_module("vrep")
    cid = module.simxStart("127.0.0.1", 19999, True, True, 5000, 5)
    try:
        yield module, model, cid, server
    finally:
        module.simxFinish(-1)
        stop.set()
        thread.join(5)
        server.close()
        sys.modules.pop("vrep", None)


def test_constants_are_the_real_values(vrep: tuple[ModuleType, ObjectModel, int]) -> None:
    v, _, cid = vrep
    assert cid == 0 or cid > 0
    assert (v.simx_opmode_oneshot, v.simx_opmode_blocking, v.simx_opmode_streaming, v.simx_opmode_buffer) == \
        (0, 0x010000, 0x020000, 0x060000)
    assert (v.simx_return_ok, v.simx_return_novalue_flag, v.simx_return_remote_error_flag) == (0, 1, 8)
    assert v.simx_opmode_oneshot_wait == v.simx_opmode_blocking and v.sim_handle_parent == -11


def test_unknown_names_give_a_nonzero_code_never_an_exception(vrep: tuple[ModuleType, ObjectModel, int]) -> None:
    v, model, cid = vrep
    assert v.simxGetObjectHandle(cid, "Pioneer_p3dx_leftMotor", v.simx_opmode_blocking) == \
        (v.simx_return_ok, model.handle("/PioneerP3DX/leftMotor"))
    rc, handle = v.simxGetObjectHandle(cid, "Pioneer_p3dx_thirdMotor", v.simx_opmode_blocking)
    assert rc == v.simx_return_remote_error_flag and handle == 0
    rc, _ = v.simxGetObjectPosition(cid, 9999, -1, v.simx_opmode_blocking)
    assert rc == v.simx_return_remote_error_flag


def test_streaming_answers_novalue_first_then_buffer_reads_the_latest(vrep: tuple[ModuleType, ObjectModel, int]) -> None:
    v, model, cid = vrep
    rc, body = v.simxGetObjectHandle(cid, "Pioneer_p3dx", v.simx_opmode_blocking)
    rc, sensor = v.simxGetObjectHandle(cid, "Pioneer_p3dx_ultrasonicSensor4", v.simx_opmode_blocking)
    assert v.simxReadProximitySensor(cid, sensor, v.simx_opmode_buffer)[0] == v.simx_return_novalue_flag  # never streamed
    assert v.simxReadProximitySensor(cid, sensor, v.simx_opmode_streaming) == \
        (v.simx_return_novalue_flag, False, [0.0, 0.0, 0.0], 0, [0.0, 0.0, 0.0])
    assert v.simxGetObjectPosition(cid, body, -1, v.simx_opmode_streaming)[0] == v.simx_return_novalue_flag
    rc, pos = v.simxGetObjectPosition(cid, body, -1, v.simx_opmode_buffer)
    assert rc == v.simx_return_ok and pos[:2] == pytest.approx([0.0, 0.0])
    rc, left = v.simxGetObjectHandle(cid, "Pioneer_p3dx_leftMotor", v.simx_opmode_blocking)
    rc, right = v.simxGetObjectHandle(cid, "Pioneer_p3dx_rightMotor", v.simx_opmode_blocking)
    assert v.simxPauseCommunication(cid, True) == v.simx_return_ok
    assert v.simxSetJointTargetVelocity(cid, left, 10.0, v.simx_opmode_oneshot) == v.simx_return_novalue_flag
    assert v.simxSetJointTargetVelocity(cid, right, 10.0, v.simx_opmode_oneshot) == v.simx_return_novalue_flag
    assert v.simxGetPingTime(cid)[0] == v.simx_return_ok
    assert model.joint_target_velocity(left) == 0.0  # held while paused
    v.simxPauseCommunication(cid, False)
    v.simxSynchronousTrigger(cid)  # both go in the trigger's message: applied at the same step
    assert model.link.readings().wheel_speeds == (10.0, 10.0)
    distances = []
    for k in range(2, 81):
        assert v.simxSynchronousTrigger(cid) == v.simx_return_ok
        assert model.time == pytest.approx(k * 0.05)
        rc, valid, point, obj, _ = v.simxReadProximitySensor(cid, sensor, v.simx_opmode_buffer)
        assert rc == v.simx_return_ok
        rc, pos = v.simxGetObjectPosition(cid, body, -1, v.simx_opmode_buffer)
        assert pos[0] == pytest.approx(model.link.readings().pose[0])
        if valid:
            distances.append(math.sqrt(sum(c * c for c in point)))
            assert obj >= 0
    assert distances and distances[-1] < distances[0]  # the east wall comes nearer
    assert v.simxGetLastCmdTime(cid) == 4000


def test_by_hand_in_synchronous_mode_a_tick_costs_one_round_trip(
        served: tuple[ModuleType, ObjectModel, int, ZmqServer | StreamServer]) -> None:
    """Started by hand (wall clock) in synchronous mode the sim moves only at the program's
    triggers: the unpaused wheel commands and the streamed reads ride on the trigger's round
    trip (as V-REP's server applies commands at its next pass), and still take effect at
    that step."""
    v, model, cid, server = served
    _, left = v.simxGetObjectHandle(cid, "Pioneer_p3dx_leftMotor", v.simx_opmode_blocking)
    _, right = v.simxGetObjectHandle(cid, "Pioneer_p3dx_rightMotor", v.simx_opmode_blocking)
    _, body = v.simxGetObjectHandle(cid, "Pioneer_p3dx", v.simx_opmode_blocking)
    v.simxGetObjectPosition(cid, body, -1, v.simx_opmode_streaming)
    assert v.simxSynchronous(cid, True) == v.simx_return_ok
    v.simxSynchronousTrigger(cid)
    for k in range(10):
        before = server.requests
        rc, pos = v.simxGetObjectPosition(cid, body, -1, v.simx_opmode_buffer)
        assert rc == v.simx_return_ok and pos[0] == pytest.approx(model.link.readings().pose[0])
        v.simxPauseCommunication(cid, True)
        v.simxSetJointTargetVelocity(cid, left, 4.0 + k, v.simx_opmode_oneshot)
        v.simxSetJointTargetVelocity(cid, right, 4.0 + k, v.simx_opmode_oneshot)
        v.simxPauseCommunication(cid, False)
        assert model.joint_target_velocity(left) == (3.0 + k if k else 0.0)  # not sent yet
        v.simxSynchronousTrigger(cid)
        assert server.requests - before == 1
        assert model.joint_target_velocity(left) == model.joint_target_velocity(right) == 4.0 + k
    assert model.link.readings().pose[0] > 0.05  # it drove
    v.simxSetJointTargetVelocity(cid, left, 0.0, v.simx_opmode_oneshot)
    assert v.simxSynchronous(cid, False) == v.simx_return_ok  # leaving it: what waited goes now
    assert model.joint_target_velocity(left) == 0.0


def test_streamed_reads_are_sent_once_and_come_back_as_the_model_gives_them(
        served: tuple[ModuleType, ObjectModel, int, ZmqServer | StreamServer]) -> None:
    """Synchronous mode: each trigger's one round trip carries the streamed reads by their
    watch set's id (the list went once); the values are the model's own, whatever way they
    travel, and a server that forgot the set (restarted) is sent the list again."""
    v, model, cid, server = served
    _, body = v.simxGetObjectHandle(cid, "Pioneer_p3dx", v.simx_opmode_blocking)
    sensors = [v.simxGetObjectHandle(cid, f"Pioneer_p3dx_ultrasonicSensor{i}", v.simx_opmode_blocking)[1]
               for i in range(1, 17)]
    for h in sensors:
        v.simxReadProximitySensor(cid, h, v.simx_opmode_streaming)
    v.simxGetObjectPosition(cid, body, -1, v.simx_opmode_streaming)
    v.simxGetObjectOrientation(cid, body, -1, v.simx_opmode_streaming)
    v.simxSynchronous(cid, True)
    _, left = v.simxGetObjectHandle(cid, "Pioneer_p3dx_leftMotor", v.simx_opmode_blocking)
    v.simxSetJointTargetVelocity(cid, left, 3.0, v.simx_opmode_oneshot)
    v.simxSynchronousTrigger(cid)
    sets = server.handler.watch_sets
    seen_near = False
    for k in range(30):
        if k == 20:
            server.handler = RemoteApiHandler(model)   # a restarted server, the same sim
        for h in sensors:
            rc, state, point, obj, normal = v.simxReadProximitySensor(cid, h, v.simx_opmode_buffer)
            result, distance, m_point, m_obj, m_normal = model.read_proximity_sensor(h)
            assert (rc, state, point, obj, normal) == (v.simx_return_ok, bool(result), m_point, m_obj, m_normal)
            assert type(obj) is int and math.hypot(*point) == pytest.approx(distance)
            seen_near |= state
        assert v.simxGetObjectPosition(cid, body, -1, v.simx_opmode_buffer) == (v.simx_return_ok,
                                                                                model.position(body))
        assert v.simxGetObjectOrientation(cid, body, -1, v.simx_opmode_buffer) == (v.simx_return_ok,
                                                                                   model.orientation(body))
        before = server.requests
        v.simxSynchronousTrigger(cid)
        assert server.requests - before == (2 if k == 20 else 1)   # the forgotten set: refused, then sent
    assert seen_near   # some sonar saw a wall: values of both kinds went through
    assert sets == 1 and server.handler.watch_sets == 1   # sent once, and once more after the restart


def test_a_streamed_read_that_fails_gives_its_error_code_and_the_others_their_values(
        served: tuple[ModuleType, ObjectModel, int, ZmqServer | StreamServer]) -> None:
    v, model, cid, _ = served
    _, body = v.simxGetObjectHandle(cid, "Pioneer_p3dx", v.simx_opmode_blocking)
    _, left = v.simxGetObjectHandle(cid, "Pioneer_p3dx_leftMotor", v.simx_opmode_blocking)
    v.simxGetObjectPosition(cid, body, -1, v.simx_opmode_streaming)
    v.simxReadProximitySensor(cid, left, v.simx_opmode_streaming)   # a motor is no proximity sensor
    v.simxGetJointPosition(cid, left, v.simx_opmode_streaming)
    v.simxSynchronous(cid, True)
    v.simxSynchronousTrigger(cid)
    assert v.simxReadProximitySensor(cid, left, v.simx_opmode_buffer)[0] == v.simx_return_remote_error_flag
    assert v.simxGetObjectPosition(cid, body, -1, v.simx_opmode_buffer) == (v.simx_return_ok, model.position(body))
    rc, angle = v.simxGetJointPosition(cid, left, v.simx_opmode_buffer)
    assert rc == v.simx_return_ok and angle == pytest.approx(model.joint_position(left))


def test_group_data_and_children(vrep: tuple[ModuleType, ObjectModel, int]) -> None:
    v, model, cid = vrep
    rc, handles, _, _, names = v.simxGetObjectGroupData(cid, v.sim_appobj_object_type, 0, v.simx_opmode_blocking)
    assert rc == 0 and names[:3] == ["Pioneer_p3dx", "Pioneer_p3dx_leftMotor", "Pioneer_p3dx_rightMotor"]
    rc, _, types, _, _ = v.simxGetObjectGroupData(cid, v.sim_appobj_object_type, 1, v.simx_opmode_blocking)
    assert types[3] == v.sim_object_proximitysensor_type
    rc, _, parents, _, _ = v.simxGetObjectGroupData(cid, v.sim_appobj_object_type, 2, v.simx_opmode_blocking)
    assert parents[1] == handles[0] and parents[0] == -1
    assert v.simxGetObjectChild(cid, handles[0], 0, v.simx_opmode_blocking) == (0, handles[1])
    assert v.simxGetObjectChild(cid, handles[0], 18, v.simx_opmode_blocking) == (0, -1)
    assert v.simxGetJointPosition(cid, handles[1], v.simx_opmode_blocking) == (0, 0.0)
    assert v.simxGetPingTime(cid)[0] == 0


def test_no_server_gives_minus_one(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(ENDPOINT_ENV, "tcp://127.0.0.1:1")
    monkeypatch.syspath_prepend(str(legacy_folder()))
    sys.modules.pop("sim", None)
    sim = importlib.import_module("sim")
    assert sim.simxStart("127.0.0.1", 19997, True, True, 300, 5) == -1
    assert sim.simxGetObjectHandle(-1, "x", sim.simx_opmode_blocking)[0] == sim.simx_return_initialize_error_flag
    sys.modules.pop("sim", None)


def test_vrep_files_copies_the_modules(tmp_path: pytest.TempPathFactory, capsys: pytest.CaptureFixture[str]) -> None:
    import subprocess
    from pathlib import Path

    from rob1a_bringup.cli import main

    folder = Path(str(tmp_path)) / "lab"
    assert main(["vrep-files", str(folder)]) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["sim.py", "simConst.py", "vrep.py", "vrepConst.py"]
    code = "import vrep, sim, vrepConst; assert vrep.simxStart and sim.simx_opmode_buffer == 0x060000"
    subprocess.run([sys.executable, "-c", code], cwd=folder, check=True)
    assert main(["vrep-files", str(folder / "vrep.py")]) == 2
    assert "is not a folder" in capsys.readouterr().err
    import site
    for root in site.getsitepackages():
        assert not (Path(root) / "vrep.py").exists() and not (Path(root) / "sim.py").exists()


def test_a_removed_read_has_no_value_until_the_next_step_and_a_discontinued_one_none_after(
        vrep: tuple[ModuleType, ObjectModel, int]) -> None:
    """``simx_opmode_remove`` empties a read's buffer, but it is still streamed (the next
    buffer read fetches it again); ``simx_opmode_discontinue`` gives the last value once and
    stops the stream (later buffer reads: novalue); the other streamed reads go on."""
    v, model, cid = vrep
    _, body = v.simxGetObjectHandle(cid, "Pioneer_p3dx", v.simx_opmode_blocking)
    _, a = v.simxGetObjectHandle(cid, "Pioneer_p3dx_ultrasonicSensor4", v.simx_opmode_blocking)
    _, b = v.simxGetObjectHandle(cid, "Pioneer_p3dx_ultrasonicSensor5", v.simx_opmode_blocking)
    for h in (a, b):
        v.simxReadProximitySensor(cid, h, v.simx_opmode_streaming)
    v.simxGetObjectPosition(cid, body, -1, v.simx_opmode_streaming)
    v.simxSynchronous(cid, True)
    v.simxSynchronousTrigger(cid)
    assert v.simxReadProximitySensor(cid, a, v.simx_opmode_buffer)[0] == v.simx_return_ok
    assert v.simxReadProximitySensor(cid, a, v.simx_opmode_remove)[0] == v.simx_return_ok
    assert v.simxReadProximitySensor(cid, a, v.simx_opmode_buffer)[0] == v.simx_return_ok
    assert v.simxReadProximitySensor(cid, b, v.simx_opmode_buffer)[0] == v.simx_return_ok
    v.simxSynchronousTrigger(cid)
    rc, _, point, _, _ = v.simxReadProximitySensor(cid, a, v.simx_opmode_buffer)
    assert rc == v.simx_return_ok and point == model.read_proximity_sensor(a)[2]
    last = v.simxReadProximitySensor(cid, b, v.simx_opmode_buffer)
    assert v.simxReadProximitySensor(cid, b, v.simx_opmode_discontinue) == last
    assert v.simxReadProximitySensor(cid, b, v.simx_opmode_buffer)[0] == v.simx_return_novalue_flag
    for _ in range(2):
        v.simxSynchronousTrigger(cid)
        assert v.simxReadProximitySensor(cid, b, v.simx_opmode_buffer)[0] == v.simx_return_novalue_flag
        assert v.simxReadProximitySensor(cid, a, v.simx_opmode_buffer)[0] == v.simx_return_ok
        assert v.simxGetObjectPosition(cid, body, -1, v.simx_opmode_buffer) == (v.simx_return_ok,
                                                                                model.position(body))
