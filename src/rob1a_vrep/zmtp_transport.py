"""The ZMQ remote API's server on plain sockets: ZMTP 3 (ZMQ's wire protocol), no libzmq here.

The official client (``coppeliasim-zmqremoteapi-client``) talks to a REP socket through its
own libzmq. A libzmq REP socket on the server's side adds an I/O thread between the wire
and the thread that answers: each round trip wakes it twice more (the request in, the
reply out). :class:`ZmtpServer` speaks the wire itself, so the client's bytes wake the
serving thread directly. Measured with the official client against a server that sends a
canned reply, alternating, on this project's loaded 2-core machine: 131-379 us a call
against libzmq's REP, 97-233 us against this framing (about 30 % less; ``bench/vrep_api.py``
prints both floors). Over a whole ``rob1a run --program`` the ZMQ calls are most of a tick.

What it speaks (https://rfc.zeromq.org/spec/23/, the subset a REQ or DEALER peer uses with
the NULL mechanism): the 64-byte greeting (version 3.0, ``NULL``, as server), the
``READY`` command with ``Socket-Type`` ``REP``, then messages of frames (flags: MORE 0x01,
LONG 0x02, COMMAND 0x04; a 1- or 8-byte size). A request is its envelope (the frames up to
the empty delimiter) and its body; the reply goes back with the same envelope, as a REP
socket answers. A ``PING`` gets its ``PONG``; other commands are ignored. A peer that is
not ZMTP 3 with ``NULL`` (a legacy program sent to the ZMQ port, a CURVE client), a socket
type that cannot talk to REP, a request without the delimiter or a frame longer than
:data:`MAX_FRAME` is closed with one line in the log naming its address and the endpoint.
"""

from __future__ import annotations

import struct
from typing import Callable

from rob1a_vrep.socket_server import PlainSocketServer, Peer, ProtocolError
from rob1a_vrep.stream_transport import EndpointError
from rob1a_vrep.transport import RequestHandler

__all__ = ["GREETING", "MAX_FRAME", "ZmtpServer", "frame", "ready_command"]

MAX_FRAME = 64 << 20
"""Largest frame accepted, in bytes (64 MiB)."""

GREETING = b"\xff" + bytes(8) + b"\x7f" + bytes([3, 0]) + b"NULL".ljust(20, b"\x00") + b"\x00" + bytes(31)
"""This server's greeting: signature, ZMTP 3.0, mechanism NULL, not as-server (NULL has no roles)."""
_GREETING_SIZE = 64
_MORE, _LONG, _COMMAND = 0x01, 0x02, 0x04
_PEER_TYPES = (b"REQ", b"DEALER")
_SIZE = struct.Struct(">Q")
_STAGE_GREETING, _STAGE_READY, _STAGE_TRAFFIC = 0, 1, 2


def frame(body: bytes, flags: int = 0) -> bytes:
    """One ZMTP frame: flags, size (1 byte, or 8 with LONG), body."""
    if len(body) > 255:
        return bytes([flags | _LONG]) + _SIZE.pack(len(body)) + body
    return bytes([flags, len(body)]) + body


def ready_command(socket_type: bytes) -> bytes:
    """The ``READY`` command frame with one property, ``Socket-Type``."""
    body = b"\x05READY" + b"\x0bSocket-Type" + struct.pack(">I", len(socket_type)) + socket_type
    return frame(body, _COMMAND)


def _properties(body: bytes) -> dict[bytes, bytes]:
    """A READY command's properties (after its name)."""
    out: dict[bytes, bytes] = {}
    pos = 1 + body[0]
    while pos < len(body):
        size = body[pos]
        name = body[pos + 1:pos + 1 + size]
        pos += 1 + size
        (length,) = struct.unpack_from(">I", body, pos)
        out[name.lower()] = body[pos + 4:pos + 4 + length]
        pos += 4 + length
    return out


_READY = ready_command(b"REP")
_DELIMITER = frame(b"", _MORE)


