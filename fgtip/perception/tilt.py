"""The object's tilt from a cloud while it tips, for the slip check: the top face's plane seen
by the overhead camera, signed about the rest pivot's axis."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drivers.interfaces import PointCloud
from fgtip.perception.cloud import merged_in_workspace, overhead_camera
from fgtip.perception.errors import PerceptionError
from fgtip.perception.plane import ransac_plane, refit_face
from fgtip.perception.result import Perception
from fgtip.perception.segment import object_points
from fgtip.perception.settings import PerceptionSettings


@dataclass(frozen=True)
class VisionTilt:
    tilt_rad: float  # about y_O of the rest pivot, positive over the pivot edge
    top_normal: np.ndarray  # shape=(3,) in {B}
    inliers: int


def tilt_from_clouds(clouds: list[PointCloud], rest: Perception, s: PerceptionSettings = PerceptionSettings(),
                     max_tilt_rad: float = math.radians(35)) -> VisionTilt:
    """The table does not move: rest.table_plane; the top face is the largest plane among the
    overhead camera's object points whose normal is within max_tilt_rad of the table's."""
    pts, cam = merged_in_workspace(clouds, s)
    idx = object_points(pts, rest.table_plane, s)
    top = pts[idx][cam[idx] == overhead_camera(clouds)]
    up = rest.table_plane[:3]
    h = top @ up + rest.table_plane[3]
    top = top[h > 0.3 * rest.top_height]  # the upper part: the top face, not the base's walls
    for _ in range(3):  # the largest plane, unless it is a wall: then the next one
        if len(top) < 30:
            break
        inl = ransac_plane(top, 0.5 * s.top_band_m)
        n, _, _ = refit_face(top, inl)
        n = n if n @ up > 0 else -n
        if math.acos(min(1.0, float(n @ up))) <= max_tilt_rad:
            x_O = rest.x_O
            return VisionTilt(math.atan2(float(n @ x_O), float(n @ up)), n, len(inl))
        top = np.delete(top, inl, axis=0)
    raise PerceptionError("no top face within 35 deg of level in the overhead view: tilt unknown")
