"""The object's rigid motion since rest, from its cloud then and now: point-to-plane ICP
(open3d) with a robust loss, started from a guess."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fgtip.perception.cloud import voxel_grid


@dataclass(frozen=True)
class Motion:
    now_T_rest: np.ndarray  # shape=(4, 4) in {B}: rest points -> where they are now
    fitness: float  # share of the rest voxels with a match within max_distance_m
    rmse_m: float  # of the matches


def registered(rest_B: np.ndarray, now_B: np.ndarray, guess: np.ndarray, voxel_m: float = 0.004,
               max_distance_m: float = 0.012, loss_m: float = 0.004, iterations: int = 40) -> Motion:
    """now_T_rest of the rest cloud (shape=(N, 3)) onto the current one (shape=(M, 3)), both in
    {B}, from the guess (shape=(4, 4)). Tukey's loss (loss_m) keeps what one view sees and the
    other does not (a face turning into or out of view, a finger on the top) from pulling."""
    import open3d as o3d  # lazy: 0.7 s to import, and a refused command needs none of it
    src = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(voxel_grid(rest_B, voxel_m)))
    tgt = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(voxel_grid(now_B, voxel_m)))
    tgt.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * voxel_m, max_nn=20))
    reg = o3d.pipelines.registration
    est = reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=loss_m))
    r = reg.registration_icp(src, tgt, max_distance_m, guess, est, reg.ICPConvergenceCriteria(max_iteration=iterations))
    return Motion(np.asarray(r.transformation).copy(), float(r.fitness), float(r.inlier_rmse))
