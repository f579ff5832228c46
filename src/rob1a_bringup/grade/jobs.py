"""The runs of a batch: shipped tracks x seeds, plus tracks generated from seeds."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from rob1a_bringup.grade.errors import GradeError
from rob1a_bringup.grade.request import GradeRequest
from rob1a_interfaces.errors import Rob1aError

__all__ = ["TrackJob", "build_jobs", "run_label", "track_data"]


@dataclass(frozen=True)
class TrackJob:
    """One run to make: a scene file, the sim seed and the label it gets in the table;
    ``generated``: the scene is made from the seed (a worker makes it again from it)."""

    label: str
    scene: Path
    seed: int
    generated: bool = False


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
            load_scene(path)
        except (ConfigError, Rob1aError) as exc:
            raise GradeError(str(exc)) from None
        jobs.extend(TrackJob(Path(name).stem, path, seed) for seed in seeds)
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
        jobs.append(TrackJob(data["name"], path, seed, generated=True))
    return jobs


def track_data(challenge: str, seed: int) -> dict:
    """The scene of ``challenge``'s track generated from ``seed`` (the same on every machine)."""
    from rob1a_sim import generate_maze, generate_track

    if challenge == "maze":  # report 002's mazes (rob1a_bringup.grade.maze scores them)
        return generate_maze(seed, name=f"maze_seed{seed}")
    return generate_track(challenge, seed, name=f"{challenge}_seed{seed}")


def run_label(track: str, seed: int) -> str:
    """A run's name in the students' tables: ``<track> seed <N>``."""
    return f"{track} seed {seed}"
