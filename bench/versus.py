"""This checkout's whole stack against another checkout's, side by side in one run.

Each round runs one fast lab run in a fresh process of each checkout (each with its own
virtual environment's Python, through that checkout's ``bench/stack.py:fast_run``),
alternating, and takes two figures from it:

- the running real-time factor (first tick to result, the run's own figure): wall time,
  which the machine's wandering speed moves by +-25 % from minute to minute;
- sim seconds per CPU second of the run's process (``time.process_time`` around the whole
  run, every thread): what a free core would give. Time the hypervisor takes away from the
  machine is not counted in it, so it wanders much less; it is the figure to compare.

The best and the median of each side are printed, and the median of the rounds' own
ratios (each round's two runs ran within seconds of each other).

    python bench/versus.py --other /path/to/old/checkout [--rounds 5] [--scene lite1 --scenario lite]

``--this-param`` / ``--other-param NODE.PARAM=VALUE`` override a node's parameter on one
side (as ``rob1a run -p``), so one checkout can run against itself with a feature off:

    python bench/versus.py --other . --other-param sim.markers=false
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

DRIVER = """
import sys, tempfile, time
from pathlib import Path
sys.path.insert(0, "bench")
from stack import fast_run
with tempfile.TemporaryDirectory() as tmp:
    cpu = time.process_time()
    extra = {"overrides": sys.argv[4:]} if sys.argv[4:] else {}
    outcome = fast_run(sys.argv[1], sys.argv[2], int(sys.argv[3]), Path(tmp) / "run", **extra)
    cpu = time.process_time() - cpu
assert outcome.result == "succeeded", outcome.reason
rtf = outcome.running_real_time_factor or outcome.sim_time / outcome.wall_time
print("figures", rtf, outcome.sim_time / cpu)
"""


def one_round(checkout: Path, scene: str, scenario: str, seed: int,
              params: list[str] | None = None) -> tuple[float, float]:
    """(running real-time factor, sim seconds per CPU second) of one run in ``checkout``
    (``params``: ``node.param=value`` overrides)."""
    python = checkout / ".venv" / "bin" / "python"
    result = subprocess.run([str(python if python.exists() else sys.executable), "-c", DRIVER, scene, scenario,
                             str(seed), *(params or [])], cwd=checkout, capture_output=True, text=True, timeout=900)
    match = _FIGURES.search(result.stdout)
    if result.returncode != 0 or match is None:
        raise SystemExit(f"the run failed in {checkout}: {result.stderr[-500:] or result.stdout[-500:]}")
    return float(match.group(1)), float(match.group(2))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--other", type=Path, required=True, help="the other checkout (with its .venv)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--scene", default="lite1")
    parser.add_argument("--scenario", default="lite")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--this-param", action="append", default=[], metavar="NODE.PARAM=VALUE",
                        help="a parameter override of this checkout's runs (repeatable)")
    parser.add_argument("--other-param", action="append", default=[], metavar="NODE.PARAM=VALUE",
                        help="a parameter override of the other checkout's runs (repeatable)")
    args = parser.parse_args()
    sides: dict[str, list[tuple[float, float]]] = {"this": [], "other": []}
    for _ in range(args.rounds):
        sides["this"].append(one_round(HERE, args.scene, args.scenario, args.seed, args.this_param))
        sides["other"].append(one_round(args.other.resolve(), args.scene, args.scenario, args.seed, args.other_param))
    print(f"whole stack, fast lockstep, one process ({args.scenario} on {args.scene}, seed {args.seed}; "
          f"{args.rounds} rounds alternating"
          + "".join(f"; {side}: {' '.join(p)}" for side, p in (("this", args.this_param), ("other", args.other_param))
                    if p) + "):")
    for k, figure in enumerate(("running real-time factor (wall)", "sim seconds per CPU second")):
        print(f"  {figure}:")
        for name, label in (("this", f"this checkout ({HERE})"), ("other", f"other ({args.other.resolve()})")):
            values = [v[k] for v in sides[name]]
            print(f"    {label:58s} best {max(values):6.1f}x  median {statistics.median(values):6.1f}x  "
                  f"[{', '.join(f'{v:.1f}' for v in values)}]")
        ratios = [a[k] / b[k] for a, b in zip(sides["this"], sides["other"])]
        best = max(v[k] for v in sides["this"]) / max(v[k] for v in sides["other"])
        print(f"    this against the other: best {100 * (best - 1):+.0f} %, median of the rounds' ratios "
              f"{100 * (statistics.median(ratios) - 1):+.0f} % [{', '.join(f'{r:.2f}' for r in ratios)}]")


if __name__ == "__main__":
    main()
