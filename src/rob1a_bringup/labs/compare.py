"""``rob1a compare``: report 003's Table II over a matrix of wall-follow variants.

Each variant is report 003's scenario (turn a random number of degrees, move until a wall
is within 0.23 m, follow the wall clockwise or counter-clockwise for one loop, stop) with
one method, one speed gain and one seed. Both of the report's followers steer alike: the
distance is the nearest of the 8 front sonars, and the wheels are biased by the square
root of its error to the 0.23 m set point (the ``sqrt`` controller). They differ in the
speed only: ``min`` drives at gain x that nearest reading, ``weighted`` at gain x Table
I's weighted sum of the 8 front readings (each capped at the 1 m range), in m/s, capped
at the P3-DX's top speed as the report capped at its datasheet's. The one addition to the
report's follower is the corner spin (``corner_turn``): without it the P3-DX's long body
touches the walls at inside corners here. The seed draws the turn (-180..180 deg) and,
unless the direction is given, the direction, as the report's ``random.randint`` and
``random.choice`` did. Every variant is written as a scenario file into the output folder
(``rob1a run --scene <scene> --scenario <file>`` runs it again) and run through the
no-ROS harness (:mod:`rob1a_bringup.labs.sweep`). The output folder gets:

- ``table.csv`` and ``table.md``: one row per variant: loop time, average speed, distance,
  navigation error, collisions, how close the loop closed (ground truth) and the result;
- ``table_ii.md``: Table II side by side with the report's figures (:data:`REPORT_TABLE_II`):
  per row (method and setting, averaged over the seeds) and column the report's value,
  rob1a's and their ratio.

The navigation error is the report's "navigational distance difference error": each
control cycle added |nearest front reading - 0.23 m| in metres (printed with a "cm"
label), so the figure is a sum over cycles, not a distance, and grows with the cycle rate.
Here ``navigation_error`` is that sum at the report's cycle rate (:data:`REPORT_CYCLE_HZ`,
the ~208 Hz its client loop ran at): ``REPORT_CYCLE_HZ`` x the time integral of the
error; ``navigation_error_cm`` is the wall-follow task's own sum over rob1a's 20 Hz ticks
(in cm), and ``mean_error_cm`` the mean error per tick.
- ``traces.png``: the ground-truth paths of all variants over the arena's walls;
- ``scenarios/<variant>.yaml``.
"""

from __future__ import annotations

import csv
import math
import random
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

from rob1a_bringup.labs.sweep import run_once, stack_settings
from rob1a_interfaces.errors import Rob1aError
from rob1a_sim import Scene, load_robot, load_scene

__all__ = ["CompareError", "CompareRow", "DEFAULT_GAINS", "DEFAULT_SCENE", "LoopVariant", "REPORT_CYCLE_HZ",
           "REPORT_TABLE_II", "TABLE_I_WEIGHTS", "compare", "loop_scenario", "plot_traces", "side_by_side",
           "write_table"]

DEFAULT_SCENE = "p3dx_table2"
"""The arena of Table II's scale (an 88.5 m loop with the report's three corner kinds)."""

TABLE_I_WEIGHTS: dict[str, float] = {
    "s0": 0.75, "s1": 0.55, "s2": 0.5, "s3": 0.25, "s4": 0.25, "s5": 0.5, "s6": 0.55, "s7": 0.75,
}
"""Report 003's Table I: degrees that become the weights (x pi / 180) of the 8 front sonars."""

DEFAULT_GAINS: dict[str, tuple[float, float]] = {"min": (1.3, 1.6), "weighted": (6.1, 7.5)}
"""(slow, fast) speed gains per method, report 003's Table II."""

REPORT_TABLE_II: dict[tuple[str, str], dict[str, float]] = {
    # Seed report 003 ("A Virtual Wall Following Robot"), Table II: min and multiple sensor results.
    ("min", "slow"): {"gain": 1.3, "time_s": 198.0, "speed_m_s": 0.45, "distance_m": 88.54, "error": 447.3},
    ("weighted", "slow"): {"gain": 6.1, "time_s": 187.93, "speed_m_s": 0.47, "distance_m": 88.54, "error": 400.21},
    ("min", "fast"): {"gain": 1.6, "time_s": 164.25, "speed_m_s": 0.56, "distance_m": 91.49, "error": 889.38},
    ("weighted", "fast"): {"gain": 7.5, "time_s": 155.0, "speed_m_s": 0.57, "distance_m": 89.07, "error": 420.85},
}
"""Report 003's Table II, per (method, setting); the report calls ``weighted`` "multiple"."""

