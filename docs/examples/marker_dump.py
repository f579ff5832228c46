"""Print the marker topics of a recorded run, one line per marker (docs/markers.md).

    python docs/examples/marker_dump.py runs/qualify1-qualify1-seed3-.../bag

The bag is read with the ``mcap`` package and ``mcap_ros2``'s decoder alone (what any
tool that reads rosbag2 MCAP does): the last ``markers/world`` and the last ``markers/robot``
(``--first``: the first of each).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

TYPES = {0: "ARROW", 1: "CUBE", 3: "CYLINDER", 4: "LINE_STRIP", 5: "LINE_LIST", 9: "TEXT_VIEW_FACING",
         11: "TRIANGLE_LIST"}


def describe(marker) -> str:
    """One line: identity, shape, pose (x, y, yaw), scale, colour, points, text."""
    if marker.action == 3:
        return "DELETEALL (a viewer clears what it drew of this topic)"
    p, q, s, c = marker.pose.position, marker.pose.orientation, marker.scale, marker.color
    yaw = math.degrees(2 * math.atan2(q.z, q.w))
    line = (f"{marker.ns + '/' + str(marker.id):22s} {TYPES.get(marker.type, marker.type):16s} "
            f"at ({p.x:7.3f}, {p.y:7.3f}, {p.z:5.3f}) yaw {yaw:7.1f} deg  scale ({s.x:.3f}, {s.y:.3f}, {s.z:.3f})  "
            f"rgba ({c.r:.2f}, {c.g:.2f}, {c.b:.2f}, {c.a:.2f})")
    if marker.points:
        # A cone's reach from its apex (its first point); a circle's or an outline's from its centre.
        o = marker.points[0] if marker.type == 11 else None
        far = max(math.hypot(a.x - (o.x if o else 0.0), a.y - (o.y if o else 0.0)) for a in marker.points)
        line += f"  {len(marker.points)} points (reach {far:.3f} m)"
    if marker.text:
        line += f"  text {marker.text!r}"
    return line


def main(bag: Path, which: str = "last") -> None:
    arrays: dict[str, list] = {"/markers/world": [], "/markers/robot": []}
    with open(next(bag.glob("*.mcap")), "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=list(arrays)):
            arrays[channel.topic].append((message.log_time, decoded))
    for topic in arrays:
        _, array = arrays[topic][0 if which == "first" else -1]
        stamp = array.markers[-1].header.stamp
        print(f"{topic}: {len(arrays[topic])} messages in the bag; the {which}, stamped "
              f"{stamp.sec + stamp.nanosec * 1e-9:.2f} s, {len(array.markers)} markers, frame "
              f"{array.markers[-1].header.frame_id!r}")
        for marker in array.markers:
            print("  " + describe(marker))


if __name__ == "__main__":
    main(Path(sys.argv[1]), "first" if "--first" in sys.argv[2:] else "last")
