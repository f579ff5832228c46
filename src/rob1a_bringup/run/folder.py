"""A run folder: run.log, summary.json and, from the bag, trajectory.csv and plot.png.

The CSV and the plot are rebuilt from the bag, the same way ``rob1a plot`` and ``rob1a bag
info`` do on any recorded bag; the bag is decoded once for all of them (:func:`recorded_run`).
"""

from __future__ import annotations

import json
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rob1a_bringup.run.engine import RunOutcome

__all__ = ["recorded_run", "write_run_folder"]


_recorded: dict[tuple, Any] = {}


def recorded_run(bag: Path):
    """The run in ``bag``, decoded (:func:`rob1a_recording.load_run`) once for the summary,
    the trajectory and the plot, which all read it (about a second for each 20 sim seconds
    of a P3-DX run). Kept while the bag's files stay as they are; raises BagError."""
    from rob1a_recording import load_run

    stats = sorted((f.name, f.stat()) for f in bag.iterdir() if f.is_file()) if bag.is_dir() else []
    key = (str(bag.resolve()), tuple((name, st.st_size, st.st_mtime_ns) for name, st in stats))
    run = _recorded.get(key)
    if run is None:
        run = load_run(bag)
        _recorded.clear()   # one run's at a time
        _recorded[key] = run
    return run


def write_run_folder(out: Path, outcome: RunOutcome, summary: dict[str, Any], *, plot: bool = True) -> list[str]:
    """run.log, summary.json, and from the bag trajectory.csv and plot.png (without ``plot``,
    no plot: the grader draws one only when asked), when it holds a trajectory (a run stopped
    at once may not); returns the names of the files written."""
    from rob1a_recording import BagError, plot_run, write_trajectory_csv

    out.mkdir(parents=True, exist_ok=True)
    lines = [f"# rob1a run log, written {datetime.now().isoformat(timespec='seconds')}",
             f"# {summary['scenario']} on {summary['scene']} with {summary['robot']}, seed {summary['seed']}, "
             f"{summary['layout']}, {summary['mode']}",
             f"# battery {summary['battery']}, compass bias {summary['compass_bias_deg']} deg"]
    lines += [f"{line.sim_time:9.2f} s  {line.text}" for line in outcome.log]
    lines.append(f"{outcome.sim_time:9.2f} s  end of run: {summary['result']}"
                 + (f" ({summary['reason']})" if summary["reason"] else ""))
    if summary["marks"]:
        lines.append(f"{outcome.sim_time:9.2f} s  marks: {summary['score']:.2f} / {summary['points']:g}")
    written = ["run.log", "summary.json"]
    run = None
    if outcome.bag is not None and outcome.bag.exists():
        try:
            run = recorded_run(outcome.bag)
        except BagError as exc:
            lines.append(f"{outcome.sim_time:9.2f} s  bag unreadable: {exc}")
        if run is not None and not run.truth:
            lines.append(f"{outcome.sim_time:9.2f} s  no trajectory recorded: no trajectory.csv, no plot.png")
            run = None
    (out / "run.log").write_text("\n".join(lines) + "\n")
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if run is not None and outcome.bag is not None:
        write_trajectory_csv(run, out / "trajectory.csv")
        written.append("trajectory.csv")
    if run is not None and outcome.bag is not None and plot:
        plot_run(run, out / "plot.png", title=f"{summary['scenario']} on {summary['scene']}, "
                 f"seed {summary['seed']}: {summary['result']}")
        written.append("plot.png")
    return written
