"""Where the view listens: the default address, and binding it with one-line errors."""

from __future__ import annotations

import socket

from rob1a_interfaces.errors import Rob1aError

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "ViewError", "bind_socket"]

DEFAULT_HOST = "127.0.0.1"
"""Localhost only: the view is for the person at this machine."""

DEFAULT_PORT = 8765


class ViewError(Rob1aError):
    """The view cannot start (port in use, bad address)."""


def bind_socket(host: str, port: int) -> tuple[socket.socket, str]:
    """A listening socket on ``host:port`` (port 0: any free one) and the page's URL."""
    if not 0 <= port <= 65535:
        raise ViewError(f"--port must be in 0..65535, got {port}")
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise ViewError(f"cannot serve on {host!r}: {exc.strerror}") from None
    family, _, _, _, address = infos[0]
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(address)
        sock.listen(64)
    except OSError as exc:
        sock.close()
        raise ViewError(f"cannot serve on {host}:{port}: {exc.strerror}") from None
    bound_host, bound_port = sock.getsockname()[:2]
    shown = f"[{bound_host}]" if ":" in bound_host else bound_host
    return sock, f"http://{shown}:{bound_port}/"
