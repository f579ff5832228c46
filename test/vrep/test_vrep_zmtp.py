"""ZMTP on a plain socket (a run's ZMQ server): what libzmq's clients and odd peers get from it."""

from __future__ import annotations

import socket
import struct
import threading
from typing import Iterator

import cbor2
import pytest
import zmq
from coppeliasim_zmqremoteapi_client import RemoteAPIClient
from served_server import ServedInThread

from rob1a_vrep import ObjectModel, RemoteApiHandler, SimulationLink, ZmqServer
from rob1a_vrep.stream_transport import ConnectionLost, StreamConnection, StreamServer
from rob1a_vrep.transport import ServerGroup
from rob1a_vrep.zmtp_transport import GREETING, ZmtpServer, frame, ready_command


class Served(ServedInThread):
    """A ZMTP server over a P3-DX model, served from a thread until the test ends."""

    def __init__(self) -> None:
        super().__init__(lambda handler, log: ZmtpServer(handler, "tcp://127.0.0.1:0", log=log, log_clients=True),
                         seed=2)
        self.port = int(self.server.endpoint.rsplit(":", 1)[1])


@pytest.fixture()
def served() -> Iterator[Served]:
    s = Served()
    try:
        yield s
    finally:
        s.close()


def _request(func: str, *args: object) -> bytes:
    return cbor2.dumps({"func": func, "args": list(args), "uuid": "raw"})


def _raw_peer(port: int, socket_type: bytes = b"REQ") -> tuple[socket.socket, bytes]:
    """A hand-written ZMTP peer: greeting and READY sent, the server's greeting read."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=10)
    sock.sendall(GREETING + ready_command(socket_type))
    data = b""
    while len(data) < 64:
        data += sock.recv(4096)
    return sock, data


def _read_message(sock: socket.socket, data: bytes) -> tuple[list[bytes], bytes]:
    """The next message's frames (commands skipped), and the bytes after it."""
    parts: list[bytes] = []
    while True:
        while len(data) < 2 or len(data) < (9 if data[0] & 2 else 2):
            data += sock.recv(4096)
        flags = data[0]
        head = 9 if flags & 2 else 2
        size = struct.unpack(">Q", data[1:9])[0] if flags & 2 else data[1]
        while len(data) < head + size:
            data += sock.recv(4096)
        body, data = data[head:head + size], data[head + size:]
        if flags & 4:
            continue
        parts.append(body)
        if not flags & 1:
            return parts, data


def test_the_official_client_gets_the_same_answers_as_from_libzmq() -> None:
    """The same calls against both servers of one seed: the same values, tick by tick."""
    def session(cls: type) -> list[object]:
        server = cls(RemoteApiHandler(ObjectModel(SimulationLink("p3dx", "basic", seed=4))), "tcp://127.0.0.1:0")
        out: list[object] = []

        def program() -> None:
            sim = RemoteAPIClient("127.0.0.1", int(server.endpoint.rsplit(":", 1)[1])).require("sim")
            sim.setStepping(True)
            left, right = sim.getObject("/PioneerP3DX/leftMotor"), sim.getObject("/PioneerP3DX/rightMotor")
            sonars = [sim.getObject(f"/PioneerP3DX/ultrasonicSensor[{i}]") for i in range(16)]
            for k in range(30):
                sim.setJointTargetVelocity(left, 3.0 + 0.1 * k)
                sim.setJointTargetVelocity(right, 2.0)
                sim.step()
                out.append([sim.readProximitySensor(h) for h in sonars])
                out.append(sim.getObjectPosition(sim.getObject("/PioneerP3DX"), -1))
        thread = threading.Thread(target=program)
        thread.start()
        while thread.is_alive():
            server.poll(10)
        server.close()
        return out

    zmtp = session(ZmtpServer)
    assert len(zmtp) == 60 and zmtp == session(ZmqServer)


def test_two_clients_at_once_each_get_their_own_answers(served: Served) -> None:
    """Two REQ sockets interleaved: each reply goes back on its own connection."""
    a, b = (zmq.Context.instance().socket(zmq.REQ) for _ in range(2))
    try:
        for s in (a, b):
            s.setsockopt(zmq.LINGER, 0)
            s.connect(f"tcp://127.0.0.1:{served.port}")
        a.send(_request("sim.getObject", "/PioneerP3DX/leftMotor"))
        b.send(_request("sim.getObject", "/PioneerP3DX/rightMotor"))
        assert cbor2.loads(b.recv()) == {"ret": [served.model.handle("/PioneerP3DX/rightMotor")]}
        assert cbor2.loads(a.recv()) == {"ret": [served.model.handle("/PioneerP3DX/leftMotor")]}
    finally:
        a.close()
        b.close()
    served.wait_for_line("left " + served.server.endpoint)


