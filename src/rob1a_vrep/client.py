"""rob1a's own small client of the ZMQ remote API (same CBOR protocol as the official one).

The legacy ``vrep``/``sim`` modules, ``rob1a_v02`` and the sim-time patch of a program all
go through one :class:`Session` per endpoint and process, so they share the socket and
know when the simulation stepped (:attr:`Session.generation`). The endpoint of a run comes
from ``$ROB1A_VREP_ENDPOINT`` (the launcher sets it).
"""

from __future__ import annotations

import atexit
import os
import time as _time
import uuid
from typing import Any, Callable

import cbor2
import zmq

from rob1a_interfaces.errors import Rob1aError
from rob1a_vrep.stream_transport import ConnectionLost, StreamConnection, is_stream_endpoint
from rob1a_vrep.watch_wire import WatchLayout

__all__ = [
    "CLIENT_POLL_BUDGET", "ENDPOINT_ENV", "Client", "RemoteError", "RunFinished", "ServerUnreachable", "Session",
    "default_endpoint", "get_session", "note_foreign_send",
]

ENDPOINT_ENV = "ROB1A_VREP_ENDPOINT"
CLIENT_POLL_BUDGET = 200
"""Consecutive polls (time reads, buffered sensor reads) without a sleep or step after which
the session steps the simulation one tick, so a busy loop still advances, deterministically."""

STREAM_PERIOD_S = 0.01
"""On the wall clock (a program started by hand), streamed values older than this are fetched
again at the next buffered read, as the real legacy client's thread keeps them fresh."""

_monotonic = _time.monotonic  # the real clock, whatever a sim-time patch does later
_zmq_send = zmq.Socket.send  # the real send, whatever the launcher wraps later


class RemoteError(Exception):
    """The server answered ``{err: ...}``: its message, unchanged."""


class ServerUnreachable(Rob1aError):
    """No remote API server answered at the endpoint within the timeout; :attr:`nothing_listens`
    when nothing even accepted a connection there (rob1a:// endpoints; ZMQ connects lazily)."""

    def __init__(self, message: str, *, nothing_listens: bool = False) -> None:
        super().__init__(message)
        self.nothing_listens = nothing_listens


class RunFinished(SystemExit):
    """The run is over (time limit, stop): ends a program cleanly with exit code 0."""

    def __init__(self) -> None:
        super().__init__(0)


def default_endpoint() -> str:
    """``$ROB1A_VREP_ENDPOINT``, else the official client's default ``tcp://127.0.0.1:23000``."""
    return os.environ.get(ENDPOINT_ENV) or "tcp://127.0.0.1:23000"


class Client:
    """A REQ socket speaking the remote API protocol: ``call(func, args) -> ret list``."""

    def __init__(self, endpoint: str, *, timeout_s: float = 600.0) -> None:
        self.endpoint = endpoint
        self._uuid = str(uuid.uuid4())
        self._sent = 0
        self.timeout_s = timeout_s
        # rob1a://: rob1a's own framing over a plain socket (rob1a_vrep.stream_transport),
        # the faster path between rob1a's own ends; tcp:// and the rest: ZMQ REQ.
        self._stream = StreamConnection(endpoint) if is_stream_endpoint(endpoint) else None
        if self._stream is None:
            self._context = zmq.Context.instance()
            self._socket = self._context.socket(zmq.REQ)
            self._socket.setsockopt(zmq.LINGER, 0)
            self._socket.connect(endpoint)

    def _exchange(self, payload: bytes, limit: float) -> bytes:
        """One request's bytes out, its reply's bytes back; raises :class:`ServerUnreachable`."""
        stream = self._stream
        if stream is not None:
            try:
                raw = stream.call(payload, limit)
            except ConnectionLost as exc:
                self._sent = 0
                raise ServerUnreachable(str(exc), nothing_listens=exc.nothing_listens) from None
            if raw is None:
                self._sent = 0
                raise ServerUnreachable(f"no remote API server answered at {self.endpoint} within {limit:g} s")
            return raw
        socket = self._socket
        _zmq_send(socket, payload)
        if not socket.poll(int(limit * 1000), zmq.POLLIN):
            self._reset()
            raise ServerUnreachable(f"no remote API server answered at {self.endpoint} within {limit:g} s")
        return socket.recv()

    def call_raw(self, func: str, args: list[Any], *, timeout_s: float | None = None) -> list[Any]:
        """Send one request, return the reply's ``ret`` list; raises :class:`RemoteError`."""
        request: dict[str, Any] = {"func": func, "args": args, "argsL": len(args), "uuid": self._uuid}
        if self._sent == 0:
            request.update(ver=2, lang="python", timeout=int(self.timeout_s))
        self._sent += 1
        limit = self.timeout_s if timeout_s is None else timeout_s
        reply = cbor2.loads(self._exchange(cbor2.dumps(request), limit))
        while isinstance(reply, dict) and reply.get("func") == "_*wait*_":
            reply = cbor2.loads(self._exchange(cbor2.dumps({"func": "_*executed*_", "args": [], "uuid": self._uuid}),
                                               limit))
        if not isinstance(reply, dict):
            raise RemoteError(f"unexpected reply {reply!r}")
        if "err" in reply:
            raise RemoteError(str(reply["err"]))
        ret = reply.get("ret", [])
        return ret if isinstance(ret, list) else [ret]

    def call(self, func: str, *args: Any) -> Any:
        """Like the official client: no value -> None, one -> it, several -> a tuple."""
        ret = self.call_raw(func, list(args))
        if not ret:
            return None
        return ret[0] if len(ret) == 1 else tuple(ret)

    def _reset(self) -> None:
        """A new ZMQ socket after a timeout: a REQ socket cannot send before its reply came."""
        self._socket.close(0)
        self._socket = self._context.socket(zmq.REQ)
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.connect(self.endpoint)
        self._sent = 0

    def close(self) -> None:
        """Close the socket."""
        if self._stream is not None:
            self._stream.close()
        else:
            self._socket.close(0)


