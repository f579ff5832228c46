"""Report 001 in one command, without ROS: run a scenario (the subsumption behaviour) in a
scene through the no-ROS harness and map it from the ground-truth pose (the report's
``sim.getObjectPosition``) or from odometry-free ground truth only.

    python -m rob1a_bringup.mapping_run --scene p3dx_room --scenario p3dx_subsumption -o map

writes ``map/hits.csv`` (every sonar hit as a world point), ``map/hits.png`` (the scatter
plot), ``map/grid.png`` (the log-odds occupancy grid) and prints the map's score against
the scene's true walls (rob1a_mapping.score_map).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rob1a_bringup.sweep import run_once, stack_settings
from rob1a_interfaces.config import resolve_config
from rob1a_interfaces.errors import Rob1aError
from rob1a_mapping import GridSpec, OccupancyGrid, plot_hits, score_map, sonar_hits, write_hits_csv
from rob1a_sim import load_robot, load_scene

__all__ = ["main", "map_run"]


def map_run(scene_name: str, scenario: str, folder: str | Path, *, seed: int = 1, every: int = 4) -> dict:
    """Run, map and score; returns the figures (hits, scores, collisions, result)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    scene = load_scene(scene_name)
    robot = load_robot(scene.robot or "p3dx")
    trace: list = []
    record = run_once(scene, resolve_config("scenarios", scenario), seed,
                      stack_settings("lab", sonars=robot.sonar_names), trace=trace)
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
    return {"result": record.final_result, "reason": record.final_reason, "collisions": record.collisions,
            "hits": len(hits), "walls_found": score.walls_found, "free_marked_free": score.free_marked_free,
            "sim_time": record.sim_time}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rob1a_bringup.mapping_run", description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("--scene", default="p3dx_room")
    parser.add_argument("--scenario", default="p3dx_subsumption")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("-o", "--out", default="map")
    args = parser.parse_args(argv)
    try:
        figures = map_run(args.scene, args.scenario, args.out, seed=args.seed)
    except Rob1aError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    print(f"{figures['result']}: {figures['reason']}; {figures['collisions']} collisions; {figures['hits']} hits; "
          f"walls found {figures['walls_found']:.1%}, free marked free {figures['free_marked_free']:.1%}; "
          f"wrote {args.out}/hits.csv, hits.png, grid.png")
    return 0 if figures["result"] == "succeeded" else 1


if __name__ == "__main__":
    raise SystemExit(main())
