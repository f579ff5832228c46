"""rob1a's own transport (rob1a://): framing, bad peers, lost servers, and serving beside ZMQ."""

from __future__ import annotations

import socket
import struct
import threading
import time
from typing import Iterator

import cbor2
import pytest
import zmq
from served_server import ServedInThread

from rob1a_vrep import ObjectModel, RemoteApiHandler, SimulationLink, ZmqServer
from rob1a_vrep.client import Client, ServerUnreachable
from rob1a_vrep.stream_transport import MAGIC, MAX_FRAME, EndpointError, StreamServer, parse_endpoint
from rob1a_vrep.transport import ServerGroup


class Served(ServedInThread):
    """A stream server over a P3-DX model, served from a thread until the test ends."""

    def __init__(self) -> None:
        super().__init__(lambda handler, log: StreamServer(handler, "rob1a://127.0.0.1:0", log=log), seed=3)

    @property
    def address(self) -> tuple[str, int]:
        return parse_endpoint(self.server.endpoint)


@pytest.fixture()
def served() -> Iterator[Served]:
    s = Served()
    try:
        yield s
    finally:
        s.close()


def _request(func: str, *args: object) -> bytes:
    return cbor2.dumps({"func": func, "args": list(args), "uuid": "test"})


def _read_frame(sock: socket.socket) -> bytes:
    data = b""
    while len(data) < 4:
        data += sock.recv(4 - len(data))
    size = struct.unpack("<I", data)[0]
    body = b""
    while len(body) < size:
        body += sock.recv(size - len(body))
    return body


def test_a_client_gets_the_servers_answers(served: Served) -> None:
    client = Client(served.server.endpoint, timeout_s=5)
    handle = client.call("sim.getObject", "/PioneerP3DX/leftMotor")
    assert handle == served.model.handle("/PioneerP3DX/leftMotor")
    assert client.call("sim.getSimulationTime") == 0.0
    client.call("sim.setStepping", True)
    client.call("sim.step")
    assert client.call("sim.getSimulationTime") == pytest.approx(0.05)   # one tick, exactly
    with pytest.raises(Exception, match="No such function: sim.noSuchCall"):
        client.call("sim.noSuchCall")
    client.close()


def test_a_request_that_arrives_in_pieces_is_answered_once_whole(served: Served) -> None:
    request = _request("sim.getObject", "/PioneerP3DX")
    frame = MAGIC + struct.pack("<I", len(request)) + request
    with socket.create_connection(served.address, timeout=5) as sock:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        for i in range(len(frame)):
            sock.sendall(frame[i:i + 1])
            time.sleep(0.001)
        assert cbor2.loads(_read_frame(sock)) == {"ret": [served.model.handle("/PioneerP3DX")]}
        # two requests in one write: two answers, in order
        both = b"".join(struct.pack("<I", len(r)) + r for r in (_request("sim.getSimulationTime"),
                                                                  _request("sim.getObject", "/PioneerP3DX/rightMotor")))
        sock.sendall(both)
        assert cbor2.loads(_read_frame(sock)) == {"ret": [0.0]}
        assert cbor2.loads(_read_frame(sock)) == {"ret": [served.model.handle("/PioneerP3DX/rightMotor")]}


def test_a_request_much_longer_than_one_read_is_answered(served: Served) -> None:
    client = Client(served.server.endpoint, timeout_s=30)
    name = "/x" * 1_500_000   # 3 MB of name: many reads of the server's socket
    with pytest.raises(Exception, match="object does not exist"):
        client.call("sim.getObject", name)
    assert client.call("sim.getSimulationTime") == 0.0   # the stream is still in step
    client.close()


