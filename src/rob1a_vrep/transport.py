"""The ZMQ remote API server's socket: a REP socket bound to an endpoint, serving a handler.

Drive it by its own blocking loop (:meth:`ZmqServer.serve`), or from an external loop with
:meth:`ZmqServer.poll`, which handles only the requests that are ready (up to a cap) so a
single-threaded runner can interleave it with its own work. :class:`ServerGroup` serves it
beside a :class:`rob1a_vrep.stream_transport.StreamServer` (rob1a's own clients' transport)
from one such loop.
"""

from __future__ import annotations

import os
import select
import socket as _socket
import time
from typing import Callable, Protocol

import zmq
from zmq.utils.monitor import recv_monitor_message

__all__ = ["DEFAULT_PORT", "PolledServer", "RequestHandler", "ServerGroup", "ZmqServer"]

DEFAULT_PORT = 23000
"""The official client's default port (``tcp://localhost:23000``)."""


class RequestHandler(Protocol):
    """Anything that turns one request's bytes into one reply's bytes."""

    def handle(self, raw: bytes) -> bytes: ...


_CLIENT_EVENTS = (zmq.EVENT_ACCEPTED | zmq.EVENT_DISCONNECTED | zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL
                  | zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL)


def _peer_address(fd: int) -> str:
    """The address at the other end of an accepted connection's file descriptor (libzmq's own:
    read from a duplicate, which is closed at once), or ``?`` when it is gone already."""
    try:
        with _socket.socket(fileno=os.dup(fd)) as sock:
            host, port = sock.getpeername()[:2]
            return f"{host}:{port}"
    except (OSError, ValueError):
        return "?"


class ZmqServer:
    """A REP socket serving ``handler``. ``endpoint`` like ``tcp://127.0.0.1:23000``;
    port 0 (``tcp://127.0.0.1:0``) binds a free port, then :attr:`endpoint` tells which.
    With ``log_clients`` (a function taking one line) each client that connects, leaves or
    fails ZMQ's handshake (not a ZMQ client: a legacy program sent to this port, say) is
    logged, from the socket's monitor."""

    def __init__(self, handler: RequestHandler, endpoint: str = "tcp://127.0.0.1:0", *,
                 context: zmq.Context | None = None, log_clients: Callable[[str], None] | None = None) -> None:
        self.handler = handler
        self._own_context = context is None
        self._context = context or zmq.Context()
        self._socket = self._context.socket(zmq.REP)
        self._socket.setsockopt(zmq.LINGER, 0)
        base, _, port = endpoint.rpartition(":")
        if port in ("0", "*"):
            chosen = self._socket.bind_to_random_port(base)
            self.endpoint = f"{base}:{chosen}"
        else:
            self._socket.bind(endpoint)
            self.endpoint = endpoint
        self.requests = 0
        self._log_clients = log_clients
        self._monitor = self._socket.get_monitor_socket(_CLIENT_EVENTS) if log_clients else None
        self._peers: dict[int, str] = {}   # file descriptor -> the client's address
        self._last_peer = "?"
        self._failed: set[str] = set()

    def pollables(self) -> list[object]:
        """What to wait on for this server's requests (for a ``zmq.Poller``); its monitor's
        events too, so a client that fails the handshake is logged without a request."""
        return [self._socket] if self._monitor is None else [self._socket, self._monitor]

    def _client_events(self) -> None:
        """Log the monitor's events that are there (never waits)."""
        assert self._monitor is not None and self._log_clients is not None
        while self._monitor.poll(0, zmq.POLLIN):
            event = recv_monitor_message(self._monitor)
            kind, value = event["event"], int(event["value"])
            if kind == zmq.EVENT_ACCEPTED:   # value: the connection's file descriptor
                self._peers[value] = self._last_peer = _peer_address(value)
                self._log_clients(f"a client connected from {self._last_peer} to {self.endpoint}")
            elif kind == zmq.EVENT_DISCONNECTED:
                peer = self._peers.pop(value, "?")
                if peer not in self._failed:
                    self._log_clients(f"the client from {peer} left {self.endpoint}")
                self._failed.discard(peer)
            else:   # a failed handshake (value: an error number): the connection accepted last
                self._failed.add(self._last_peer)
                self._log_clients(f"the client from {self._last_peer} does not speak ZMQ (a legacy vrep/sim "
                                  f"program sent to the ZMQ port?): {self.endpoint} closed its connection")

    def poll(self, timeout_ms: int = 0, *, max_requests: int = 100) -> int:
        """Handle the requests that are ready (waiting up to ``timeout_ms`` for the first);
        returns how many were handled."""
        if self._monitor is not None:
            self._client_events()
        socket = self._socket
        handled = 0
        wait = timeout_ms
        while handled < max_requests and socket.poll(wait, zmq.POLLIN):
            reply = self.handler.handle(socket.recv())
            self.requests += 1   # before the reply goes: a client that has its reply sees it counted
            socket.send(reply)
            handled += 1
            wait = 0
        return handled

    def serve(self, until: Callable[[], bool] = lambda: False, *, timeout_s: float | None = None,
              poll_ms: int = 50) -> None:
        """Serve until ``until()`` is true (checked between requests) or ``timeout_s`` passed."""
        serve_until(self, until, timeout_s=timeout_s, poll_ms=poll_ms)

    def close(self) -> None:
        """Close the socket (and the context if this server made it)."""
        if self._monitor is not None:
            self._socket.disable_monitor()
            self._monitor.close(0)
        self._socket.close(0)
        if self._own_context:
            self._context.term()

    def __enter__(self) -> "ZmqServer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class PolledServer(Protocol):
    """A server one loop can serve: :class:`ZmqServer` or
    :class:`rob1a_vrep.stream_transport.StreamServer`."""

    endpoint: str
    requests: int

    def pollables(self) -> list[object]: ...

    def poll(self, timeout_ms: int = 0, *, max_requests: int = 100) -> int: ...

    def close(self) -> None: ...


