"""Whether a face's boundary seen from above is where the face ends, or where something nearer
the camera hides the rest of it (a monitor's screen over the back of its base)."""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from fgtip.perception.errors import PerceptionError


class RayOcclusion:
    """The overhead camera's rays through the object: a boundary point of a face hides more of
    it when the ray to a point just beyond it, at the face's level, passes an object point on
    its way up to the camera (a taller part in front). camera_T: the camera's centre in {T},
    shape=(3,); obj_points_T: the object, shape=(M, 3) (a 4 mm voxel grid is enough);
    top_height: the object's top [m], above which no ray can meet it."""

    def __init__(self, camera_T: np.ndarray, obj_points_T: np.ndarray, top_height: float,
                 radius_m: float = 0.004, clear_m: float = 0.012, step_m: float = 0.004, max_march_m: float = 1.5):
        self.camera = np.asarray(camera_T, float)
        self.max_march_m = max_march_m  # no object in the workspace is further along a ray
        self.tree = cKDTree(obj_points_T)
        self.top, self.radius, self.clear, self.step = top_height, radius_m, clear_m, step_m

    def hidden(self, xy: np.ndarray, outward: np.ndarray, level: float, beyond_m: float) -> np.ndarray:
        """For boundary points xy (shape=(K, 2)) of a face at height level [m], facing outward
        (shape=(2,)): whether the point beyond_m further out is hidden. shape=(K,) bool.
        PerceptionError if the camera is not above the face."""
        if len(xy) == 0:
            return np.zeros(0, bool)
        q = np.column_stack([xy + beyond_m * np.asarray(outward), np.full(len(xy), level)])
        ray = self.camera - q
        ray /= np.linalg.norm(ray, axis=1, keepdims=True)
        if ray[:, 2].min() <= 0.05:
            raise PerceptionError("the overhead camera is not above the footprint face (its rays to the face's "
                                  "boundary are within 3 deg of level): check the camera poses")
        rise = self.top + self.radius - level  # the rays leave the object's height after this
        s = np.arange(self.clear, max(self.clear, min(float(rise / ray[:, 2].min()), self.max_march_m)) + self.step,
                      self.step)
        pts = q[:, None, :] + ray[:, None, :] * s[None, :, None]
        below = pts[..., 2] <= self.top + self.radius
        d = np.full(below.shape, np.inf)
        d[below], _ = self.tree.query(pts[below], distance_upper_bound=self.radius)
        return np.isfinite(d).any(axis=1)