def test_a_zmq_client_on_the_legacy_port_is_closed_and_the_server_goes_on(served: Served) -> None:
    """The official client pointed at the wrong port: its connection is closed with a line in
    the log, never an exception in the server; a rob1a client is served meanwhile."""
    context = zmq.Context()
    wrong = context.socket(zmq.REQ)
    wrong.setsockopt(zmq.LINGER, 0)
    wrong.connect(f"tcp://127.0.0.1:{served.address[1]}")
    wrong.send(_request("sim.getSimulationTime"))
    deadline = time.monotonic() + 60   # a condition, not a delay: ends once the line is there
    while not served.log and time.monotonic() < deadline:
        time.sleep(0.01)
    assert served.log and "does not speak rob1a's framing" in served.log[0]
    assert not wrong.poll(100)   # no reply ever comes to it
    wrong.close()
    context.term()
    client = Client(served.server.endpoint, timeout_s=5)
    assert client.call("sim.getSimulationTime") == 0.0
    client.close()


def test_a_frame_longer_than_the_limit_closes_that_connection(served: Served) -> None:
    with socket.create_connection(served.address, timeout=5) as sock:
        sock.sendall(MAGIC + struct.pack("<I", MAX_FRAME + 1))
        assert sock.recv(16) == b""   # closed by the server, nothing answered
    assert any(f"frame of {MAX_FRAME + 1} bytes" in line for line in served.log)
    assert Client(served.server.endpoint, timeout_s=5).call("sim.getSimulationTime") == 0.0


def test_bad_cbor_is_answered_with_an_error_not_a_closed_connection(served: Served) -> None:
    with socket.create_connection(served.address, timeout=5) as sock:
        sock.sendall(MAGIC + struct.pack("<I", 3) + b"\xff\xff\xff")
        reply = cbor2.loads(_read_frame(sock))
        assert "Error trying to decode received data" in reply["err"]


def test_no_server_is_unreachable_within_the_timeout() -> None:
    with socket.socket() as probe:   # a port nobody listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    client = Client(f"rob1a://127.0.0.1:{port}", timeout_s=0.3)
    start = time.monotonic()
    with pytest.raises(ServerUnreachable, match=f"rob1a://127.0.0.1:{port}"):
        client.call("sim.getSimulationTime")
    # It retried until its own 0.3 s timeout, then said so (not the default 600 s; the upper
    # bound is loose so that a slow or loaded machine passes too).
    assert 0.25 <= time.monotonic() - start < 30


def test_a_server_that_goes_away_during_a_call_is_reported_at_once() -> None:
    listener = socket.create_server(("127.0.0.1", 0))
    port = listener.getsockname()[1]

    def accept_and_drop() -> None:
        conn, _ = listener.accept()
        conn.recv(1024)   # the request, never answered
        conn.close()

    thread = threading.Thread(target=accept_and_drop, daemon=True)
    thread.start()
    client = Client(f"rob1a://127.0.0.1:{port}", timeout_s=30)
    start = time.monotonic()
    with pytest.raises(ServerUnreachable, match="closed the connection"):
        client.call("sim.getSimulationTime")
    assert time.monotonic() - start < 20   # not the 30 s timeout (loose: a loaded machine passes)
    thread.join(5)
    listener.close()


def test_a_reply_that_arrives_in_pieces_is_read_whole() -> None:
    listener = socket.create_server(("127.0.0.1", 0))
    reply = cbor2.dumps({"ret": [list(range(3000))]})   # a long reply, sent a few bytes at a time

    def answer_slowly() -> None:
        conn, _ = listener.accept()
        with conn:
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            got = b""
            while len(got) < 8 or len(got) < 8 + struct.unpack_from("<I", got, 4)[0]:
                got += conn.recv(4096)
            frame = struct.pack("<I", len(reply)) + reply
            for i in range(0, len(frame), 997):
                conn.sendall(frame[i:i + 997])
                time.sleep(0.002)

    thread = threading.Thread(target=answer_slowly, daemon=True)
    thread.start()
    client = Client(f"rob1a://127.0.0.1:{listener.getsockname()[1]}", timeout_s=10)
    assert client.call("rob1a.robot") == list(range(3000))
    thread.join(5)
    listener.close()


