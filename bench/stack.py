"""The whole stack (sim + filters + control + recording) against its targets.

1. Fast lockstep, one process: the real-time factor of a lab run, the number of message
   deliveries per tick (messages x subscribers, from the run's own bag and graph), the
   cost of one delivery on this machine measured in the same process (a ping-pong chain
   through the same EventsExecutor, as the lockstep is a chain), the ceiling that cost
   implies (tick period / (deliveries per tick x cost)) and the ratio of the two.
   The stack's nodes take their per-tick messages as serialized bytes, so the cost is
   measured both ways: typed (rclpy builds a Python message) and raw (bytes in, bytes
   out, as the nodes do). The share is given against the raw ceiling, the higher one.
   This machine's speed wanders within seconds, and the wandering only ever slows
   things down, so each figure is taken ``--rounds`` times (5; a whole run, then one
   chain each way) and each side's best is compared: the fastest run against the
   cheapest delivery, i.e. the highest ceiling (the ``timeit`` rule: the minimum is the
   estimate, the rest is noise). The median of the rounds' own shares is printed too.
   Targets: >= 30x real time and >= 50 % of the ceiling. ``--ab``: instead, what each speed
   layer (rob1a_interfaces.speed_layers) buys, each switched off in turn.
2. Memory: peak resident set size of this process after the run. Target: < 300 MB.
3. Realtime, one process per node: the wall-clock period of the control loop seen from
   outside (cmd_vel arrivals in this process over DDS) at 20 Hz. Target: p99 error < 2 ms.

    python bench/stack.py [--scene lite1 --scenario lite] [--rounds 5] [--realtime-seconds 20]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def fast_run(scene: str, scenario: str, seed: int, out: Path, overrides: list[str] | tuple[str, ...] = ()):
    """One fast lab run; ``overrides``: ``node.param=value`` texts (as ``rob1a run -p``)."""
    from rob1a_bringup.controllers.scenario import ScenarioController
    from rob1a_bringup.run.controller import PassiveRuntime
    from rob1a_bringup.run.description import load_run_description, parse_override
    from rob1a_bringup.run.engine import RunSettings, execute_run
    from rob1a_bringup.run.inputs import check_inputs, run_variables

    inputs = check_inputs(scene, None, ScenarioController(scenario))
    variables = run_variables(inputs, seed=seed)
    params: dict[str, dict] = {}
    for text in overrides:
        node, name, value = parse_override(text)
        params.setdefault(node, {})[name] = value
    description = load_run_description("lab", variables, params)
    outcome = execute_run(RunSettings(description=description, out_dir=out, controller=PassiveRuntime(),
                                      run_metadata={"scene": variables["scene"]}))
    return outcome


def deliveries_per_tick(outcome) -> tuple[float, int]:
    from rob1a_recording import read_bag_info

    info = read_bag_info(outcome.bag)
    counts = {t.name: t.message_count for t in info.topics}
    ticks = counts.get("/lockstep/tick", 0)
    # Every message recorded was delivered to each of its subscribers (the recorder included).
    deliveries = sum(count * max(1, outcome.subscribers.get(topic, 1)) for topic, count in counts.items())
    return deliveries / max(1, ticks), ticks


def delivery_cost(n: int = 8000, *, raw: bool = False) -> float:
    """Seconds per message delivery in a ping-pong chain between two nodes (EventsExecutor);
    ``raw``: the subscriptions take serialized bytes and pass them on."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from std_msgs.msg import Header

    from rob1a_interfaces.ros import qos
    from rob1a_interfaces.ros.spinning import SpinSlices

    from rob1a_interfaces.ros.domain import process_domain

    context = Context()
    rclpy.init(args=[], context=context, domain_id=process_domain(use_exported=False).domain_id)
    try:
        a = Node("bench_ping", context=context)
        b = Node("bench_pong", context=context)
        ping_pub = a.create_publisher(Header, "bench/ping", qos.LOCKSTEP)
        pong_pub = b.create_publisher(Header, "bench/pong", qos.LOCKSTEP)
        state = {"left": n}

        def on_ping(msg):
            pong_pub.publish(msg)

        def on_pong(msg):
            state["left"] -= 1
            if state["left"] > 0:
                ping_pub.publish(msg)

        b.create_subscription(Header, "bench/ping", on_ping, qos.LOCKSTEP, raw=raw)
        a.create_subscription(Header, "bench/pong", on_pong, qos.LOCKSTEP, raw=raw)
        executor = EventsExecutor(context=context)
        executor.add_node(a)
        executor.add_node(b)
        deadline = time.monotonic() + 5
        while (a.count_subscribers("bench/ping") == 0 or b.count_subscribers("bench/pong") == 0) \
                and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        msg = Header(frame_id="12 /sonar/front /sonar/back /heading /wheel_ticks")
        # Spun as the run loop spins (rob1a_interfaces.ros.spinning): in slices, not one
        # spin_once per callback, so the ceiling is the one the stack itself runs against.
        slices = SpinSlices(executor, a, 0.1)
        start = time.perf_counter()
        ping_pub.publish(msg)
        while state["left"] > 0:
            slices.spin(0.1)
        elapsed = time.perf_counter() - start
        executor.shutdown()
        a.destroy_node()
        b.destroy_node()
        return elapsed / (2 * n)
    finally:
        rclpy.try_shutdown(context=context)


