"""Sweep the P3-DX reference solutions over unseen seeds, without ROS.

- maze: report 002's explorer on mazes generated from seeds 100..119 (sim seed = maze
  seed): exit reached (the ground truth inside the exit waypoint's green disk), time,
  collisions;
- loop: report 003's wall-follow loop in p3dx_table2 (compare's arena) for both methods at both speeds,
  with turn and direction drawn from seeds 100..104: loop closed within 7 cm, collisions.

    python bench/p3dx_sweep.py                    # both
    python bench/p3dx_sweep.py maze --seeds 100-119 --jobs 2
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

from rob1a_bringup.labs.compare import DEFAULT_GAINS, LoopVariant, compare
from rob1a_bringup.labs.sweep import run_once, stack_settings
from rob1a_interfaces.config import resolve_config
from rob1a_sim import load_robot, parse_scene
from rob1a_sim.mazes import generate_maze


def maze_run(seed: int) -> dict:
    robot = load_robot("p3dx")
    scene = parse_scene(generate_maze(seed), f"<maze seed {seed}>")
    trace: list = []
    record = run_once(scene, resolve_config("scenarios", "maze_explorer"), seed,
                      stack_settings("lab", sonars=robot.sonar_names), trace=trace, max_time=900)
    exit_wp = scene.waypoints[0]
    closest = min(math.hypot(p.x - exit_wp.x, p.y - exit_wp.y) for _, p, _, _ in trace)
    return {"seed": seed, "maze": scene.description, "exit": closest <= exit_wp.green_radius,
            "result": record.final_result, "time": record.sim_time, "collisions": record.collisions,
            "reason": record.final_reason, "wall": record.wall_time}


def _seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("what", nargs="*", help="maze, loop or both (default both)")
    parser.add_argument("--seeds", default=None, help="maze seeds (default 100-119) / loop seeds (default 100-104)")
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args(argv)
    what = args.what or ["maze", "loop"]
    unknown = [w for w in what if w not in ("maze", "loop")]
    if unknown:
        parser.error(f"unknown sweep {unknown[0]!r} (known: maze, loop)")
    ok = True
    if "maze" in what:
        t0 = time.perf_counter()
        seeds = _seeds(args.seeds or "100-119")
        with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            rows = list(pool.map(maze_run, seeds))
        for r in rows:
            flag = "" if r["exit"] and r["collisions"] == 0 and r["result"] == "succeeded" else "  <-- " + r["reason"]
            print(f"maze seed {r['seed']:>4}  exit {'yes' if r['exit'] else 'NO ':<3}  {r['time']:6.1f} s sim  "
                  f"collisions {r['collisions']}  {r['maze']}{flag}")
        good = sum(r["exit"] and r["collisions"] == 0 and r["result"] == "succeeded" for r in rows)
        print(f"mazes: exit reached without collisions {good}/{len(rows)}; longest {max(r['time'] for r in rows):.1f} s "
              f"sim; {time.perf_counter() - t0:.1f} s wall\n")
        ok = ok and good == len(rows)
    if "loop" in what:
        t0 = time.perf_counter()
        seeds = _seeds(args.seeds or "100-104")
        variants = [LoopVariant(m, g, s) for m in DEFAULT_GAINS for g in DEFAULT_GAINS[m] for s in seeds]
        with tempfile.TemporaryDirectory() as folder:
            rows = compare(variants, folder, jobs=max(1, args.jobs))
        for row in rows:
            v = row.values
            flag = "" if row.closed and v["collisions"] == 0 else "  <-- " + v["reason"]
            print(f"loop {v['variant']:<28} {v['direction']:<3} closed at {v['loop_closure_m']} m  "
                  f"{v['loop_time_s']} s  error {v['navigation_error']} (report's sum)  collisions {v['collisions']}{flag}")
        good = sum(r.closed and r.values["collisions"] == 0 for r in rows)
        print(f"loops closed within 7 cm without collisions: {good}/{len(rows)}; {time.perf_counter() - t0:.1f} s wall")
        ok = ok and good == len(rows)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