_Key = tuple[Any, ...]

foreign_sends = 0
"""Requests sent by other clients in this process that may have moved sim time (the launcher
tells :func:`note_foreign_send` of each of the official client's); while it has not changed,
the sim time this session last saw is still true."""
_foreign_since_step = 0   # other clients' requests since this process's last step
answered_locally = 0
"""The official client's reads answered in this process (rob1a_vrep.req_wire) since its last
request that went to the server (or this process's last step, which starts the server's poll
budget again): the next one it sends tells the server (watch_wire.LOCAL_CALLS_KEY)."""

SERVER_POLL_BUDGET = 200
"""The server's :data:`rob1a_vrep.remote_api.POLL_BUDGET` (not imported: it would load the
simulator into every program): calls without a step after which the server steps a tick."""
_TIME_MOVERS = frozenset({"sim.step", "sim.wait", "sim.startSimulation", "sim.stopSimulation"})


def note_foreign_send(payload: object) -> dict[str, Any] | None:
    """Another client in this process sent ``payload`` (the official client's CBOR request).
    It counts in :data:`foreign_sends` when it may have moved sim time: a step, a wait, a
    start or stop, any ``rob1a.*`` call, a request not understood, or any call once the
    server's poll budget may be complete (:data:`SERVER_POLL_BUDGET` requests since this
    process last stepped). A read does not: a student's ``time.time()`` between ZMQ reads
    needs no round trip (two of the 23 a tick of a loop paced by ``time.sleep``).
    Returns the request decoded (None when it is not one)."""
    global foreign_sends, _foreign_since_step
    _foreign_since_step += 1
    func = request = None
    if isinstance(payload, (bytes, bytearray, memoryview)):
        try:
            request = cbor2.loads(payload)
            func = request.get("func") if isinstance(request, dict) else None
        except Exception:  # noqa: BLE001 - not a request we understand: assume it moved time
            func = request = None
    if not isinstance(func, str) or func in _TIME_MOVERS or func.startswith("rob1a.") \
            or _foreign_since_step >= SERVER_POLL_BUDGET - 1:
        foreign_sends += 1
    if func in ("sim.step", "sim.wait"):
        _foreign_since_step = 0   # the server's poll budget starts again at its steps too
    return request if isinstance(request, dict) else None