def realtime_period_errors(scene: str, scenario: str, seconds: float, out: Path) -> list[float]:
    """Wall-clock intervals between cmd_vel messages of a realtime run across processes."""
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node

    from rob1a_interfaces.ros import qos

    from rob1a_interfaces.ros.domain import process_domain

    claim = process_domain(use_exported=False)   # held here; the run below uses it, unclaimed
    domain = claim.domain_id
    env = claim.pass_to(dict(os.environ))
    cmd = [sys.executable, "-m", "rob1a_bringup.cli", "run", "--scene", scene, "--scenario", scenario,
           "--processes", "--mode", "realtime", "--max-time", str(seconds), "--quiet", "-o", str(out)]
    context = Context()
    rclpy.init(args=[], context=context, domain_id=domain)
    arrivals: list[float] = []
    try:
        probe = Node("bench_probe", context=context)
        probe.create_subscription(Twist, "cmd_vel", lambda m: arrivals.append(time.monotonic()), qos.COMMAND)
        executor = EventsExecutor(context=context)
        executor.add_node(probe)
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                pass_fds=() if claim.fd is None else (claim.fd,))
        while proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown()
        probe.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    intervals = [b - a for a, b in zip(arrivals, arrivals[1:])]
    # Leave out the start (processes discovering each other) and the very end.
    return [abs(i - 0.05) for i in intervals[20:-5]]


def control_loop_stats(out: Path) -> dict:
    """The control node's own loop statistics from the run's summary."""
    import json

    return json.loads((out / "summary.json").read_text()).get("control_loop", {})


def percentile(values: list[float], q: float) -> float:
    values = sorted(values)
    if not values:
        return float("nan")
    k = min(len(values) - 1, max(0, round(q / 100 * (len(values) - 1))))
    return values[k]


