"""A client of the Foxglove WebSocket protocol for the tests (aiohttp), written from the
protocol's specification: JSON text frames (serverInfo, advertise, subscribe...) and
binary messageData frames (opcode 1, uint32 subscription id, uint64 log time, payload)."""

from __future__ import annotations

import asyncio
import json
import signal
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


class LineReader:
    """A child's stdout lines, collected in a thread, so a test can wait for one."""

    def __init__(self, proc) -> None:
        import threading

        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._thread.start()

    def _read(self, proc) -> None:
        for line in proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, needle: str, timeout: float, proc=None) -> str:
        """The first line containing ``needle``; fails after ``timeout`` s or when ``proc`` ended without it."""
        import time

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in list(self.lines):
                if needle in line:
                    return line
            if proc is not None and proc.poll() is not None:
                self._thread.join(5)
                if not any(needle in line for line in self.lines):
                    raise AssertionError(f"the process ended ({proc.returncode}) without {needle!r}: {self.lines}"
                                         f"\n{proc.stderr.read() if proc.stderr else ''}")
            time.sleep(0.05)
        raise AssertionError(f"no line with {needle!r} within {timeout} s; got {self.lines}")


class StalledClient:
    """A raw WebSocket client over a plain socket with a small receive buffer: it does the
    handshake, reads until the topics it wants are advertised, subscribes to every channel
    advertised, reads until the first message arrives, and then never reads again."""

    def __init__(self, url: str) -> None:
        import base64
        import os
        import socket

        host, port = url.removeprefix("ws://").rsplit(":", 1)
        self.sock = socket.socket()
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        self.sock.settimeout(60)
        self.sock.connect((host, int(port)))
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                           f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                           f"Sec-WebSocket-Protocol: {SUBPROTOCOLS[0]}\r\n\r\n").encode())
        self._buffer = b""
        while b"\r\n\r\n" not in self._buffer:
            self._buffer += self.sock.recv(4096)
        head, self._buffer = self._buffer.split(b"\r\n\r\n", 1)
        assert head.startswith(b"HTTP/1.1 101"), head
        self.channels: dict[str, int] = {}

    def _frame(self) -> tuple[int, bytes]:
        def need(n: int) -> bytes:
            while len(self._buffer) < n:
                chunk = self.sock.recv(65536)
                if not chunk:
                    raise ConnectionError("closed")
                self._buffer += chunk
            out, self._buffer = self._buffer[:n], self._buffer[n:]
            return out
        b0, b1 = need(2)
        length = b1 & 0x7F
        if length == 126:
            length = struct.unpack(">H", need(2))[0]
        elif length == 127:
            length = struct.unpack(">Q", need(8))[0]
        return b0 & 0x0F, need(length)

    def read_until_advertised(self, topics: set[str]) -> None:
        while not topics <= set(self.channels):
            opcode, payload = self._frame()
            if opcode == 1:
                data = json.loads(payload)
                if data["op"] == "advertise":
                    self.channels.update({ch["topic"]: ch["id"] for ch in data["channels"]})

    def subscribe_all_and_stall(self) -> None:
        import os

        subs = [{"id": k + 1, "channelId": cid} for k, cid in enumerate(self.channels.values())]
        payload = json.dumps({"op": "subscribe", "subscriptions": subs}).encode()
        mask = os.urandom(4)
        header = bytes([0x81]) + (bytes([0x80 | 126]) + struct.pack(">H", len(payload)) if len(payload) > 125
                                  else bytes([0x80 | len(payload)]))
        self.sock.sendall(header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))
        while True:   # the first message, then nothing is read any more
            opcode, payload = self._frame()
            if opcode == 2 and payload[:1] == bytes([MESSAGE_DATA]):
                return

    def close(self) -> None:
        self.sock.close()


def stop(proc) -> int:
    """Ctrl-C to a ``rob1a`` process still running (killed if it has not ended 60 s later); its exit code."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            return proc.wait(timeout=60)
        except Exception:
            proc.kill()
    return proc.wait()
