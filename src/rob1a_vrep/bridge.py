"""The V-REP / CoppeliaSim remote APIs by hand: serve unchanged programs against a sim in another terminal.

Three terminals::

    rob1a-sim --ros-args -p scene:=p3dx_arena            # realtime, paced by the wall clock
    rob1a-vrep-bridge                                     # ports 23000 (ZMQ) and 19997 (legacy)
    python lab.py                                         # unchanged: import vrep / sim, or the ZMQ client

The bridge is a :class:`rob1a_vrep.node.ProgramBridge` in ``live`` mode (it follows the
sim's ticks as they come, sends ``cmd_vel`` at each tick) with the remote API server on two
ports: ``zmq_port`` (23000, the official client's default) and ``legacy_port`` (19997, the
port of V-REP's ``remoteApiConnections.txt``, where ``simxStart('127.0.0.1', 19997, ...)``
connects the shipped ``vrep.py`` / ``sim.py``). The program lives on the wall clock: its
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

from rob1a_interfaces.ros.params import ParamSpec, declare_parameters
from rob1a_vrep.node import PARAMETERS, ProgramBridge

__all__ = ["HAND_PARAMETERS", "HandBridge", "main"]

LEGACY_PORT = 19997
"""V-REP's default legacy remote API port (remoteApiConnections.txt: portIndex1_port = 19997)."""

HAND_PARAMETERS = (
    ParamSpec("zmq_port", 23000, "Port of the ZMQ remote API (the official client's default, 23000)",
              read_only=True, minimum=1, maximum=65535),
    ParamSpec("legacy_port", LEGACY_PORT, "Port of the legacy remote API (simxStart(..., 19997, ...)); 0 = none",
              read_only=True, minimum=0, maximum=65535),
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
        self.servers: list[PolledServer] = [ZmqServer(self.handler, f"tcp://{p['host']}:{p['zmq_port']}")]
        if p["legacy_port"]:   # the legacy modules' port: rob1a's own framing (rob1a_vrep.stream_transport)
            self.servers.append(StreamServer(self.handler, f"rob1a://{p['host']}:{p['legacy_port']}",
                                             log=self._program_message))
        self._group = ServerGroup(self.servers)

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

    def destroy_node(self) -> None:
        for server in self.servers:
            server.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run the bridge until Ctrl-C."""
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException
    from zmq import ZMQError

    from rob1a_interfaces.errors import Rob1aError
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
        while rclpy.ok():
            # One loop: the ROS callbacks (ticks, sensors) and the programs' requests, each
            # waiting at most a millisecond so neither starves the other.
            handled = node.serve()
            executor.spin_once(timeout_sec=0.0 if handled else 0.001)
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