REPORT_CYCLE_HZ = 208.0
"""Report 003's control cycles per second (its client loop with a 4 ms sleep)."""

STEER_KP = round(100.0 / 1.2, 2)
"""The ``sqrt`` controller's gain for the report's bare sqrt(error) in m/s (1.2 m/s = 100 %)."""

FRONT = ("s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7")
SET_POINT = 0.23       # report 003's minimum wall distance (m)
CLOSE_RADIUS = 0.07    # loop closed within 7 cm of the start ...
CLOSE_AFTER = 5.0      # ... after a 5 s delay
COLUMNS = ("variant", "method", "gain", "setting", "seed", "direction", "turn_deg", "result", "loop_time_s",
           "average_speed_m_s", "distance_m", "navigation_error", "navigation_error_cm", "mean_error_cm", "collisions", "loop_collisions", "loop_closure_m",
           "reason")


class CompareError(Rob1aError):
    """A compare request that cannot run (names the option and the value)."""


@dataclass(frozen=True)
class LoopVariant:
    """One cell of the matrix: method, gain, seed and (None = drawn from the seed) direction."""

    method: str
    gain: float
    seed: int
    direction: str | None = None
    setting: str = ""      # "slow" / "fast" when the gain is one of DEFAULT_GAINS

    def drawn(self) -> tuple[int, str]:
        """(turn degrees, direction) drawn from the seed, as report 003's Scenario.py did."""
        rng = random.Random(self.seed)
        degrees = rng.randint(-180, 180)
        direction = rng.choice(("cw", "ccw"))
        return degrees, self.direction or direction

    @property
    def name(self) -> str:
        return f"{self.method}-g{self.gain:g}-seed{self.seed}" + (f"-{self.direction}" if self.direction else "")


def _radians(weights: dict[str, float]) -> dict[str, float]:
    return {name: round(w / 180.0 * math.pi, 6) for name, w in weights.items()}


def loop_scenario(variant: LoopVariant) -> dict[str, Any]:
    """The scenario data (a YAML mapping) of one variant."""
    if variant.method not in DEFAULT_GAINS:
        raise CompareError(f"method must be one of {', '.join(DEFAULT_GAINS)}, got {variant.method!r}")
    degrees, direction = variant.drawn()
    side = "left" if direction == "cw" else "right"   # clockwise round the room: the wall is on the left
    speed_sonars: Any = list(FRONT) if variant.method == "min" else _radians(TABLE_I_WEIGHTS)
    return {
        "name": variant.name.replace(".", "_"),
        "description": (f"Report 003 loop: turn {degrees} deg, move to 0.23 m of a wall, follow it {direction} "
                        f"for one loop ({variant.method}, gain {variant.gain:g}), stop"),
        "robot": "p3dx",
        "period": 0.05,
        "max_collisions": 0,
        "tasks": [
            {"turn": {"by_deg": float(degrees), "speed": 15.0}},
            {"move": {"until_front": SET_POINT, "sensors": list(FRONT), "speed": 35.0, "safety_stop": 0.08}},
            {"wall_follow": {
                "side": side, "set_point": SET_POINT, "speed": 100.0, "speed_gain": float(variant.gain),
                "speed_sonars": speed_sonars, "speed_figure": variant.method, "clip_wheels": True,
                "controller": {"type": "sqrt", "kp": STEER_KP},
                "sensing": {"mode": "min", "sonars": list(FRONT)}, "corner_turn": 0.35, "corner_pivot": True,
                "until": {"back_at_start": {"radius": CLOSE_RADIUS, "after": CLOSE_AFTER, "using": "ground_truth"}},
                "timeout": 450.0,   # a 88.5 m loop at 0.3 m/s takes ~300 s
            }},
            "stop",
        ],
    }


