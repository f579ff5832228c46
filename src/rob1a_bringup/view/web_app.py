"""The view's aiohttp application: the page, and a websocket per tab that pushes frames.

Each tab gets its own session from the source (live: a cursor on the shared state;
replay: its own player) and a frame about 30 times a second, whatever the message rate,
skipped when nothing changed. The tab sends play/pause/speed/seek commands back as JSON.
"""

from __future__ import annotations

import asyncio
import json
import weakref
from importlib.resources import files
from typing import Any, Protocol

from aiohttp import WSMsgType, web

__all__ = ["FRAME_RATE", "FrameSession", "FrameSource", "make_app"]

FRAME_RATE = 30.0
"""Frames per second pushed to each tab."""

class FrameSession(Protocol):
    """One tab's reader: frames out, commands in."""

    def frame(self) -> dict[str, Any]: ...

    def command(self, command: dict[str, Any]) -> None: ...


class FrameSource(Protocol):
    """What the view shows: a live feed or a bag's timeline."""

    def session(self) -> FrameSession: ...


_SOURCE = web.AppKey("source", FrameSource)
_SOCKETS = web.AppKey("sockets", weakref.WeakSet)


def page_html() -> str:
    """The self-contained page (inline script and style, no network but its own websocket)."""
    return (files("rob1a_bringup.view") / "static" / "index.html").read_text(encoding="utf-8")


def make_app(source: FrameSource) -> web.Application:
    """The application serving ``/`` (the page), ``/ws`` (frames) and ``/frame.json``."""
    app = web.Application()
    app[_SOURCE] = source
    app[_SOCKETS] = weakref.WeakSet()
    html = page_html()

    async def index(request: web.Request) -> web.Response:
        return web.Response(text=html, content_type="text/html", headers={"Cache-Control": "no-store"})

    async def frame_json(request: web.Request) -> web.Response:
        return web.json_response(source.session().frame(), dumps=_dumps)

    async def websocket(request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=10.0)
        await ws.prepare(request)
        request.app[_SOCKETS].add(ws)
        session = source.session()
        sender = asyncio.ensure_future(_push_frames(ws, session))
        try:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    try:
                        command = json.loads(msg.data)
                    except json.JSONDecodeError:
                        continue
                    if isinstance(command, dict):
                        session.command(command)
        finally:
            sender.cancel()
        return ws

    async def close_sockets(app: web.Application) -> None:
        for ws in list(app[_SOCKETS]):
            await ws.close(code=1001, message=b"view stopped")

    app.router.add_get("/", index)
    app.router.add_get("/frame.json", frame_json)
    app.router.add_get("/ws", websocket)
    app.on_shutdown.append(close_sockets)
    return app


async def _push_frames(ws: web.WebSocketResponse, session: FrameSession) -> None:
    period = 1.0 / FRAME_RATE
    loop = asyncio.get_running_loop()
    last = ""
    next_at = loop.time()
    while not ws.closed:
        text = _dumps(session.frame())
        if text != last:
            try:
                await ws.send_str(text)   # waits while a slow tab drains: it just gets fewer frames
            except (ConnectionError, RuntimeError):
                return
            last = text
        next_at = max(next_at + period, loop.time())
        await asyncio.sleep(next_at - loop.time())


def _dumps(value: Any) -> str:
    return json.dumps(value, separators=(",", ":"), allow_nan=False)
