"""What a recorded run did, rebuilt from its bag alone: trajectory, summary, run log.

Reads only the topics it needs, through :mod:`rob1a_recording.bag_reader`
(``mcap`` + ``mcap_ros2`` decoding, independent of the writer). Times are sim seconds:
header stamps for ``ground_truth`` / ``odom``, log (receive) time for the rest.
"""

from __future__ import annotations

import bisect
import csv
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rob1a_recording.bag_reader import read_bag_info, read_messages
from rob1a_recording.errors import BagError
from rob1a_recording.pose_decoding import Pose, SummaryDecoders
from rob1a_interfaces import topics as T

__all__ = [
    "ControlState", "Pose", "RunData", "load_run", "marks_text", "summarize_bag", "summarize_run",
    "trajectory_rows", "write_trajectory_csv",
]

CSV_COLUMNS = ("t", "x", "y", "yaw", "odom_x", "odom_y", "odom_yaw", "task_index", "task", "state")


@dataclass(frozen=True)
class ControlState:
    t: float  # log time, sim seconds
    index: int | None
    task: str
    state: str


@dataclass
class RunData:
    """The parts of a bag a run summary needs, decoded."""

    bag: Path
    complete: bool
    run_metadata: dict[str, str]
    counts: dict[str, int]
    truth: list[Pose] = field(default_factory=list)
    odom: list[Pose] = field(default_factory=list)
    states: list[ControlState] = field(default_factory=list)
    status: list[tuple[float, dict[str, str], str]] = field(default_factory=list)  # t, values, hardware_id
    marks: dict[str, str] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)
    result: dict[str, Any] | None = None
    result_text: str = ""
    scene_description: dict[str, Any] | None = None  # the sim's latched sim/scene message
    clock_end: float | None = None
    drawing: list[tuple[float, float]] = field(default_factory=list)  # vrep/drawing points (x, y), map frame

    @property
    def scene_name(self) -> str:
        """The scene's name: from the sim's own description of it (``sim/scene``), else from the
        one run metadata key ``scene`` (a shipped name or a scene file, as ``rob1a run`` and
        ``rob1a record --scene`` store it)."""
        described = (self.scene_description or {}).get("scene") or {}
        if isinstance(described, dict) and described.get("name"):
            return str(described["name"])
        given = self.run_metadata.get("scene", "")
        return Path(given).stem if given.endswith((".yaml", ".yml")) else given

    @property
    def scene_source(self) -> str:
        """What loads the run's scene (``rob1a_sim.load_scene``): the run metadata's ``scene``,
        else the file the sim said it loaded; empty when the bag names none."""
        described = (self.scene_description or {}).get("scene") or {}
        return self.run_metadata.get("scene") or (str(described.get("file") or "")
                                                  if isinstance(described, dict) else "")

    def task_at(self, t: float) -> ControlState | None:
        """The control state in force at sim time ``t`` (latest published at or before t)."""
        if not self.states:
            return None
        i = bisect.bisect_right([s.t for s in self.states], t + 1e-9) - 1
        return self.states[i] if i >= 0 else None


def _topic(namespace: str, name: str) -> str:
    ns = namespace.strip("/")
    return f"/{ns}/{name}" if ns else f"/{name}"


def parse_state(text: str, t: float) -> ControlState:
    """``"<index> <task> <state>"`` (docs/control.md); lenient with other text."""
    parts = text.split(maxsplit=2)
    if len(parts) == 3 and parts[0].lstrip("-").isdigit():
        return ControlState(t, int(parts[0]), parts[1], parts[2])
    return ControlState(t, None, text.strip(), "")


