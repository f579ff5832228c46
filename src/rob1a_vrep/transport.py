"""The ZMQ remote API server's socket: a REP socket bound to an endpoint, serving a handler.

Drive it by its own blocking loop (:meth:`ZmqServer.serve`), or from an external loop with
:meth:`ZmqServer.poll`, which handles only the requests that are ready (up to a cap) so a
single-threaded runner can interleave it with its own work.
"""

from __future__ import annotations

import time
from typing import Callable, Protocol

import zmq

__all__ = ["DEFAULT_PORT", "RequestHandler", "ZmqServer"]

DEFAULT_PORT = 23000
"""The official client's default port (``tcp://localhost:23000``)."""


class RequestHandler(Protocol):
    """Anything that turns one request's bytes into one reply's bytes."""

    def handle(self, raw: bytes) -> bytes: ...


class ZmqServer:
    """A REP socket serving ``handler``. ``endpoint`` like ``tcp://127.0.0.1:23000``;
    port 0 (``tcp://127.0.0.1:0``) binds a free port, then :attr:`endpoint` tells which."""

    def __init__(self, handler: RequestHandler, endpoint: str = "tcp://127.0.0.1:0", *,
                 context: zmq.Context | None = None) -> None:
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

    def poll(self, timeout_ms: int = 0, *, max_requests: int = 100) -> int:
        """Handle the requests that are ready (waiting up to ``timeout_ms`` for the first);
        returns how many were handled."""
        socket = self._socket
        handled = 0
        wait = timeout_ms
        while handled < max_requests and socket.poll(wait, zmq.POLLIN):
            raw = socket.recv()
            socket.send(self.handler.handle(raw))
            handled += 1
            wait = 0
        self.requests += handled
        return handled

    def serve(self, until: Callable[[], bool] = lambda: False, *, timeout_s: float | None = None,
              poll_ms: int = 50, spin_us: int = 0) -> None:
        """Serve until ``until()`` is true (checked between requests) or ``timeout_s`` passed.
        ``spin_us`` > 0 keeps polling without sleeping that long after each reply (a client
        in a tight loop sends its next request within a round trip), which saves the
        server's wake-up at the price of a busy CPU."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        socket = self._socket
        clock = time.perf_counter
        while not until():
            if deadline is not None and time.monotonic() > deadline:
                return
            if socket.poll(poll_ms, zmq.POLLIN):
                socket.send(self.handler.handle(socket.recv()))
                self.requests += 1
                if spin_us:
                    end = clock() + spin_us * 1e-6
                    while clock() < end:
                        if socket.poll(0, zmq.POLLIN):
                            socket.send(self.handler.handle(socket.recv()))
                            self.requests += 1
                            end = clock() + spin_us * 1e-6

    def close(self) -> None:
        """Close the socket (and the context if this server made it)."""
        self._socket.close(0)
        if self._own_context:
            self._context.term()

    def __enter__(self) -> "ZmqServer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