@dataclass(frozen=True)
class CompareRow:
    """One row of Table II."""

    values: dict[str, Any]
    trace: tuple[tuple[float, float], ...]

    @property
    def closed(self) -> bool:
        closure = self.values.get("loop_closure_m")
        return self.values["result"] == "succeeded" and closure is not None and closure <= CLOSE_RADIUS


def _run_variant(variant: LoopVariant, scene_name: str, folder: str, sim_seed: int) -> CompareRow:
    scene = load_scene(scene_name)
    path = Path(folder) / "scenarios" / f"{variant.name}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    data = loop_scenario(variant)
    degrees, direction = variant.drawn()
    path.write_text(f"# rob1a compare: {variant.name} (turn {degrees} deg and direction {direction} drawn from "
                    f"seed {variant.seed})\n# rob1a run --scene {scene_name} --scenario {path}\n"
                    + yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    robot = load_robot("p3dx")
    trace: list = []
    settings = stack_settings("lab", sonars=robot.sonar_names)
    record = run_once(scene, path, sim_seed, settings, trace=trace)
    follow = next((t for t in record.tasks if t["kind"] == "wall_follow"), {})
    metrics = follow.get("metrics", {})
    summed_cm, loop_time = metrics.get("navigation_error_cm"), follow.get("duration_s")
    period = settings.period or float(data["period"])
    report_error = mean_cm = None
    if summed_cm is not None and loop_time:
        # sum over ticks x tick length = the time integral; x the report's cycle rate = its sum
        report_error = round(summed_cm / 100.0 * period * REPORT_CYCLE_HZ, 2)
        mean_cm = round(summed_cm * period / loop_time, 3)
    values = {
        "variant": variant.name, "method": variant.method, "gain": variant.gain, "setting": variant.setting,
        "seed": variant.seed, "direction": direction, "turn_deg": degrees,
        "result": record.final_result, "loop_time_s": follow.get("duration_s"),
        "average_speed_m_s": metrics.get("average_speed_m_s"), "distance_m": metrics.get("distance_m"),
        "navigation_error": report_error, "navigation_error_cm": summed_cm, "mean_error_cm": mean_cm,
        "collisions": record.collisions,
        "loop_closure_m": metrics.get("loop_closure_m"), "loop_collisions": metrics.get("collisions"),
        "reason": record.final_reason,
    }
    return CompareRow(values, tuple((p.x, p.y) for _, p, _, _ in trace[::4]))


def _run_star(args: tuple) -> CompareRow:
    return _run_variant(*args)


def compare(variants: Sequence[LoopVariant], folder: str | Path, *, scene: str = DEFAULT_SCENE,
            sim_seed: int = 1, jobs: int = 1) -> list[CompareRow]:
    """Run every variant on ``scene``; write the scenarios, the table and the trace plot to ``folder``."""
    folder = Path(folder)
    scene_data = load_scene(scene)    # fail early on a bad scene name
    folder.mkdir(parents=True, exist_ok=True)
    todo = [(v, scene, str(folder), sim_seed) for v in variants]
    if jobs <= 1:
        rows = [_run_star(t) for t in todo]
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            rows = list(pool.map(_run_star, todo))
    write_table(rows, folder)
    (folder / "table_ii.md").write_text(side_by_side(rows))
    plot_traces(scene_data, rows, folder / "traces.png")
    return rows


def _shown(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.4g}" if abs(value) < 1000 else f"{value:.1f}"
    return str(value)


def write_table(rows: Sequence[CompareRow], folder: str | Path) -> None:
    """``table.csv`` (every column) and ``table.md`` (Table II's columns and the closure)."""
    folder = Path(folder)
    with open(folder / "table.csv", "w", newline="") as out:
        writer = csv.DictWriter(out, fieldnames=list(COLUMNS))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row.values.get(k) for k in COLUMNS})
    shown = ("method", "gain", "setting", "seed", "direction", "loop_time_s", "average_speed_m_s", "distance_m",
             "navigation_error", "mean_error_cm", "collisions", "loop_closure_m", "result")
    heads = ("Method", "Gain", "Setting", "Seed", "Direction", "Time for one loop (s)", "Average speed (m/s)",
             "Distance (m)", "Navigation error (report's sum)", "Mean error (cm)", "Collisions", "Loop closed at (m)",
             "Result")
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for row in rows:
        lines.append("| " + " | ".join(_shown(row.values.get(k)) for k in shown) + " |")
    (folder / "table.md").write_text("\n".join(lines) + "\n")


