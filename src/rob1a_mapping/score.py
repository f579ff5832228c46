"""A map's score against the scene's true walls.

- wall cells found: of the cells a true wall passes through (centre within half the
  thickness plus half a cell of a wall's centre line), the share the grid marks occupied
  (P > 0.5);
- free cells marked free: of the cells the robot could stand in (reached by a flood fill
  from the start over cells more than 0.15 m from every wall), the share marked free
  (P < 0.5). Both over the whole room, seen or not.
"""

from __future__ import annotations

from collections import deque
from typing import NamedTuple

import numpy as np

from rob1a_mapping.grid import OccupancyGrid
from rob1a_sim.scene import Scene

__all__ = ["MapScore", "score_map"]


class MapScore(NamedTuple):
    """Shares (0..1) of wall cells found and of free cells marked free, and the cell counts."""

    walls_found: float
    free_marked_free: float
    wall_cells: int
    free_cells: int


def _wall_distance(grid: OccupancyGrid, scene: Scene) -> np.ndarray:
    cx, cy = np.meshgrid(grid._cx, grid._cy)
    best = np.full(cx.shape, np.inf)
    for w in scene.walls:
        (ax, ay), (bx, by) = w.a, w.b
        dx, dy = bx - ax, by - ay
        length2 = dx * dx + dy * dy
        t = np.clip(((cx - ax) * dx + (cy - ay) * dy) / length2, 0.0, 1.0)
        d = np.hypot(cx - (ax + t * dx), cy - (ay + t * dy)) - w.thickness / 2.0
        best = np.minimum(best, d)
    return best


def score_map(grid: OccupancyGrid, scene: Scene, *, free_clearance: float = 0.15) -> MapScore:
    """Score ``grid`` against ``scene`` (see the module docstring)."""
    res = grid.spec.resolution
    distance = _wall_distance(grid, scene)
    p = grid.probabilities()
    wall = distance <= res / 2.0
    standable = distance > free_clearance
    start = (int((scene.start.y - grid.spec.y0) / res), int((scene.start.x - grid.spec.x0) / res))
    reach = np.zeros_like(standable)
    if standable[start]:
        reach[start] = True
        queue = deque([start])
        h, w = standable.shape
        while queue:
            j, i = queue.popleft()
            for nj, ni in ((j + 1, i), (j - 1, i), (j, i + 1), (j, i - 1)):
                if 0 <= nj < h and 0 <= ni < w and standable[nj, ni] and not reach[nj, ni]:
                    reach[nj, ni] = True
                    queue.append((nj, ni))
    walls_found = float((p[wall] > 0.5).mean()) if wall.any() else 0.0
    free_ok = float((p[reach] < 0.5).mean()) if reach.any() else 0.0
    return MapScore(walls_found, free_ok, int(wall.sum()), int(reach.sum()))
