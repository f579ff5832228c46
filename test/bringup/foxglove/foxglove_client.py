"""A client of the Foxglove WebSocket protocol for the tests (aiohttp), written from the
protocol's specification: JSON text frames (serverInfo, advertise, subscribe...) and
binary messageData frames (opcode 1, uint32 subscription id, uint64 log time, payload)."""

from __future__ import annotations

import asyncio
import json
import struct
from dataclasses import dataclass, field
from typing import Any

import aiohttp

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
"""What Foxglove offers: foxglove-sdk's servers (foxglove_bridge 3.x among them) answer
foxglove.sdk.v1, the same protocol as the older foxglove.websocket.v1 under a new name."""
MESSAGE_DATA = 0x01


@dataclass
class Received:
    """What the client heard."""

    server_info: dict[str, Any] | None = None
    channels: dict[str, dict[str, Any]] = field(default_factory=dict)   # by topic
    messages: list[tuple[str, int, bytes]] = field(default_factory=list)  # (topic, log time ns, CDR)
    protocol: str | None = None

    def of(self, topic: str) -> list[tuple[int, bytes]]:
        return [(t, data) for name, t, data in self.messages if name == topic]


class FoxgloveClient:
    """``async with FoxgloveClient(url) as c``: connected, serverInfo read."""

    def __init__(self, url: str) -> None:
        self.url = url
        self.got = Received()
        self._by_subscription: dict[int, str] = {}
        self._session: aiohttp.ClientSession | None = None
        self._ws: aiohttp.ClientWebSocketResponse | None = None

    async def __aenter__(self) -> FoxgloveClient:
        self._session = aiohttp.ClientSession()
        self._ws = await self._session.ws_connect(self.url, protocols=SUBPROTOCOLS, max_msg_size=0)
        self.got.protocol = self._ws.protocol
        while self.got.server_info is None:
            await self.receive_one(30.0)
        return self

    async def __aexit__(self, *exc: object) -> None:
        assert self._ws is not None and self._session is not None
        await self._ws.close()
        await self._session.close()

    async def receive_one(self, timeout: float) -> None:
        """Read one frame (raises asyncio.TimeoutError after ``timeout`` s)."""
        assert self._ws is not None
        msg = await self._ws.receive(timeout=timeout)
        if msg.type == aiohttp.WSMsgType.TEXT:
            data = json.loads(msg.data)
            if data["op"] == "serverInfo":
                self.got.server_info = data
            elif data["op"] == "advertise":
                for ch in data["channels"]:
                    self.got.channels[ch["topic"]] = ch
        elif msg.type == aiohttp.WSMsgType.BINARY:
            if msg.data[0] == MESSAGE_DATA:
                sub, log_time = struct.unpack_from("<IQ", msg.data, 1)
                self.got.messages.append((self._by_subscription[sub], log_time, bytes(msg.data[13:])))
        else:
            raise ConnectionError(f"the server closed the connection ({msg.type.name}: {msg.data})")

    async def until(self, condition, timeout: float = 60.0) -> bool:
        """Read frames until ``condition(self.got)`` or ``timeout`` s pass."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        while not condition(self.got):
            left = deadline - loop.time()
            if left <= 0:
                return False
            try:
                await self.receive_one(left)
            except asyncio.TimeoutError:
                return condition(self.got)
        return True

    async def subscribe(self, *topics: str) -> None:
        assert self._ws is not None
        subs = []
        for topic in topics:
            sub = len(self._by_subscription) + 1
            self._by_subscription[sub] = topic
            subs.append({"id": sub, "channelId": self.got.channels[topic]["id"]})
        await self._ws.send_str(json.dumps({"op": "subscribe", "subscriptions": subs}))


def address_in(line: str) -> str:
    """The ws:// address in a line the CLI printed."""
    return next(word for word in line.split() if word.startswith("ws://"))