def ab_layers(scene: str, scenario: str, seed: int, rounds: int, out: Path) -> None:
    """Each speed layer of rob1a_interfaces.speed_layers switched off in turn, rounds
    interleaved: the running real-time factor of each variant (best and median of the
    rounds) and what each layer buys against the run with every layer on."""
    from rob1a_interfaces import speed_layers

    variants = [("every layer on", set())] + [(f"without {name}", {name}) for name in speed_layers.LAYERS] + [
        ("every layer off", set(speed_layers.LAYERS))]
    results: dict[str, list[float]] = {label: [] for label, _ in variants}
    for k in range(rounds):
        for label, off in variants:
            speed_layers.DISABLED.clear()
            speed_layers.DISABLED.update(off)
            outcome = fast_run(scene, scenario, seed, out / f"ab{k}-{len(results[label])}-{label.replace(' ', '_')}")
            results[label].append(outcome.running_real_time_factor or outcome.sim_time / outcome.wall_time)
    speed_layers.DISABLED.clear()
    best_all = max(results["every layer on"])
    print(f"speed layers A/B ({scenario} on {scene}, seed {seed}; {rounds} rounds interleaved; running RTF):")
    for label, _ in variants:
        values = sorted(results[label])
        gain = best_all / values[-1] - 1.0
        print(f"  {label:26s} best {values[-1]:6.1f}x  median {values[len(values) // 2]:6.1f}x  "
              + ("" if label == "every layer on" else f"(every layer on is {100 * gain:+.0f} % faster)"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scene", default="lite1")
    parser.add_argument("--scenario", default="lite")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=5, help="fast runs, each with its cost measurement")
    parser.add_argument("--realtime-seconds", type=float, default=40.0,
                        help="max sim time of the realtime run (0: no realtime run)")
    parser.add_argument("--realtime-scene", default="basic")
    parser.add_argument("--realtime-scenario", default="square")
    parser.add_argument("--ab", action="store_true", help="measure what each speed layer buys, then stop")
    args = parser.parse_args()
    if args.ab:
        with tempfile.TemporaryDirectory() as tmp:
            ab_layers(args.scene, args.scenario, args.seed, args.rounds, Path(tmp))
        return
    with tempfile.TemporaryDirectory() as tmp:
        # This machine's speed wanders from second to second: each round is one whole run
        # and, right after it, one ping-pong chain each way, so a round's share compares
        # figures taken together; the medians of the rounds are reported.
        rounds = []
        for k in range(args.rounds):
            outcome = fast_run(args.scene, args.scenario, args.seed, Path(tmp) / f"fast{k}")
            rtf = outcome.running_real_time_factor or outcome.sim_time / outcome.wall_time
            per_tick, ticks = deliveries_per_tick(outcome)
            rounds.append((rtf, outcome, per_tick, ticks, delivery_cost(raw=True), delivery_cost()))
        tick = 0.05
        shares = sorted(rtf * per_tick * cost / tick for rtf, _, per_tick, _, cost, _ in rounds)
        rtfs = sorted(r[0] for r in rounds)
        costs = sorted(r[4] for r in rounds)
        typed_costs = sorted(r[5] for r in rounds)
        mid = len(rounds) // 2
        rtf, cost, typed_cost = rtfs[-1], costs[0], typed_costs[0]   # each side's best
        _, outcome, per_tick, ticks, _, _ = max(rounds, key=lambda r: r[0])
        whole = outcome.sim_time / outcome.wall_time
        ceiling = tick / (per_tick * cost)
        typed_ceiling = tick / (per_tick * typed_cost)
        ratio = rtf / ceiling
        rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"whole stack, fast lockstep, one process ({args.scenario} on {args.scene}, seed {args.seed}; "
              f"{len(rounds)} rounds, each side's best, all rounds in brackets):")
        print(f"  result                {outcome.result} ({outcome.reason})")
        print(f"  sim / wall            {outcome.sim_time:.2f} s / {outcome.wall_time:.2f} s (the fastest run)")
        print(f"  real-time factor      {rtf:.1f}x [{rtfs[0]:.1f}-{rtfs[-1]:.1f}] from the first tick to the result "
              f"(target >= 30x: {'meets' if rtf >= 30 else 'MISSES'}); {whole:.1f}x with start-up and shutdown")
        print(f"  deliveries per tick   {per_tick:.1f}  ({ticks} ticks, messages x subscribers)")
        print(f"  cost per delivery     {cost * 1e6:.1f} us raw [{costs[0] * 1e6:.1f}-{costs[-1] * 1e6:.1f}], "
              f"{typed_cost * 1e6:.1f} us typed [{typed_costs[0] * 1e6:.1f}-{typed_costs[-1] * 1e6:.1f}]  "
              f"(ping-pong chains, EventsExecutor, same process)")
        print(f"  ceiling               {ceiling:.1f}x real time with raw deliveries "
              f"({typed_ceiling:.1f}x with typed ones)")
        print(f"  share of the ceiling  {100 * ratio:.0f} % of the raw ceiling  (target >= 50 %: "
              f"{'meets' if ratio >= 0.5 else 'MISSES'}); {100 * rtf / typed_ceiling:.0f} % of the typed one; "
              f"the rounds' own shares {100 * shares[mid]:.0f} % median [{100 * shares[0]:.0f}-{100 * shares[-1]:.0f}]")
        print(f"  peak memory           {rss_mb:.0f} MB resident  (target < 300 MB: "
              f"{'meets' if rss_mb < 300 else 'MISSES'})")
        if args.realtime_seconds <= 0:
            return
        errors = realtime_period_errors(args.realtime_scene, args.realtime_scenario, args.realtime_seconds,
                                        Path(tmp) / "realtime")
        loop = control_loop_stats(Path(tmp) / "realtime")
        print(f"realtime, one process per node, 20 Hz control ({args.realtime_scenario} on {args.realtime_scene}, "
              f"{args.realtime_seconds:g} s):")
        if loop:
            p99 = loop["period_error_p99_s"] * 1000
            print(f"  period error (control node's own loop, {loop['iterations']} iterations): "
                  f"p50 {loop['period_error_p50_s'] * 1000:.2f} ms, p99 {p99:.2f} ms, "
                  f"max {loop['period_error_max_s'] * 1000:.2f} ms  (target p99 < 2 ms: "
                  f"{'meets' if p99 < 2 else 'MISSES'})")
        p50, p99 = percentile(errors, 50) * 1000, percentile(errors, 99) * 1000
        print(f"  cmd_vel seen from another process ({len(errors)} periods, DDS latency included): "
              f"p50 {p50:.2f} ms, p99 {p99:.2f} ms, max {max(errors, default=0) * 1000:.2f} ms")


if __name__ == "__main__":
    main()
