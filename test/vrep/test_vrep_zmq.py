"""The ZMQ remote API server, driven by the official client over real sockets: each test
against both servers of that protocol, libzmq's REP socket (:class:`ZmqServer`, the bridge
by hand) and ZMTP on a plain socket (:class:`ZmtpServer`, a run's)."""

from __future__ import annotations

import threading
from typing import Iterator

import cbor2
import pytest
import zmq
from coppeliasim_zmqremoteapi_client import RemoteAPIClient

from rob1a_vrep import ObjectModel, RemoteApiHandler, SimulationLink, ZmqServer
from rob1a_vrep.zmtp_transport import ZmtpServer


@pytest.fixture(params=[ZmqServer, ZmtpServer], ids=["libzmq", "zmtp"])
def served(request: pytest.FixtureRequest) -> Iterator[tuple[ObjectModel, RemoteApiHandler, int]]:
    model = ObjectModel(SimulationLink("p3dx", "basic", seed=2))
    handler = RemoteApiHandler(model)
    server = request.param(handler, "tcp://127.0.0.1:0")
    stop = threading.Event()
    thread = threading.Thread(target=server.serve, kwargs={"until": stop.is_set, "poll_ms": 10}, daemon=True)
    thread.start()
    try:
        yield model, handler, int(server.endpoint.rsplit(":", 1)[1])
    finally:
        stop.set()
        thread.join(5)
        server.close()


def test_official_client_steps_exactly_one_tick(served: tuple[ObjectModel, RemoteApiHandler, int]) -> None:
    model, _, port = served
    client = RemoteAPIClient("localhost", port)
    sim = client.require("sim")
    left = sim.getObject("/PioneerP3DX/leftMotor")
    assert left == model.handle("Pioneer_p3dx_leftMotor")
    assert sim.getObjectHandle("Pioneer_p3dx_rightMotor") == model.handle("/PioneerP3DX/rightMotor")
    assert sim.setStepping(True) == 0
    sim.startSimulation()
    assert sim.getSimulationState() == sim.simulation_advancing_running
    t0 = sim.getSimulationTime()
    for k in range(1, 6):
        sim.step()
        assert sim.getSimulationTime() == pytest.approx(t0 + k * 0.05)
    assert sim.getSimulationTimeStep() == pytest.approx(0.05)


def test_official_client_reads_and_drives(served: tuple[ObjectModel, RemoteApiHandler, int]) -> None:
    model, _, port = served
    sim = RemoteAPIClient("localhost", port).require("sim")
    sim.setStepping(True)
    body = sim.getObject("/PioneerP3DX")
    sensor = sim.getObject("/PioneerP3DX/ultrasonicSensor[3]")
    result, distance, point, obj, normal = sim.readProximitySensor(sensor)
    assert (result, distance, point, obj) == (0, 0.0, [0.0, 0.0, 0.0], -1)
    for h in (sim.getObject("/PioneerP3DX/leftMotor"), sim.getObject("/PioneerP3DX/rightMotor")):
        sim.setJointTargetVelocity(h, 4.0)
    x0 = sim.getObjectPosition(body, sim.handle_world)[0]
    for _ in range(10):
        sim.step()
    x1 = sim.getObjectPosition(body, -1)[0]
    assert x1 - x0 == pytest.approx(4.0 * 0.0975 * 0.5, rel=1e-6)
    assert sim.getObjectOrientation(body, -1) == pytest.approx([0.0, 0.0, 0.0], abs=1e-6)
    assert sim.getObjectParent(sensor) == body and sim.getObjectChild(body, 0) == sim.getObject("/PioneerP3DX/leftMotor")
    drawing = sim.addDrawingObject(sim.drawing_points, 2, 0.0, -1, 100)
    sim.addDrawingObjectItem(drawing, [1.0, 2.0, 0.1])
    assert model.drawing_points()[drawing] == [(1.0, 2.0, 0.1)]


