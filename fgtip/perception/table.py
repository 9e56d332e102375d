"""The table plane (RANSAC) and the table frame {T}: z_T along the plane's upward normal,
x_T the projection of x_B, origin below the robot base's origin."""
from __future__ import annotations

import numpy as np

from fgtip.perception.errors import NoTableError
from fgtip.perception.plane import segment_plane
from fgtip.perception.settings import PerceptionSettings


def table_plane(points: np.ndarray, s: PerceptionSettings, seed: int = 0, refine_band_m: float = 0.012) -> np.ndarray:
    """(a, b, c, d) with a x + b y + c z + d = 0, (a, b, c) the unit normal pointing up. The
    dominant plane must be near-horizontal and hold a good share of the points."""
    plane, inliers = segment_plane(points, s.table_distance_m, s.table_iterations, seed)
    plane /= np.linalg.norm(plane[:3])
    if plane[2] < 0:
        plane = -plane
    if plane[2] < np.cos(np.radians(10)) or len(inliers) < 0.2 * len(points):
        raise NoTableError(f"no horizontal table plane in the workspace (best plane normal "
                           f"{np.round(plane[:3], 3).tolist()}, {len(inliers)} of {len(points)} points)")
    # RANSAC's plane is the one of its samples that holds most points within the threshold,
    # and with depth noise growing with range that one leans towards the far, noisy points
    # (0.3 deg, 4 mm at the object, measured). Least squares in a band symmetric about the
    # current plane, wider than the noise, iterated, does not.
    for _ in range(4):
        q = points[np.abs(points @ plane[:3] + plane[3]) < refine_band_m]
        c = q.mean(axis=0)
        n = np.linalg.svd(q - c, full_matrices=False)[2][2]
        n = n if n[2] > 0 else -n
        plane = np.r_[n, -n @ c]
    return plane


def heights(points: np.ndarray, plane: np.ndarray) -> np.ndarray:
    """Signed height of each point above the plane [m]. shape=(N,)."""
    return points @ plane[:3] + plane[3]


def table_frame(plane: np.ndarray) -> np.ndarray:
    """base_T_table (4x4): z_T the plane's normal, x_T along x_B projected, origin the base
    origin's foot on the plane."""
    z = plane[:3]
    x = np.array([1.0, 0, 0]) - z[0] * z
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = -plane[3] * z
    return T