class ZmtpServer(PlainSocketServer):
    """A REP server for ZMQ clients (the official client's REQ socket), on plain sockets.

    ``endpoint`` like ``tcp://127.0.0.1:23000``; port 0 binds a free port, then
    :attr:`endpoint` tells which. Same use as :class:`~rob1a_vrep.transport.ZmqServer`
    (:meth:`poll`, :meth:`serve`, :attr:`requests`, :meth:`close`). ``log`` gets one line
    per connection closed for a protocol error; with ``log_clients`` also one line per
    client that connects and one when it leaves."""

    def __init__(self, handler: RequestHandler, endpoint: str = "tcp://127.0.0.1:0", *,
                 log: Callable[[str], None] | None = None, log_clients: bool = False) -> None:
        base, _, port = endpoint.rpartition(":")
        host = base[len(self.scheme):] if base.startswith(self.scheme) else ""
        if not host or not (port.isdigit() or port == "*"):
            raise EndpointError(f"endpoint {endpoint!r}: expected tcp://HOST:PORT")
        super().__init__(handler, host, 0 if port == "*" else int(port), log=log, log_clients=log_clients)

    def _greet(self, peer: Peer) -> None:
        peer.sock.sendall(GREETING)

    def _refuse(self, peer: Peer, what: str) -> ProtocolError:
        return ProtocolError(f"the client from {peer.address} {what}: {self.endpoint} closed its connection")

    def _answer(self, peer: Peer, data: bytes | bytearray) -> list[bytes]:
        if peer.stage == _STAGE_TRAFFIC and not peer.parts and data[:2] == _DELIMITER \
                and len(data) > 4 and data[2] == 0 and data[3] == len(data) - 4:
            # The usual case, a REQ socket's request in one read: the empty delimiter, then one
            # short body frame that ends the data (a third of a call's cost here otherwise).
            reply = self.handler.handle(bytes(data[4:]) if isinstance(data, bytearray) else data[4:])
            peer.requests += 1
            peer.buffer = bytearray()
            return [_DELIMITER, frame(reply)]
        pos = 0
        replies: list[bytes] = []
        if peer.stage == _STAGE_GREETING:
            if len(data) < _GREETING_SIZE:
                if data[:1] not in (b"", b"\xff"):
                    raise self._refuse(peer, "does not speak ZMQ (a legacy vrep/sim program sent to the ZMQ port?)")
                peer.buffer = bytearray(data)
                return []
            if data[0] != 0xFF or data[9] & 0x01 != 0x01 or data[10] < 3:
                raise self._refuse(peer, "does not speak ZMQ 3 (ZMTP 3.0 or later)")
            mechanism = bytes(data[12:32]).rstrip(b"\x00")
            if mechanism != b"NULL":
                raise self._refuse(peer, f"asks for the security mechanism {mechanism.decode(errors='replace')!r} "
                                         "(only NULL)")
            peer.stage = _STAGE_READY
            replies.append(_READY)
            pos = _GREETING_SIZE
        size = len(data)
        while pos < size:
            flags = data[pos]
            head = 9 if flags & _LONG else 2
            if size - pos < head:
                break
            length = _SIZE.unpack_from(data, pos + 1)[0] if flags & _LONG else data[pos + 1]
            if length > MAX_FRAME:
                raise self._refuse(peer, f"sent a frame of {length} bytes (at most {MAX_FRAME})")
            end = pos + head + length
            if end > size:
                break
            body = bytes(data[pos + head:end])
            pos = end
            if flags & _COMMAND:
                replies += self._command(peer, body)
            elif peer.stage != _STAGE_TRAFFIC:
                raise self._refuse(peer, "sent a message before its READY command")
            elif flags & _MORE:
                peer.parts.append(body)
            else:
                replies += self._request(peer, body)
        peer.buffer = bytearray(data[pos:]) if pos < size else bytearray()
        return replies

    def _command(self, peer: Peer, body: bytes) -> list[bytes]:
        """A command frame: READY (the peer's socket type), PING (answered PONG), others ignored."""
        name = body[1:1 + body[0]] if body else b""
        if name == b"READY":
            kind = _properties(body).get(b"socket-type", b"")
            if kind not in _PEER_TYPES:
                raise self._refuse(peer, f"is a ZMQ {kind.decode(errors='replace') or '?'} socket (a REP server "
                                         "answers REQ or DEALER)")
            peer.stage = _STAGE_TRAFFIC
            return []
        if name == b"PING":   # ZMTP 3.1 heartbeat: TTL (2 bytes), then the context to echo
            return [frame(b"\x04PONG" + body[7:], _COMMAND)]
        return []

    def _request(self, peer: Peer, last: bytes) -> list[bytes]:
        """A whole message (``peer.parts`` + ``last``): the handler's reply in its envelope."""
        parts, peer.parts = peer.parts, []
        if b"" not in parts:
            raise self._refuse(peer, "sent a request without the empty delimiter frame (not a REQ/DEALER envelope)")
        cut = parts.index(b"")
        body = b"".join(parts[cut + 1:]) + last
        reply = self.handler.handle(body)
        peer.requests += 1
        envelope = [frame(part, _MORE) for part in parts[:cut]]
        return [*envelope, _DELIMITER, frame(reply)]
