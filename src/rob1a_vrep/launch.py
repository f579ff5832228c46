"""Run a student's program unchanged against a run's remote API server, in sim time.

``python -m rob1a_vrep.launch --endpoint rob1a://127.0.0.1:PORT [--zmq-endpoint
tcp://127.0.0.1:PORT2] PROGRAM [ARGS...]``

- the program's folder comes first on ``sys.path`` (its own ``control.py``, ``filt.py``),
  then the legacy modules' folder (``import vrep`` / ``import sim``, ``rob1a_v02``);
- ``$ROB1A_VREP_ENDPOINT`` is set to the endpoint (rob1a's own modules reach the run there:
  ``rob1a://`` is their plain-socket transport, ``tcp://`` a ZMQ one), ``time`` follows sim
  time (:mod:`rob1a_vrep.sim_time`), and the official client's default address
  (``tcp://localhost:23000`` or ``127.0.0.1``) is redirected to the ZMQ endpoint
  (``--zmq-endpoint``, else ``--endpoint`` when that is a ``tcp://`` one); with
  ``--zmq-over-stream`` (what ``rob1a run`` asks for) its requests travel over the
  ``rob1a://`` endpoint instead, the same bytes to the same handler
  (:mod:`rob1a_vrep.req_wire`);
- the program runs as ``__main__``; exit code 0 when it ends (or the run is over), its
  traceback on stderr and exit code 1 when it raises.
"""

from __future__ import annotations

import argparse
import os
import runpy
import sys
import traceback
import weakref
from importlib import resources
from pathlib import Path
from typing import Any

import zmq

from rob1a_vrep import client as _client
from rob1a_vrep.client import ENDPOINT_ENV, get_session
from rob1a_vrep.req_wire import ReqWire
from rob1a_vrep.stream_transport import is_stream_endpoint
from rob1a_vrep.transport import DEFAULT_PORT

__all__ = ["legacy_folder", "main", "redirect_default_port", "run_as_main"]

_DEFAULT_ADDRESSES = {f"tcp://{host}:{DEFAULT_PORT}" for host in ("localhost", "127.0.0.1", "0.0.0.0", "*")}


def legacy_folder() -> Path:
    """The folder of the shipped ``vrep.py``, ``sim.py``, ``vrepConst.py``, ``simConst.py``."""
    return Path(str(resources.files("rob1a_vrep") / "legacy"))


def redirect_default_port(endpoint: str, *, over: str | None = None) -> None:
    """Make every zmq connect to the official client's default address reach ``endpoint``,
    and tell the session of each request other clients send (the session's sim time is stale
    after one that may have moved it: :func:`rob1a_vrep.client.note_foreign_send`).

    ``over`` (a ``rob1a://`` endpoint whose server answers as ``endpoint``'s does, as a
    ``rob1a run`` serves them): a socket connecting to the default address or to
    ``endpoint`` opens no ZMQ connection; its requests and replies travel over ``over``
    instead (:class:`rob1a_vrep.req_wire.ReqWire`), the same bytes with fewer thread
    wake-ups a call."""
    # The official client (2.0.4) only connects, sends, receives and closes its socket; poll
    # is there for a program that polls a socket of its own to that address.
    original_connect, original_send = zmq.Socket.connect, zmq.Socket.send
    original_recv, original_poll, original_close = zmq.Socket.recv, zmq.Socket.poll, zmq.Socket.close
    wires: weakref.WeakKeyDictionary[zmq.Socket, ReqWire] = weakref.WeakKeyDictionary()
    routed = _DEFAULT_ADDRESSES | {endpoint}

    def connect(self: zmq.Socket, addr: str) -> object:
        if over is not None and addr in routed and self.type == zmq.REQ:
            wires[self] = ReqWire(over, session=_client.get_session(over))
            return None
        return original_connect(self, endpoint if addr in _DEFAULT_ADDRESSES else addr)

    def send(self: zmq.Socket, *args: Any, **kwargs: Any) -> object:
        data = args[0] if args else kwargs.get("data")
        request = _client.note_foreign_send(data)
        wire = wires.get(self)
        if wire is None:
            return original_send(self, *args, **kwargs)
        wire.send(data, request)
        return None

    def recv(self: zmq.Socket, flags: int = 0, copy: bool = True, track: bool = False) -> Any:
        wire = wires.get(self)
        return original_recv(self, flags, copy, track) if wire is None else wire.recv(copy)

    def poll(self: zmq.Socket, timeout: int | None = None, flags: int = zmq.POLLIN) -> int:
        wire = wires.get(self)
        return original_poll(self, timeout, flags) if wire is None else wire.poll(flags)

    def close(self: zmq.Socket, linger: int | None = None) -> None:
        wire = wires.pop(self, None)
        if wire is not None:
            wire.close()
        original_close(self, linger)

    zmq.Socket.connect = connect  # type: ignore[method-assign]
    zmq.Socket.send = send  # type: ignore[method-assign]
    if over is not None:
        zmq.Socket.recv = recv  # type: ignore[method-assign]
        zmq.Socket.poll = poll  # type: ignore[method-assign]
        zmq.Socket.close = close  # type: ignore[method-assign]


