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

from rob1a_interfaces.robot import SonarSpec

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
        rays = len(ox)
        self._rays = rays
        self._group_starts = np.asarray(group_starts, dtype=np.intp)
        counts = {s.rays for s in sonars}
        self._rays_each = counts.pop() if len(counts) == 1 else 0  # equal cones: one reshape, no reduceat
        self.max_range = np.asarray([s.max_range for s in sonars], dtype=float)
        reach = float(self.max_range.max()) if len(sonars) else 0.0
        mount = max((math.hypot(s.x, s.y) for s in sonars), default=0.0)
        self._cull_radius = reach + mount
        self._mount = mount
        self._pose_map = _pose_map(np.asarray(ox, float), np.asarray(oy, float), np.asarray(angles, float))
        starts = np.asarray(edge_starts, dtype=float).reshape(-1, 2)
        vectors = np.asarray(edge_vectors, dtype=float).reshape(-1, 2)
        px, py, ex, ey = starts[:, 0], starts[:, 1], vectors[:, 0], vectors[:, 1]
        # Per edge: [ex, ey, px, py, cross(p, e), 1], what the ray products are made of.
        self._edges = np.ascontiguousarray(np.stack([ex, ey, px, py, px * ey - py * ex, np.ones_like(px)]))
        ends = starts + vectors
        self._lo = np.minimum(starts, ends)
        self._hi = np.maximum(starts, ends)
        self._cull = len(px) > _CULL_ABOVE
        # Back-face culling: walls are convex polygons listed counter-clockwise, so a ray
        # from outside meets a wall first on an edge that faces it. An edge whose line has
        # the robot's centre more than the farthest sonar mount on its inner side faces
        # none of the sonars and is skipped. Worth it when the pair arrays are large.
        length = np.maximum(np.hypot(ex, ey), 1e-12)
        ux, uy = ex / length, ey / length
        # signed distance of (x, y) to each edge's line, > 0 on the inner side: [x, y, 1] @ this
        self._inner = np.ascontiguousarray(np.stack([-uy, ux, -(ux * py - uy * px)]))
        self._backface = rays * len(px) > 1500  # measured: pays above ~1000 pairs

    def ranges(self, x: float, y: float, yaw: float) -> np.ndarray:
        """Nearest hit per sonar from the robot pose (x, y, yaw); +inf when nothing within
        ``max_range``. Distances are measured from each sonar's mounting point."""
        n = len(self.names)
        edges = self._edges
        if n == 0 or edges.shape[1] == 0:
            return np.full(n, math.inf)
        # (mask).nonzero()[0] and take(): the same indices and columns as flatnonzero and
        # fancy indexing, at half their fixed cost (measured: 4.7 against 9.9 us, 1.0 against 2.3 us).
        if self._cull:
            r = self._cull_radius
            lo, hi = self._lo, self._hi
            near = ((lo[:, 0] <= x + r) & (hi[:, 0] >= x - r) & (lo[:, 1] <= y + r) & (hi[:, 1] >= y - r)).nonzero()[0]
            if len(near) == 0:
                return np.full(n, math.inf)
            edges = edges.take(near, axis=1)
        if self._backface:
            inner = self._inner if not self._cull else self._inner.take(near, axis=1)
            facing = (np.array((x, y, 1.0)) @ inner <= self._mount).nonzero()[0]
            if len(facing) == 0:   # inside a wall's outline (a pose no physics allows, but asked for)
                return np.full(n, math.inf)
            edges = edges.take(facing, axis=1)
        # For every (ray, edge) pair, solve o + t d = p + u e: t = cross(p - o, e) / cross(d, e),
        # u = cross(p - o, d) / cross(d, e). Each of the three products is linear in the
        # edge's [e, p, cross(p, e), 1] and in the pose's (1, cos, sin, x, y and their
        # products): one small matrix product for the rays' coefficients, one for all the
        # pairs. Few numpy calls on purpose: for a few dozen rays and edges their fixed cost
        # is what counts.
        c, s = math.cos(yaw), math.sin(yaw)
        coefficients = (self._pose_map @ np.array((1.0, c, s, x, y, x * c, x * s, y * c, y * s)))
        products = coefficients.reshape(3 * self._rays, 6) @ edges
        rays = self._rays
        with np.errstate(divide="ignore", invalid="ignore"):
            t = products[:rays] / products[2 * rays:]
            u = products[rays:2 * rays] / products[2 * rays:]
        # Keep hits ahead of the ray (t >= 0) that fall on the edge (0 <= u <= 1). A ray
        # parallel to an edge gives t = +-inf or NaN: -inf is caught by t < 0, and fmin
        # (unlike min) skips NaN.
        t[(t < 0.0) | (u < 0.0) | (u > 1.0)] = math.inf
        if self._rays_each:
            per_sonar = np.fmin.reduce(t.reshape(n, -1), axis=1)
        else:
            per_sonar = np.fmin.reduceat(np.fmin.reduce(t, axis=1), self._group_starts)
        per_sonar[per_sonar > self.max_range] = math.inf
        return per_sonar


def _pose_map(ox: np.ndarray, oy: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """The (3 R x 6, 9) matrix taking the pose terms (1, cos, sin, x, y, x cos, x sin, y cos,
    y sin) to each ray's coefficients on the edge terms [ex, ey, px, py, cross(p, e), 1]:
    rows for cross(p - o, e), then cross(p - o, d), then cross(d, e), ray by ray."""
    dx, dy = np.cos(angles), np.sin(angles)
    rays = len(ox)
    m = np.zeros((3, rays, 6, 9))
    # World ray origin O = (x + c ox - s oy, y + s ox + c oy), direction D = (c dx - s dy, s dx + c dy).
    # cross(p - O, e) = Oy ex - Ox ey + cross(p, e)
    m[0, :, 0, 4] = 1.0                      # Oy: y
    m[0, :, 0, 2] = ox                       #     s ox
    m[0, :, 0, 1] = oy                       #     c oy
    m[0, :, 1, 3] = -1.0                     # -Ox: -x
    m[0, :, 1, 1] = -ox                      #      -c ox
    m[0, :, 1, 2] = oy                       #      s oy
    m[0, :, 4, 0] = 1.0
    # cross(p - O, D) = px Dy - py Dx - cross(O, D); cross(O, D) = cross((x, y), D) + cross(o, d)
    m[1, :, 2, 2] = dx                       # Dy = s dx + c dy
    m[1, :, 2, 1] = dy
    m[1, :, 3, 1] = -dx                      # -Dx = -c dx + s dy
    m[1, :, 3, 2] = dy
    m[1, :, 5, 0] = -(ox * dy - oy * dx)     # -cross(o, d)
    m[1, :, 5, 6] = -dx                      # -(x Dy - y Dx) = -(xs dx + xc dy - yc dx + ys dy)
    m[1, :, 5, 5] = -dy
    m[1, :, 5, 7] = dx
    m[1, :, 5, 8] = -dy
    # cross(D, e) = Dx ey - Dy ex
    m[2, :, 0, 2] = -dx                      # -Dy
    m[2, :, 0, 1] = -dy
    m[2, :, 1, 1] = dx                       # Dx
    m[2, :, 1, 2] = -dy
    return np.ascontiguousarray(m.reshape(3 * rays * 6, 9))
