"""A ZMQ REQ socket's requests carried over rob1a's own transport (``rob1a://``).

Under ``rob1a run`` the official client's REQ socket needs no ZMQ at all: the run's ZMQ
server and its ``rob1a://`` server answer with the same remote API handler, so the same
CBOR requests give the same replies over either wire. Over ZMQ each call crosses libzmq's
I/O thread twice in the program's process (a thread wake-up on the send, another on the
reply) besides the socket itself; over ``rob1a://`` the program's thread writes and reads
the socket itself. :func:`rob1a_vrep.launch.redirect_default_port` gives the official
client's socket a :class:`ReqWire` when the launcher is told to (``--zmq-over-stream``).

Speed layer ``zmq_read_ahead`` (given the process's :class:`~rob1a_vrep.client.Session`):
a sensor, position or orientation read between two steps is answered here, from the values
the step brought back (the reads a program made once are streamed with every step, as the
legacy module's streamed reads are; after a step of the official client's own, one fetch
brings them all), with the very reply the server would send. A student-style P3-DX tick
made 21 round trips (16 sonars, a position, two wheels, the sleep), now 3. The server still
counts each read in its poll budget (the next request it gets says how many:
``watch_wire.LOCAL_CALLS_KEY``), and sees the call at which the budget steps it, so a loop
that reads without sleeping moves time exactly as before.
"""

from __future__ import annotations

from typing import Any

import cbor2
import zmq

from rob1a_interfaces import speed_layers
from rob1a_vrep import client as _client
from rob1a_vrep.client import ServerUnreachable, Session
from rob1a_vrep.stream_transport import ConnectionLost, StreamConnection
from rob1a_vrep.watch_wire import LOCAL_CALLS_KEY

__all__ = ["LAYER", "REPLY_TIMEOUT_S", "ReqWire"]

LAYER = "zmq_read_ahead"
_READS = {"sim.readProximitySensor": "readProximitySensor", "sim.getObjectPosition": "getObjectPosition",
          "sim.getObjectOrientation": "getObjectOrientation"}
"""The official client's reads answered here: pure functions of the tick's readings."""

REPLY_TIMEOUT_S = 600.0
"""Longest wait for one reply: the official client's own request timeout (10 minutes)."""


class ReqWire:
    """One REQ socket's strict send-then-receive over a :class:`StreamConnection` to
    ``endpoint``: :meth:`send` makes the round trip, :meth:`recv` hands out its reply. A
    second send before the reply was taken, or a receive with no request out, raises
    ``zmq.ZMQError(EFSM)`` as a REQ socket does. With ``session`` (and the layer on) it
    answers reads itself (the module's docstring)."""

    def __init__(self, endpoint: str, session: Session | None = None) -> None:
        self.endpoint = endpoint
        self._connection = StreamConnection(endpoint)
        self._reply: bytes | None = None
        self._session = session if speed_layers.enabled(LAYER) else None

    def send(self, data: object, request: dict[str, Any] | None = None) -> None:
        """Send one request (``request``: it decoded, when the caller has it)."""
        if self._reply is not None:
            raise zmq.ZMQError(zmq.EFSM)
        payload = data if isinstance(data, bytes) else bytes(memoryview(data))  # type: ignore[arg-type]
        if self._session is not None and request is not None:
            reply = self._read_ahead(request)
            if reply is not None:
                self._reply = reply
                return
            if _client.answered_locally:
                payload = cbor2.dumps({**request, LOCAL_CALLS_KEY: _client.answered_locally})
                _client.answered_locally = 0
        try:
            reply = self._connection.call(payload, REPLY_TIMEOUT_S)
        except ConnectionLost as exc:
            raise ServerUnreachable(str(exc), nothing_listens=exc.nothing_listens) from None
        if reply is None:
            raise ServerUnreachable(f"no remote API server answered at {self.endpoint} within {REPLY_TIMEOUT_S:g} s")
        self._reply = reply

    def _read_ahead(self, request: dict[str, Any]) -> bytes | None:
        """The server's reply to ``request`` when it is a read this process can answer."""
        name = _READS.get(request.get("func"))  # type: ignore[arg-type]
        args = request.get("args")
        if name is None or not isinstance(args, list) or not all(type(a) is int for a in args):
            return None
        assert self._session is not None
        value = self._session.foreign_read((name, *args))
        if value is None:
            return None
        _client.answered_locally += 1
        # As the server encodes a result: a tuple's items, else the one value.
        return cbor2.dumps({"ret": list(value) if isinstance(value, tuple) else [value]})

    def recv(self, copy: bool = True) -> bytes | zmq.Frame:
        reply = self._reply
        if reply is None:
            raise zmq.ZMQError(zmq.EFSM)
        self._reply = None
        return reply if copy else zmq.Frame(reply)

    def poll(self, flags: int) -> int:
        """What ``zmq.Socket.poll`` reports: readable while a reply waits, else writable."""
        ready = zmq.POLLIN if self._reply is not None else zmq.POLLOUT
        return int(ready & flags)

    def close(self) -> None:
        self._connection.close()