def run_as_main(program: Path, args: list[str]) -> int:
    """Run ``program`` in this process as ``python program args`` would, with its folder then
    the legacy modules' folder first on ``sys.path``; returns its exit code (0 when it ends,
    its ``sys.exit`` code, 130 for Ctrl-C, 1 with its traceback on stderr when it raises)."""
    sys.path[:0] = [str(program.parent), str(legacy_folder())]
    sys.argv = [str(program), *args]
    try:
        runpy.run_path(str(program), run_name="__main__")
    except SystemExit as exc:
        code = exc.code
        if code is None or code == 0:
            return 0
        if isinstance(code, int):
            return code
        print(code, file=sys.stderr)   # sys.exit("message"), as Python prints it
        return 1
    except KeyboardInterrupt:
        return 130
    except BaseException:  # noqa: BLE001 - the student's error, reported as Python would
        traceback.print_exc()
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the program; returns its exit code."""
    parser = argparse.ArgumentParser(prog="python -m rob1a_vrep.launch", description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--endpoint", default=os.environ.get(ENDPOINT_ENV), help="the run's remote API endpoint")
    parser.add_argument("--zmq-endpoint", help="the run's ZMQ endpoint, for the official client (default: --endpoint)")
    parser.add_argument("--wall-clock", action="store_true", help="keep the real clock (no sim-time patch)")
    parser.add_argument("--zmq-over-stream", action="store_true",
                        help="carry the official client's requests over --endpoint (rob1a://, whose server "
                             "answers as the ZMQ endpoint's does) instead of ZMQ")
    parser.add_argument("program")
    parser.add_argument("args", nargs=argparse.REMAINDER)
    ns = parser.parse_args(argv)
    if not ns.endpoint:
        print("rob1a_vrep.launch: error: no endpoint (--endpoint or $ROB1A_VREP_ENDPOINT)", file=sys.stderr)
        return 2
    program = Path(ns.program).resolve()
    if not program.is_file():
        print(f"rob1a_vrep.launch: error: program {ns.program!r} not found", file=sys.stderr)
        return 2
    os.environ[ENDPOINT_ENV] = ns.endpoint
    zmq_endpoint = ns.zmq_endpoint or (None if is_stream_endpoint(ns.endpoint) else ns.endpoint)
    if ns.zmq_over_stream and not is_stream_endpoint(ns.endpoint):
        print("rob1a_vrep.launch: error: --zmq-over-stream needs a rob1a:// --endpoint", file=sys.stderr)
        return 2
    if zmq_endpoint:
        redirect_default_port(zmq_endpoint, over=ns.endpoint if ns.zmq_over_stream else None)
    if not ns.wall_clock:
        from rob1a_vrep import sim_time
        sim_time.install(get_session(ns.endpoint))
    return run_as_main(program, ns.args)


if __name__ == "__main__":
    sys.exit(main())
