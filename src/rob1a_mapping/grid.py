"""A log-odds occupancy grid updated along sonar cones.

For each reading, the cells inside the sonar's cone (within half the field of view of its
axis) nearer than the range get ``free`` added to their log-odds, the cells at the range
(within one cell) ``occupied``; a sonar that detects nothing frees its cone out to its
maximum range (the P3-DX's 1 m). Log-odds are clamped to +-``clamp``; probability
1 / (1 + exp(-l)). The grid can be drawn (PNG) and converted to ``nav_msgs/OccupancyGrid``
values (0-100, -1 unknown).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from rob1a_interfaces.robot import RobotSpec, SonarSpec

__all__ = ["GridSpec", "OccupancyGrid"]


@dataclass(frozen=True)
class GridSpec:
    """Extent (world metres, lower-left corner) and resolution of a grid."""

    x0: float
    y0: float
    width: int
    height: int
    resolution: float = 0.05

    @classmethod
    def around(cls, walls: Sequence, resolution: float = 0.05, margin: float = 0.5) -> "GridSpec":
        xs = [c for w in walls for c in (w.a[0], w.b[0])]
        ys = [c for w in walls for c in (w.a[1], w.b[1])]
        x0, y0 = min(xs) - margin, min(ys) - margin
        return cls(x0, y0, int(math.ceil((max(xs) + margin - x0) / resolution)),
                   int(math.ceil((max(ys) + margin - y0) / resolution)), resolution)


class OccupancyGrid:
    """Log-odds grid (rows = y, columns = x)."""

    def __init__(self, spec: GridSpec, *, free: float = -0.4, occupied: float = 0.85, clamp: float = 5.0) -> None:
        if spec.width < 1 or spec.height < 1 or not spec.resolution > 0:
            raise ValueError(f"a grid needs a positive size and resolution, got {spec}")
        self.spec = spec
        self.free, self.occupied, self.clamp = float(free), float(occupied), float(clamp)
        self.log_odds = np.zeros((spec.height, spec.width))
        self.observed = np.zeros((spec.height, spec.width), dtype=bool)
        res = spec.resolution
        self._cx = spec.x0 + (np.arange(spec.width) + 0.5) * res
        self._cy = spec.y0 + (np.arange(spec.height) + 0.5) * res
        self.updates = 0

    @classmethod
    def from_values(cls, spec: GridSpec, values: Sequence[int]) -> "OccupancyGrid":
        """The grid a ``nav_msgs/OccupancyGrid`` carries (row-major 0..100, -1 unknown), e.g. read
        back from a bag: log-odds from each cell's probability (clamped), unknown cells unobserved."""
        grid = cls(spec)
        cells = np.asarray(values, dtype=float).reshape(spec.height, spec.width)
        grid.observed = cells >= 0
        p = np.clip(cells / 100.0, 1e-6, 1.0 - 1e-6)
        grid.log_odds = np.where(grid.observed, np.clip(np.log(p / (1.0 - p)), -grid.clamp, grid.clamp), 0.0)
        return grid

    def update(self, robot: RobotSpec, pose: tuple[float, float, float], sonars: Mapping[str, float]) -> None:
        """Add every sonar reading at ``pose`` (x, y, yaw)."""
        for spec in robot.sonars:
            value = sonars.get(spec.name)
            if value is None or math.isnan(value) or value == -math.inf:
                continue
            self.update_cone(spec, pose, value)

    def update_cone(self, sonar: SonarSpec, pose: tuple[float, float, float], range_m: float) -> None:
        """One reading of one sonar (``inf`` = nothing within its maximum range)."""
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        ox, oy = x + c * sonar.x - s * sonar.y, y + s * sonar.x + c * sonar.y
        axis = yaw + sonar.angle
        hit = math.isfinite(range_m)
        reach = min(range_m, sonar.max_range) if hit else sonar.max_range
        res = self.spec.resolution
        extent = reach + res
        # the window of cells the cone can touch
        i0 = max(0, int((ox - extent - self.spec.x0) / res))
        i1 = min(self.spec.width, int((ox + extent - self.spec.x0) / res) + 1)
        j0 = max(0, int((oy - extent - self.spec.y0) / res))
        j1 = min(self.spec.height, int((oy + extent - self.spec.y0) / res) + 1)
        if i0 >= i1 or j0 >= j1:
            return
        dx = self._cx[i0:i1][None, :] - ox
        dy = self._cy[j0:j1][:, None] - oy
        dist = np.hypot(dx, dy)
        bearing = np.abs(np.remainder(np.arctan2(dy, dx) - axis + math.pi, math.tau) - math.pi)
        in_cone = bearing <= sonar.fov / 2.0 + res / np.maximum(dist, res)
        window = self.log_odds[j0:j1, i0:i1]
        free = in_cone & (dist < reach - res)
        window[free] += self.free
        if hit:
            wall = in_cone & (np.abs(dist - reach) <= res)
            window[wall] += self.occupied
            self.observed[j0:j1, i0:i1] |= wall
        self.observed[j0:j1, i0:i1] |= free
        np.clip(window, -self.clamp, self.clamp, out=window)
        self.updates += 1

    def probabilities(self) -> np.ndarray:
        """P(occupied) per cell."""
        return 1.0 / (1.0 + np.exp(-self.log_odds))

    def occupancy_values(self) -> list[int]:
        """Row-major 0..100 per cell, -1 where no reading ever reached (nav_msgs/OccupancyGrid.data)."""
        values = np.rint(self.probabilities() * 100.0).astype(int)
        values[~self.observed] = -1
        return values.ravel().tolist()

    def plot(self, path: str | Path, *, walls: Sequence = (), title: str = "occupancy grid") -> None:
        """The grid as an image (white free, black occupied, grey unknown) over the true walls."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        image = 1.0 - self.probabilities()
        image[~self.observed] = 0.6
        spec = self.spec
        fig, ax = plt.subplots(figsize=(7, 6))
        ax.imshow(image, origin="lower", cmap="gray", vmin=0.0, vmax=1.0,
                  extent=(spec.x0, spec.x0 + spec.width * spec.resolution, spec.y0,
                          spec.y0 + spec.height * spec.resolution))
        for wall in walls:
            ax.plot([wall.a[0], wall.b[0]], [wall.a[1], wall.b[1]], color="tab:red", linewidth=0.6)
        ax.set_title(title)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
