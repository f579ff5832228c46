"""rob1a's own transport for its own clients: CBOR frames over a plain TCP connection.

The official ZMQ client needs a ZMQ server (:class:`rob1a_vrep.transport.ZmqServer`). The
legacy ``vrep``/``sim`` modules, ``rob1a_v02`` and the sim-time patch are rob1a's code on
both ends, and they can skip libzmq: a ZMQ round trip wakes an I/O thread on each side
twice (six thread wake-ups between two processes), a plain socket's wakes the other process
once each way. Measured between two processes on this project's 2-core virtual machine:
171-282 us per ZMQ REQ/REP round trip, 42-72 us over a plain socket (``bench/vrep_api.py``
prints both).

The protocol: endpoints are written ``rob1a://HOST:PORT``. A client opens a TCP connection
and sends :data:`MAGIC` once; then each request is a frame, a 4-byte little-endian length
and that many bytes of the same CBOR request the ZMQ remote API carries, and the server
answers each with one frame, in order. A frame longer than :data:`MAX_FRAME` or a
connection that does not start with :data:`MAGIC` (a ZMQ client sent to this port, say)
is closed; the server goes on serving the others.
"""

from __future__ import annotations

import select
import socket
import struct
import time
from typing import Callable

from rob1a_interfaces.errors import Rob1aError
from rob1a_vrep.socket_server import SEND_TIMEOUT_S, PlainSocketServer, Peer, ProtocolError
from rob1a_vrep.transport import RequestHandler

__all__ = ["LEGACY_PORTS", "MAGIC", "MAX_FRAME", "SCHEME", "SEND_TIMEOUT_S", "StreamConnection", "StreamServer",
           "is_stream_endpoint", "parse_endpoint"]

SCHEME = "rob1a://"
MAGIC = b"R1A\x01"
"""The first 4 bytes a client sends: rob1a's framing, version 1."""
MAX_FRAME = 64 << 20
"""Largest request or reply, in bytes (64 MiB)."""
LEGACY_PORTS = (19997, 19999)
"""The legacy remote API ports rob1a's servers listen on by default: 19997 is V-REP's
``remoteApiConnections.txt`` port, 19999 the one most legacy programs pass to ``simxStart``."""
_HEADER = struct.Struct("<I")
_monotonic = time.monotonic  # the real clock, whatever a sim-time patch does later
_READ_SIZE = 1 << 16


class EndpointError(Rob1aError):
    """An endpoint that is not ``rob1a://HOST:PORT``."""


def is_stream_endpoint(endpoint: str) -> bool:
    """True for a ``rob1a://`` endpoint."""
    return endpoint.startswith(SCHEME)


def parse_endpoint(endpoint: str) -> tuple[str, int]:
    """``rob1a://HOST:PORT`` -> (host, port)."""
    host, sep, port = endpoint[len(SCHEME):].rpartition(":") if is_stream_endpoint(endpoint) else ("", "", "")
    if not sep or not host or not port.isdigit() or int(port) > 65535:
        raise EndpointError(f"endpoint {endpoint!r}: expected rob1a://HOST:PORT")
    return host, int(port)


class StreamServer(PlainSocketServer):
    """A listening socket serving ``handler`` to any number of clients, one frame at a time.

    ``endpoint`` like ``rob1a://127.0.0.1:19997``; port 0 binds a free port, then
    :attr:`endpoint` tells which. Same use as :class:`~rob1a_vrep.transport.ZmqServer`:
    :meth:`poll` from an external loop, or :meth:`serve`. ``log`` gets one line per
    connection closed for a protocol error, naming the client's address and this endpoint;
    with ``log_clients`` also one line per client that connects and one when it leaves (a
    learner's terminal shows that the program reached the bridge)."""

    scheme = SCHEME

    def __init__(self, handler: RequestHandler, endpoint: str = "rob1a://127.0.0.1:0", *,
                 log: Callable[[str], None] | None = None, log_clients: bool = False) -> None:
        host, port = parse_endpoint(endpoint)
        super().__init__(handler, host, port, log=log, log_clients=log_clients)

    def _answer(self, peer: Peer, data: bytes | bytearray) -> list[bytes]:
        """Every complete frame of ``data`` answered (peer.stage 1: the MAGIC was read)."""
        pos = 0
        if not peer.stage:
            if len(data) < len(MAGIC):
                peer.buffer = bytearray(data)
                return []
            if data[:len(MAGIC)] != MAGIC:
                raise ProtocolError(f"a client from {peer.address} that does not speak rob1a's framing (no rob1a:// "
                                    f"client: a ZMQ client sent to the legacy port?) connected to {self.endpoint}: "
                                    "closed its connection")
            peer.stage = 1
            pos = len(MAGIC)
        replies = []
        while len(data) - pos >= 4:
            size = _HEADER.unpack_from(data, pos)[0]
            if size > MAX_FRAME:
                raise ProtocolError(f"a client from {peer.address} sent a frame of {size} bytes (at most {MAX_FRAME}) "
                                    f"to {self.endpoint}: closed its connection")
            end = pos + 4 + size
            if len(data) < end:
                break
            reply = self.handler.handle(bytes(data[pos + 4:end]))
            replies.append(_HEADER.pack(len(reply)))
            replies.append(reply)
            pos = end
        peer.buffer = bytearray(data[pos:]) if pos < len(data) else bytearray()
        peer.requests += len(replies) // 2
        return replies