def test_a_dealer_envelope_comes_back_with_the_reply(served: Served) -> None:
    """A DEALER that routes (frames before the delimiter) gets them back in front of the reply."""
    dealer = zmq.Context.instance().socket(zmq.DEALER)
    dealer.setsockopt(zmq.LINGER, 0)
    dealer.connect(f"tcp://127.0.0.1:{served.port}")
    try:
        dealer.send_multipart([b"route-1", b"", _request("sim.getSimulationTime")])
        assert dealer.poll(10_000)
        route, delimiter, body = dealer.recv_multipart()
        assert (route, delimiter, cbor2.loads(body)) == (b"route-1", b"", {"ret": [0.0]})
    finally:
        dealer.close()


def test_a_request_in_pieces_is_answered_once_whole_and_a_ping_gets_its_pong(served: Served) -> None:
    sock, data = _raw_peer(served.port)
    try:
        assert data[:1] == b"\xff" and data[10] == 3 and data[12:16] == b"NULL"
        message = frame(b"", 0x01) + frame(_request("sim.getSimulationTimeStep"))
        for byte in message:   # one byte at a time: nothing is answered before the whole request
            sock.sendall(bytes([byte]))
        parts, data = _read_message(sock, data[64:])
        assert parts[0] == b"" and cbor2.loads(parts[1]) == {"ret": [0.05]}
        sock.sendall(frame(b"\x04PING" + b"\x00\x0a" + b"ctx", 0x04))
        while b"\x04PONGctx" not in data:
            data += sock.recv(4096)
        long_request = _request("sim.getObject", "/PioneerP3DX/" + "x" * 300, {"noError": True})
        sock.sendall(frame(b"", 0x01) + frame(long_request))   # a LONG frame (> 255 bytes)
        parts, _ = _read_message(sock, data[data.index(b"\x04PONGctx") + 8:])
        assert cbor2.loads(parts[1]) == {"ret": [-1]}
    finally:
        sock.close()


@pytest.mark.parametrize(("what", "line"), [
    ("legacy", "does not speak ZMQ"),
    ("pub", "is a ZMQ PUB socket"),
    ("no delimiter", "without the empty delimiter"),
])
def test_a_peer_that_cannot_talk_to_rep_is_closed_and_named(served: Served, what: str, line: str) -> None:
    """Each is closed with one line naming its address and the endpoint; the server goes on."""
    if what == "legacy":
        with pytest.raises(ConnectionLost):   # it reads the ZMTP greeting, then the connection closes
            StreamConnection(f"rob1a://127.0.0.1:{served.port}").call(b"\x80", 5.0)
    else:
        sock, _ = _raw_peer(served.port, b"PUB" if what == "pub" else b"REQ")
        if what == "no delimiter":
            sock.sendall(frame(_request("sim.getSimulationTime")))
        sock.settimeout(10)
        try:
            while sock.recv(4096):   # until the server closes it
                pass
        except ConnectionResetError:
            pass
        sock.close()
    served.wait_for_line(line)
    assert any(line in text and served.server.endpoint in text and "127.0.0.1:" in text for text in served.log)
    assert RemoteAPIClient("127.0.0.1", served.port).require("sim").getSimulationTime() == 0.0


def test_a_group_of_plain_socket_servers_serves_both_from_one_poll() -> None:
    """The run's pair (ZMTP and rob1a://) on one handler: both answered, counted apart."""
    handler = RemoteApiHandler(ObjectModel(SimulationLink("p3dx", "basic", seed=2)))
    zmtp, stream = ZmtpServer(handler, "tcp://127.0.0.1:0"), StreamServer(handler, "rob1a://127.0.0.1:0")
    group = ServerGroup([zmtp, stream])
    results: list[object] = []

    def clients() -> None:
        sim = RemoteAPIClient("127.0.0.1", int(zmtp.endpoint.rsplit(":", 1)[1])).require("sim")
        sim.setStepping(True)
        sim.step()
        reply = StreamConnection(stream.endpoint).call(_request("sim.getSimulationTime"), 10.0)
        results.extend([sim.getSimulationTime(), cbor2.loads(reply or b"\xf6")])

    thread = threading.Thread(target=clients)
    thread.start()
    try:
        while thread.is_alive():
            group.poll(10)
    finally:
        group.close()
    assert results == [pytest.approx(0.05), {"ret": [pytest.approx(0.05)]}]
    assert stream.requests == 1 and zmtp.requests == group.requests - 1 >= 4
