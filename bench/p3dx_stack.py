"""The P3-DX stack against the Rob1A stack, side by side in one invocation (issue 26).

The P3-DX stock stack is the P3-DX wall follower on p3dx_arena (``p3dx_wall_follow``,
the stock control node, as ``bench/vrep_api.py``'s reference); the Rob1A stack is the
lite scenario on lite1 (as ``bench/stack.py`` and ``bench/versus.py``). Both in fast
lockstep, one process, recorded. Each round runs one of each, alternating which goes
first, every run in a fresh process (``bench/versus.py``'s driver: ``stack.fast_run``),
and takes two figures from each:

- the running real-time factor (first tick to result, the run's own figure), which the
  machine's wandering speed moves a lot from minute to minute;
- sim seconds per CPU second of the run's process, which wanders much less.

Printed: each stack's best and median, the ratio of the bests (P3-DX / Rob1A) and the
median of the rounds' own ratios (each round's two runs ran within seconds of each
other). Target (DESIGN.md): the P3-DX stack >= 60 % of the Rob1A stack's real-time factor.

Then the floor the messages alone set (``--no-floor`` skips it): a P3-DX tick carries 14
sonar messages more than a Rob1A one (16 against 4 every other tick), and each of them is
published twice (``sonar/<name>`` by the sim, ``filtered/sonar/<name>`` by the filter node)
and received four times (the filter node, the control node, the recorder twice). Measured
in this process with the stack's QoS and executor, no Python work in the callbacks: the
cost of a publish without subscribers and of one reception (a publish to one, then two
subscriptions a builtin ``list.append`` takes, through the EventsExecutor in slices as the
run loop spins it). With the Rob1A stack's best tick time of this invocation, that gives
the highest ratio any P3-DX stack with these topics could reach on this machine.

    python bench/p3dx_stack.py [--rounds 5] [--seed 1] [--no-floor]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from versus import one_round

from rob1a_interfaces.ros.domain import process_domain

HERE = Path(__file__).resolve().parents[1]
STACKS = {"Rob1A (lite on lite1)": ("lite1", "lite"),
          "P3-DX (p3dx_wall_follow on p3dx_arena)": ("p3dx_arena", "p3dx_wall_follow")}
TARGET = 0.60
EXTRA_SONAR_MESSAGES = 16 - 4 / 2
"""Sonar messages a P3-DX tick carries more than a Rob1A tick (16 against 4 every 100 ms)."""
PUBLISHES, RECEPTIONS = 2, 4
"""Per sonar message: raw and filtered; received by filters, control and the recorder (both)."""


def message_costs(count: int = 400, topics: int = 16) -> tuple[float, float]:
    """(seconds per publish without subscribers, seconds per reception) of a raw
    ``sensor_msgs/Range`` with the stack's sensor QoS, each the best of 5 rounds."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Range

    from rob1a_interfaces.ros import qos
    from rob1a_interfaces.ros.spinning import SpinSlices

    context = Context()
    rclpy.init(args=[], context=context, domain_id=process_domain(use_exported=False).domain_id)
    try:
        source, sink = Node("bench_source", context=context), Node("bench_sink", context=context)
        executor = EventsExecutor(context=context)
        executor.add_node(source)
        executor.add_node(sink)
        inbox: list[bytes] = []
        sets = {}
        for readers in (0, 1, 2):
            pubs = [source.create_publisher(Range, f"bench/r{readers}/s{i}", qos.SENSOR) for i in range(topics)]
            for _ in range(readers):
                for i in range(topics):
                    sink.create_subscription(Range, f"bench/r{readers}/s{i}", inbox.append, qos.SENSOR, raw=True)
            sets[readers] = pubs
        slices = SpinSlices(executor, source, 0.1)
        deadline = time.monotonic() + 10
        while any(p.get_subscription_count() < r for r, pubs in sets.items() for p in pubs) \
                and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        data = serialize_message(Range(range=1.0))
        best = {readers: float("inf") for readers in sets}
        for _ in range(5):
            for readers, pubs in sets.items():
                inbox.clear()
                start = time.perf_counter()
                for _ in range(count):
                    for pub in pubs:
                        pub.publish(data)
                    slices.spin(0.0)
                while len(inbox) < readers * topics * count:
                    slices.spin(0.01)
                best[readers] = min(best[readers], (time.perf_counter() - start) / (count * topics))
        executor.shutdown()
        return best[0], min(best[1] - best[0], (best[2] - best[0]) / 2)
    finally:
        rclpy.try_shutdown(context=context)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--no-floor", action="store_true", help="skip the floor of the message costs")
    args = parser.parse_args()
    names = list(STACKS)
    figures: dict[str, list[tuple[float, float]]] = {name: [] for name in names}
    for k in range(args.rounds):
        # Alternate which stack goes first, so neither always meets the same moment of a round.
        for name in (names if k % 2 == 0 else names[::-1]):
            scene, scenario = STACKS[name]
            figures[name].append(one_round(HERE, scene, scenario, args.seed))
    rob1a, p3dx = (figures[name] for name in names)
    print(f"Rob1A and P3-DX stacks, fast lockstep, one process, recorded (seed {args.seed}; "
          f"{args.rounds} rounds alternating, a fresh process per run):")
    for k, figure in enumerate(("running real-time factor (wall)", "sim seconds per CPU second")):
        print(f"  {figure}:")
        for name in names:
            values = [v[k] for v in figures[name]]
            print(f"    {name:42s} best {max(values):6.1f}x  median {statistics.median(values):6.1f}x  "
                  f"[{', '.join(f'{v:.1f}' for v in values)}]")
        ratios = [p[k] / r[k] for p, r in zip(p3dx, rob1a)]
        best = max(v[k] for v in p3dx) / max(v[k] for v in rob1a)
        median = statistics.median(ratios)
        verdict = "" if k else f"  (target >= {100 * TARGET:.0f} %: {'meets' if median >= TARGET else 'MISSES'})"
        print(f"    P3-DX / Rob1A: best {100 * best:.0f} %, median of the rounds' ratios {100 * median:.0f} % "
              f"[{', '.join(f'{r:.2f}' for r in ratios)}]{verdict}")
    if args.no_floor:
        return
    publish, reception = message_costs()
    per_message = PUBLISHES * publish + RECEPTIONS * reception
    tick = 0.05 / max(v[0] for v in rob1a)   # the Rob1A stack's fastest wall seconds per tick
    extra = EXTRA_SONAR_MESSAGES * per_message
    print(f"the floor of the messages (this process, {PUBLISHES} publishes + {RECEPTIONS} receptions per sonar "
          f"message, {EXTRA_SONAR_MESSAGES:g} more a P3-DX tick, no Python work):")
    print(f"  publish {publish * 1e6:.1f} us, reception {reception * 1e6:.1f} us: {per_message * 1e6:.1f} us a "
          f"sonar message, {extra * 1e6:.0f} us a tick")
    print(f"  Rob1A tick {tick * 1e6:.0f} us (its best run): the P3-DX stack can reach at most "
          f"{100 * tick / (tick + extra):.0f} % of the Rob1A stack with these topics")


if __name__ == "__main__":
    main()
