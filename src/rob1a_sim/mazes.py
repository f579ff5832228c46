"""Mazes for the P3-DX (report 002) from a seed, and their checks.

A maze is a grid of square cells (``cell`` metres, 1.2 m by default: a P3-DX is 0.38 m
wide) carved by a seeded depth-first search from the start cell, so it is a perfect maze:
corridors, dead ends, one way between any two cells. Every wall is connected to the outer
wall, so a wall follower reaches any gap in it. The exit is a gap in the outer wall at the
boundary cell farthest from the start; the ``exit`` waypoint is one cell outside it.

Mazes are valid by construction and checked again on the finished scene by
:func:`check_maze`, as :func:`rob1a_sim.tracks.check_track` checks tracks: walls never
cross, every corridor is wide enough for the robot, and the exit is reachable: a search
over the cells, two cells joined when no wall crosses the line between their centres,
finds a way from the start to the exit waypoint, and the robot's footprint keeps clear of
the walls all along it.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from rob1a_sim.scene import Scene, parse_scene
from rob1a_sim.tracks import TrackError, _point_segment_distances, _segments_cross

__all__ = ["MAZE_CELL", "MazeError", "check_maze", "generate_maze", "maze_path"]

MAZE_CELL = 1.2
THICKNESS = 0.05
ROBOT_WIDTH = 0.381        # P3-DX datasheet
_DIRS = {"E": (1, 0), "N": (0, 1), "W": (-1, 0), "S": (0, -1)}
_HEADING = {"E": 90.0, "N": 0.0, "W": 270.0, "S": 180.0}   # compass heading of each grid direction


class MazeError(TrackError):
    """A maze that breaks the rules (crossing walls, too narrow, exit unreachable)."""


def generate_maze(seed: int, *, cols: int | None = None, rows: int | None = None, cell: float = MAZE_CELL,
                  name: str | None = None) -> dict[str, Any]:
    """Scene data (the YAML mapping) of a new maze made from ``seed`` (size drawn from the
    seed unless given: 4-6 columns, 3-5 rows)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 2002]))
    cols = int(rng.integers(4, 7)) if cols is None else int(cols)
    rows = int(rng.integers(3, 6)) if rows is None else int(rows)
    if cols < 2 or rows < 2:
        raise MazeError(f"a maze needs at least 2 x 2 cells, got {cols} x {rows}")
    if cell - THICKNESS < ROBOT_WIDTH + 0.3:
        raise MazeError(f"cell {cell} m is too narrow for a P3-DX ({ROBOT_WIDTH} m wide)")
    for _attempt in range(100):    # two dead ends at least, besides the exit cell (cells with one way out)
        open_edges = _carve(cols, rows, rng)
        ways = {}
        for edge in open_edges:
            for c in edge:
                ways[c] = ways.get(c, 0) + 1
        if sum(1 for n in ways.values() if n == 1) >= 3:
            break
    distance = _cell_distances(cols, rows, open_edges, (0, 0))
    boundary = [(i, j) for i in range(cols) for j in range(rows) if i in (0, cols - 1) or j in (0, rows - 1)]
    far = max(boundary, key=lambda c: (distance[c], c != (0, 0), c))
    exit_side = next(side for side, (di, dj) in sorted(_DIRS.items())
                     if not (0 <= far[0] + di < cols and 0 <= far[1] + dj < rows))
    walls = _wall_segments(cols, rows, open_edges, far, exit_side, cell)
    start_dir = next(side for side in ("E", "N", "W", "S") if _edge((0, 0), side) in open_edges)
    di, dj = _DIRS[exit_side]
    exit_point = ((far[0] + di + 0.5) * cell, (far[1] + dj + 0.5) * cell)
    data = {
        "name": name or f"maze_seed{seed}",
        "description": f"P3-DX maze {cols} x {rows} cells of {cell} m, exit at cell {list(far)} ({exit_side})",
        "robot": "p3dx",
        "lab": "maze",
        "walls": [{"points": [list(_r(a)), list(_r(b))], "thickness": THICKNESS} for a, b in walls],
        "start": {"x": _r1(0.5 * cell), "y": _r1(0.5 * cell), "heading": _HEADING[start_dir]},
        "waypoints": [{"name": "exit", "x": _r1(exit_point[0]), "y": _r1(exit_point[1]),
                       "green_radius": 0.4, "red_radius": 0.8, "kind": "pass"}],
        "generator": {"kind": "maze", "seed": int(seed), "cols": cols, "rows": rows, "cell": cell},
    }
    check_maze(parse_scene(data, f"<generated maze seed {seed}>"), cell=cell)
    return data


