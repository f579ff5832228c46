"""The map files of a run with a mapper (report 001), made from its bag.

A run whose bag holds ``map`` (``nav_msgs/OccupancyGrid``, from ``rob1a-mapper``: run
description ``mapping``) gets in its folder:

- ``grid.png``: the last grid recorded, drawn over the scene's true walls;
- ``hits.csv`` and ``hits.png``: the recorded sonar detections (each sonar's every
  ``HIT_PERIOD`` s) as world points, placed at the ground-truth pose of their time (the report's ``simxGetObjectPosition``), and its
  scatter plot over the walls and the robot's path;
- the map's score against the scene's true walls (:func:`rob1a_mapping.score_map`) in
  ``summary.json`` (``map``) and in the printed summary.
"""

from __future__ import annotations

import bisect
from pathlib import Path
from typing import Any

from rob1a_interfaces import topics
from rob1a_mapping import GridSpec, OccupancyGrid, plot_hits, score_map, sonar_hits, write_hits_csv

__all__ = ["HIT_PERIOD", "map_line", "write_map_files"]

HIT_PERIOD = 0.2
"""Sim seconds between two hits taken from one sonar (the mapper's default update_period)."""


def write_map_files(out: Path, bag: Path | None, scene, robot) -> dict[str, Any] | None:
    """Write grid.png, hits.csv and hits.png from ``bag`` into ``out``; the figures, or None
    when the bag holds no map (a run without a mapper)."""
    from rob1a_bringup.run.folder import recorded_run
    from rob1a_recording import BagError, read_messages

    if bag is None or not bag.exists():
        return None
    map_topic = "/" + topics.MAP
    try:
        run = recorded_run(bag)  # decoded once for the summary, the trajectory and this
        if map_topic not in run.counts:
            return None
        last = None
        for m in read_messages(bag, [map_topic]):
            last = m.message
        if last is None:
            return None
        info = last.info
        spec = GridSpec(float(info.origin.position.x), float(info.origin.position.y), int(info.width),
                        int(info.height), float(info.resolution))
        grid = OccupancyGrid.from_values(spec, list(last.data))
        times = [p.t for p in run.truth]
        hits = []
        last_hit: dict[str, float] = {}
        sonar_topics = {"/" + topics.sonar(name): name for name in robot.sonar_names}
        for m in read_messages(bag, list(sonar_topics)):
            stamp = m.message.header.stamp
            t = stamp.sec + stamp.nanosec * 1e-9
            i = bisect.bisect_right(times, t + 1e-9) - 1
            if i < 0:
                continue
            name = sonar_topics[m.topic]
            if t < last_hit.get(name, -HIT_PERIOD) + HIT_PERIOD - 1e-9:
                continue   # the sim repeats a sonar's reading every tick: one point per period
            last_hit[name] = t
            pose = run.truth[i]
            hits += sonar_hits(robot, (pose.x, pose.y, pose.yaw), {name: float(m.message.range)}, t)
    except BagError as exc:
        return {"error": f"no map files: {exc}"}
    write_hits_csv(hits, out / "hits.csv")
    plot_hits(hits, out / "hits.png", walls=scene.walls, path_xy=[(p.x, p.y) for p in run.truth],
              title=f"{scene.name}: sonar hits ({len(hits)} points)")
    score = score_map(grid, scene)
    stamp = last.header.stamp
    grid.plot(out / "grid.png", walls=scene.walls,
              title=f"{scene.name}: the map recorded at t = {stamp.sec + stamp.nanosec * 1e-9:.1f} s\nwalls found "
                    f"{score.walls_found:.1%}, free marked free {score.free_marked_free:.1%}")
    return {"maps_recorded": run.counts.get(map_topic, 0), "map_time_s": round(stamp.sec + stamp.nanosec * 1e-9, 3),
            "hits": len(hits), "walls_found": round(score.walls_found, 4),
            "free_marked_free": round(score.free_marked_free, 4), "wall_cells": score.wall_cells,
            "free_cells": score.free_cells, "files": ["hits.csv", "hits.png", "grid.png"]}


def map_line(figures: dict[str, Any]) -> str:
    """One line of the map's figures for the end of a run."""
    if "error" in figures:
        return f"map: {figures['error']}"
    return (f"map: {figures['maps_recorded']} grids recorded, the last at t = {figures['map_time_s']:.1f} s: walls "
            f"found {figures['walls_found']:.1%}, free marked free {figures['free_marked_free']:.1%}; "
            f"{figures['hits']} sonar hits (hits.csv, hits.png, grid.png)")
