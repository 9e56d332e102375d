"""A face's plane from noisy points: RANSAC (open3d) for which points, then least squares in a
band about the plane wider than the depth noise. RANSAC keeps the points within a band narrower
than the noise and truncates it unevenly, which leans the plane (1.5 deg on the heart's top)."""
from __future__ import annotations

import numpy as np


def segment_plane(points: np.ndarray, distance_m: float, iterations: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """open3d's RANSAC plane: ((a, b, c, d), the inliers' indices). points shape=(N, 3).

    On one thread: open3d's multithreaded segment_plane is not reproducible even when seeded
    (isl-org/Open3D#7270) - with the machine loaded, one cloud gave two top heights 2 um apart
    and two runs of one seeded sim session planned different presses."""
    import open3d as o3d  # lazy: 0.7 s to import, and a refused command needs none of it
    threads = o3d.utility.get_max_threads()
    o3d.utility.set_max_threads(1)
    try:
        o3d.utility.random.seed(seed)
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
        plane, inliers = pc.segment_plane(distance_m, 3, iterations)
    finally:
        o3d.utility.set_max_threads(threads)
    return np.asarray(plane, float), np.asarray(inliers)


def ransac_plane(points: np.ndarray, distance_m: float, iterations: int = 300, seed: int = 0) -> np.ndarray:
    """Indices of RANSAC's inliers. points shape=(N, 3)."""
    return segment_plane(points, distance_m, iterations, seed)[1]


def refit_face(points: np.ndarray, inliers: np.ndarray, band_m: float = 0.009, inner: float = 0.85,
               rounds: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(unit normal, centroid, the points used) of the face RANSAC found: least squares on the
    points within band_m of the current plane, keeping the inner share of them by distance from
    their centre (walls meet a face at its rim and lean it), rounds times."""
    q = points[inliers]
    n = np.linalg.svd(q - q.mean(axis=0), full_matrices=False)[2][2]
    for _ in range(rounds):
        c = q.mean(axis=0)
        near = points[np.abs((points - c) @ n) < band_m]
        r = np.linalg.norm((near - c) - np.outer((near - c) @ n, n), axis=1)
        q = near[r < np.percentile(r, 100 * inner)]
        n = np.linalg.svd(q - q.mean(axis=0), full_matrices=False)[2][2]
    return n, q.mean(axis=0), q
