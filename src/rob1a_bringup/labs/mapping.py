"""``rob1a map``: report 001 in one command, without ROS: run a scenario (the subsumption
behaviour) in a scene through the no-ROS harness and map it from the ground-truth pose
(the report's ``sim.getObjectPosition``).

    rob1a map --scene p3dx_room --scenario p3dx_subsumption --seed 1 -o map

writes ``map/hits.csv`` (every sonar hit as a world point), ``map/hits.png`` (the scatter
plot), ``map/grid.png`` (the log-odds occupancy grid) and ``map/map.json`` (the figures),
and prints the map's score against the scene's true walls (rob1a_mapping.score_map). The
same map from a ROS run, recorded in its bag: ``rob1a run --run mapping`` (rob1a-mapper).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from rob1a_interfaces.errors import Rob1aError

__all__ = ["MapRunError", "map_run"]



class MapRunError(Rob1aError):
    """Bad input to ``rob1a map`` (seed, tick step, time limit)."""


def map_run(scene_name: str, scenario: str, folder: str | Path, *, seed: int = 1, every: int = 4,
            max_time: float = 600.0) -> dict[str, Any]:
    """Run, map and score; returns the figures (hits, scores, collisions, result). The grid
    and the hits take every ``every``-th control tick."""
    from rob1a_bringup.labs.sweep import run_once, stack_settings
    from rob1a_bringup.run.inputs import choose_robot
    from rob1a_bringup.run.output_folder import make_output_folder
    from rob1a_control import load_scenario
    from rob1a_interfaces.config import resolve_config
    from rob1a_mapping import GridSpec, OccupancyGrid, plot_hits, score_map, sonar_hits, write_hits_csv
    from rob1a_sim import load_scene

    folder = Path(folder)
    scene = load_scene(scene_name)
    scenario_path = resolve_config("scenarios", scenario)
    make_output_folder(folder, "map folder", may_hold_files=True)
    # The robot mapped is the robot simulated: the one rule of every run (run.inputs.choose_robot).
    robot = choose_robot(scene, None, load_scenario(scenario_path).robot_path(), what=f"scenario {scenario!r}")
    trace: list = []
    record = run_once(scene, scenario_path, seed, stack_settings("lab", sonars=robot.sonar_names), trace=trace,
                      max_time=max_time, robot=str(robot.file))
    grid = OccupancyGrid(GridSpec.around(scene.walls))
    hits = []
    for time, pose, _, sonars in trace[::max(1, every)]:
        xyz = (pose.x, pose.y, pose.yaw)
        hits += sonar_hits(robot, xyz, sonars, time)
        grid.update(robot, xyz, sonars)
    write_hits_csv(hits, folder / "hits.csv")
    plot_hits(hits, folder / "hits.png", walls=scene.walls, path_xy=[(p.x, p.y) for _, p, _, _ in trace],
              title=f"{scene.name}: sonar hits ({len(hits)} points)")
    score = score_map(grid, scene)
    grid.plot(folder / "grid.png", walls=scene.walls,
              title=f"{scene.name}: walls found {score.walls_found:.0%}, free marked free {score.free_marked_free:.0%}")
    figures = {"scene": scene.name, "scenario": scenario_path.stem, "seed": seed, "every": every,
               "result": record.final_result, "reason": record.final_reason, "collisions": record.collisions,
               "hits": len(hits), "walls_found": round(score.walls_found, 4),
               "free_marked_free": round(score.free_marked_free, 4), "wall_cells": score.wall_cells,
               "free_cells": score.free_cells, "sim_time": record.sim_time}
    (folder / "map.json").write_text(json.dumps(figures, indent=2) + "\n")
    return figures