class ConnectionLost(Rob1aError):
    """The server closed the connection, or none could be opened, before the reply came;
    :attr:`nothing_listens` when no connection could be opened at all (refused until the timeout)."""

    def __init__(self, message: str, *, nothing_listens: bool = False) -> None:
        super().__init__(message)
        self.nothing_listens = nothing_listens


class StreamConnection:
    """The client's side: one connection, one request at a time (:meth:`call`)."""

    def __init__(self, endpoint: str) -> None:
        self.endpoint = endpoint
        self._address = parse_endpoint(endpoint)
        self._sock: socket.socket | None = None
        self._greet = True
        self._timeout: float | None = None   # the socket's timeout now

    def _connect(self, deadline: float) -> socket.socket:
        """Connect, retrying while nothing listens yet (a server still starting), until ``deadline``."""
        while True:
            try:
                sock = socket.create_connection(self._address, timeout=max(0.05, deadline - _monotonic()))
                break
            except OSError as exc:
                if _monotonic() >= deadline:
                    raise ConnectionLost(f"cannot connect to {self.endpoint}: {exc.strerror or exc}",
                                         nothing_listens=True) from None
                select.select([], [], [], min(0.05, max(0.0, deadline - _monotonic())))
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock = sock
        self._greet = True
        self._timeout = None
        return sock

    def call(self, payload: bytes, timeout_s: float) -> bytes | None:
        """Send one request, return the reply's bytes; None when no reply came within
        ``timeout_s`` (the connection is closed then, so a late reply is never taken for the
        next one's). Raises :class:`ConnectionLost` if the server went away."""
        # The real clock: socket timeouts are C's, and _monotonic is saved before any sim-time patch.
        deadline = _monotonic() + timeout_s
        sock = self._sock
        if sock is None:
            sock = self._connect(deadline)
        frame = _HEADER.pack(len(payload)) + payload
        if self._greet:
            frame = MAGIC + frame
            self._greet = False
        try:
            if timeout_s != self._timeout:   # settimeout is a system call: only when it changes
                sock.settimeout(timeout_s)
                self._timeout = timeout_s
            sock.sendall(frame)
            data = sock.recv(_READ_SIZE)
            if len(data) >= 4 and len(data) == 4 + _HEADER.unpack_from(data)[0]:
                return data[4:]   # the usual case: the whole reply at once
            return self._rest(sock, data, deadline)
        except (socket.timeout, TimeoutError):
            self.close()
            return None
        except OSError as exc:
            self.close()
            raise ConnectionLost(f"the connection to {self.endpoint} was lost: {exc.strerror or exc}") from None

    def _rest(self, sock: socket.socket, data: bytes, deadline: float) -> bytes:
        """The reply that began with ``data``, read to its end (one request is out at a time,
        so nothing follows it)."""
        buffer = bytearray(data)
        while True:
            if not data:
                self.close()
                raise ConnectionLost(f"{self.endpoint} closed the connection before its reply")
            if len(buffer) >= 4:
                size = _HEADER.unpack_from(buffer)[0]
                if size > MAX_FRAME:
                    self.close()
                    raise ConnectionLost(f"{self.endpoint} sent a frame of {size} bytes: not a rob1a server")
                if len(buffer) >= 4 + size:
                    return bytes(buffer[4:4 + size])
            remaining = deadline - _monotonic()
            if remaining <= 0:
                raise TimeoutError
            sock.settimeout(remaining)
            self._timeout = None
            data = sock.recv(_READ_SIZE)
            buffer += data

    def close(self) -> None:
        """Close the connection (the next call opens a new one)."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None

