"""Sonar cones ray-cast against every wall edge at once with numpy.

Each sonar is a cone of ``rays`` rays spread evenly across its field of view; the reading
is the nearest hit of any ray (what an ultrasound echo reports first). On large tracks,
edges out of reach are culled first. The number of numpy operations per call is kept
small on purpose: for a few dozen rays and edges their fixed cost dominates.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from rob1a_sim.robot import SonarSpec

__all__ = ["SonarCones", "wall_edges"]

_CULL_ABOVE = 96  # edges; below this culling costs more than it saves


def wall_edges(polygons: Sequence[Sequence[tuple[float, float]]]) -> tuple[np.ndarray, np.ndarray]:
    """Edges of closed polygons as (start points (E, 2), edge vectors (E, 2))."""
    starts, vectors = [], []
    for poly in polygons:
        for i, a in enumerate(poly):
            b = poly[(i + 1) % len(poly)]
            starts.append(a)
            vectors.append((b[0] - a[0], b[1] - a[1]))
    if not starts:
        return np.zeros((0, 2)), np.zeros((0, 2))
    return np.asarray(starts, dtype=float), np.asarray(vectors, dtype=float)


class SonarCones:
    """True (noise-free) ranges of a set of sonar cones mounted on a robot."""

    def __init__(self, sonars: Sequence[SonarSpec], edge_starts: np.ndarray, edge_vectors: np.ndarray) -> None:
        self.names = tuple(s.name for s in sonars)
        ox, oy, angles, group_starts = [], [], [], []
        for spec in sonars:
            group_starts.append(len(ox))
            offsets = [0.0] if spec.rays == 1 else np.linspace(-spec.fov / 2.0, spec.fov / 2.0, spec.rays)
            for offset in offsets:
                ox.append(spec.x)
                oy.append(spec.y)
                angles.append(spec.angle + float(offset))
        self._ray_offset = np.asarray(ox, dtype=float) + 1j * np.asarray(oy, dtype=float)
        self._ray_dir = np.exp(1j * np.asarray(angles, dtype=float))
        self._group_starts = np.asarray(group_starts, dtype=np.intp)
        self.max_range = np.asarray([s.max_range for s in sonars], dtype=float)
        reach = float(self.max_range.max()) if len(sonars) else 0.0
        mount = max((math.hypot(s.x, s.y) for s in sonars), default=0.0)
        self._cull_radius = reach + mount
        self._p = edge_starts[:, 0] + 1j * edge_starts[:, 1]
        self._e = edge_vectors[:, 0] + 1j * edge_vectors[:, 1]
        ends = edge_starts + edge_vectors
        self._lo = np.minimum(edge_starts, ends)
        self._hi = np.maximum(edge_starts, ends)
        self._cull = len(self._p) > _CULL_ABOVE
        # Back-face culling: walls are convex polygons listed counter-clockwise, so a ray
        # from outside meets a wall first on an edge that faces it. An edge whose line has
        # the robot's centre more than the farthest sonar mount on its inner side faces
        # none of the sonars and is skipped. Worth it when the pair arrays are large.
        self._mount = mount
        self._conj_unit_e = np.conj(self._e) / np.maximum(np.abs(self._e), 1e-12)
        self._backface = len(self._ray_dir) * len(self._p) > 1500  # measured: pays above ~1000 pairs

    def ranges(self, x: float, y: float, yaw: float) -> np.ndarray:
        """Nearest hit per sonar from the robot pose (x, y, yaw); +inf when nothing within
        ``max_range``. Distances are measured from each sonar's mounting point."""
        n = len(self.names)
        if n == 0 or len(self._p) == 0:
            return np.full(n, math.inf)
        p, e = self._p, self._e
        if self._cull:
            r = self._cull_radius
            lo, hi = self._lo, self._hi
            near = np.flatnonzero(
                (lo[:, 0] <= x + r) & (hi[:, 0] >= x - r) & (lo[:, 1] <= y + r) & (hi[:, 1] >= y - r)
            )
            if len(near) == 0:
                return np.full(n, math.inf)
            p, e = p[near], e[near]
        if self._backface:
            unit = self._conj_unit_e if not self._cull else self._conj_unit_e[near]
            inside = (unit * (complex(x, y) - p)).imag  # signed distance, > 0 on the inner side
            facing = np.flatnonzero(inside <= self._mount)
            p, e = p[facing], e[facing]
        # Complex numbers carry the 2D vectors: cross(a, b) = Im(conj(a) * b), which halves
        # the number of numpy calls, and their fixed cost is what dominates here.
        rot = complex(math.cos(yaw), math.sin(yaw))
        o = complex(x, y) + rot * self._ray_offset
        d = rot * self._ray_dir
        w = (p - o[:, None]).conj()
        # Solve o + t d = p + u e for every (ray, edge) pair.
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / (d.conj()[:, None] * e).imag
            t = (w * e).imag * inv
            u = (w * d[:, None]).imag * inv
        # Keep hits ahead of the ray (t >= 0) that fall on the edge (0 <= u <= 1). A ray
        # parallel to an edge gives t = +-inf or NaN: -inf is caught by t < 0, and fmin
        # (unlike min) skips NaN.
        t[(t < 0.0) | (u * (1.0 - u) < 0.0)] = math.inf
        per_sonar = np.fmin.reduceat(np.fmin.reduce(t, axis=1), self._group_starts)
        per_sonar[per_sonar > self.max_range] = math.inf
        return per_sonar
