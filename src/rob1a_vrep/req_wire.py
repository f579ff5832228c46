"""A ZMQ REQ socket's requests carried over rob1a's own transport (``rob1a://``).

Under ``rob1a run`` the official client's REQ socket needs no ZMQ at all: the run's ZMQ
server and its ``rob1a://`` server answer with the same remote API handler, so the same
CBOR requests give the same replies over either wire. Over ZMQ each call crosses libzmq's
I/O thread twice in the program's process (a thread wake-up on the send, another on the
reply) besides the socket itself; over ``rob1a://`` the program's thread writes and reads
the socket itself. :func:`rob1a_vrep.launch.redirect_default_port` gives the official
client's socket a :class:`ReqWire` when the launcher is told to (``--zmq-over-stream``).
"""

from __future__ import annotations

import zmq

from rob1a_vrep.client import ServerUnreachable
from rob1a_vrep.stream_transport import ConnectionLost, StreamConnection

__all__ = ["REPLY_TIMEOUT_S", "ReqWire"]

REPLY_TIMEOUT_S = 600.0
"""Longest wait for one reply: the official client's own request timeout (10 minutes)."""


class ReqWire:
    """One REQ socket's strict send-then-receive over a :class:`StreamConnection` to
    ``endpoint``: :meth:`send` makes the round trip, :meth:`recv` hands out its reply. A
    second send before the reply was taken, or a receive with no request out, raises
    ``zmq.ZMQError(EFSM)`` as a REQ socket does."""

    def __init__(self, endpoint: str) -> None:
        self.endpoint = endpoint
        self._connection = StreamConnection(endpoint)
        self._reply: bytes | None = None

    def send(self, data: object) -> None:
        if self._reply is not None:
            raise zmq.ZMQError(zmq.EFSM)
        payload = data if isinstance(data, bytes) else bytes(memoryview(data))  # type: ignore[arg-type]
        try:
            reply = self._connection.call(payload, REPLY_TIMEOUT_S)
        except ConnectionLost as exc:
            raise ServerUnreachable(str(exc), nothing_listens=exc.nothing_listens) from None
        if reply is None:
            raise ServerUnreachable(f"no remote API server answered at {self.endpoint} within {REPLY_TIMEOUT_S:g} s")
        self._reply = reply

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
