"""The object's tilt and pivot from a cloud while it tips, for the slip check: the top face's
plane seen by the overhead camera, signed about the rest pivot's axis; the pivot where the low
camera's near wall, leaning out by height x tan(tilt), meets the table. A finger that slips
shows as a vision tilt that disagrees with the arc's; a table slide as a pivot that moves."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drivers.interfaces import PointCloud
from fgtip.perception.boundary import contact_line, front_samples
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
    pivot_point: np.ndarray | None = None  # shape=(3,) {B}, on the table; None if the near wall is unseen
    pivot_shift_m: float = float("nan")  # along x_O from the rest pivot: a sliding object moves it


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
            tilt = math.atan2(float(n @ rest.x_O), float(n @ up))
            low = pts[idx][cam[idx] != overhead_camera(clouds)]
            point, shift = _tipping_pivot(low, rest, tilt, s)
            return VisionTilt(tilt, n, len(inl), point, shift)
        top = np.delete(top, inl, axis=0)
    raise PerceptionError("no top face within 35 deg of level in the overhead view: tilt unknown")


def _tipping_pivot(low: np.ndarray, rest: Perception, tilt: float, s: PerceptionSettings):
    """(pivot point in {B}, its shift along x_O from the rest pivot) from the low camera's
    points just above the table: each moved back by its height x tan(tilt), the lean of a wall
    turning about the pivot edge; then the rest pipeline's boundary line. (None, nan) if unseen."""
    up, d = rest.table_plane[:3], rest.table_plane[3]
    h = low @ up + d
    x_O, y_O = rest.x_O, rest.pivot_axis
    band = (h > s.band_low_m) & (h < s.band_high_m)
    if band.sum() < 30:
        return None, float("nan")
    rel = low[band] - rest.pivot_point
    u = rel @ x_O - h[band] * math.tan(tilt)
    v = rel @ y_O
    vb, ub = front_samples(u, v, s.bin_m)
    if len(vb) < 5:
        return None, float("nan")
    a, b, use = contact_line(vb, ub, s.contact_band_m)
    v_mid = 0.5 * (vb[use].min() + vb[use].max()) if use.any() else 0.0
    shift = a + b * v_mid
    return rest.pivot_point + shift * x_O + v_mid * y_O, float(shift)
