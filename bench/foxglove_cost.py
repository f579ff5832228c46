"""What ``rob1a run --foxglove`` costs a fast lockstep run, side by side in one run.

Each round runs one fast lab run per variant, each in a fresh process of this checkout,
alternating (as bench/versus.py does), and takes the running real-time factor (wall) and
the sim seconds per CPU second of the run's process (every thread, the SDK server's
included: the figure to compare):

- ``off``: no server (``rob1a run``);
- ``tap``: the server fed by the recorder's tap (``rob1a run --foxglove``), no client;
- ``tap+client``: the same, with a client (another process) subscribed to every topic,
  reading everything;
- ``dds+client``: the server fed by a relay node with a second DDS subscription per topic
  (the way ``rob1a foxglove`` serves a stack in other processes), with the same client.

The median of each variant's per-round ratio to ``off`` is printed. Target: >= 0.90.

    python bench/foxglove_cost.py [--rounds 4] [--scene lite1 --scenario lite]
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
_FIGURES = re.compile(r"^figures ([0-9.]+) ([0-9.]+)$", re.MULTILINE)
VARIANTS = ("off", "tap", "tap+client", "dds+client")

CLIENT = """
import asyncio, json, sys
import aiohttp
async def main(url):
    async with aiohttp.ClientSession() as s:
        async with s.ws_connect(url, protocols=["foxglove.sdk.v1"], max_msg_size=0) as ws:
            print("connected", flush=True)
            n = 0
            new = []
            loop = asyncio.get_running_loop()
            last = loop.time()
            async for msg in ws:
                if msg.type == aiohttp.WSMsgType.TEXT:
                    data = json.loads(msg.data)
                    if data["op"] == "advertise":
                        new += [ch["id"] for ch in data["channels"]]
                # Subscribed a little after the advertisement, as Foxglove does: foxglove-sdk
                # may refuse a subscription sent the instant a channel was advertised.
                if new and loop.time() - last > 0.5:
                    subs = [{"id": n + k + 1, "channelId": c} for k, c in enumerate(new)]
                    n += len(new)
                    new = []
                    last = loop.time()
                    await ws.send_str(json.dumps({"op": "subscribe", "subscriptions": subs}))
asyncio.run(main(sys.argv[1]))
"""

DRIVER = """
import subprocess, sys, tempfile, time
from pathlib import Path
import os
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
from rob1a_bringup.controllers.scenario import ScenarioController
from rob1a_bringup.run.controller import PassiveRuntime
from rob1a_bringup.run.description import load_run_description
from rob1a_bringup.run.engine import RunSettings, execute_run
from rob1a_bringup.run.inputs import check_inputs, run_variables
variant = sys.argv[4]
server = client = None
with tempfile.TemporaryDirectory() as tmp:
    inputs = check_inputs(sys.argv[1], None, ScenarioController(sys.argv[2]))   # as bench/stack.py's fast_run
    variables = run_variables(inputs, seed=int(sys.argv[3]))
    settings = RunSettings(description=load_run_description("lab", variables), out_dir=Path(tmp) / "run",
                           controller=PassiveRuntime(), run_metadata={"scene": variables["scene"]})
    if variant != "off":
        from rob1a_bringup.foxglove.server import FoxgloveServer
        server = FoxgloveServer(port=0)
        if variant.startswith("tap"):
            from rob1a_bringup.foxglove.tap import RecorderRelay
            settings.recording_taps = (RecorderRelay(server),)
        else:
            from rob1a_bringup.foxglove.relay import TopicRelayNode
            def attach(context, executor):
                node = TopicRelayNode(server, context=context)
                executor.add_node(node)
                return lambda: (executor.remove_node(node), node.destroy_node())
            settings.attach = attach
        if variant.endswith("client"):
            client = subprocess.Popen([sys.executable, "-c", sys.argv[5], server.url], stdout=subprocess.PIPE, text=True)
            assert client.stdout.readline().startswith("connected")
    cpu = time.process_time()
    outcome = execute_run(settings)
    cpu = time.process_time() - cpu
if client is not None:
    client.kill()
if server is not None:
    server.stop()
assert outcome.result == "succeeded", outcome.reason
rtf = outcome.running_real_time_factor or outcome.sim_time / outcome.wall_time
print("figures", rtf, outcome.sim_time / cpu)
"""


def one_round(variant: str, scene: str, scenario: str, seed: int) -> tuple[float, float]:
    """(running real-time factor, sim seconds per CPU second) of one run of ``variant``."""
    python = HERE / ".venv" / "bin" / "python"
    result = subprocess.run([str(python if python.exists() else sys.executable), "-c", DRIVER, scene, scenario,
                             str(seed), variant, CLIENT], cwd=HERE, capture_output=True, text=True, timeout=900)
    match = _FIGURES.search(result.stdout)
    if result.returncode != 0 or match is None:
        raise SystemExit(f"the {variant} run failed: {result.stderr[-800:] or result.stdout[-800:]}")
    return float(match.group(1)), float(match.group(2))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--scene", default="lite1")
    parser.add_argument("--scenario", default="lite")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    sides: dict[str, list[tuple[float, float]]] = {v: [] for v in VARIANTS}
    for _ in range(args.rounds):
        for variant in VARIANTS:
            sides[variant].append(one_round(variant, args.scene, args.scenario, args.seed))
    print(f"rob1a run --foxglove, fast lockstep, one process ({args.scenario} on {args.scene}, seed {args.seed}; "
          f"{args.rounds} rounds alternating):")
    for k, figure in enumerate(("running real-time factor (wall)", "sim seconds per CPU second")):
        print(f"  {figure}:")
        for variant in VARIANTS:
            values = [v[k] for v in sides[variant]]
            ratios = [a[k] / b[k] for a, b in zip(sides[variant], sides["off"])]
            print(f"    {variant:11s} median {statistics.median(values):6.1f}x  [{', '.join(f'{v:.1f}' for v in values)}]"
                  + ("" if variant == "off" else f"  against off: median ratio {statistics.median(ratios):.2f} "
                     f"[{', '.join(f'{r:.2f}' for r in ratios)}]"))


if __name__ == "__main__":
    main()
