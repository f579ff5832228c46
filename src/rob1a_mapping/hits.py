"""Sonar hits as world points (report 001's scatter-gram map).

A detection ``r`` of a sonar mounted at (mx, my) in the robot frame, looking at angle
``a``, is the point mount + r (cos a, sin a) in the robot frame, rotated by the robot's
yaw and moved to its position: the report's trigonometry and rotation matrix, with the
real mount offsets instead of one robot radius. No detection (+inf) gives no point.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Iterable, Mapping, NamedTuple, Sequence

from rob1a_interfaces.robot import RobotSpec

__all__ = ["SonarHit", "plot_hits", "sonar_hits", "write_hits_csv"]


class SonarHit(NamedTuple):
    """One sonar detection in the world frame (metres), with when and which sonar."""

    time: float
    sonar: str
    x: float
    y: float
    range_m: float


def sonar_hits(robot: RobotSpec, pose: tuple[float, float, float], sonars: Mapping[str, float],
               time: float = 0.0) -> list[SonarHit]:
    """The world points of every finite, positive reading in ``sonars`` at ``pose`` (x, y, yaw)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for spec in robot.sonars:
        r = sonars.get(spec.name)
        if r is None or not math.isfinite(r) or r <= 0.0:
            continue
        px = spec.x + r * math.cos(spec.angle)
        py = spec.y + r * math.sin(spec.angle)
        out.append(SonarHit(time, spec.name, x + c * px - s * py, y + s * px + c * py, float(r)))
    return out


def write_hits_csv(hits: Iterable[SonarHit], path: str | Path) -> int:
    """Write ``time,sonar,x,y,range`` rows; returns the number of points."""
    count = 0
    with open(path, "w", newline="") as out:
        writer = csv.writer(out)
        writer.writerow(["time_s", "sonar", "x_m", "y_m", "range_m"])
        for h in hits:
            writer.writerow([f"{h.time:.3f}", h.sonar, f"{h.x:.4f}", f"{h.y:.4f}", f"{h.range_m:.4f}"])
            count += 1
    return count


def plot_hits(hits: Sequence[SonarHit], path: str | Path, *, walls: Sequence = (), path_xy: Sequence = (),
              title: str = "sonar hits") -> None:
    """Scatter plot of the hits (PNG), over the true walls and the robot's path if given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 6))
    for wall in walls:
        ax.plot([wall.a[0], wall.b[0]], [wall.a[1], wall.b[1]], color="0.75", linewidth=3, zorder=1)
    if hits:
        ax.scatter([h.x for h in hits], [h.y for h in hits], s=1.5, color="tab:red", zorder=2, label="sonar hits")
    if path_xy:
        ax.plot([p[0] for p in path_xy], [p[1] for p in path_xy], color="tab:blue", linewidth=0.6, zorder=3,
                label="robot path")
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)   # outside: hits line the walls
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