def _edge(c: tuple[int, int], side: str) -> frozenset:
    di, dj = _DIRS[side]
    return frozenset((c, (c[0] + di, c[1] + dj)))


def _carve(cols: int, rows: int, rng: np.random.Generator) -> set[frozenset]:
    """Depth-first search from (0, 0): the set of open edges between neighbouring cells."""
    seen = {(0, 0)}
    stack = [(0, 0)]
    opened: set[frozenset] = set()
    while stack:
        c = stack[-1]
        options = [(c[0] + di, c[1] + dj) for di, dj in _DIRS.values()
                   if 0 <= c[0] + di < cols and 0 <= c[1] + dj < rows and (c[0] + di, c[1] + dj) not in seen]
        if not options:
            stack.pop()
            continue
        nxt = options[int(rng.integers(len(options)))]
        opened.add(frozenset((c, nxt)))
        seen.add(nxt)
        stack.append(nxt)
    return opened


def _cell_distances(cols: int, rows: int, opened: set[frozenset], start: tuple[int, int]) -> dict:
    distance = {start: 0}
    queue = deque([start])
    while queue:
        c = queue.popleft()
        for di, dj in _DIRS.values():
            n = (c[0] + di, c[1] + dj)
            if n not in distance and frozenset((c, n)) in opened:
                distance[n] = distance[c] + 1
                queue.append(n)
    return distance


