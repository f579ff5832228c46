"""The handout's Rob1A robot module: ``import rob1a_v02 as rob1a; rb = rob1a.Rob1A()``.

Provided by rob1a (the class lives in :mod:`rob1a_vrep.handout`). Two ways to meet a robot:

- **Run by rob1a** (``rob1a run --program``, ``rob1a grade --programs``): rob1a's launcher
  sets ``$ROB1A_VREP_ENDPOINT``, the run's remote API server, and ``time`` follows sim time.
- **Started by hand** (``python advance.py`` next to a running ``rob1a-sim``): no endpoint
  is set. A rob1a remote API server already answering at ``tcp://127.0.0.1:23000`` (a
  by-hand bridge) is used if there is one; else the program talks to the sim's topics
  itself, through a :class:`rob1a_vrep.node.ProgramBridge` node in a thread of its own
  (ROS domain from ``ROS_DOMAIN_ID``, as any node started by hand), that takes part in
  every tick: the latest complete tick is what the sensors read, and the wheel speeds go
  to ``cmd_vel`` at every tick (the sim's watchdog never stops a robot that was told to
  move). ``time.time()``/``time.sleep()`` are the real ones: the program lives on the wall
  clock, against a realtime sim.
"""

from __future__ import annotations

import atexit
import os
import sys
import threading
import time
from typing import Any

from rob1a_vrep.client import ENDPOINT_ENV, Client, RemoteError, ServerUnreachable
from rob1a_vrep.handout import Rob1A as _Rob1A
from rob1a_vrep.handout import Rob1AError

__all__ = ["BY_HAND_ENDPOINT", "Rob1A", "Rob1AError"]

BY_HAND_ENDPOINT = "tcp://127.0.0.1:23000"
"""Where a by-hand bridge serves, if one runs (the official client's default address)."""
_PROBE_S = 0.5
_FIRST_TICK_S = 15.0
"""Wall seconds a program started by hand waits to hear the sim's first tick."""


class Rob1A(_Rob1A):
    """The lab robot, as the handout's ``rob1a_v02.Rob1A`` (see the module doc)."""

    def __init__(self, endpoint: str | None = None) -> None:
        self._by_hand = endpoint is None and not os.environ.get(ENDPOINT_ENV)
        if self._by_hand:
            endpoint = _by_hand_endpoint()
        super().__init__(endpoint)
        if self._by_hand:
            # the real clock: reads never step the simulation, it advances by itself
            self._session.poll_budget = sys.maxsize

    def _now(self) -> dict[str, Any]:
        if not self._by_hand:
            return super()._now()
        # the sim advances by itself: every read asks for the latest complete tick
        return self._session.fetch([["rob1a.readings", []]])[0][1]

    def set_speed(self, left: float, right: float) -> None:
        super().set_speed(left, right)
        if self._by_hand:
            self._session.flush()   # at once: the program may sleep on the real clock next


def _by_hand_endpoint() -> str:
    """A rob1a server already at :data:`BY_HAND_ENDPOINT`, else this process's own bridge."""
    probe = Client(BY_HAND_ENDPOINT, timeout_s=_PROBE_S)
    try:
        probe.call_raw("rob1a.robot", [])
        return BY_HAND_ENDPOINT
    except (ServerUnreachable, RemoteError):
        pass   # nobody, or a server that is not rob1a's (CoppeliaSim itself)
    finally:
        probe.close()
    return _RosBridge.start().endpoint


class _RosBridge:
    """A :class:`~rob1a_vrep.node.ProgramBridge` over the running sim's topics and a remote
    API server over it, both served from one thread; shut down at exit."""

    _instance: _RosBridge | None = None

    @classmethod
    def start(cls) -> _RosBridge:
        if cls._instance is None:
            cls._instance = cls()
        return cls._instance

    def __init__(self) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.signals import SignalHandlerOptions

        from rob1a_interfaces.ros.entry import events_executor
        from rob1a_vrep import ObjectModel, RemoteApiHandler, ZmqServer
        from rob1a_vrep.node import ProgramBridge

        self._context = Context()
        # Ctrl-C stays the program's own KeyboardInterrupt
        rclpy.init(args=[], context=self._context, signal_handler_options=SignalHandlerOptions.NO)
        self._bridge = ProgramBridge(context=self._context, node_name="rob1a_v02")
        self._executor = events_executor(context=self._context)
        self._executor.add_node(self._bridge)
        self._model = ObjectModel(self._bridge)
        self._server = ZmqServer(RemoteApiHandler(self._model, poll_budget=None), "tcp://127.0.0.1:0")
        self.endpoint = self._server.endpoint
        self._stop = threading.Event()
        self._first = threading.Event()
        self._bridge.spin = self._spin
        self._bridge.keep_waiting = lambda: not self._stop.is_set()
        # registered before the program's session: its last commands are flushed first
        atexit.register(self.shutdown)
        self._thread = threading.Thread(target=self._run, name="rob1a_v02-bridge", daemon=True)
        self._thread.start()
        if not self._first.wait(_FIRST_TICK_S):
            domain = os.environ.get("ROS_DOMAIN_ID", "0")
            raise Rob1AError(f"no rob1a-sim heard on ROS domain {domain} within {_FIRST_TICK_S:g} s: start "
                             f"rob1a-sim first (same ROS_DOMAIN_ID), or run the program with rob1a run --program")

    def _spin(self, timeout_s: float) -> None:
        """Serve the program's requests, then spin the executor once (short waits: a read
        is answered within a few ms while the bridge waits for the next tick)."""
        self._server.poll(1)
        self._executor.spin_once(timeout_sec=min(timeout_s, 0.002))

    def _has_every_sensor(self) -> bool:
        """The held tick has a value of every sonar (they read every other tick: a program
        that joins a running sim may first see a tick without them)."""
        readings = self._bridge.readings()
        return all(s.name in readings.sonars for s in self._bridge.robot.sonars)

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                if self._bridge.holding is None:
                    self._spin(0.01)
                    continue
                if not self._first.is_set() and self._has_every_sensor():
                    self._first.set()
                # acknowledge the tick with the current wheel speeds; serve while waiting for the next
                if not self._model.step():
                    self._spin(0.01)
        except Exception as exc:  # noqa: BLE001 - said once; the program's next call then times out
            print(f"rob1a_v02: the bridge to rob1a-sim stopped: {exc}", file=sys.stderr)

    def shutdown(self) -> None:
        """Let one more tick carry the last command, then stop the thread and the node."""
        steps, deadline = self._bridge.steps, time.monotonic() + 0.5
        while self._thread.is_alive() and self._bridge.steps == steps and time.monotonic() < deadline:
            time.sleep(0.01)
        self._stop.set()
        self._thread.join(2.0)
        import rclpy

        self._executor.shutdown()
        self._bridge.destroy_node()
        self._server.close()
        rclpy.try_shutdown(context=self._context)
