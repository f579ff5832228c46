"""The shipped Foxglove layouts (package data ``layouts/<robot>.json``), in the JSON Foxglove
exports and imports (Layouts > Import from file): ``configById`` (each panel's settings
under ``Type!id``) and ``layout`` (the split tree).

One per robot: a 3D panel on the fixed frame ``map`` showing ``markers/world`` (walls,
waypoints, start and finish), ``markers/robot`` (footprint, heading, sonar cones) and a
mapper's ``map``; plots of the sonar ranges (Rob1A's four; the P3-DX's 16 in a front and
a rear plot), of ``cmd_vel`` and of the marks (``sim/marks``' score and total); the run
log (``/rosout``) and the sim's events. No rclpy, no foxglove-sdk here.
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

from rob1a_bringup.foxglove.errors import FoxgloveError

__all__ = ["LAYOUTS", "layout_data", "layout_text", "layout_topics", "write_layout"]

LAYOUTS = ("p3dx", "rob1a")
"""The robots a layout is shipped for."""


def layout_text(robot: str = "rob1a") -> str:
    """The shipped layout of ``robot``, as its file holds it."""
    if robot not in LAYOUTS:
        raise FoxgloveError(f"no Foxglove layout for robot {robot!r} (there are: {', '.join(LAYOUTS)})")
    return resources.files("rob1a_bringup.foxglove").joinpath("layouts", f"{robot}.json").read_text()


def layout_data(robot: str = "rob1a") -> dict[str, Any]:
    """The shipped layout of ``robot``, parsed."""
    return json.loads(layout_text(robot))


def layout_topics(robot: str = "rob1a") -> set[str]:
    """Every topic the layout's panels name (3D topics, plot and log paths)."""
    topics: set[str] = set()
    for config in layout_data(robot)["configById"].values():
        topics.update(config.get("topics", {}))
        paths = [p["value"] for p in config.get("paths", [])]
        paths += [config[key] for key in ("topicToRender", "topicPath") if key in config]
        topics.update(_topic_of(path) for path in paths)
    return topics


def _topic_of(path: str) -> str:
    """``/sonar/front.range`` -> ``/sonar/front`` (a message path's topic)."""
    return path.split(".", 1)[0]


def write_layout(path: Path, robot: str = "rob1a") -> None:
    """Write the layout of ``robot`` to ``path``; a path that cannot be written is one FoxgloveError line."""
    text = layout_text(robot)
    try:
        path.write_text(text)
    except OSError as exc:
        raise FoxgloveError(f"cannot write the layout to {path}: {exc.strerror}") from None
