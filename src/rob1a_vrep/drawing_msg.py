"""The points a program draws as a ROS message: ``vrep/drawing``, ``sensor_msgs/PointCloud2``.

Frame ``map``; fields x, y, z (float32, metres) and ``drawing`` (uint32, the drawing
object's handle); little-endian, unordered (height 1). Each message holds the points added
during one tick, so the whole drawing is the union of the messages (the run's plot).
"""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField

__all__ = ["DRAWING_FIELDS", "DRAWING_POINT", "drawing_cloud"]

NS_PER_S = 1_000_000_000

DRAWING_FIELDS = (("x", 0, PointField.FLOAT32), ("y", 4, PointField.FLOAT32), ("z", 8, PointField.FLOAT32),
                  ("drawing", 12, PointField.UINT32))
DRAWING_POINT = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("drawing", "<u4")])
"""One point of ``vrep/drawing``: x, y, z (m, frame map) and the drawing object's handle."""


def drawing_cloud(points: list[tuple[int, float, float, float]], stamp_ns: int) -> PointCloud2:
    """``points`` (drawing handle, x, y, z) as an unordered PointCloud2 in the ``map`` frame."""
    data = np.empty(len(points), dtype=DRAWING_POINT)
    if points:
        values = np.asarray(points, dtype=np.float64)
        data["drawing"], data["x"], data["y"], data["z"] = values[:, 0], values[:, 1], values[:, 2], values[:, 3]
    msg = PointCloud2(height=1, width=len(points), is_bigendian=False, point_step=DRAWING_POINT.itemsize,
                      row_step=DRAWING_POINT.itemsize * len(points), is_dense=True, data=data.tobytes())
    msg.header.frame_id = "map"
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, NS_PER_S)
    msg.fields = [PointField(name=name, offset=offset, datatype=kind, count=1) for name, offset, kind in DRAWING_FIELDS]
    return msg
