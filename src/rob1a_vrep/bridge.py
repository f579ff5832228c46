"""The V-REP / CoppeliaSim remote APIs by hand: serve unchanged programs against a sim in another terminal.

Three terminals::

    rob1a-sim --ros-args -p scene:=p3dx_arena            # realtime, paced by the wall clock
    rob1a-vrep-bridge                                     # ports 23000 (ZMQ), 19997 and 19999 (legacy)
    rob1a vrep-run lab.py                                 # unchanged: import vrep / sim, or the ZMQ client

The bridge is a :class:`rob1a_vrep.node.ProgramBridge` in ``live`` mode (it follows the
sim's ticks as they come, sends ``cmd_vel`` at each tick) with the remote API server on
``zmq_port`` (23000, the official client's default) and ``legacy_ports`` (19997, the port of
V-REP's ``remoteApiConnections.txt``, and 19999, the one most legacy programs pass to
``simxStart('127.0.0.1', 19999, ...)``: the shipped ``vrep.py`` / ``sim.py`` connect there).
Each client that connects or leaves is a line of the bridge's log, with its address, and
so is one that does not speak the port's protocol. The program lives on the wall clock: its
``time.sleep`` is real, wheel commands reach the robot at the next tick. While a client is in
stepping mode (``sim.setStepping(True)``) the bridge holds each tick until the client's
``sim.step()``; a sim started with ``-p lockstep:=true`` then waits for it, so one step is
exactly one tick, as in CoppeliaSim (without lockstep the sim goes on and each step takes
the next tick in order). A program's
``stopSimulation`` stops the robot; the next program's ``startSimulation`` (or any call)
goes on; a client left in stepping mode that sends nothing for ``stepping_timeout`` (10 s:
a program that crashed) lets the sim go on. One program at a time per port; Ctrl-C ends
the bridge.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from rob1a_interfaces.errors import Rob1aError
from rob1a_interfaces.ros.params import ParamSpec, declare_parameters
from rob1a_vrep.node import PARAMETERS, ProgramBridge
from rob1a_vrep.stream_transport import LEGACY_PORTS

__all__ = ["HAND_PARAMETERS", "HandBridge", "main"]


def _ports(value: Any) -> str | None:
    """Why a ``legacy_ports`` value is refused, or None: port numbers, each once, or ``[0]`` (none)."""
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
        return f"must be a list of port numbers, got {value!r}"
    if list(value) == [0]:
        return None
    if not value or not all(1 <= v <= 65535 for v in value) or len(set(value)) != len(value):
        return f"must be distinct ports in [1, 65535] (or [0]: none), got {list(value)!r}"
    return None


HAND_PARAMETERS = (
    ParamSpec("zmq_port", 23000, "Port of the ZMQ remote API (the official client's default, 23000)",
              read_only=True, minimum=1, maximum=65535),
    ParamSpec("legacy_ports", list(LEGACY_PORTS), "Ports of the legacy remote API (simxStart(..., 19997 or "
              "19999, ...)); [0] = none", read_only=True, validator=_ports),
    ParamSpec("host", "127.0.0.1", "Address to serve on (0.0.0.0: every interface)", read_only=True),
    ParamSpec("stepping_timeout", 10.0, "Wall seconds without a request after which a client in stepping mode "
              "(a program that ended or crashed) lets the sim go on", minimum=0.1, maximum=3600.0),
)

_BRIDGE_PARAMETERS = tuple(
    ParamSpec(s.name, "p3dx", "Robot name or file: the sim's robot (the V-REP labs' P3-DX by default)",
              read_only=True) if s.name == "robot" else
    ParamSpec(s.name, True, s.description, read_only=True) if s.name == "live" else s
    for s in PARAMETERS)


class HandBridge(ProgramBridge):
    """The by-hand bridge: a live :class:`ProgramBridge` and its two remote API servers."""

    parameters = _BRIDGE_PARAMETERS

    def __init__(self, **kwargs: Any) -> None:
        from rob1a_vrep.objects import ObjectModel
        from rob1a_vrep.remote_api import RemoteApiHandler
        from rob1a_vrep.stream_transport import StreamServer
        from rob1a_vrep.transport import PolledServer, ServerGroup, ZmqServer

        super().__init__(**kwargs)
        p = declare_parameters(self, HAND_PARAMETERS)
        self.model = ObjectModel(self)
        self.model.restartable = True
        # No poll budget: on the wall clock the sim goes on by itself.
        self.handler = RemoteApiHandler(self.model, log=self._program_message, poll_budget=None)
        self.drawing_source = self.model.take_new_drawing_points
        self.hold = lambda: self.handler.stepping   # a stepping client steps the sim (with lockstep:=true)
        self._stepping_timeout = float(p["stepping_timeout"])
        self._next_idle_check = 0.0
        log = self._client_line
        self.servers: list[PolledServer] = [ZmqServer(self.handler, f"tcp://{p['host']}:{p['zmq_port']}",
                                                      log_clients=log)]
        try:
            for port in [v for v in p["legacy_ports"] if v]:   # rob1a's own framing (rob1a_vrep.stream_transport)
                self.servers.append(StreamServer(self.handler, f"rob1a://{p['host']}:{port}", log=log,
                                                 log_clients=True))
        except Rob1aError:
            self.close_servers()   # the ports bound so far are free again for the next try
            raise
        self._group = ServerGroup(self.servers)

    @property
    def sim_there(self) -> bool:
        """True once a tick of the sim has come (the programs' requests are answered from then on)."""
        return self.holding is not None

    def _client_line(self, text: str) -> None:
        """A client connected, left or spoke the wrong protocol: the bridge's log."""
        self.get_logger().info(text)

    def _program_message(self, text: str) -> None:
        """sim.addLog / addStatusbarMessage of a program: the bridge's log."""
        self._log.info(f"program: {text}")

    def serve(self, timeout_ms: int = 0) -> int:
        """Answer the requests that are ready (only once a tick is there); wheel targets out."""
        if self.holding is None:
            return 0
        handled = self._group.poll(timeout_ms)
        if handled:
            self.model.send_targets()
        now = time.monotonic()
        if now >= self._next_idle_check:
            self._next_idle_check = now + 0.1
            if self.handler.end_idle_stepping(self._stepping_timeout):
                self._log.warning(f"a client in stepping mode sent nothing for {self._stepping_timeout:g} s: "
                                          "the sim goes on")
                self.release()
        return handled

    def close_servers(self) -> None:
        """Close every remote API server (their ports are free again)."""
        for server in self.servers:
            server.close()
        self.servers.clear()

    def destroy_node(self) -> None:
        self.close_servers()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the bridge until Ctrl-C."""
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException
    from zmq import ZMQError

    from rob1a_interfaces.ros.entry import check_arguments, events_executor

    prog = "rob1a-vrep-bridge"
    argv = sys.argv if args is None else args
    answered = check_arguments(prog, argv, (__doc__ or "").split("\n\n")[0].strip(),
                               [*_BRIDGE_PARAMETERS, *HAND_PARAMETERS])
    if answered is not None:
        return answered
    try:
        rclpy.init(args=argv)
    except Exception as exc:  # rcl rejects malformed --ros-args before any node exists
        print(f"{prog}: error: bad --ros-args: {exc}", file=sys.stderr)
        return 2
    node = None
    try:
        node = HandBridge()
        executor = events_executor()
        executor.add_node(node)
        node.spin = lambda timeout: executor.spin_once(timeout_sec=timeout)
        print(f"{prog}: serving the {node.robot.name} at {', '.join(s.endpoint for s in node.servers)} "
              f"(waiting for the sim's ticks)", flush=True)
        announced = False
        while rclpy.ok():
            # One loop: the ROS callbacks (ticks, sensors) and the programs' requests, each
            # waiting at most a millisecond so neither starves the other.
            handled = node.serve()
            executor.spin_once(timeout_sec=0.0 if handled else 0.001)
            if not announced and node.sim_there:
                announced = True
                print(f"{prog}: the sim is there (its ticks arrive, sim time {node.model.time:.2f} s): "
                      "programs are answered", flush=True)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except ZMQError as exc:
        print(f"{prog}: error: cannot serve the remote API: {exc} (is another bridge or CoppeliaSim running?)",
              file=sys.stderr)
        return 2
    except (Rob1aError, ParameterException) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