SIDE_COLUMNS = (("Time taken (s)", "time_s", "loop_time_s"), ("Average speed (m/s)", "speed_m_s", "average_speed_m_s"),
                ("Distance (m)", "distance_m", "distance_m"), ("Navigation error", "error", "navigation_error"))


def side_by_side(rows: Sequence[CompareRow]) -> str:
    """Table II beside the report's: per row and column "report / rob1a / ratio" (rob1a / report).

    A row is a (method, setting) of :data:`REPORT_TABLE_II`; rob1a's value is the mean over
    the rows of that method at that setting's gain (over the seeds); a row none ran is left out.
    """
    heads = ["Method", "Gain"] + [title for title, _, _ in SIDE_COLUMNS]
    lines = ["Table II (report 003) beside rob1a: report / rob1a / ratio (rob1a / report)", "",
             "| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for (method, setting), report in REPORT_TABLE_II.items():
        ran = [r.values for r in rows if r.values["method"] == method and r.values["gain"] == report["gain"]]
        if not ran:
            continue
        cells = [f"{'multiple' if method == 'weighted' else method} ({setting})", f"{report['gain']:g}"]
        for _, key, ours in SIDE_COLUMNS:
            values = [v[ours] for v in ran if v.get(ours) is not None]
            if not values:
                cells.append(f"{report[key]:g} / - / -")
                continue
            mean = sum(values) / len(values)
            cells.append(f"{report[key]:g} / {mean:.4g} / {mean / report[key]:.2f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_traces(scene: Scene, rows: Sequence[CompareRow], path: str | Path) -> None:
    """The variants' ground-truth paths overlaid on the scene's walls (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 6))
    for wall in scene.walls:
        ax.plot([wall.a[0], wall.b[0]], [wall.a[1], wall.b[1]], color="black", linewidth=2.5)
    for row in rows:
        if row.trace:
            xs, ys = zip(*row.trace)
            ax.plot(xs, ys, linewidth=0.9, label=f"{row.values['variant']} ({_shown(row.values['loop_time_s'])} s)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{scene.name}: wall-follow loops (ground truth)")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def variants_from(methods: Sequence[str], gains: Mapping[str, Sequence[float]] | None, seeds: Sequence[int],
                  direction: str | None) -> list[LoopVariant]:
    """The matrix method x gain x seed (gains default to DEFAULT_GAINS, labelled slow / fast)."""
    out = []
    for method in methods:
        if method not in DEFAULT_GAINS:
            raise CompareError(f"--methods: unknown method {method!r} (known: {', '.join(DEFAULT_GAINS)})")
        for gain in (gains or {}).get(method, DEFAULT_GAINS[method]):
            if not gain > 0:
                raise CompareError(f"--gains: {method} gain must be > 0, got {gain!r}")
            defaults = DEFAULT_GAINS[method]
            setting = "slow" if gain == defaults[0] else "fast" if gain == defaults[1] else ""
            for seed in seeds:
                out.append(LoopVariant(method, float(gain), int(seed), direction, setting))
    return out


def parse_gains(text: str | None) -> dict[str, list[float]] | None:
    """``"min:1.3,1.6;weighted:6.1,7.5"`` -> {method: gains}."""
    if not text:
        return None
    out: dict[str, list[float]] = {}
    for part in text.split(";"):
        if not part.strip():
            continue
        method, sep, values = part.partition(":")
        if not sep:
            raise CompareError(f"--gains: expected method:g1,g2 (e.g. min:1.3,1.6), got {part!r}")
        try:
            out[method.strip()] = [float(v) for v in values.split(",") if v.strip()]
        except ValueError:
            raise CompareError(f"--gains: not a number in {part!r}") from None
    return out