def load_run(bag: str | os.PathLike[str], *, namespace: str = "", fixed_layout: bool = True) -> RunData:
    """Decode the run topics of ``bag`` (ground truth, odom, control state/result, sim
    status/marks/events/scene). Raises BagError for a missing or unreadable bag.
    ``fixed_layout=False``: every message through ``mcap_ros2`` (same result, slower)."""
    info = read_bag_info(bag)
    names = {key: _topic(namespace, name) for key, name in {
        "truth": T.GROUND_TRUTH, "odom": T.ODOM, "state": T.CONTROL_STATE, "result": T.CONTROL_RESULT,
        "status": T.SIM_STATUS, "marks": T.SIM_MARKS, "events": T.SIM_EVENTS, "scene": T.SIM_SCENE,
        "drawing": T.VREP_DRAWING}.items()}
    names["clock"] = T.CLOCK
    present = {t.name for t in info.topics}
    run = RunData(bag=info.location.folder, complete=info.complete, run_metadata=dict(info.run_metadata),
                  counts={t.name: t.message_count for t in info.topics})
    wanted = [n for n in names.values() if n in present]
    by_topic = {v: k for k, v in names.items()}
    try:
        # Ground truth and odometry come decoded as Pose, /clock as seconds (SummaryDecoders).
        # The .mcap found above: its metadata.yaml is not parsed a second time.
        for m in read_messages(info.location.mcap, wanted, decoders=[SummaryDecoders(fixed=fixed_layout)]):
            kind = by_topic[m.topic]
            msg = m.message
            t_log = m.log_time * 1e-9
            if kind == "truth":
                run.truth.append(msg)
            elif kind == "odom":
                run.odom.append(msg)
            elif kind == "state":
                run.states.append(parse_state(msg.data, t_log))
            elif kind == "result":
                run.result_text = msg.data
                try:
                    parsed = json.loads(msg.data)
                    run.result = parsed if isinstance(parsed, dict) else {"result": parsed}
                except json.JSONDecodeError:
                    run.result = {"result": msg.data}
            elif kind == "status":
                values = {kv.key: kv.value for kv in msg.values}
                run.status.append((t_log, values, msg.hardware_id))
            elif kind == "marks":
                run.marks = {kv.key: kv.value for kv in msg.values}
            elif kind == "events":
                run.events.append(msg.data)
            elif kind == "drawing":
                run.drawing += _cloud_xy(msg)
            elif kind == "clock":
                run.clock_end = msg
            elif kind == "scene" and run.scene_description is None:
                try:
                    described = json.loads(msg.data)
                except json.JSONDecodeError:
                    described = None  # not the sim's description: the metadata still names the scene
                run.scene_description = described if isinstance(described, dict) else None
    except BagError:
        raise
    except Exception as exc:  # a schema mcap_ros2 cannot parse, a corrupt message
        raise BagError(f"{info.location.mcap}: cannot decode messages ({exc})") from None
    return run


def _cloud_xy(msg) -> list[tuple[float, float]]:
    """The (x, y) of a PointCloud2 whose x and y are little-endian float32 fields."""
    import struct

    offsets = {f.name: f.offset for f in msg.fields if f.datatype == 7}  # PointField.FLOAT32
    if "x" not in offsets or "y" not in offsets or msg.is_bigendian or not msg.point_step:
        return []
    data = bytes(msg.data)
    step, ox, oy = int(msg.point_step), offsets["x"], offsets["y"]
    return [(struct.unpack_from("<f", data, i + ox)[0], struct.unpack_from("<f", data, i + oy)[0])
            for i in range(0, len(data) - step + 1, step)]


def _float(values: dict[str, str], key: str) -> float | None:
    try:
        return float(values[key])
    except (KeyError, ValueError):
        return None


def collision_events(run: RunData) -> list[tuple[float, int]]:
    """(sim time, collision count) where ``sim/status`` ``collisions`` increased."""
    out = []
    previous = None
    for t_log, values, _ in run.status:
        n = _float(values, "collisions")
        if n is None:
            continue
        if previous is not None and n > previous:
            t = _float(values, "sim_time")
            out.append((t_log if t is None else t, int(n)))
        previous = n
    return out


def pose_at(run: RunData, t: float) -> Pose | None:
    """Ground-truth pose at sim time ``t`` (the latest at or before it, else the first)."""
    if not run.truth:
        return None
    i = bisect.bisect_right([p.t for p in run.truth], t + 1e-9) - 1
    return run.truth[max(i, 0)]


def odom_in_map(run: RunData) -> list[tuple[float, float]]:
    """Odometry positions drawn in the map frame: the odom frame starts at the first ground
    truth pose (docs/topics.md), so rotate by its yaw and shift by its position."""
    if not run.truth or not run.odom:
        return []
    start = run.truth[0]
    c, s = math.cos(start.yaw), math.sin(start.yaw)
    return [(start.x + c * p.x - s * p.y, start.y + s * p.x + c * p.y) for p in run.odom]


