"""The ``rob1a`` command line.

``rob1a drive`` drives a Rob1A around a square on a shipped scene through the real ROS 2
stack (SimNode in fast lockstep with a small tick-counting driver node, one process), and
prints what the robot did.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

__all__ = ["main"]


def _drive(args: argparse.Namespace) -> int:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from rob1a_bringup.square_driver import SquareDriver
    from rob1a_sim.config_errors import ConfigError
    from rob1a_sim.node import SimNode

    context = Context()
    rclpy.init(args=[], context=context)
    try:
        try:
            sim = SimNode(context=context, parameter_overrides=[
                Parameter("scene", value=args.scene), Parameter("robot", value="rob1a"),
                Parameter("seed", value=args.seed), Parameter("mode", value="fast"),
                Parameter("lockstep", value=True)])
        except (ConfigError, ValueError) as exc:
            print(f"rob1a drive: error: {exc}", file=sys.stderr)
            return 2
        driver = SquareDriver(context=context, side=args.side, robot=sim.sim.robot)
        executor = EventsExecutor(context=context)
        executor.add_node(sim)
        executor.add_node(driver)
        start = time.perf_counter()
        deadline = start + 120.0
        while not driver.done and time.perf_counter() < deadline:
            executor.spin_once(timeout_sec=0.1)
        wall = time.perf_counter() - start
        r = sim.sim.readings
        mpt = math.tau * sim.sim.robot.wheels.radius / sim.sim.robot.wheels.ticks_per_rev
        print(f"Rob1A drove a {args.side:g} m square on scene {args.scene!r} (seed {args.seed})")
        print(f"  battery level        {sim.sim.battery:.3f}   compass bias {sim.sim.compass_bias_deg:+.2f} deg")
        for line in driver.log:
            print(f"  {line}")
        print(f"  sim time             {r.time:.2f} s in {wall:.2f} s wall ({r.time / wall:.0f}x real time)")
        print(f"  wheel ticks          left {r.ticks[0]}, right {r.ticks[1]} "
              f"({(r.ticks[0] + r.ticks[1]) / 2 * mpt:.3f} m by odometry)")
        print(f"  end pose (truth)     x {r.pose.x:+.3f} m, y {r.pose.y:+.3f} m, heading {r.pose.heading_deg:.1f} deg")
        print(f"  wall contacts        {r.collisions}")
        return 0 if driver.done else 1
    finally:
        rclpy.try_shutdown(context=context)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="rob1a", description="rob1a: the Rob1A lab on ROS 2")
    sub = parser.add_subparsers(dest="command", required=True)
    drive = sub.add_parser("drive", help="drive a square on a scene through the ROS 2 stack")
    drive.add_argument("--scene", default="basic")
    drive.add_argument("--seed", type=int, default=0)
    drive.add_argument("--side", type=float, default=1.0, help="side of the square, metres")
    args = parser.parse_args(argv)
    if args.command == "drive":
        return _drive(args)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
