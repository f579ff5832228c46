"""Speed of the simulator core alone, as a multiple of real time.

Targets (DESIGN.md): Rob1A >= 2000x, P3-DX with all 16 sonars >= 500x. The robot drives a
reactive wander through the basic scene (cruise, turn away when a front sonar reads
< 0.35 m), at the default 50 ms tick with every sensor at its lab rate.

    python bench/sim_core.py [--sim-seconds 600] [--repeats 3]
"""

from __future__ import annotations

import argparse
import math
import time

from rob1a_sim import Simulation, load_robot, load_scene

TARGETS = {"rob1a": 2000.0, "p3dx": 500.0}


def run(robot_name: str, sim_seconds: float, seed: int) -> tuple[float, int, int]:
    """Simulate ``sim_seconds`` of a reactive wander; return (x real time, collisions, sonars)."""
    sim = Simulation(load_robot(robot_name), load_scene("basic"), seed=seed)
    ticks = round(sim_seconds / sim.tick_period)
    limit = sim.robot.wheels.max_speed
    front = [s.name for s in sim.robot.sonars if abs(s.angle) < 0.6]
    turning = 0
    start = time.perf_counter()
    readings = sim.readings
    for i in range(ticks):
        # A cheap reactive controller, as a lab student would write: cruise, and turn on
        # the spot for a while when something is close ahead.
        if turning:
            turning -= 1
        elif min(readings.sonar_ranges[n] for n in front) < 0.35:
            turning = 12 + (i % 7)
        if turning:
            sim.command_wheels(0.5 * limit, -0.5 * limit)
        else:
            sim.command_wheels(0.7 * limit, (0.6 + 0.1 * math.sin(i / 40.0)) * limit)
        readings = sim.step()
    elapsed = time.perf_counter() - start
    return sim_seconds / elapsed, sim.collisions, len(sim.robot.sonars)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sim-seconds", type=float, default=600.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print(f"sim core, {args.sim_seconds:g} sim seconds per run, best of {args.repeats}")
    for robot in ("rob1a", "p3dx"):
        best = 0.0
        for seed in range(args.repeats):
            rtf, collisions, sonars = run(robot, args.sim_seconds, seed)
            best = max(best, rtf)
            print(f"    {robot} seed {seed}: {rtf:8.0f} x real time, {collisions} wall contacts")
        verdict = "meets" if best >= TARGETS[robot] else "MISSES"
        print(f"  {robot:6s} {sonars:2d} sonars: {best:8.0f} x real time  (target >= {TARGETS[robot]:.0f}x: {verdict})")


if __name__ == "__main__":
    main()