def summarize_run(run: RunData) -> dict[str, Any]:
    """The run in numbers (see docs/recording.md for every key)."""
    truth = run.truth
    distance = sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(truth, truth[1:]))
    if truth:
        duration = truth[-1].t - truth[0].t
    elif run.clock_end is not None:
        duration = run.clock_end
    else:
        duration = 0.0
    last_status = run.status[-1][1] if run.status else {}
    collisions = _float(last_status, "collisions")
    hits = collision_events(run)
    state = run.states[-1] if run.states else None
    seen_tasks: list[str] = []
    for s in run.states:
        label = f"{s.index} {s.task}" if s.index is not None else s.task
        if label not in seen_tasks:
            seen_tasks.append(label)

    def pose(p: Pose | None) -> dict[str, float] | None:
        return None if p is None else {"t": round(p.t, 6), "x": round(p.x, 6), "y": round(p.y, 6),
                                       "yaw": round(p.yaw, 6)}

    return {
        "bag": str(run.bag),
        "complete": run.complete,
        "scene": run.scene_name or None,
        "robot": run.run_metadata.get("robot") or (run.status[-1][2] if run.status else None),
        "seed": run.run_metadata.get("seed") or last_status.get("seed"),
        "sim_duration_s": round(duration, 6),
        "distance_m": round(distance, 6),
        "average_speed_m_s": round(distance / duration, 6) if duration > 0 else 0.0,
        "collisions": None if collisions is None else int(collisions),
        "collision_times_s": [round(t, 3) for t, _ in hits],
        "start": pose(truth[0] if truth else None),
        "end": pose(truth[-1] if truth else None),
        "control_result": run.result,
        "control_state": None if state is None else {"index": state.index, "task": state.task,
                                                     "state": state.state},
        "tasks": seen_tasks,
        "marks": dict(run.marks) or None,
        "events": list(run.events),
        "message_counts": dict(run.counts),
        "run_metadata": dict(run.run_metadata),
    }


def marks_text(marks: dict[str, str] | None) -> str | None:
    """The run's marks from the sim's own figures, two decimals: ``8.00 of 8 (waypoints 5.00 of 5)``
    (the challenge score of its points, then the sum of the waypoint marks of the waypoints).
    None when the run has no waypoints."""
    if not marks or marks.get("waypoints", "0") in ("", "0"):
        return None
    score, points, total = _float(marks, "score"), _float(marks, "points"), _float(marks, "total")
    waypoints = marks.get("waypoints", "?")
    per_waypoint = f"waypoints {total:.2f} of {waypoints}" if total is not None else f"{waypoints} waypoints"
    if score is not None and points:
        return f"{score:.2f} of {points:g} ({per_waypoint})"
    return per_waypoint


def summarize_bag(bag: str | os.PathLike[str], *, namespace: str = "") -> dict[str, Any]:
    """:func:`summarize_run` of :func:`load_run`."""
    return summarize_run(load_run(bag, namespace=namespace))


def trajectory_rows(run: RunData) -> list[dict[str, Any]]:
    """One row per tick: CSV_COLUMNS (odometry in the odom frame, matched by stamp; task =
    the control state in force at that time). A tick the sim re-sent while it waited for
    the nodes repeats its stamp and pose: only its first sample is a row."""
    odom = {round(p.t, 6): p for p in run.odom}
    rows = []
    seen: set[float] = set()
    for p in run.truth:
        stamp = round(p.t, 9)
        if stamp in seen:
            continue
        seen.add(stamp)
        o = odom.get(round(p.t, 6))
        s = run.task_at(p.t)
        rows.append({
            "t": f"{p.t:.6f}", "x": f"{p.x:.6f}", "y": f"{p.y:.6f}", "yaw": f"{p.yaw:.6f}",
            "odom_x": "" if o is None else f"{o.x:.6f}", "odom_y": "" if o is None else f"{o.y:.6f}",
            "odom_yaw": "" if o is None else f"{o.yaw:.6f}",
            "task_index": "" if s is None or s.index is None else s.index,
            "task": "" if s is None else s.task, "state": "" if s is None else s.state,
        })
    return rows


def write_trajectory_csv(bag: str | os.PathLike[str] | RunData, path: str | os.PathLike[str], *,
                         namespace: str = "") -> Path:
    """Write the trajectory CSV (columns :data:`CSV_COLUMNS`) of a bag or loaded run."""
    run = bag if isinstance(bag, RunData) else load_run(bag, namespace=namespace)
    if not run.truth:
        raise BagError(f"{run.bag}: no ground_truth messages, no trajectory to write")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="", encoding="utf-8") as f:
        writer: csv.DictWriter[str] = csv.DictWriter(f, fieldnames=list(CSV_COLUMNS))
        writer.writeheader()
        writer.writerows(trajectory_rows(run))
    return out
