"""A request server on plain TCP sockets, for any framing: the part rob1a:// and ZMTP share.

:class:`PlainSocketServer` listens, accepts any number of clients, waits on all of them with
one ``select.poll`` and hands each connection's bytes to its subclass's framing
(:meth:`PlainSocketServer._answer`), which returns the replies to send back. Its two
framings: :class:`rob1a_vrep.stream_transport.StreamServer` (rob1a's own, ``rob1a://``) and
:class:`rob1a_vrep.zmtp_transport.ZmtpServer` (ZMQ's wire, ZMTP 3, for the official client).

A request is answered in the thread that polls, with no library thread in between: the
client's bytes wake this thread, the reply goes out with one ``sendall``.
"""

from __future__ import annotations

import select
import socket
from typing import Callable

from rob1a_interfaces.errors import Rob1aError
from rob1a_vrep.transport import RequestHandler, serve_until

__all__ = ["PlainSocketServer", "Peer", "ProtocolError", "SEND_TIMEOUT_S"]

SEND_TIMEOUT_S = 10.0
"""A reply the client does not take within this long closes its connection."""

_READ_SIZE = 1 << 16


class ProtocolError(Exception):
    """A peer broke the framing: its connection is closed with this line in the log."""


class Peer:
    """One connection: its socket, the bytes of a frame not yet complete, the framing's
    state (``stage``, ``parts``: the frames of a message not yet complete)."""

    __slots__ = ("sock", "buffer", "stage", "parts", "address", "requests")

    def __init__(self, sock: socket.socket, address: str) -> None:
        self.sock = sock
        self.buffer = bytearray()
        self.stage = 0
        self.parts: list[bytes] = []
        self.address = address
        self.requests = 0


class PlainSocketServer:
    """A listening socket serving ``handler`` to any number of clients (see the module doc).

    ``log`` gets one line per connection closed for a protocol error, naming the client's
    address and :attr:`endpoint`; with ``log_clients`` also one line per client that
    connects and one when it leaves. Drive it with :meth:`poll` from an external loop, or
    :meth:`serve`; :meth:`serve_ready` answers one file descriptor that a shared poll found
    ready (:class:`rob1a_vrep.transport.ServerGroup`)."""

    scheme = "tcp://"

    def __init__(self, handler: RequestHandler, host: str, port: int, *,
                 log: Callable[[str], None] | None = None, log_clients: bool = False) -> None:
        self.handler = handler
        try:
            self._listener = socket.create_server((host, port), backlog=16)
        except OSError as exc:
            raise Rob1aError(f"cannot serve at {self.scheme}{host}:{port}: {exc.strerror or exc}") from None
        self._listener.setblocking(False)
        self.endpoint = f"{self.scheme}{host}:{self._listener.getsockname()[1]}"
        self._log = log or (lambda text: None)
        self._log_clients = log_clients
        self._poller = select.poll()
        self._poller.register(self._listener.fileno(), select.POLLIN)
        self._peers: dict[int, Peer] = {}
        self.requests = 0
        self.generation = 0   # goes up when a connection opens or closes (pollables() changed)

    def pollables(self) -> list[object]:
        """The file descriptors to wait on (the listener and every connection)."""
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
        while handled < max_requests:
            events = self._poller.poll(wait)
            if not events:
                break
            wait = 0
            for fd, _ in events:
                handled += self.serve_ready(fd)
        return handled

    def serve_ready(self, fd: int) -> int:
        """``fd`` (the listener or a connection of this server) is ready: accept, or answer
        what the connection sent. Returns the requests answered."""
        if fd == self._listener.fileno():
            self._accept()
            return 0
        return self._serve(fd)

    def serve(self, until: Callable[[], bool] = lambda: False, *, timeout_s: float | None = None,
              poll_ms: int = 50) -> None:
        """Serve until ``until()`` is true (checked between requests) or ``timeout_s`` passed."""
        serve_until(self, until, timeout_s=timeout_s, poll_ms=poll_ms)

    def _accept(self) -> None:
        try:
            sock, address = self._listener.accept()
        except (BlockingIOError, InterruptedError, ConnectionAbortedError):
            return
        peer = Peer(sock, f"{address[0]}:{address[1]}")
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        # Blocking with a timeout: a recv after POLLIN never waits, and a reply the client
        # does not take (it stopped reading) ends its connection, not the server.
        sock.settimeout(SEND_TIMEOUT_S)
        self._peers[sock.fileno()] = peer
        self._poller.register(sock.fileno(), select.POLLIN)
        self.generation += 1
        if self._log_clients:
            self._log(f"a client connected from {peer.address} to {self.endpoint}")
        try:
            self._greet(peer)
        except OSError:
            self._close(sock.fileno())

    def _greet(self, peer: Peer) -> None:
        """What the framing sends a new connection first (nothing by default)."""

    def _answer(self, peer: Peer, data: bytes | bytearray) -> list[bytes]:
        """The framing: ``data`` (the peer's unparsed bytes) -> the bytes to send back; keeps
        what is not a whole frame yet in ``peer.buffer`` and counts answered requests in
        ``peer.requests``. Raises :class:`ProtocolError` to close the connection."""
        raise NotImplementedError

    def _serve(self, fd: int) -> int:
        """Read what a connection sent; answer every complete request. Returns requests answered."""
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
            data = peer.buffer
        before = peer.requests
        try:
            replies = self._answer(peer, data)
        except ProtocolError as exc:
            self._close(fd, str(exc))
            return 0
        answered = peer.requests - before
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
        self.generation += 1
        if why:
            self._log(why)   # before the close: a peer that sees its connection closed finds the line
        peer.sock.close()

    def close(self) -> None:
        """Close every connection and the listener."""
        for fd in list(self._peers):
            self._close(fd)
        self._listener.close()

    def __enter__(self) -> "PlainSocketServer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
