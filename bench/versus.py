"""This checkout's whole stack against another checkout's, side by side in one run.

Each round runs ``bench/stack.py --rounds 1 --realtime-seconds 0`` once in each checkout
(each with its own virtual environment's Python), alternating, and reads the running
real-time factor it prints; the best and the median of each side are compared (the
machine's speed wanders from minute to minute, and only ever downwards).

    python bench/versus.py --other /path/to/old/checkout [--rounds 5] [--scene lite1 --scenario lite]
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
_RTF = re.compile(r"real-time factor\s+([0-9.]+)x")


def one_round(checkout: Path, scene: str, scenario: str, seed: int) -> float:
    python = checkout / ".venv" / "bin" / "python"
    result = subprocess.run([str(python if python.exists() else sys.executable), "bench/stack.py", "--rounds", "1",
                             "--realtime-seconds", "0", "--scene", scene, "--scenario", scenario,
                             "--seed", str(seed)], cwd=checkout, capture_output=True, text=True, timeout=900)
    match = _RTF.search(result.stdout)
    if result.returncode != 0 or match is None:
        raise SystemExit(f"bench/stack.py failed in {checkout}: {result.stderr[-500:] or result.stdout[-500:]}")
    return float(match.group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--other", type=Path, required=True, help="the other checkout (with its .venv)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--scene", default="lite1")
    parser.add_argument("--scenario", default="lite")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    sides: dict[str, list[float]] = {"this": [], "other": []}
    for _ in range(args.rounds):
        sides["this"].append(one_round(HERE, args.scene, args.scenario, args.seed))
        sides["other"].append(one_round(args.other.resolve(), args.scene, args.scenario, args.seed))
    print(f"whole stack, fast lockstep, one process ({args.scenario} on {args.scene}, seed {args.seed}; "
          f"{args.rounds} rounds alternating; running real-time factor):")
    for name, label in (("this", f"this checkout ({HERE})"), ("other", f"other ({args.other})")):
        values = sides[name]
        print(f"  {label:60s} best {max(values):6.1f}x  median {statistics.median(values):6.1f}x  "
              f"[{', '.join(f'{v:.1f}' for v in values)}]")
    print(f"  best against best: this is {100 * (max(sides['this']) / max(sides['other']) - 1):+.0f} %")


if __name__ == "__main__":
    main()
