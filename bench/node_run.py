"""A learner's node against the reference controller, on one track, in one batch.

Runs lite1 (seed 1) three ways, one after the other, each a ``rob1a run`` in its own
process: the reference control node (``--scenario lite``), the documented node
``docs/examples/lite_node.py`` in the runner's process (``--node``: its own context and
thread) and in its own process (``--node-cmd``). Prints each run's real-time factor
(running, and with start-up) and marks, and the ratios to the reference measured here.

    python bench/node_run.py [--scene lite1] [--seed 1]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "lite_node.py"


def run(out: Path, *args: str) -> dict:
    subprocess.run([sys.executable, "-m", "rob1a_bringup.cli", "run", "--quiet", "-o", str(out), *args],
                   check=False, capture_output=True)
    return json.loads((out / "summary.json").read_text())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="lite1")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    common = ["--scene", args.scene, "--seed", str(args.seed), "--max-time", "300"]
    with tempfile.TemporaryDirectory() as tmp:
        runs = {
            "reference control node": run(Path(tmp) / "ref", *common, "--scenario", "lite"),
            "--node (one process)": run(Path(tmp) / "node", *common, "--node", f"{EXAMPLE}:LiteNode"),
            "--node-cmd (own process)": run(Path(tmp) / "cmd", *common, "--node-cmd", f"python {EXAMPLE}"),
        }
    ref = runs["reference control node"]["real_time_factor"] or float("nan")
    print(f"{args.scene} seed {args.seed}")
    for name, s in runs.items():
        rtf = s["real_time_factor"] or float("nan")
        print(f"  {name:26s} {s['result']:10s} {s['score']:.2f}/{s['points']:g}  sim {s['sim_time_s']:6.2f} s  "
              f"rtf {rtf:6.1f}x running ({s['real_time_factor_with_startup']:5.1f}x with start-up)  "
              f"{rtf / ref:4.2f} of the reference")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
