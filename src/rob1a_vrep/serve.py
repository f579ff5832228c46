"""A standalone ZMQ remote API server over the simulator core (no ROS), for trying a
program by hand or running one with the launcher. (With ROS, against ``rob1a-sim``: the
bridge ``rob1a-vrep-bridge``, :mod:`rob1a_vrep.bridge`.)

``python -m rob1a_vrep.serve [--robot p3dx] [--scene basic] [--seed 0] [--port 23000]
[--legacy-ports 19997 19999] [--realtime] [--time-limit S]``

Without ``--realtime`` the simulation advances only when a client steps or sleeps
(lockstep: pair it with ``python -m rob1a_vrep.launch``). With ``--realtime`` it also
advances with the wall clock while no client is in stepping mode, as V-REP does, so an
unpatched program (``python lab.py``) runs on the real clock.
"""

from __future__ import annotations

import argparse
import sys
import time

import zmq

from rob1a_interfaces.errors import Rob1aError
from rob1a_vrep.link import SimulationLink
from rob1a_vrep.objects import ObjectModel
from rob1a_vrep.remote_api import RemoteApiHandler
from rob1a_vrep.stream_transport import LEGACY_PORTS, StreamServer
from rob1a_vrep.transport import DEFAULT_PORT, PolledServer, ServerGroup, ZmqServer

__all__ = ["main", "serve_realtime"]


def serve_realtime(servers: ServerGroup, handler: RemoteApiHandler, *, rtf: float = 1.0) -> None:
    """Serve, stepping the simulation whenever the wall clock passes the next tick and no
    client is in stepping mode; ends when the run is over."""
    model = handler.model
    start_wall, start_sim = time.monotonic(), model.time
    while model.running:
        due = start_wall + (model.time - start_sim + model.tick_period) / rtf
        wait = max(0, int((due - time.monotonic()) * 1000))
        servers.poll(wait)
        if handler.stepping:
            start_wall, start_sim = time.monotonic(), model.time
        elif time.monotonic() >= due:
            model.step()


def main(argv: list[str] | None = None) -> int:
    """Serve one run until it is over (or Ctrl-C)."""
    parser = argparse.ArgumentParser(prog="python -m rob1a_vrep.serve", description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--robot", default="p3dx")
    parser.add_argument("--scene", default="basic")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help="ZMQ remote API port (default 23000)")
    parser.add_argument("--legacy-ports", type=int, nargs="*", default=list(LEGACY_PORTS), metavar="PORT",
                        help="legacy remote API ports, simxStart(..., 19997, ...) (default 19997 19999, the two "
                             "ports legacy programs use; none after the option: no legacy port)")
    parser.add_argument("--realtime", action="store_true", help="advance with the wall clock too")
    parser.add_argument("--rtf", type=float, default=1.0, help="real-time factor with --realtime")
    parser.add_argument("--time-limit", type=float, help="sim seconds before the run is over")
    ns = parser.parse_args(argv)
    try:
        model = ObjectModel(SimulationLink(ns.robot, ns.scene, ns.seed, time_limit=ns.time_limit))
    except Rob1aError as exc:
        print(f"rob1a_vrep.serve: error: {exc}", file=sys.stderr)
        return 2
    handler = RemoteApiHandler(model, log=print)
    listening: list[PolledServer] = []
    try:
        endpoint = f"tcp://{ns.host}:{ns.port}"
        listening.append(ZmqServer(handler, endpoint))
        for port in dict.fromkeys(ns.legacy_ports):   # the legacy modules' ports: rob1a's own framing
            listening.append(StreamServer(handler, f"rob1a://{ns.host}:{port}", log=print, log_clients=True))
    except (Rob1aError, zmq.ZMQError) as exc:
        where = f"cannot serve at {endpoint}: " if isinstance(exc, zmq.ZMQError) else ""
        print(f"rob1a_vrep.serve: error: {where}{exc}", file=sys.stderr)
        ServerGroup(listening).close()
        return 2
    servers = ServerGroup(listening)
    print(f"serving {ns.robot} in {ns.scene} (seed {ns.seed}) at {', '.join(s.endpoint for s in listening)}",
          flush=True)
    try:
        if ns.realtime:
            serve_realtime(servers, handler, rtf=ns.rtf)
        else:
            while model.running:
                servers.poll(50)
    except KeyboardInterrupt:
        pass
    finally:
        servers.close()
    pose = model.link.readings().pose
    print(f"run over at t = {model.time:.2f} s, pose x {pose[0]:+.3f} y {pose[1]:+.3f} yaw {pose[2]:+.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
