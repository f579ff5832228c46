"""rob1a_vrep: the V-REP / CoppeliaSim APIs over rob1a's robots (pure Python, no rclpy).

- :mod:`rob1a_vrep.link`: :class:`RobotLink`, what a front end needs from a running robot,
  and :class:`SimulationLink` over the simulator core.
- :mod:`rob1a_vrep.objects`: the object model (names of both schemes, handles, call semantics).
- :mod:`rob1a_vrep.remote_api` / :mod:`rob1a_vrep.transport`: the ZMQ remote API server;
  :mod:`rob1a_vrep.stream_transport`: the same requests over rob1a's own framing (``rob1a://``).
- :mod:`rob1a_vrep.client`: rob1a's own small client of that protocol (over either).
- :mod:`rob1a_vrep.legacy_api`: the legacy ``simx*`` functions (shipped as ``vrep.py`` / ``sim.py``).
- :mod:`rob1a_vrep.sim_time`, :mod:`rob1a_vrep.launch`: programs that live in sim time.
- :mod:`rob1a_vrep.lua_host`: CoppeliaSim child scripts in embedded Lua.
"""

from rob1a_vrep.link import LinkFinished, LinkReadings, RobotLink, SimulationLink
from rob1a_vrep.objects import ObjectModel, SceneObject, UnknownObject
from rob1a_vrep.remote_api import POLL_BUDGET, RemoteApiHandler
from rob1a_vrep.stream_transport import StreamServer
from rob1a_vrep.transport import DEFAULT_PORT, ServerGroup, ZmqServer

__all__ = [
    "DEFAULT_PORT",
    "LinkFinished",
    "LinkReadings",
    "ObjectModel",
    "POLL_BUDGET",
    "RemoteApiHandler",
    "RobotLink",
    "SceneObject",
    "ServerGroup",
    "SimulationLink",
    "StreamServer",
    "UnknownObject",
    "ZmqServer",
]
