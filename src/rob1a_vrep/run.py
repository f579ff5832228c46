"""Run a V-REP / CoppeliaSim program by hand, unchanged, with rob1a's vrep / sim modules on its path.

``rob1a vrep-run lab.py [ARGS...]`` (or ``python -m rob1a_vrep.run lab.py [ARGS...]``) is
``python lab.py [ARGS...]`` against the sim and ``rob1a-vrep-bridge`` of two other terminals,
without copying ``vrep.py`` next to the program:

- ``lab.py``'s folder comes first on ``sys.path`` (its own modules, and a ``vrep.py`` it
  has), then the folder of rob1a's ``vrep.py``, ``vrepConst.py``, ``sim.py``, ``simConst.py``;
- nothing is patched: the program runs on the wall clock against a realtime sim, its
  ``simxStart(address, port, ...)`` and ``RemoteAPIClient(host, port)`` reach the address
  and port it names (``$ROB1A_VREP_ENDPOINT`` is ignored);
- when nothing listens where the program asked, one line on stderr says so at once (a
  ``simxStart`` that returns -1, a ZMQ client whose connection is refused), naming the
  address and the bridge's ports;
- the exit code is the program's (0 when it ends, its ``sys.exit`` code, 1 with its
  traceback when it raises, 130 for Ctrl-C); a program that cannot be run is one line and 2.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
from pathlib import Path
from typing import Callable, Sequence

import zmq
from zmq.utils.monitor import recv_monitor_message

from rob1a_interfaces.errors import Rob1aError
from rob1a_vrep import legacy_api
from rob1a_vrep.client import ENDPOINT_ENV
from rob1a_vrep.launch import run_as_main
from rob1a_vrep.stream_transport import LEGACY_PORTS
from rob1a_vrep.transport import DEFAULT_PORT

__all__ = ["BRIDGE_PORTS", "ProgramNotRunnable", "legacy_failure_text", "main", "run_by_hand", "watch_zmq_connects"]

BRIDGE_PORTS = (f"rob1a-vrep-bridge serves the legacy remote API (vrep / sim) on ports "
                f"{' and '.join(str(p) for p in LEGACY_PORTS)} and the ZMQ remote API on port {DEFAULT_PORT}")
"""The bridge's default ports, in the words the messages use."""

ZMQ_WATCH_S = 30.0
"""Wall seconds a ZMQ client's connection is watched for a refusal (then it is left alone)."""

_ZMQ_EVENTS = (zmq.EVENT_CONNECT_RETRIED | zmq.EVENT_HANDSHAKE_SUCCEEDED | zmq.EVENT_DISCONNECTED
               | zmq.EVENT_HANDSHAKE_FAILED_PROTOCOL | zmq.EVENT_HANDSHAKE_FAILED_NO_DETAIL)


class ProgramNotRunnable(Rob1aError):
    """The program named is not a Python file that exists."""


def legacy_failure_text(failure: legacy_api.ConnectFailure) -> str:
    """One line on a ``simxStart`` that returned -1: nothing listens there, or no answer."""
    where = f"simxStart({failure.address!r}, {failure.port}, ...) returned -1"
    if failure.nothing_listens:
        return (f"{where}: nothing listens on {failure.address}:{failure.port} ({failure.reason}); "
                f"{BRIDGE_PORTS}: is it running, and does the program use one of its ports?")
    return (f"{where}: {failure.address}:{failure.port} accepted the connection but no legacy remote API answered "
            f"within {failure.timeout_s:g} s ({failure.reason}); the bridge answers once the sim's ticks arrive (is "
            f"rob1a-sim running?), and {DEFAULT_PORT} is its ZMQ port, not a legacy one ({BRIDGE_PORTS})")


def _watch(monitor: zmq.Socket, address: str, notify: Callable[[str], None]) -> None:
    """Read a ZMQ client's monitor events until it reaches a server, is refused, or the watch ends."""
    try:
        waited = 0.0
        while waited < ZMQ_WATCH_S:
            if not monitor.poll(100):
                waited += 0.1
                continue
            kind = recv_monitor_message(monitor)["event"]
            if kind == zmq.EVENT_HANDSHAKE_SUCCEEDED:   # a ZMQ server: the program is on its way
                return
            if kind == zmq.EVENT_CONNECT_RETRIED:
                notify(f"nothing listens on {address} (the connection was refused), where the program's ZMQ client "
                       f"connects: it waits until something does; {BRIDGE_PORTS}")
            else:   # closed, or a failed handshake, before the handshake succeeded
                notify(f"{address} closed the program's ZMQ connection: no ZMQ remote API server listens there "
                       f"(a legacy port?); {BRIDGE_PORTS}")
            return
    except zmq.ZMQError:   # the client's context is being terminated: the program is done with it
        pass
    finally:
        monitor.close(0)


def watch_zmq_connects(notify: Callable[[str], None]) -> None:
    """Have every ZMQ REQ socket the program connects to a ``tcp://`` address watched: ``notify``
    gets one line if nothing listens there (the official client would wait for ever, silently)."""
    original_connect = zmq.Socket.connect

    def connect(self: zmq.Socket, addr: str) -> object:
        result = original_connect(self, addr)
        if addr.startswith("tcp://") and self.socket_type == zmq.REQ:
            monitor = self.get_monitor_socket(_ZMQ_EVENTS)   # made here, then handed over to the thread
            threading.Thread(target=_watch, args=(monitor, addr, notify), daemon=True,
                             name="rob1a-vrep-run-watch").start()
        return result

    zmq.Socket.connect = connect  # type: ignore[method-assign]


def run_by_hand(program: str | Path, args: Sequence[str] = (), *,
                notify: Callable[[str], None] = lambda text: None) -> int:
    """Run ``program`` in this process as ``python program args`` would, with rob1a's legacy
    modules on its path and ``notify`` told (one line each) when nothing listens where it
    connects; returns its exit code. Raises :class:`ProgramNotRunnable`."""
    path = Path(program)
    if not path.is_file() or path.suffix != ".py":
        what = "not found" if not path.exists() else "not a Python file (.py)"
        raise ProgramNotRunnable(f"program {str(program)!r}: {what}")
    os.environ.pop(ENDPOINT_ENV, None)   # by hand: the address and port the program names
    legacy_api.on_connect_failure(lambda failure: notify(legacy_failure_text(failure)))
    watch_zmq_connects(notify)
    return run_as_main(path.resolve(), list(args))


def main(argv: list[str] | None = None, prog: str = "python -m rob1a_vrep.run") -> int:
    """``PROGRAM [ARGS...]``: run it by hand; returns its exit code."""
    parser = argparse.ArgumentParser(prog=prog, description=(__doc__ or "").splitlines()[0])
    parser.add_argument("program", help="the program (lab.py), run unchanged on the wall clock")
    parser.add_argument("args", nargs=argparse.REMAINDER, help="its own arguments")
    ns = parser.parse_args(argv)

    def notify(text: str) -> None:
        print(f"{prog}: {text}", file=sys.stderr, flush=True)

    try:
        return run_by_hand(ns.program, ns.args, notify=notify)
    except ProgramNotRunnable as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
