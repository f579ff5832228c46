"""The runs of a batch: shipped tracks x seeds, plus tracks generated from seeds."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import yaml

from rob1a_bringup.grade.errors import GradeError
from rob1a_bringup.grade.request import GradeRequest
from rob1a_interfaces.errors import Rob1aError

__all__ = ["TrackJob", "build_jobs", "longest_first", "route_length", "run_label", "track_data"]


@dataclass(frozen=True)
class TrackJob:
    """One run to make: a scene file, the sim seed and the label it gets in the table;
    ``generated``: the scene is made from the seed (a worker makes it again from it);
    ``route_m``: the way from the start through every waypoint (m), what a run's length
    goes with."""

    label: str
    scene: Path
    seed: int
    generated: bool = False
    route_m: float = 0.0


def build_jobs(request: GradeRequest, out: Path) -> list[TrackJob]:
    """The runs ``request`` asks for: shipped tracks x seeds, then generated tracks
    (written to ``out/tracks``); GradeError for an unknown or malformed track."""
    from rob1a_interfaces.config import ConfigError, resolve_config
    from rob1a_sim import load_scene

    jobs: list[TrackJob] = []
    seeds = request.seed_list()
    for name in request.tracks:
        try:
            path = resolve_config("scenes", name)
            scene = load_scene(path)
        except (ConfigError, Rob1aError) as exc:
            raise GradeError(str(exc)) from None
        route = route_length((scene.start.x, scene.start.y), ((w.x, w.y) for w in scene.waypoints))
        jobs.extend(TrackJob(Path(name).stem, path, seed, route_m=route) for seed in seeds)
    generated = request.generated_seeds()
    if generated:
        jobs.extend(_generate(request.challenge, generated, out / "tracks"))
    if not jobs:
        raise GradeError("nothing to grade: give --tracks and/or --generate")
    return jobs


def _generate(challenge: str, seeds: list[int], track_dir: Path) -> list[TrackJob]:
    track_dir.mkdir(parents=True, exist_ok=True)
    jobs = []
    for seed in seeds:
        data = track_data(challenge, seed)
        path = track_dir / f"{data['name']}.yaml"
        path.write_text(yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
        # A generated track is run with its own seed: battery and compass bias vary too.
        route = route_length((data["start"]["x"], data["start"]["y"]), ((w["x"], w["y"]) for w in data["waypoints"]))
        jobs.append(TrackJob(data["name"], path, seed, generated=True, route_m=route))
    return jobs


def route_length(start: tuple[float, float], waypoints: Iterable[tuple[float, float]]) -> float:
    """Metres from ``start`` through each of ``waypoints`` in turn, in straight lines."""
    points = [start, *waypoints]
    return sum(math.dist(a, b) for a, b in zip(points, points[1:]))


def longest_first(routes: dict[int, float]) -> list[int]:
    """The keys of ``routes`` (a job's index -> its route length), the longest route first
    (ties in index order): started in this order, a batch's last runs are its shortest, so
    its workers finish close together (on 20 generated lite tracks a run's sim time was
    5.2-7.2 s per metre of route)."""
    return sorted(routes, key=lambda index: (-routes[index], index))


def track_data(challenge: str, seed: int) -> dict:
    """The scene of ``challenge``'s track generated from ``seed`` (the same on every machine)."""
    from rob1a_sim import generate_maze, generate_track

    if challenge == "maze":  # report 002's mazes (rob1a_bringup.grade.maze scores them)
        return generate_maze(seed, name=f"maze_seed{seed}")
    return generate_track(challenge, seed, name=f"{challenge}_seed{seed}")


def run_label(track: str, seed: int) -> str:
    """A run's name in the students' tables: ``<track> seed <N>``."""
    return f"{track} seed {seed}"
