"""``rob1a drive``, ``rob1a track``, ``rob1a compare``, ``rob1a map`` and ``rob1a vrep-files``:
the lab's smaller commands (their work is in :mod:`rob1a_bringup.labs`, :mod:`rob1a_sim`
and :mod:`rob1a_vrep`)."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

__all__ = ["add_lab_arguments", "compare_command", "drive_command", "map_command", "track_command",
           "vrep_files_command", "vrep_run_command"]


def add_lab_arguments(sub) -> None:
    """The ``drive``, ``track``, ``compare``, ``map``, ``vrep-files`` and ``vrep-run`` sub-commands."""
    drive = sub.add_parser("drive", help="drive a square by wheel ticks through SimNode")
    drive.add_argument("--scene", default="basic")
    drive.add_argument("--seed", type=int, default=0)
    drive.add_argument("--side", type=float, default=1.0, help="side of the square, metres")

    track = sub.add_parser("track", help="write a new lab track made from a seed")
    track.add_argument("challenge", choices=("qualify1", "qualify2", "lite", "advanced"))
    track.add_argument("--seed", type=int, required=True)
    track.add_argument("--name", help="scene name (default <challenge>_seed<N>)")
    track.add_argument("-o", "--output", default="-", help="file to write (default: standard output)")

    # V-REP legacy modules (rob1a_vrep): one block.
    vrep_files = sub.add_parser("vrep-files", help="copy the legacy vrep.py / sim.py modules into a folder")
    vrep_files.add_argument("dir", help="folder to copy them into (created if missing)")
    vrep_run = sub.add_parser("vrep-run", help="run a V-REP program by hand: python lab.py with rob1a's vrep / sim "
                              "modules on its path (rob1a_vrep.run, docs/vrep.md)")
    vrep_run.add_argument("program", help="the program (lab.py), run unchanged on the wall clock")
    vrep_run.add_argument("args", nargs=argparse.REMAINDER, help="its own arguments")

    # rob1a compare: report 003's Table II over method x gain x seed (no ROS; rob1a_bringup.labs.compare)
    comp = sub.add_parser("compare", help="report 003's Table II: wall-follow variants method x gain x seed")
    comp.add_argument("--scene", default="p3dx_table2", help="scene name or file (default p3dx_table2)")
    comp.add_argument("--methods", default="min,weighted", help="sensing methods (default min,weighted)")
    comp.add_argument("--gains", help="speed gains per method, e.g. 'min:1.3,1.6;weighted:6.1,7.5' (the default)")
    comp.add_argument("--seeds", default="1", help="seeds of the random turn and direction, e.g. 1,2,5-7")
    comp.add_argument("--direction", choices=("seeded", "cw", "ccw"), default="cw", help="default cw, as the report")
    comp.add_argument("--sim-seed", type=int, default=1, help="the simulator's seed (sonar noise)")
    comp.add_argument("--jobs", type=int, default=1, help="runs at a time")
    comp.add_argument("-o", "--out", default="compare", help="folder for table.csv, table.md, traces.png, scenarios/")

    # rob1a map: report 001's mapping run without ROS (rob1a_bringup.labs.mapping)
    map_help = ("report 001 without ROS: run a scenario, map its sonar hits (CSV, scatter plot, occupancy grid "
                "PNG, score against the scene's true walls)")
    mapping = sub.add_parser("map", help=map_help, description=map_help)
    mapping.add_argument("--scene", default="p3dx_room", help="scene name or file (default p3dx_room)")
    mapping.add_argument("--scenario", default="p3dx_subsumption", help="scenario (default p3dx_subsumption)")
    mapping.add_argument("--seed", type=int, default=1, help="seed of every random draw (default 1)")
    mapping.add_argument("--every", type=int, default=4, help="map every N-th control tick (default 4: 0.2 s)")
    mapping.add_argument("--max-time", type=float, default=600.0, help="sim seconds before the run is stopped")
    mapping.add_argument("-o", "--out", default="map", help="folder for hits.csv, hits.png, grid.png, map.json")


def drive_command(args: argparse.Namespace) -> int:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from rob1a_bringup.run.engine import pick_domain_id
    from rob1a_bringup.labs.square_driver import SquareDriver
    from rob1a_interfaces.errors import Rob1aError
    from rob1a_interfaces.ros.entry import events_executor
    from rob1a_sim.node import SimNode

    context = Context()
    rclpy.init(args=[], context=context, domain_id=pick_domain_id())
    try:
        try:
            sim = SimNode(context=context, parameter_overrides=[
                Parameter("scene", value=args.scene), Parameter("robot", value="rob1a"),
                Parameter("seed", value=args.seed), Parameter("mode", value="fast"),
                Parameter("lockstep", value=True)])
        except (ValueError, Rob1aError) as exc:
            print(f"rob1a drive: error: {exc}", file=sys.stderr)
            return 2
        driver = SquareDriver(context=context, side=args.side, robot=sim.sim.robot)
        executor = events_executor(context=context)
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
        executor.shutdown()
        sim.destroy_node()
        driver.destroy_node()
        return 0 if driver.done else 1
    finally:
        rclpy.try_shutdown(context=context)


def track_command(args: argparse.Namespace) -> int:
    import yaml

    from rob1a_sim import TrackError, generate_track

    from rob1a_bringup.run.seeds import SeedError, check_seed

    try:
        data = generate_track(args.challenge, check_seed(args.seed), name=args.name)
    except (SeedError, TrackError) as exc:
        print(f"rob1a track: error: {exc}", file=sys.stderr)
        return 2
    text = (f"# {data['name']}: generated by `rob1a track {args.challenge} --seed {args.seed}` (rob1a_sim.tracks).\n"
            "# Regenerate instead of editing by hand; the generator checks the track.\n")
    text += yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
    if args.output == "-":
        sys.stdout.write(text)
    else:
        try:
            Path(args.output).write_text(text)
        except OSError as exc:
            print(f"rob1a track: error: cannot write {args.output}: {exc.strerror}", file=sys.stderr)
            return 2
        print(f"wrote {args.output}: {data['description']}, {len(data['waypoints'])} waypoints")
    return 0


def compare_command(args: argparse.Namespace) -> int:
    """``rob1a compare``: the table on stdout; exit 0 when every loop closed without a wall contact."""
    from rob1a_bringup.labs.compare import compare, parse_gains, variants_from
    from rob1a_bringup.run.seeds import parse_seed_range
    from rob1a_interfaces.errors import Rob1aError

    try:
        seeds = parse_seed_range(args.seeds)
        variants = variants_from([m.strip() for m in args.methods.split(",") if m.strip()], parse_gains(args.gains),
                                 seeds, None if args.direction == "seeded" else args.direction)
        rows = compare(variants, args.out, scene=args.scene, sim_seed=args.sim_seed, jobs=args.jobs)
    except Rob1aError as exc:
        print(f"rob1a compare: error: {exc}", file=sys.stderr)
        return 2
    print((Path(args.out) / "table.md").read_text(), end="")
    print()
    print((Path(args.out) / "table_ii.md").read_text(), end="")
    print(f"wrote {args.out}/table.csv, table.md, table_ii.md, traces.png and {len(rows)} scenario files in "
          f"{args.out}/scenarios")
    return 0 if all(r.closed and r.values["collisions"] == 0 for r in rows) else 1


def map_command(args: argparse.Namespace) -> int:
    """``rob1a map``: exit 0 when the scenario succeeded, 1 when not, 2 on bad input."""
    from rob1a_bringup.labs.mapping import MapRunError, map_run
    from rob1a_bringup.run.seeds import check_seed
    from rob1a_interfaces.errors import Rob1aError

    try:
        check_seed(args.seed)
        if args.every < 1:
            raise MapRunError(f"--every must be >= 1 (every N-th control tick), got {args.every}")
        if not math.isfinite(args.max_time) or args.max_time <= 0:
            raise MapRunError(f"--max-time must be a positive number of sim seconds, got {args.max_time}")
        figures = map_run(args.scene, args.scenario, args.out, seed=args.seed, every=args.every,
                          max_time=args.max_time)
    except Rob1aError as exc:
        print(f"rob1a map: error: {exc}", file=sys.stderr)
        return 2
    print(f"{figures['result']}: {figures['reason']}; {figures['collisions']} collisions; {figures['hits']} hits; "
          f"walls found {figures['walls_found']:.1%}, free marked free {figures['free_marked_free']:.1%}; "
          f"wrote {args.out}/hits.csv, hits.png, grid.png, map.json")
    return 0 if figures["result"] == "succeeded" else 1


def vrep_run_command(args: argparse.Namespace) -> int:
    """``rob1a vrep-run lab.py [ARGS]``: the program's own exit code (rob1a_vrep.run)."""
    from rob1a_vrep.run import main as vrep_run_main

    return vrep_run_main([args.program, *args.args], prog="rob1a vrep-run")


def vrep_files_command(args: argparse.Namespace) -> int:
    """``rob1a vrep-files DIR``: copy the legacy modules; their paths on stdout."""
    from rob1a_interfaces.errors import Rob1aError
    from rob1a_vrep.files import copy_legacy_files

    try:
        print("\n".join(str(p) for p in copy_legacy_files(args.dir)))
    except (Rob1aError, OSError) as exc:
        print(f"rob1a vrep-files: error: {exc}", file=sys.stderr)
        return 2
    return 0