def _wall_segments(cols: int, rows: int, opened: set[frozenset], exit_cell: tuple[int, int], exit_side: str,
                   cell: float) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Closed edges merged into straight runs of a grid line, split where walls cross."""
    def closed(c: tuple[int, int], side: str) -> bool:
        if c == exit_cell and side == exit_side:
            return False
        di, dj = _DIRS[side]
        n = (c[0] + di, c[1] + dj)
        inside = 0 <= n[0] < cols and 0 <= n[1] < rows
        return not inside or frozenset((c, n)) not in opened

    def vertical(i: int, j: int) -> bool:      # the edge from vertex (i, j) up to (i, j + 1)
        return 0 <= j < rows and (closed((i, j), "W") if i < cols else closed((cols - 1, j), "E"))

    def horizontal(i: int, j: int) -> bool:    # the edge from vertex (i, j) right to (i + 1, j)
        return 0 <= i < cols and (closed((i, j), "S") if j < rows else closed((i, rows - 1), "N"))

    def crossing(i: int, j: int) -> bool:
        """Walls meet in a '+' at vertex (i, j): runs end there, so pieces only touch at ends."""
        return vertical(i, j) and vertical(i, j - 1) and horizontal(i, j) and horizontal(i - 1, j)

    segments = []
    for j in range(rows + 1):          # horizontal grid lines y = j * cell: the south side of row j
        run = None
        for i in range(cols + 1):
            present = i < cols and (closed((i, j), "S") if j < rows else closed((i, rows - 1), "N"))
            if run is not None and (not present or crossing(i, j)):
                segments.append(((run * cell, j * cell), (i * cell, j * cell)))
                run = None
            if present and run is None:
                run = i
    for i in range(cols + 1):          # vertical grid lines x = i * cell: the west side of column i
        run = None
        for j in range(rows + 1):
            present = j < rows and (closed((i, j), "W") if i < cols else closed((cols - 1, j), "E"))
            if run is not None and (not present or crossing(i, j)):
                segments.append(((i * cell, run * cell), (i * cell, j * cell)))
                run = None
            if present and run is None:
                run = j
    return segments


def _r(p: tuple[float, float]) -> tuple[float, float]:
    return (_r1(p[0]), _r1(p[1]))


def _r1(v: float) -> float:
    return round(float(v), 4)


def maze_path(scene: Scene, cell: float = MAZE_CELL) -> list[tuple[float, float]]:
    """Cell centres from the start to the exit waypoint, cells joined where no wall crosses
    the line between their centres (geometry only: the scene as it is); [] = unreachable."""
    exit_wp = next((w for w in scene.waypoints if w.name == "exit"), None)
    if exit_wp is None:
        raise MazeError(f"{scene.name}: a maze needs a waypoint named 'exit'")
    xs = [c for w in scene.walls for c in (w.a[0], w.b[0])]
    ys = [c for w in scene.walls for c in (w.a[1], w.b[1])]
    lo_i, hi_i = math.floor(min(xs) / cell) - 1, math.ceil(max(xs) / cell) + 1
    lo_j, hi_j = math.floor(min(ys) / cell) - 1, math.ceil(max(ys) / cell) + 1

    def centre(c):
        return ((c[0] + 0.5) * cell, (c[1] + 0.5) * cell)

    def cell_of(x, y):
        return (math.floor(x / cell), math.floor(y / cell))

    def joined(a, b) -> bool:
        pa, pb = centre(a), centre(b)
        return not any(_segments_cross(pa, pb, w.a, w.b) or _touches(pa, pb, w) for w in scene.walls)

    start, goal = cell_of(scene.start.x, scene.start.y), cell_of(exit_wp.x, exit_wp.y)
    previous: dict[tuple[int, int], tuple[int, int] | None] = {start: None}
    queue = deque([start])
    while queue:
        c = queue.popleft()
        if c == goal:
            break
        for di, dj in _DIRS.values():
            n = (c[0] + di, c[1] + dj)
            if lo_i <= n[0] <= hi_i and lo_j <= n[1] <= hi_j and n not in previous and joined(c, n):
                previous[n] = c
                queue.append(n)
    if goal not in previous:
        return []
    path = []
    c = goal
    while c is not None:
        path.append(centre(c))
        c = previous[c]
    return path[::-1]


def _touches(pa, pb, wall) -> bool:
    """True when the wall's end lies on the segment pa-pb (a T-junction the line grazes)."""
    starts = np.array([pa])
    ends = np.array([pb])
    return any(float(_point_segment_distances(p[0], p[1], starts, ends)[0]) < wall.thickness / 2
               for p in (wall.a, wall.b))


def check_maze(scene: Scene, *, cell: float = MAZE_CELL, robot_width: float = ROBOT_WIDTH) -> None:
    """Raise MazeError when the maze breaks the rules (see the module docstring)."""
    walls = scene.walls
    for i in range(len(walls)):
        for j in range(i + 1, len(walls)):
            a, b = walls[i], walls[j]
            if _segments_cross(a.a, a.b, b.a, b.b):
                raise MazeError(f"{scene.name}: wall {i} {list(a.a)}-{list(a.b)} crosses wall {j} "
                                f"{list(b.a)}-{list(b.b)}")
    path = maze_path(scene, cell)
    if not path:
        raise MazeError(f"{scene.name}: the exit is not reachable from the start")
    starts = np.array([w.a for w in walls])
    ends = np.array([w.b for w in walls])
    faces = np.array([w.thickness / 2 for w in walls])
    margin = robot_width / 2 + 0.1
    for (x0, y0), (x1, y1) in zip(path, path[1:]):
        for t in np.linspace(0.0, 1.0, max(2, int(math.hypot(x1 - x0, y1 - y0) / 0.05))):
            x, y = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
            clearance = float((_point_segment_distances(x, y, starts, ends) - faces).min())
            if clearance < margin:
                raise MazeError(f"{scene.name}: the corridor is too narrow at ({x:.2f}, {y:.2f}) "
                                f"({clearance:.3f} m to a wall, the robot needs {margin:.3f} m)")
