"""ViewServer: the view's web server in a background thread with its own asyncio loop.

So a ROS executor (or a run) keeps the main thread. The socket is bound before the
thread starts, so a port in use is a ``ViewError`` in the caller, in one line.
"""

from __future__ import annotations

import asyncio
import threading

from aiohttp import web

from rob1a_bringup.view.server_address import DEFAULT_HOST, DEFAULT_PORT, bind_socket
from rob1a_bringup.view.web_app import FrameSource, make_app

__all__ = ["ViewServer"]


class ViewServer:
    """Serves a :class:`FrameSource` on ``host:port`` (port 0: any free port) until stopped."""

    def __init__(self, source: FrameSource, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> None:
        sock, self.url = bind_socket(host, port)
        self._sock = sock
        self._source = source
        self._loop = asyncio.new_event_loop()
        self._runner: web.AppRunner | None = None
        self._started = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="rob1a-view", daemon=True)

    def start(self) -> str:
        """Start serving; returns the page's URL."""
        self._thread.start()
        self._started.wait(10.0)
        return self.url

    def _serve(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._runner = web.AppRunner(make_app(self._source), shutdown_timeout=1.0, access_log=None)
        self._loop.run_until_complete(self._runner.setup())
        self._loop.run_until_complete(web.SockSite(self._runner, self._sock).start())
        self._started.set()
        self._loop.run_forever()
        self._loop.run_until_complete(self._runner.cleanup())
        self._loop.close()

    def stop(self) -> None:
        """Close every tab's websocket, stop serving and wait for the thread (idempotent)."""
        if self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(5.0)
        else:
            self._sock.close()
