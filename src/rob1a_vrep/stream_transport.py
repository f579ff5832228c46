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
from rob1a_vrep.transport import RequestHandler, serve_until

__all__ = ["LEGACY_PORTS", "MAGIC", "MAX_FRAME", "SCHEME", "StreamConnection", "StreamServer",
           "is_stream_endpoint", "parse_endpoint"]

SCHEME = "rob1a://"
MAGIC = b"R1A\x01"
"""The first 4 bytes a client sends: rob1a's framing, version 1."""
MAX_FRAME = 64 << 20
"""Largest request or reply, in bytes (64 MiB)."""
LEGACY_PORTS = (19997, 19999)
"""The legacy remote API ports rob1a's servers listen on by default: 19997 is V-REP's
``remoteApiConnections.txt`` port, 19999 the one most legacy programs pass to ``simxStart``."""
SEND_TIMEOUT_S = 10.0
"""A reply the client does not take within this long closes its connection."""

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


class _Peer:
    __slots__ = ("sock", "buffer", "greeted", "address", "requests")

    def __init__(self, sock: socket.socket, address: str) -> None:
        self.sock = sock
        self.buffer = bytearray()   # the start of a frame not yet complete
        self.greeted = False
        self.address = address
        self.requests = 0


class StreamServer:
    """A listening socket serving ``handler`` to any number of clients, one frame at a time.

    ``endpoint`` like ``rob1a://127.0.0.1:19997``; port 0 binds a free port, then
    :attr:`endpoint` tells which. Same use as :class:`~rob1a_vrep.transport.ZmqServer`:
    :meth:`poll` from an external loop, or :meth:`serve`. ``log`` gets one line per
    connection closed for a protocol error, naming the client's address and this endpoint;
    with ``log_clients`` also one line per client that connects and one when it leaves (a
    learner's terminal shows that the program reached the bridge)."""

    def __init__(self, handler: RequestHandler, endpoint: str = "rob1a://127.0.0.1:0", *,
                 log: Callable[[str], None] | None = None, log_clients: bool = False) -> None:
        self.handler = handler
        host, port = parse_endpoint(endpoint)
        try:
            self._listener = socket.create_server((host, port), backlog=16)
        except OSError as exc:
            raise Rob1aError(f"cannot serve at {endpoint}: {exc.strerror or exc}") from None
        self._listener.setblocking(False)
        self.endpoint = f"{SCHEME}{host}:{self._listener.getsockname()[1]}"
        self._log = log or (lambda text: None)
        self._log_clients = log_clients
        self._poller = select.poll()
        self._poller.register(self._listener.fileno(), select.POLLIN)
        self._peers: dict[int, _Peer] = {}
        self.requests = 0

    def pollables(self) -> list[object]:
        """The file descriptors to wait on (the listener and every connection), for a ``zmq.Poller``."""
        return [self._listener.fileno(), *self._peers]

    @property
    def connections(self) -> int:
        """Clients connected now."""
        return len(self._peers)

    def poll(self, timeout_ms: int = 0, *, max_requests: int = 100) -> int:
        """Handle the requests that are ready (waiting up to ``timeout_ms`` for the first);
        returns how many were handled."""
        handled = 0
        wait = timeout_ms
        listener = self._listener.fileno()
        while handled < max_requests:
            events = self._poller.poll(wait)
            if not events:
                break
            wait = 0
            for fd, _ in events:
                if fd == listener:
                    self._accept()
                else:
                    handled += self._serve(fd)
        return handled

    def serve(self, until: Callable[[], bool] = lambda: False, *, timeout_s: float | None = None,
              poll_ms: int = 50) -> None:
        """Serve until ``until()`` is true (checked between requests) or ``timeout_s`` passed."""
        serve_until(self, until, timeout_s=timeout_s, poll_ms=poll_ms)

    def _accept(self) -> None:
        try:
            sock, address = self._listener.accept()
        except (BlockingIOError, InterruptedError, ConnectionAbortedError):
            return
        peer = _Peer(sock, f"{address[0]}:{address[1]}")
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        # Blocking with a timeout: a recv after POLLIN never waits, and a reply the client
        # does not take (it stopped reading) ends its connection, not the server.
        sock.settimeout(SEND_TIMEOUT_S)
        self._peers[sock.fileno()] = peer
        self._poller.register(sock.fileno(), select.POLLIN)
        if self._log_clients:
            self._log(f"a client connected from {peer.address} to {self.endpoint}")

    def _serve(self, fd: int) -> int:
        """Read what a connection sent; answer every complete frame. Returns frames answered."""
        peer = self._peers.get(fd)
        if peer is None:
            return 0
        try:
            data = peer.sock.recv(_READ_SIZE)
        except OSError:
            data = b""
        if not data:
            if self._log_clients:
                self._log(f"the client from {peer.address} left {self.endpoint} after {peer.requests} requests")
            self._close(fd)
            return 0
        if peer.buffer:   # the rest of a frame begun before (a bytearray: long frames grow in place)
            peer.buffer += data
            buffer: bytes | bytearray = peer.buffer
        else:
            buffer = data   # the usual case: one whole request in one read
        pos = 0
        if not peer.greeted:
            if len(buffer) < len(MAGIC):
                peer.buffer = bytearray(buffer)
                return 0
            if buffer[:len(MAGIC)] != MAGIC:
                self._close(fd, f"a client from {peer.address} that does not speak rob1a's framing (no rob1a:// "
                                f"client: a ZMQ client sent to the legacy port?) connected to {self.endpoint}: "
                                "closed its connection")
                return 0
            peer.greeted = True
            pos = len(MAGIC)
        replies = []
        while len(buffer) - pos >= 4:
            size = _HEADER.unpack_from(buffer, pos)[0]
            if size > MAX_FRAME:
                self._close(fd, f"a client from {peer.address} sent a frame of {size} bytes (at most {MAX_FRAME}) "
                                f"to {self.endpoint}: closed its connection")
                return 0
            end = pos + 4 + size
            if len(buffer) < end:
                break
            reply = self.handler.handle(bytes(buffer[pos + 4:end]))
            replies.append(_HEADER.pack(len(reply)))
            replies.append(reply)
            pos = end
        peer.buffer = bytearray(buffer[pos:]) if pos < len(buffer) else bytearray()
        answered = len(replies) // 2
        peer.requests += answered
        self.requests += answered   # before the replies go: a client that has its reply sees it counted
        if replies:
            try:
                peer.sock.sendall(b"".join(replies))
            except OSError:
                self._close(fd)
        return answered

    def _close(self, fd: int, why: str = "") -> None:
        peer = self._peers.pop(fd, None)
        if peer is None:
            return
        self._poller.unregister(fd)
        peer.sock.close()
        if why:
            self._log(why)

    def close(self) -> None:
        """Close every connection and the listener."""
        for fd in list(self._peers):
            self._close(fd)
        self._listener.close()

    def __enter__(self) -> "StreamServer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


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

