"""The object model: a robot as V-REP / CoppeliaSim saw it, over a :class:`RobotLink`.

Scene objects have integer handles, a V-REP 3 name (``Pioneer_p3dx_leftMotor``), a
CoppeliaSim 4 path (``/PioneerP3DX/leftMotor``), a type (``sim.object_*_type``) and a
parent. The calls follow CoppeliaSim's documented semantics:

- joint target velocities are wheel joint speeds in rad/s (passed to the link unchanged);
- ``read_proximity_sensor`` gives ``(result, distance, point, object, normal)``: the point
  lies on the sensor's detection axis (its z axis) so ``norm(point) == distance``; result 0
  (and zeros, handle -1) when nothing is within range; ``-inf`` readings (closer than the
  minimum range) are reported as a detection at the minimum range;
- positions in metres and Euler angles (alpha, beta, gamma) in radians, in the world frame
  (-1) or relative to another object (``sim.handle_parent`` = -11 for the parent);
- a wheel joint's position is the wheel angle from its encoder ticks, wrapped to
  [-pi, pi) as a cyclic revolute joint reports it;
- drawing objects keep their points (:meth:`ObjectModel.drawing_points`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

from rob1a_interfaces.errors import Rob1aError
from rob1a_vrep.link import LinkFinished, LinkReadings, RobotLink

__all__ = [
    "HANDLE_PARENT",
    "HANDLE_WORLD",
    "OBJECT_DUMMY",
    "OBJECT_JOINT",
    "OBJECT_PROXIMITY_SENSOR",
    "OBJECT_SHAPE",
    "DrawingObject",
    "ObjectModel",
    "SceneObject",
    "UnknownObject",
    "SIMULATION_ADVANCING_RUNNING",
    "SIMULATION_STOPPED",
]

HANDLE_WORLD = -1
HANDLE_PARENT = -11
OBJECT_SHAPE = 0
OBJECT_JOINT = 1
OBJECT_DUMMY = 4
OBJECT_PROXIMITY_SENSOR = 5
SIMULATION_STOPPED = 0x00
SIMULATION_PAUSED = 0x08
SIMULATION_ADVANCING_RUNNING = 0x11
DRAWING_CYCLIC = 0x001000

_BODY_Z = 0.14     # m: height of the body frame (V-REP model: chassis centre)
_SONAR_Z = 0.19    # m: height of the sonar ring
_WHEEL_Z = 0.0975  # m: wheel axle height (its radius) unless the robot says otherwise
_FIRST_HANDLE = 15  # handles start above 0 like a scene's first objects


class UnknownObject(Rob1aError):
    """A name, path or handle that names no object of the scene."""


@dataclass(frozen=True)
class SceneObject:
    """One scene object: handle, both names, type, parent handle (-1: none)."""

    handle: int
    name: str            # V-REP 3 name, e.g. Pioneer_p3dx_leftMotor
    path: str            # CoppeliaSim 4 path, e.g. /PioneerP3DX/leftMotor
    alias: str           # last path element without index, e.g. leftMotor
    type: int
    parent: int
    role: str            # body | left_wheel | right_wheel | sonar | walls
    sonar: str | None = None  # the robot's sonar name for role == sonar
    local_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    local_yaw: float = 0.0   # about z, in the parent frame
    pitch: float = 0.0       # about y after yaw (sonars: +pi/2 so z looks outward)


@dataclass
class DrawingObject:
    """A drawing object and its items (points x, y, z in the world frame)."""

    handle: int
    kind: int
    size: float
    max_items: int
    cyclic: bool
    points: list[tuple[float, float, float]] = field(default_factory=list)


def _matrix(yaw: float, pitch: float = 0.0) -> list[list[float]]:
    """Rz(yaw) @ Ry(pitch)."""
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    return [[cy * cp, -sy, cy * sp], [sy * cp, cy, sy * sp], [-sp, 0.0, cp]]


def _mul(a: Sequence[Sequence[float]], b: Sequence[Sequence[float]]) -> list[list[float]]:
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _transpose(a: Sequence[Sequence[float]]) -> list[list[float]]:
    return [[a[j][i] for j in range(3)] for i in range(3)]


def _apply(a: Sequence[Sequence[float]], v: Sequence[float]) -> tuple[float, float, float]:
    return (a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
            a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
            a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2])


def euler_from_matrix(m: Sequence[Sequence[float]]) -> tuple[float, float, float]:
    """CoppeliaSim's Euler angles (alpha, beta, gamma): R = Rx(alpha) Ry(beta) Rz(gamma)."""
    beta = math.asin(max(-1.0, min(1.0, m[0][2])))
    if abs(m[0][2]) < 1.0 - 1e-12:
        alpha = math.atan2(-m[1][2], m[2][2])
        gamma = math.atan2(-m[0][1], m[0][0])
    else:  # gimbal lock: put everything into alpha
        alpha = math.atan2(m[2][1], m[1][1])
        gamma = 0.0
    return (alpha + 0.0, beta + 0.0, gamma + 0.0)