def test_a_reply_late_past_the_timeout_is_never_taken_for_the_next_one(served: Served) -> None:
    """After a timeout the connection is dropped, so the next call gets its own reply."""
    client = Client(served.server.endpoint, timeout_s=5)
    assert client.call("sim.getSimulationTime") == 0.0
    slow = served.server.handler
    gate = threading.Event()

    class Slow:
        def handle(self, raw: bytes) -> bytes:
            gate.wait(2)
            return slow.handle(raw)

    served.server.handler = Slow()
    with pytest.raises(ServerUnreachable):
        client.call_raw("sim.getObject", ["/PioneerP3DX"], timeout_s=0.2)
    gate.set()
    served.server.handler = slow
    assert client.call("sim.getObject", "/PioneerP3DX/leftMotor") == served.model.handle("/PioneerP3DX/leftMotor")


def test_one_loop_serves_zmq_and_rob1a_clients_without_either_waiting() -> None:
    model = ObjectModel(SimulationLink("p3dx", "basic", seed=3))
    handler = RemoteApiHandler(model)
    zmq_server = ZmqServer(handler, "tcp://127.0.0.1:0")
    stream_server = StreamServer(handler, "rob1a://127.0.0.1:0")
    group = ServerGroup([zmq_server, stream_server])
    stop = threading.Event()

    def loop() -> None:
        while not stop.is_set():
            group.poll(1000)   # a long wait: a request on either must end it at once

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    try:
        via_zmq, via_stream = Client(zmq_server.endpoint, timeout_s=5), Client(stream_server.endpoint, timeout_s=5)
        start = time.monotonic()
        for _ in range(20):
            assert via_zmq.call("sim.getObject", "/PioneerP3DX") == via_stream.call("sim.getObject", "/PioneerP3DX")
        # 40 calls: held for the other's 1 s wait they would take 40 s (loose: a loaded machine passes)
        assert time.monotonic() - start < 20
        assert group.requests == 40 and zmq_server.requests == 20 and stream_server.requests == 20
        via_zmq.close()
        via_stream.close()
    finally:
        stop.set()
        thread.join(5)
        group.close()


@pytest.mark.parametrize("endpoint", ["tcp://127.0.0.1:5", "rob1a://127.0.0.1", "rob1a://:80", "rob1a://h:99999"])
def test_a_bad_endpoint_is_named(endpoint: str) -> None:
    with pytest.raises(EndpointError, match="expected rob1a://HOST:PORT"):
        parse_endpoint(endpoint)


def test_a_port_in_use_says_so() -> None:
    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
        with pytest.raises(Exception, match=f"cannot serve at rob1a://127.0.0.1:{port}"):
            StreamServer(RemoteApiHandler(ObjectModel(SimulationLink("p3dx", "basic"))), f"rob1a://127.0.0.1:{port}")


def test_a_req_wire_keeps_a_req_sockets_order_and_says_when_the_server_is_gone(served):
    """What the official client's socket becomes under rob1a run: one reply per request, in
    order; a second send before the reply was taken, or a receive with nothing sent, is
    ZMQ's EFSM; a server that went away is ServerUnreachable, not a hang."""
    import cbor2
    import zmq

    from rob1a_vrep.req_wire import ReqWire

    wire = ReqWire(served.server.endpoint)
    with pytest.raises(zmq.ZMQError) as refused:
        wire.recv()
    assert refused.value.errno == zmq.EFSM
    assert wire.poll(zmq.POLLIN | zmq.POLLOUT) == zmq.POLLOUT
    wire.send(cbor2.dumps({"func": "sim.getSimulationTime", "args": [], "uuid": "u"}))
    assert wire.poll(zmq.POLLIN) == zmq.POLLIN
    with pytest.raises(zmq.ZMQError):
        wire.send(b"too soon")
    assert cbor2.loads(wire.recv()) == {"ret": [0.0]}
    wire.send(cbor2.dumps({"func": "sim.getObject", "args": ["/PioneerP3DX"], "uuid": "u"}))
    frame = wire.recv(False)   # copy=False: a zmq.Frame, as pyzmq gives
    assert isinstance(frame, zmq.Frame) and isinstance(cbor2.loads(frame.bytes)["ret"][0], int)
    served.close()
    with pytest.raises(ServerUnreachable):
        wire.send(cbor2.dumps({"func": "sim.getSimulationTime", "args": [], "uuid": "u"}))
    wire.close()