class Session:
    """The process's view of one run: its client, the queued set commands, the streamed
    reads and the step count.

    ``generation`` goes up whenever this session made the simulation step. Streamed reads
    (:attr:`streams`) are fetched in the same round trip as the step, so a legacy program's
    tick costs one round trip; :meth:`stored` gives them with their :meth:`mark` (and
    :meth:`latest`, a legacy buffered read's usual case, in one call). :meth:`poll`
    counts polls towards :data:`CLIENT_POLL_BUDGET`.

    :attr:`sim_time` is true when the program lives in sim time (:mod:`rob1a_vrep.sim_time`
    installed, as the launcher does). Otherwise (a program started by hand) the simulation
    goes on by itself: no poll budget, streamed values are fresh for :data:`STREAM_PERIOD_S`
    of wall time, and set commands go out at once (unless communication is paused). By
    hand in synchronous mode (:attr:`synchronous`, ``simxSynchronous(True)``) the sim waits
    for this program's steps, as in sim time: streamed values stay fresh until the next
    step, and set commands go with the next round trip (V-REP's server, too, applies them
    at the next simulation pass).
    """

    def __init__(self, endpoint: str) -> None:
        self.client = Client(endpoint)
        self.generation = 0
        self.pending: list[list[Any]] = []
        self.paused = False
        self.polls = 0
        self.poll_budget = CLIENT_POLL_BUDGET
        self.running = True
        self.streams: dict[_Key, list[Any]] = {}
        self.values: dict[_Key, tuple[int, bool, Any]] = {}   # read them with stored(): see _store
        # The usual answer's streamed values stay its packed numbers, each rebuilt when it is
        # read (a legacy tick reads each once): with latest() and the legacy module's short
        # way, a student-style P3-DX tick's own Python went from 57 to 42 us alone (replayed
        # answers), and in a run from 125 to 85 us at best (issue 26).
        self._numbers: list[float] | None = None
        self._numbers_mark = -1
        self._places: dict[_Key, tuple[Callable[[list[float], int], Any], int]] = {}
        self._forgotten: set[_Key] = set()   # removed (forget) since the numbers came
        self._time: float | None = None
        self._time_mark = (-1, -1)
        self.sim_time = False
        self.synchronous = False
        self._watch_id: int | None = None      # the server's id of the streamed reads' watch set
        self._watch_keys: list[_Key] = []      # the reads that set holds, in its order
        self._watch_layout = WatchLayout([])
        self._stored_at = (-1, -1)   # (generation, foreign_sends) when the streamed values came

    @property
    def stepped(self) -> bool:
        """True when the simulation moves only when this program steps it (sim time, or
        synchronous mode by hand)."""
        return self.sim_time or self.synchronous

    def mark(self) -> int:
        """The freshness of a stored value: the generation when stepped, else a wall-clock slot."""
        return self.generation if self.stepped else int(_monotonic() / STREAM_PERIOD_S)

    def _batch(self, calls: list[list[Any]], *, watched: bool = False
               ) -> tuple[list[list[Any]], list[Any] | None]:
        """Queued sets (unless paused), then ``calls``, in one round trip; with ``watched``
        the streamed reads too (as the server's watch set: sent once, then by its id).
        Returns the calls' results and the watch set's answer (packed numbers, other
        values, indices of the reads that failed; None without ``watched``)."""
        skip = 0
        if self.pending and not self.paused:
            calls = self.pending + calls
            skip = len(self.pending)
            self.pending = []
        keys = list(self.streams) if watched else []
        if not keys:
            ret = self.client.call_raw("rob1a.fetch", [calls])
            self._time, self._time_mark = float(ret[0]), (self.generation, foreign_sends)
            return list(ret[1])[skip:], None
        known = self._watch_id is not None and keys == self._watch_keys
        try:
            ret = self.client.call_raw("rob1a.fetch", [calls, self._watch_id if known else self._reads(keys)])
        except RemoteError as exc:
            if not (known and "unknown watch set" in str(exc)):
                raise
            # The server forgot the set (restarted, or too many sets): nothing ran; send the reads.
            ret = self.client.call_raw("rob1a.fetch", [calls, self._reads(keys)])
        self._time, self._time_mark = float(ret[0]), (self.generation, foreign_sends)
        if not known:
            self._keep_numbers()   # what the old layout's numbers hold, before they mean nothing
            layout = WatchLayout([k[0] for k in keys])
            self._watch_keys, self._watch_layout = keys, layout
            places = layout.places
            self._places = dict(zip(keys, places)) if places is not None else {}
        self._watch_id = int(ret[5])
        return list(ret[1])[skip:], [ret[2], ret[3], list(ret[4])]

    def _reads(self, keys: list[_Key]) -> list[list[Any]]:
        return [self.streams[k] for k in keys]

    def flush(self) -> None:
        """Send the queued set commands now (unless communication is paused)."""
        if self.pending and not self.paused:
            self._batch([])

    def fetch(self, calls: list[list[Any]]) -> list[list[Any]]:
        """Several calls in one round trip (queued sets first): [[0, value] | [1, error], ...]."""
        return self._batch(calls)[0]

    def refresh_streams(self) -> None:
        """Fetch every streamed read now."""
        if self.streams:
            self._store(self._batch([], watched=True)[1])

    def _store(self, answer: list[Any] | None) -> None:
        """The streamed values of the last round trip, with the freshness they have now:
        kept as the answer's numbers when every read is packed and none failed (the usual
        tick), else rebuilt into :attr:`values` at once."""
        if answer is None:
            return
        self._stored_at = (self.generation, foreign_sends)
        packed, others, failed = answer
        mark = self.mark()
        self._forgotten.clear()
        if self._places and not failed:
            self._numbers, self._numbers_mark = WatchLayout.numbers(packed), mark
            return
        self._numbers = None
        values = self._watch_layout.rebuild(packed, others, failed)
        store = self.values
        for key, value in zip(self._watch_keys, values):
            store[key] = (mark, True, value)
        for k in failed:
            store[self._watch_keys[k]] = (mark, False, values[k])

    def _keep_numbers(self) -> None:
        """The values still held as numbers, into :attr:`values` (the watch set changes)."""
        numbers = self._numbers
        if numbers is None:
            return
        for key, (rebuild, at) in self._places.items():
            if key not in self._forgotten:
                self.values[key] = (self._numbers_mark, True, rebuild(numbers, at))
        self._numbers = None

    def stored(self, key: _Key) -> tuple[int, bool, Any] | None:
        """A streamed read's last value as (its freshness, :meth:`mark`; True unless the read
        failed; the value), or None when none came since the read began or was forgotten."""
        numbers = self._numbers
        if numbers is not None:
            place = self._places.get(key)
            if place is not None and key not in self._forgotten:
                return self._numbers_mark, True, place[0](numbers, place[1])
        return self.values.get(key)

    def latest(self, key: _Key) -> Any:
        """A legacy buffered read's common case in one call: one :meth:`poll`, then the
        read's value if this step's answer brought it (fresh, not failed); else None, and the
        caller goes the long way (without polling again)."""
        self.polls += 1
        if self.polls >= self.poll_budget and self.sim_time:
            self.step()
        numbers = self._numbers
        if numbers is None:
            return None
        mark = self.generation if self.sim_time or self.synchronous else int(_monotonic() / STREAM_PERIOD_S)
        place = self._places.get(key)
        if place is None or mark != self._numbers_mark or key in self._forgotten:
            return None
        return place[0](numbers, place[1])

    def foreign_read(self, key: _Key) -> Any:
        """An official client's read in this process (``key``: the function without
        ``sim.``, then its arguments) answered from the streamed reads when they hold its
        value of this tick: after a step of this session, or fetched once for all of them
        after a step of the other client's (one round trip, not one per read). None: let
        the server answer it, when the clock is not sim time, when this read was not
        streamed yet (it is from now on: the next step brings it), when it failed, and
        once the server's poll budget may be complete (:func:`note_foreign_send`): the
        server must see the call at which it steps."""
        if not self.sim_time or _foreign_since_step >= SERVER_POLL_BUDGET - 1:
            return None
        if key not in self.streams:
            self.streams[key] = [key[0], list(key[1:])]
            return None
        if self._stored_at != (self.generation, foreign_sends):
            self.refresh_streams()
        stored = self.stored(key)
        return stored[2] if stored is not None and stored[1] else None

    def forget(self, key: _Key) -> None:
        """Drop a read's stored value (the next :meth:`stored` is None until a new one comes)."""
        self.values.pop(key, None)
        if key in self._places:
            self._forgotten.add(key)

    def _advance(self, call: list[Any]) -> float:
        results, answer = self._batch([call], watched=True)
        failed_step, value = results[0]
        if failed_step:
            raise RemoteError(str(value))
        self.generation += 1
        self.polls = 0
        global _foreign_since_step, answered_locally
        _foreign_since_step = answered_locally = 0   # the server's poll budget starts again at each step
        self._store(answer)
        now, self.running = float(value[0]), bool(value[1])
        self._time, self._time_mark = now, (self.generation, foreign_sends)
        if not self.running:
            raise RunFinished()
        return now

    def sleep(self, seconds: float) -> float:
        """Step until the first tick at or after now + ``seconds``; returns the sim time.
        ``sleep(0)`` is a poll."""
        if seconds == 0:
            return self.time()
        return self._advance(["rob1a.sleepFor", [float(seconds)]])

    def step(self) -> float:
        """One tick."""
        return self._advance(["rob1a.advance", [1]])

    def time(self) -> float:
        """The sim time now (counts as a poll; no round trip while nothing could have stepped)."""
        self.poll()
        if self._time is None or self._time_mark != (self.generation, foreign_sends) or not self.sim_time:
            self._time = float(self.client.call_raw("rob1a.time", [])[0])
            self._time_mark = (self.generation, foreign_sends)
        return self._time

    def poll(self) -> None:
        """One poll without waiting; the budget's last one steps the simulation a tick."""
        self.polls += 1
        if self.polls >= self.poll_budget and self.sim_time:
            self.step()


_sessions: dict[str, Session] = {}


def get_session(endpoint: str | None = None) -> Session:
    """The process's session for ``endpoint`` (default: :func:`default_endpoint`)."""
    key = endpoint or default_endpoint()
    session = _sessions.get(key)
    if session is None:
        session = _sessions[key] = Session(key)
        atexit.register(_flush_at_exit, session)
    return session


def _flush_at_exit(session: Session) -> None:
    """A program's last commands (e.g. ``rb.stop()``) still reach the robot."""
    session.paused = False
    try:
        if session.pending:
            session.client.call_raw("rob1a.fetch", [session.pending], timeout_s=2.0)
            session.pending = []
    except (RemoteError, ServerUnreachable):
        pass
