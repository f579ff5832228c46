"""Lab tracks from a seed: qualify 1 and 2, lite and advanced corridors, and their checks.

Every track is a corridor around a centre line. Generated tracks are valid by
construction (the random walk refuses a segment whose corridor would touch an earlier
one) and are checked again by :func:`check_track` on the finished scene: walls of
different pieces never cross, every waypoint and the whole centre line keep clear of the
walls by more than the robot's half width, the start pose is free.

The challenges (lab handout, chapter 2):
- qualify 1: the robot starts at the closed end of a corridor facing a random direction;
  it must find the free direction with its 4 sonars, turn, drive and stop on the finish
  waypoint using the front sonar. Low noise: usable without filtering.
- qualify 2: as qualify 1 to a first waypoint at a corner, then choose left or right with
  the side sonars, turn, drive, stop on the finish. Noisy: needs filtering.
- lite: a corridor of straight segments with random turn directions and lengths,
  waypoints at every corner and the finish. Noisy: needs filtering.
- advanced: a corridor of random bends (30 to 75 degrees either way) for wall following;
  sonars with spikes (outliers) and dropouts as well as noise: needs a median stage.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from rob1a_sim.scene import Scene, parse_scene
from rob1a_interfaces.errors import Rob1aError

__all__ = ["CHALLENGES", "TrackError", "check_track", "generate_track", "track_centre_line"]

CHALLENGES = ("qualify1", "qualify2", "lite", "advanced")
POINTS = {"qualify1": 2.0, "qualify2": 2.0, "lite": 8.0, "advanced": 6.0}

# Corridor geometry (metres). The width keeps both side walls within the 1.5 m sonar
# range from anywhere in the corridor; segments are long enough that the open way ahead
# reads "no detection" from a corner.
WIDTH = {"qualify1": 0.8, "qualify2": 0.8, "lite": 0.8, "advanced": 1.0}
THICKNESS = 0.05
BACK = 0.4        # closed end behind the start, from the start point to the wall's face

NOISE = {
    "qualify1": {"sonar": {"sigma": 0.005}, "compass": {"sigma_deg": 1.0, "bias_max_deg": 2.0}},
    "qualify2": {"sonar": {"sigma": 0.03}, "compass": {"sigma_deg": 3.0, "bias_max_deg": 10.0}},
    "lite": {"sonar": {"sigma": 0.04}, "compass": {"sigma_deg": 4.0, "bias_max_deg": 10.0}},
    "advanced": {"sonar": {"sigma": 0.03, "spike_prob": 0.05, "dropout_prob": 0.01},
                 "compass": {"sigma_deg": 4.0, "bias_max_deg": 10.0}},
}
WAYPOINT_RADII = {  # (green, red)
    "qualify1": (0.10, 0.40), "qualify2": (0.10, 0.40), "lite": (0.12, 0.45), "advanced": (0.25, 0.60),
}


class TrackError(Rob1aError):
    """A track that breaks the rules (overlapping walls, unreachable waypoint, ...)."""


@dataclass(frozen=True)
class _Plan:
    points: list[tuple[float, float]]   # centre line, start first
    heading: float                      # compass heading of the robot at the start


def generate_track(challenge: str, seed: int, *, name: str | None = None) -> dict[str, Any]:
    """Scene data (the YAML mapping) of a new ``challenge`` track made from ``seed``."""
    if challenge not in CHALLENGES:
        raise TrackError(f"unknown challenge {challenge!r} (known: {', '.join(CHALLENGES)})")
    rng = np.random.default_rng(np.random.SeedSequence([seed, CHALLENGES.index(challenge)]))
    for _attempt in range(200):
        plan = _plan(challenge, rng)
        if plan is not None:
            break
    else:  # pragma: no cover - the walk always finds room within a few attempts
        raise TrackError(f"no valid {challenge} track for seed {seed}")
    data = _scene_data(challenge, plan, name or f"{challenge}_seed{seed}")
    data["generator"] = {"challenge": challenge, "seed": int(seed)}
    scene = parse_scene(data, f"<generated {challenge} seed {seed}>")
    check_track(scene)
    return data


def _plan(challenge: str, rng: np.random.Generator) -> _Plan | None:
    width = WIDTH[challenge]
    if challenge == "qualify1":
        turns: list[float] = []
        lengths = [float(rng.uniform(2.5, 4.0))]
    elif challenge == "qualify2":
        turns = [float(rng.choice([-90.0, 90.0]))]
        lengths = [float(rng.uniform(2.0, 3.5)), float(rng.uniform(2.0, 3.5))]
    elif challenge == "lite":
        n = int(rng.integers(4, 7))
        turns = [float(rng.choice([-90.0, 90.0])) for _ in range(n)]
        lengths = [float(rng.uniform(2.0, 3.5)) for _ in range(n + 1)]
    else:
        n = int(rng.integers(5, 8))
        turns = [float(rng.choice([-1.0, 1.0]) * rng.uniform(30.0, 75.0)) for _ in range(n)]
        lengths = [float(rng.uniform(1.8, 3.0)) for _ in range(n + 1)]
    direction = float(rng.choice([0.0, 90.0, 180.0, 270.0]))  # compass bearing of the first segment
    points = [(0.0, 0.0)]
    bearing = direction
    for i, length in enumerate(lengths):
        yaw = math.radians(90.0 - bearing)
        x, y = points[-1]
        points.append((x + length * math.cos(yaw), y + length * math.sin(yaw)))
        if i < len(turns):
            bearing = (bearing + turns[i]) % 360.0
    if not _corridor_is_free(points, width):
        return None
    if challenge == "qualify1":
        heading = float(rng.choice([0.0, 90.0, 180.0, 270.0]))
        # Start facing anything but the free way: the robot must find it.
        while heading == direction:
            heading = float(rng.choice([0.0, 90.0, 180.0, 270.0]))
    else:
        heading = direction
    return _Plan(points=points, heading=heading)


def _corridor_is_free(points: Sequence[tuple[float, float]], width: float) -> bool:
    """True when no segment's corridor comes near a non-adjacent segment's corridor."""
    segs = list(zip(points, points[1:]))
    clearance = width + 0.6  # centre lines of two pieces must be this far apart
    for i in range(len(segs)):
        for j in range(i + 2, len(segs)):
            if _segment_distance(*segs[i], *segs[j]) < clearance:
                return False
    # The closed start end must not touch later pieces either.
    start_back = _behind(points[0], points[1], BACK + THICKNESS)
    for j in range(1, len(segs)):
        if _segment_distance(start_back, points[0], *segs[j]) < clearance:
            return False
    return True


def _behind(p0, p1, distance):
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    n = math.hypot(dx, dy)
    return (p0[0] - dx / n * distance, p0[1] - dy / n * distance)


def _scene_data(challenge: str, plan: _Plan, name: str) -> dict[str, Any]:
    width = WIDTH[challenge]
    points = plan.points
    half = width / 2 + THICKNESS / 2            # centre line to wall centre line
    left, right = _offset(points, half), _offset(points, -half)
    # Close the start behind the robot and the far end with a dead end.
    start_cap = _behind(points[0], points[1], BACK + THICKNESS / 2)
    end_dir = (points[-1][0] - points[-2][0], points[-1][1] - points[-2][1])
    n = math.hypot(*end_dir)
    ex, ey = end_dir[0] / n, end_dir[1] / n
    # The far wall's face is width / 2 beyond the last point, as at a corner.
    far = (points[-1][0] + ex * (width / 2 + THICKNESS / 2), points[-1][1] + ey * (width / 2 + THICKNESS / 2))
    lx, ly = -ey * half, ex * half
    sdx, sdy = points[1][0] - points[0][0], points[1][1] - points[0][1]
    sn = math.hypot(sdx, sdy)
    slx, sly = -sdy / sn * half, sdx / sn * half
    left = [(start_cap[0] + slx, start_cap[1] + sly)] + left[1:-1] + [(far[0] + lx, far[1] + ly)]
    right = [(start_cap[0] - slx, start_cap[1] - sly)] + right[1:-1] + [(far[0] - lx, far[1] - ly)]
    walls = [
        {"points": [list(_r(p)) for p in left], "thickness": THICKNESS},
        {"points": [list(_r(p)) for p in right], "thickness": THICKNESS},
        {"points": [list(_r(left[0])), list(_r(right[0]))], "thickness": THICKNESS},
        {"points": [list(_r(left[-1])), list(_r(right[-1]))], "thickness": THICKNESS},
    ]
    green, red = WAYPOINT_RADII[challenge]
    waypoints = []
    for i, p in enumerate(points[1:], start=1):
        last = i == len(points) - 1
        waypoints.append({"name": "finish" if last else f"wp{i}", "x": _r1(p[0]), "y": _r1(p[1]),
                          "green_radius": green, "red_radius": red, "kind": "stop" if last else "pass"})
    return {
        "name": name,
        "description": f"{challenge} track: {len(points) - 1} straight pieces, corridor {width} m wide",
        "challenge": challenge,
        "points": POINTS[challenge],
        "walls": walls,
        "start": {"x": 0.0, "y": 0.0, "heading": plan.heading},
        "waypoints": waypoints,
        "noise": NOISE[challenge],
    }


def _offset(points: Sequence[tuple[float, float]], distance: float) -> list[tuple[float, float]]:
    """The polyline offset sideways by ``distance`` (positive = left), mitred at corners."""
    out = []
    for i, p in enumerate(points):
        dirs = []
        if i > 0:
            dirs.append(_unit(points[i - 1], p))
        if i < len(points) - 1:
            dirs.append(_unit(p, points[i + 1]))
        nx = sum(-d[1] for d in dirs)
        ny = sum(d[0] for d in dirs)
        nn = math.hypot(nx, ny)
        nx, ny = nx / nn, ny / nn
        # Mitre: the offset along the bisector grows as 1 / cos(half the turn).
        first = dirs[0]
        cos_half = nx * -first[1] + ny * first[0]
        out.append((p[0] + nx * distance / cos_half, p[1] + ny * distance / cos_half))
    return out


def _unit(a, b):
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = math.hypot(dx, dy)
    return dx / n, dy / n


def _r(p):
    return (_r1(p[0]), _r1(p[1]))


def _r1(v: float) -> float:
    return round(float(v), 4)


def track_centre_line(scene: Scene) -> list[tuple[float, float]]:
    """Start point then waypoint centres: the path a robot is meant to follow."""
    return [(scene.start.x, scene.start.y)] + [(w.x, w.y) for w in scene.waypoints]


def check_track(scene: Scene, robot_half_width: float = 0.1) -> None:
    """Raise TrackError when the track breaks the rules (see the module docstring)."""
    walls = scene.walls
    # 1. Walls of different pieces never cross (pieces of one polyline share end points).
    for i in range(len(walls)):
        for j in range(i + 1, len(walls)):
            a, b = walls[i], walls[j]
            shared = {a.a, a.b} & {b.a, b.b}
            if shared:
                continue
            if _segments_cross(a.a, a.b, b.a, b.b):
                raise TrackError(f"{scene.name}: wall {i} {list(a.a)}-{list(a.b)} crosses wall {j} "
                                 f"{list(b.a)}-{list(b.b)}")
    starts = np.array([w.a for w in walls])
    ends = np.array([w.b for w in walls])
    faces = np.array([w.thickness / 2 for w in walls])

    def clearance(x: float, y: float) -> float:
        return float((_point_segment_distances(x, y, starts, ends) - faces).min())

    # 2. Waypoints and the whole path keep clear of the walls.
    margin = robot_half_width + 0.05
    path = track_centre_line(scene)
    for k, wp in enumerate(scene.waypoints):
        if clearance(wp.x, wp.y) < margin:
            raise TrackError(f"{scene.name}: waypoint {k + 1} at ({wp.x}, {wp.y}) is {clearance(wp.x, wp.y):.3f} m "
                             f"from a wall: unreachable for the robot")
    for (x0, y0), (x1, y1) in zip(path, path[1:]):
        n = max(2, int(math.hypot(x1 - x0, y1 - y0) / 0.05))
        for t in np.linspace(0.0, 1.0, n):
            x, y = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
            if clearance(x, y) < margin:
                raise TrackError(f"{scene.name}: the corridor is too narrow at ({x:.2f}, {y:.2f}) "
                                 f"({clearance(x, y):.3f} m to a wall)")
    # 3. The start is free.
    if clearance(scene.start.x, scene.start.y) < margin:
        raise TrackError(f"{scene.name}: the start pose touches a wall")


def _point_segment_distances(x, y, starts, ends):
    d = ends - starts
    length2 = (d * d).sum(axis=1)
    t = np.clip(((x - starts[:, 0]) * d[:, 0] + (y - starts[:, 1]) * d[:, 1]) / np.where(length2 > 0, length2, 1), 0, 1)
    px = starts[:, 0] + t * d[:, 0]
    py = starts[:, 1] + t * d[:, 1]
    return np.hypot(px - x, py - y)


def _segments_cross(p1, p2, p3, p4) -> bool:
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    d1, d2 = orient(p3, p4, p1), orient(p3, p4, p2)
    d3, d4 = orient(p1, p2, p3), orient(p1, p2, p4)
    return (d1 * d2 < 0) and (d3 * d4 < 0)


def _segment_distance(a, b, c, d) -> float:
    """Shortest distance between segments ab and cd."""
    if _segments_cross(a, b, c, d):
        return 0.0
    starts = np.array([c, c, a, a], dtype=float)
    ends = np.array([d, d, b, b], dtype=float)
    pts = [a, b, c, d]
    return float(min(_point_segment_distances(p[0], p[1], starts[k:k + 1], ends[k:k + 1])[0]
                     for k, p in enumerate(pts)))
