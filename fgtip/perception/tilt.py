"""The object's tilt and pivot from a cloud while it tips, for the slip check: the object's
whole cloud at rest registered onto the current one (ICP), started from the arm's tilt when
given, else from the top face's plane;
the tilt is the rotation about the rest pivot's axis, the pivot shift how far the rest pivot
moved along x_O. A finger that slips shows as a vision tilt that disagrees with the arc's; a
table slide as a pivot that moves."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from core.interfaces import PointCloud
from fgtip.perception.cloud import merged_in_workspace, overhead_camera, voxel_grid
from fgtip.perception.errors import PerceptionError
from fgtip.perception.plane import ransac_plane, refit_face
from fgtip.perception.register import registered
from fgtip.perception.result import Perception
from fgtip.perception.segment import object_points
from fgtip.perception.self_filter import Capsule, outside_capsules
from fgtip.perception.settings import PerceptionSettings


@dataclass(frozen=True)
class VisionTilt:
    tilt_rad: float  # about y_O of the rest pivot, positive over the pivot edge
    top_normal: np.ndarray  # shape=(3,) in {B}: the rest top face's normal, moved
    pivot_point: np.ndarray  # shape=(3,) {B}: the rest pivot point, moved
    pivot_shift_m: float  # along x_O from the rest pivot: a sliding object moves it
    fitness: float  # share of the rest cloud matched in the current one
    start_tilt_rad: float  # the registration's start: the guess, or the top face's plane


def tilt_from_clouds(clouds: list[PointCloud], rest: Perception, s: PerceptionSettings = PerceptionSettings(),
                     robot: tuple[Capsule, ...] = (), guess_tilt_rad: float | None = None,
                     max_tilt_rad: float = math.radians(35), min_fitness: float = 0.5) -> VisionTilt:
    """The table does not move: rest.table_plane. robot: capsules around the arm and finger
    pressing the object (core.models.irb120.body_capsules), cut out first. The registration
    starts from guess_tilt_rad (the arm's tilt: within a few degrees is enough), else from the
    top face's plane. The object may reach past the workspace's side while it tips (a
    monitor's screen): no view check here."""
    pts, cam = merged_in_workspace(clouds, s)
    if robot:
        keep = outside_capsules(pts, robot)
        pts, cam = pts[keep], cam[keep]
    if guess_tilt_rad is None:  # the plane first, on the object as the rest pipeline finds it
        idx = object_points(pts, rest.table_plane, s, check_view=False)
        guess_tilt_rad = _top_plane_tilt(pts[idx][cam[idx] == overhead_camera(clouds)], rest, s, max_tilt_rad)
    guess = _about_pivot(rest, guess_tilt_rad)
    expected = voxel_grid(rest.object_points, s.cluster_voxel_m) @ guess[:3, :3].T + guess[:3, 3]
    now = pts[object_points(pts, rest.table_plane, s, check_view=False, expected=expected)]
    m = registered(rest.object_points, now, guess)
    if m.fitness < min_fitness:
        raise PerceptionError(f"the object's cloud now matches only {m.fitness:.0%} of its rest cloud "
                              f"(rmse {1e3 * m.rmse_m:.1f} mm): tilt unknown")
    R, t = m.now_T_rest[:3, :3], m.now_T_rest[:3, 3]
    up = rest.table_plane[:3]
    z = R @ up
    pivot = R @ rest.pivot_point + t
    return VisionTilt(math.atan2(float(z @ rest.x_O), float(z @ up)), R @ rest.top_normal, pivot,
                      float((pivot - rest.pivot_point) @ rest.x_O), m.fitness, guess_tilt_rad)


def look_region(rest: Perception, tilt_rad: float, s: PerceptionSettings = PerceptionSettings()) -> np.ndarray:
    """Points in {B} around where a look must see the object: its rest cloud (voxelised) at rest
    and turned by tilt_rad about the pivot, so that an object left behind by a slipping finger
    is in the region as well as one that follows the arc. shape=(N, 3)."""
    rest_p = voxel_grid(rest.object_points, s.cluster_voxel_m)
    T = _about_pivot(rest, tilt_rad)
    return np.vstack([rest_p, rest_p @ T[:3, :3].T + T[:3, 3]])


def _about_pivot(rest: Perception, tilt: float) -> np.ndarray:
    """now_T_rest of a turn by tilt about the rest pivot's axis. shape=(4, 4)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rest.pivot_axis * tilt).as_matrix()
    T[:3, 3] = rest.pivot_point - T[:3, :3] @ rest.pivot_point
    return T


def _top_plane_tilt(top: np.ndarray, rest: Perception, s: PerceptionSettings, max_tilt_rad: float) -> float:
    """Tilt about y_O of the largest plane the overhead camera sees in the object's upper part
    whose normal is within max_tilt_rad of the table's (a wall is skipped) [rad]."""
    up = rest.table_plane[:3]
    top = top[top @ up + rest.table_plane[3] > 0.3 * rest.top_height]  # the top face, not the base's walls
    for _ in range(3):
        if len(top) < 30:
            break
        inl = ransac_plane(top, 0.5 * s.top_band_m)
        n, _, _ = refit_face(top, inl)
        n = n if n @ up > 0 else -n
        if math.acos(min(1.0, float(n @ up))) <= max_tilt_rad:
            return math.atan2(float(n @ rest.x_O), float(n @ up))
        top = np.delete(top, inl, axis=0)
    raise PerceptionError("no top face within 35 deg of level in the overhead view: tilt unknown")