def test_errors_as_coppeliasim_answers_them(served: tuple[ObjectModel, RemoteApiHandler, int]) -> None:
    _, _, port = served
    client = RemoteAPIClient("localhost", port)
    sim = client.require("sim")
    with pytest.raises(Exception, match=r"^No such function: sim.getVisionSensorImg$"):
        client.call("sim.getVisionSensorImg", [1])
    with pytest.raises(Exception, match=r"does not exist.*\(in function 'sim.getObject'\)"):
        sim.getObject("/PioneerP3DX/frontMotor")
    assert sim.getObject("/PioneerP3DX/frontMotor", {"noError": True}) == -1
    with pytest.raises(Exception, match="module 'simIK' not found"):
        client.require("simIK")
    assert not hasattr(sim, "getVisionSensorImg")


def test_raw_protocol_fields(served: tuple[ObjectModel, RemoteApiHandler, int]) -> None:
    _, _, port = served
    socket = zmq.Context.instance().socket(zmq.REQ)
    socket.setsockopt(zmq.LINGER, 0)
    socket.connect(f"tcp://127.0.0.1:{port}")
    try:
        socket.send(cbor2.dumps({"func": "sim.getSimulationTime", "args": [], "uuid": "u1", "ver": 2, "argsL": 0}))
        assert cbor2.loads(socket.recv()) == {"ret": [0.0]}
        socket.send(cbor2.dumps({"func": "zmqRemoteApi.info", "args": ["sim"], "uuid": "u1"}))
        info = cbor2.loads(socket.recv())["ret"][0]
        assert info["readProximitySensor"] == {"func": {}} and info["handle_world"] == {"const": -1}
        socket.send(cbor2.dumps({"func": "sim.getSimulationTime", "args": []}))  # no uuid: an old client
        assert cbor2.loads(socket.recv())["success"] is False
    finally:
        socket.close()


def test_free_running_client_advances_after_the_poll_budget() -> None:
    model = ObjectModel(SimulationLink("p3dx", "basic", seed=2))
    handler = RemoteApiHandler(model, poll_budget=10)
    request = cbor2.dumps({"func": "sim.getSimulationTime", "args": [], "uuid": "u"})
    times = [cbor2.loads(handler.handle(request))["ret"][0] for _ in range(25)]
    assert times[8] == 0.0 and times[9] == pytest.approx(0.05) and times[19] == pytest.approx(0.10)


def test_the_server_logs_each_client_and_one_that_does_not_speak_zmq() -> None:
    """A learner's bridge terminal shows who connected; a legacy (rob1a://) client sent to the
    ZMQ port is named, not left waiting unseen."""
    import time

    from rob1a_vrep.stream_transport import StreamConnection

    log: list[str] = []
    server = ZmqServer(RemoteApiHandler(ObjectModel(SimulationLink("p3dx", "basic", seed=2))), "tcp://127.0.0.1:0",
                       log_clients=log.append)
    port = int(server.endpoint.rsplit(":", 1)[1])

    def serve_until(what: str) -> None:
        deadline = time.monotonic() + 30
        while not any(what in line for line in log):
            assert time.monotonic() < deadline, log
            server.poll(10)

    try:
        client = RemoteAPIClient("localhost", port)
        result: list[float] = []
        thread = threading.Thread(target=lambda: result.append(client.require("sim").getSimulationTime()))
        thread.start()
        while thread.is_alive():
            server.poll(10)
        assert result == [0.0]
        serve_until("a client connected from 127.0.0.1:")
        client.socket.close(0)   # what its __del__ does when the program ends
        serve_until("left " + server.endpoint)
        legacy = StreamConnection(f"rob1a://127.0.0.1:{port}")
        assert legacy.call(b"\x80", 0.5) is None   # libzmq answers no rob1a frame
        serve_until("does not speak ZMQ")
        legacy.close()
    finally:
        server.close()
    assert all(server.endpoint in line for line in log)