def _wrap_joint(angle: float) -> float:
    """Wrap to [-pi, pi) as a cyclic revolute joint's position."""
    return (angle + math.pi) % math.tau - math.pi


class ObjectModel:
    """The scene objects of one robot over a :class:`RobotLink`, and the calls on them.

    Handles are stable for a given robot. Wheel targets set by
    :meth:`set_joint_target_velocity` go to the link together at :meth:`step`.
    """

    def __init__(self, link: RobotLink) -> None:
        self.link = link
        robot = link.robot
        self.objects: list[SceneObject] = []
        self._by_handle: dict[int, SceneObject] = {}
        self._by_name: dict[str, SceneObject] = {}
        self._drawings: dict[int, DrawingObject] = {}
        self._targets = [0.0, 0.0]
        self._sent = (0.0, 0.0)
        self.stepping = False
        self.state = SIMULATION_ADVANCING_RUNNING
        self.stop_requested = False
        self.restartable = False   # by hand: startSimulation after a stopSimulation runs again
        self.messages: list[str] = []
        p3dx = robot.name == "p3dx"
        base3, base4 = ("Pioneer_p3dx", "PioneerP3DX") if p3dx else (_title(robot.name), _title(robot.name))
        wheel_z = robot.wheels.radius if robot.wheels.radius else _WHEEL_Z
        body = self._add(base3, f"/{base4}", base4, OBJECT_SHAPE, HANDLE_WORLD, "body")
        half = robot.wheels.track / 2.0
        self._add(f"{base3}_leftMotor", f"/{base4}/leftMotor", "leftMotor", OBJECT_JOINT, body.handle,
                  "left_wheel", local_xyz=(0.0, half, wheel_z - _BODY_Z))
        self._add(f"{base3}_rightMotor", f"/{base4}/rightMotor", "rightMotor", OBJECT_JOINT, body.handle,
                  "right_wheel", local_xyz=(0.0, -half, wheel_z - _BODY_Z))
        for i, sonar in enumerate(robot.sonars):
            if p3dx:
                name, path, alias = (f"{base3}_ultrasonicSensor{i + 1}", f"/{base4}/ultrasonicSensor[{i}]",
                                     "ultrasonicSensor")
            else:
                name, path, alias = f"{base3}_sonar_{sonar.name}", f"/{base4}/sonar_{sonar.name}", f"sonar_{sonar.name}"
            self._add(name, path, alias, OBJECT_PROXIMITY_SENSOR, body.handle, "sonar", sonar=sonar.name,
                      local_xyz=(sonar.x, sonar.y, _SONAR_Z - _BODY_Z), local_yaw=sonar.angle, pitch=math.pi / 2)
        self.walls = self._add("Walls", "/Walls", "Walls", OBJECT_SHAPE, HANDLE_WORLD, "walls")
        self.body = body
        self._sonar_handles = {o.sonar: o.handle for o in self.objects if o.sonar is not None}
        self._next_drawing = 1000
        self._new_points: list[tuple[int, float, float, float]] = []

    def _add(self, name: str, path: str, alias: str, kind: int, parent: int, role: str, **extra: object) -> SceneObject:
        obj = SceneObject(_FIRST_HANDLE + len(self.objects), name, path, alias, kind, parent, role, **extra)  # type: ignore[arg-type]
        self.objects.append(obj)
        self._by_handle[obj.handle] = obj
        self._by_name[name] = obj
        self._by_name[path] = obj
        if path.endswith("[0]"):
            self._by_name[path[:-3]] = obj
        return obj

    # -- names and handles --------------------------------------------------------------

    def find(self, name: str) -> SceneObject | None:
        """The object called ``name`` (V-REP 3 name, CoppeliaSim 4 path), or None."""
        if not isinstance(name, str):
            return None
        key = name[:-1] if name.endswith("#") else name
        if key == ".":
            return self.body
        if key.startswith("./"):  # relative to the robot (the object a child script is on)
            key = f"{self.body.path}/{key[2:]}"
        obj = self._by_name.get(key)
        if obj is None and key.startswith("/") is False and f"/{key}" in self._by_name:
            obj = self._by_name[f"/{key}"]
        return obj

    def handle(self, name: str) -> int:
        """The handle of ``name``; raises :class:`UnknownObject`."""
        obj = self.find(name)
        if obj is None:
            raise UnknownObject(f"object {name!r} does not exist")
        return obj.handle

    def get(self, handle: int) -> SceneObject:
        """The object with ``handle``; raises :class:`UnknownObject`."""
        obj = self._by_handle.get(handle) if isinstance(handle, int) else None
        if obj is None:
            raise UnknownObject(f"object handle {handle!r} does not exist")
        return obj

    def children(self, handle: int) -> list[SceneObject]:
        """Direct children of ``handle`` (-1: the scene's top objects), in handle order."""
        return [o for o in self.objects if o.parent == handle]

    def child(self, handle: int, index: int) -> int:
        """The ``index``-th child's handle, -1 past the last (sim.getObjectChild)."""
        if handle != HANDLE_WORLD:
            self.get(handle)
        kids = self.children(handle)
        return kids[index].handle if 0 <= index < len(kids) else -1

    def parent(self, handle: int) -> int:
        """The parent's handle, -1 for a top object."""
        return self.get(handle).parent

    # -- geometry -----------------------------------------------------------------------

    @staticmethod
    def _body_position(r: LinkReadings) -> tuple[float, float, float]:
        """Where the robot's body frame is in the world."""
        x, y, _ = r.pose
        return (x, y, _BODY_Z)

    def _world(self, obj: SceneObject, r: LinkReadings) -> tuple[tuple[float, float, float], list[list[float]]]:
        body_pos = self._body_position(r)
        body_rot = _matrix(r.pose[2])
        if obj.role == "body":
            return body_pos, body_rot
        if obj.role == "walls":
            return (0.0, 0.0, 0.0), _matrix(0.0)
        offset = _apply(body_rot, obj.local_xyz)
        pos = (body_pos[0] + offset[0], body_pos[1] + offset[1], body_pos[2] + offset[2])
        rot = _mul(body_rot, _matrix(obj.local_yaw, obj.pitch))
        return pos, rot

    def _frame(self, handle: int, relative_to: int, obj: SceneObject,
               r: LinkReadings) -> tuple[tuple[float, float, float], list[list[float]]]:
        pos, rot = self._world(obj, r)
        if relative_to == HANDLE_PARENT:
            relative_to = obj.parent
        if relative_to == HANDLE_WORLD:
            return pos, rot
        ref_pos, ref_rot = self._world(self.get(relative_to), r)
        inv = _transpose(ref_rot)
        rel = _apply(inv, (pos[0] - ref_pos[0], pos[1] - ref_pos[1], pos[2] - ref_pos[2]))
        return rel, _mul(inv, rot)

    def position(self, handle: int, relative_to: int = HANDLE_WORLD) -> list[float]:
        """[x, y, z] in metres (sim.getObjectPosition)."""
        obj = self.get(handle)
        pos, _ = self._frame(handle, relative_to, obj, self.link.readings())
        return [pos[0] + 0.0, pos[1] + 0.0, pos[2] + 0.0]

    def orientation(self, handle: int, relative_to: int = HANDLE_WORLD) -> list[float]:
        """[alpha, beta, gamma] in radians (sim.getObjectOrientation)."""
        obj = self.get(handle)
        _, rot = self._frame(handle, relative_to, obj, self.link.readings())
        return list(euler_from_matrix(rot))

    # -- sensors and joints -------------------------------------------------------------

    def sonar_handles(self) -> dict[str, int]:
        """Robot sonar name -> proximity sensor handle."""
        return dict(self._sonar_handles)

    def read_proximity_sensor(self, handle: int) -> tuple[int, float, list[float], int, list[float]]:
        """(result, distance, detectedPoint, detectedObjectHandle, detectedSurfaceNormalVector)."""
        obj = self.get(handle)
        if obj.role != "sonar" or obj.sonar is None:
            raise UnknownObject(f"object {obj.name!r} is not a proximity sensor")
        value = self.link.readings().sonars[obj.sonar]
        if value == math.inf or math.isnan(value):
            return 0, 0.0, [0.0, 0.0, 0.0], -1, [0.0, 0.0, 0.0]
        if value == -math.inf:
            value = self.link.robot.sonar(obj.sonar).min_range
        return 1, float(value), [0.0, 0.0, float(value)], self.walls.handle, [0.0, 0.0, -1.0]

    def proximity_reader(self, handle: Any) -> Callable[[LinkReadings], tuple[float, ...]] | None:
        """For a watched read: a function of the tick's readings (:meth:`snapshot`) giving
        :meth:`read_proximity_sensor`'s value of ``handle`` as its 9 numbers (result,
        distance, point, object, normal), or None when ``handle`` is not a proximity sensor.
        The sensor is looked up once, not at every tick: 16 sonars' answer took 18-29 us
        against 44-55 us through 16 calls (measured here)."""
        obj = self._watched_object(handle)
        if obj is None or obj.role != "sonar" or obj.sonar is None:
            return None
        name, walls = obj.sonar, float(self.walls.handle)
        closest = float(self.link.robot.sonar(name).min_range)
        inf = math.inf

        def read(r: LinkReadings) -> tuple[float, ...]:
            value = r.sonars[name]
            if value == inf or value != value:   # nothing in range (or NaN)
                return (0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0)
            if value == -inf:
                value = closest
            value = float(value)
            return (1.0, value, 0.0, 0.0, value, walls, 0.0, 0.0, -1.0)

        return read

    def position_reader(self, handle: Any, relative_to: Any) -> Callable[[LinkReadings], tuple[float, ...]] | None:
        """For a watched read: :meth:`position` of the robot's body in the world frame as a
        function of the tick's readings (:meth:`snapshot`); None for any other read."""
        obj = self._watched_object(handle)
        if obj is None or obj.role != "body" or relative_to != HANDLE_WORLD:
            return None

        body_position = self._body_position

        def read(r: LinkReadings) -> tuple[float, ...]:
            x, y, z = body_position(r)
            return (x + 0.0, y + 0.0, z + 0.0)   # as position() gives it

        return read

    def _watched_object(self, handle: Any) -> SceneObject | None:
        """The object a watched read names by ``handle``, None for anything else (a bool too)."""
        return self._by_handle.get(handle) if isinstance(handle, int) and not isinstance(handle, bool) else None

    def snapshot(self) -> LinkReadings:
        """The tick's readings, what the watched reads' functions read: one look-up for all
        of them (with the position read among them, the server's answer to a student-style
        P3-DX tick, its sets and 17 watched reads, went from 24 to 18.5 us: issue 26)."""
        return self.link.readings()

    def _wheel_index(self, handle: int) -> int:
        role = self.get(handle).role
        if role == "left_wheel":
            return 0
        if role == "right_wheel":
            return 1
        raise UnknownObject(f"object {self.get(handle).name!r} is not a joint")

    def set_joint_target_velocity(self, handle: int, velocity: float) -> None:
        """Target speed of a wheel joint in rad/s, applied at the next step."""
        v = float(velocity)
        if not math.isfinite(v):
            raise Rob1aError(f"target velocity must be a finite number, got {velocity!r}")
        self._targets[self._wheel_index(handle)] = v

    def set_wheel_targets(self, left: float, right: float) -> None:
        """Both wheel targets at once (rad/s)."""
        for v in (left, right):
            if not math.isfinite(v):
                raise Rob1aError(f"target velocity must be a finite number, got {v!r}")
        self._targets[0], self._targets[1] = float(left), float(right)

    def joint_target_velocity(self, handle: int) -> float:
        """The target set for a wheel joint (rad/s)."""
        return self._targets[self._wheel_index(handle)]

    def joint_position(self, handle: int) -> float:
        """The wheel angle in radians from its ticks, wrapped to [-pi, pi)."""
        index = self._wheel_index(handle)
        ticks = self.link.readings().ticks[index]
        return _wrap_joint(ticks * math.tau / self.link.robot.wheels.ticks_per_rev)

    def joint_velocity(self, handle: int) -> float:
        """The wheel's actual speed (rad/s)."""
        return float(self.link.readings().wheel_speeds[self._wheel_index(handle)])

    # -- time and stepping --------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulation time in seconds."""
        return float(self.link.readings().time)

    @property
    def tick_period(self) -> float:
        """Seconds per tick (sim.getSimulationTimeStep)."""
        return float(self.link.tick_period)

    @property
    def running(self) -> bool:
        """True while the simulation advances (not stopped, run not finished)."""
        return self.state != SIMULATION_STOPPED and not self.link.finished

    def simulation_state(self) -> int:
        """sim.getSimulationState(): advancing_running, or stopped once the run is over."""
        return self.state if not self.link.finished else SIMULATION_STOPPED

    def start(self) -> None:
        """sim.startSimulation: the run is already going, so this only resumes after a stop request."""
        if not self.stop_requested or self.restartable:
            self.stop_requested = False
            self.state = SIMULATION_ADVANCING_RUNNING

    def stop(self) -> None:
        """sim.stopSimulation: the program asks the run to end."""
        self.stop_requested = True
        self.state = SIMULATION_STOPPED
        self._targets = [0.0, 0.0]

    def step(self) -> bool:
        """Send the wheel targets and advance one tick; False when the run is over."""
        if not self.running:
            return False
        self.send_targets()
        try:
            self.link.step()
        except LinkFinished:
            return False
        return True

    def send_targets(self) -> None:
        """Give the link the wheel targets now if they changed (:meth:`step` does it too; a
        program on the wall clock that never steps needs it after its calls)."""
        targets = (self._targets[0], self._targets[1])
        if targets != self._sent:
            self.link.set_wheel_speeds(*targets)
            self._sent = targets

    def step_until(self, t: float) -> float:
        """Step until the first tick at or after sim time ``t``; returns the time reached."""
        eps = self.tick_period * 1e-6
        while self.time < t - eps and self.step():
            pass
        return self.time

    # -- drawing ------------------------------------------------------------------------

    def add_drawing_object(self, kind: int, size: float = 1.0, max_items: int = 0, options: int = 0) -> int:
        """sim.addDrawingObject: returns the new drawing object's handle."""
        handle = self._next_drawing
        self._next_drawing += 1
        self._drawings[handle] = DrawingObject(handle, int(kind) & 0xFF, float(size), int(max_items),
                                               bool(int(kind) & DRAWING_CYCLIC or int(options) & DRAWING_CYCLIC))
        return handle

    def add_drawing_object_item(self, handle: int, data: Iterable[float] | None) -> int:
        """sim.addDrawingObjectItem: None clears; each (x, y, z, ...) triple adds a point.
        Returns 1 when a point was added, 0 when the object is full (not cyclic)."""
        drawing = self._drawings.get(handle)
        if drawing is None:
            raise UnknownObject(f"drawing object handle {handle!r} does not exist")
        if data is None:
            drawing.points.clear()
            return 1
        values = [float(v) for v in data]
        added = 0
        for i in range(0, len(values) - 2, 3):
            if drawing.max_items > 0 and len(drawing.points) >= drawing.max_items:
                if not drawing.cyclic:
                    break
                drawing.points.pop(0)
            drawing.points.append((values[i], values[i + 1], values[i + 2]))
            self._new_points.append((handle, values[i], values[i + 1], values[i + 2]))
            added = 1
        return added

    def remove_drawing_object(self, handle: int) -> None:
        """sim.removeDrawingObject."""
        if self._drawings.pop(handle, None) is None:
            raise UnknownObject(f"drawing object handle {handle!r} does not exist")

    def drawing_points(self) -> dict[int, list[tuple[float, float, float]]]:
        """Drawing object handle -> its points (world frame), for publishing and plots."""
        return {h: list(d.points) for h, d in self._drawings.items()}

    def take_new_drawing_points(self) -> list[tuple[int, float, float, float]]:
        """The points added since the last call, as (drawing handle, x, y, z), oldest first
        (what a run publishes on ``vrep/drawing`` tick by tick)."""
        points, self._new_points = self._new_points, []
        return points


def _title(name: str) -> str:
    special = {"rob1a": "Rob1A"}
    return special.get(name, name[:1].upper() + name[1:])