def serve_until(server: PolledServer, until: Callable[[], bool], *, timeout_s: float | None, poll_ms: int) -> None:
    """A server's own blocking loop: one request at a time (waiting up to ``poll_ms`` for
    it) until ``until()`` is true or ``timeout_s`` passed."""
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    while not until():
        if deadline is not None and time.monotonic() > deadline:
            return
        server.poll(poll_ms, max_requests=1)


class ServerGroup:
    """Several servers (of one handler, say the ZMQ and the rob1a:// one) served from one loop:
    :meth:`poll` waits on all of them at once, so none waits behind another's timeout.

    When every server is on plain sockets (it has ``serve_ready(fd)`` and ``generation``: the
    rob1a:// and the ZMTP servers) one ``select.poll`` waits on all their file descriptors,
    rebuilt only when a connection opened or closed, and each ready one is answered at once,
    without a second poll per server: a run's program makes about 20 requests a tick, and
    each pass through this method is part of its round trip."""

    def __init__(self, servers: list[PolledServer]) -> None:
        self.servers = list(servers)
        self._items: list[tuple[object, ...]] = []
        self._poller = zmq.Poller()
        self._owner: dict[object, PolledServer] = {}
        self._plain = all(hasattr(server, "serve_ready") and hasattr(server, "generation") for server in self.servers)
        self._fds: select.poll = select.poll()
        self._generation = -1   # the plain servers' connections' generation the poll waits on

    @property
    def requests(self) -> int:
        """Requests handled by all of them."""
        return sum(server.requests for server in self.servers)

    def _watch(self, items: list[tuple[object, ...]]) -> None:
        """Wait on ``items`` (every server's pollables) from now on."""
        self._owner = {}
        self._poller = zmq.Poller()
        self._fds = select.poll()
        for server, own in zip(self.servers, items):
            for item in own:
                if self._plain:
                    self._fds.register(item, select.POLLIN)  # type: ignore[arg-type]
                else:
                    self._poller.register(item, zmq.POLLIN)
                self._owner[item] = server
        self._items = items

    def poll(self, timeout_ms: int = 0, *, max_requests: int = 100) -> int:
        """Handle the requests that are ready on any server (waiting up to ``timeout_ms`` for the
        first); returns how many were handled."""
        if len(self.servers) == 1:
            return self.servers[0].poll(timeout_ms, max_requests=max_requests)
        if self._plain:
            generation = sum(server.generation for server in self.servers)  # type: ignore[attr-defined]
            if generation != self._generation:   # a connection opened or closed: wait on the new set
                self._watch([tuple(server.pollables()) for server in self.servers])
                self._generation = generation
            handled = 0
            for fd, _ in self._fds.poll(timeout_ms):
                server = self._owner.get(fd)
                if server is not None:
                    handled += server.serve_ready(fd)  # type: ignore[attr-defined]
            return handled
        items = [tuple(server.pollables()) for server in self.servers]
        if items != self._items:   # a connection opened or closed: wait on the new set
            self._watch(items)
        ready = {id(self._owner[item]): self._owner[item] for item, _ in self._poller.poll(timeout_ms)}
        return sum(server.poll(0, max_requests=max_requests) for server in ready.values())

    def close(self) -> None:
        """Close every server."""
        for server in self.servers:
            server.close()
