"""Merging the cameras' clouds in {B}, cropping to the workspace, the voxel grid."""
from __future__ import annotations

import numpy as np

from core.interfaces import PointCloud, project_pinhole
from fgtip.perception.errors import EmptyCloudError, PartlyOutOfViewError
from fgtip.perception.settings import PerceptionSettings


def merged_in_workspace(clouds: list[PointCloud], s: PerceptionSettings) -> tuple[np.ndarray, np.ndarray]:
    """All cameras' finite points inside the workspace box, in {B} (shape=(N, 3) [m]), and for
    each the index of its camera in clouds (shape=(N,))."""
    if not clouds:
        raise EmptyCloudError("no camera clouds given")
    lo, hi = np.asarray(s.workspace_min), np.asarray(s.workspace_max)
    parts, cams = [], []
    for i, c in enumerate(clouds):
        p = np.asarray(c.points, float).reshape(-1, 3)
        if len(p) == 0 or not (np.isfinite(p[:: max(1, len(p) // 1000)]).any() or np.isfinite(p).any()):
            raise EmptyCloudError(f"camera {c.serial or i}: no valid depth (empty cloud or every pixel NaN)")
        inside = (p[:, 0] >= lo[0]) & (p[:, 0] <= hi[0]) & (p[:, 1] >= lo[1]) & (p[:, 1] <= hi[1]) \
            & (p[:, 2] >= lo[2]) & (p[:, 2] <= hi[2])  # NaN compares false: dropped here too
        parts.append(p[inside])
        cams.append(np.full(int(inside.sum()), i))
    p = np.concatenate(parts)
    if len(p) < 100:
        raise EmptyCloudError(f"only {len(p)} points inside the workspace {lo.tolist()}..{hi.tolist()} m")
    return p, np.concatenate(cams)


def overhead_camera(clouds: list[PointCloud]) -> int:
    """Index of the camera whose optical axis points most nearly straight down."""
    return int(np.argmin([c.base_T_camera[2, 2] for c in clouds]))


def voxel_grid(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """One point per occupied voxel (the mean of its points). shape=(M, 3)."""
    import open3d as o3d  # lazy: 0.7 s to import, and a refused command needs none of it
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    return np.asarray(pc.voxel_down_sample(voxel_m).points)


def check_in_images(points_B: np.ndarray, camera: np.ndarray, clouds: list[PointCloud], border_px: float = 3.0,
                    min_points: int = 20) -> None:
    """An object whose points from a camera reach that camera's image border (within border_px)
    goes on beyond it: PartlyOutOfViewError, naming the camera. points_B: the object's points,
    shape=(N, 3); camera: each one's index into clouds, shape=(N,). Clouds without intrinsics
    are not checked."""
    for k, c in enumerate(clouds):
        if c.intrinsics is None or c.image_size is None:
            continue
        p = points_B[camera == k]
        if len(p) == 0:
            continue
        u, v, _ = project_pinhole(c.base_T_camera, c.intrinsics, p).T
        w, h = c.image_size
        edge = (u < border_px) | (u > w - 1 - border_px) | (v < border_px) | (v > h - 1 - border_px)
        if edge.sum() >= min_points:
            raise PartlyOutOfViewError(f"the object in front of the robot runs off camera {c.serial or k}'s image "
                                       f"({int(edge.sum())} of its points at the border): move it into view")
