"""Whether a face's boundary seen from above is where the face ends, or where something nearer
the camera hides the rest of it (a monitor's screen over the back of its base)."""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from fgtip.perception.boundary import front_samples


def hidden_share(face_xy: np.ndarray, level: float, outward: np.ndarray, camera_T: np.ndarray,
                 obj_T: np.ndarray, bin_m: float, beyond_m: float, end_m: float = 0.005,
                 radius_m: float = 0.004, clear_m: float = 0.012, step_m: float = 0.004) -> float:
    """Share of the boundary bins at the face's far end (within end_m of its furthest reach
    along outward) where the camera's ray to a point beyond_m further out, at the face's level,
    passes within radius_m of an object point on its way to the camera (starting clear_m from
    that point): there the face may go on unseen. face_xy: the face's points in {T},
    shape=(N, 2); level: its height [m]; outward: unit, shape=(2,); camera_T: the camera's
    centre, shape=(3,); obj_T: every object point, shape=(M, 3)."""
    across = np.array([-outward[1], outward[0]])
    u, v = face_xy @ outward, face_xy @ across
    vb, ub = front_samples(u, v, bin_m, stat="area", min_points=2)
    end = ub >= ub.max() - end_m
    beyond = (ub[end] + beyond_m)[:, None] * outward + vb[end][:, None] * across
    q = np.column_stack([beyond, np.full(len(beyond), level)])
    to_camera = camera_T - q
    length = np.linalg.norm(to_camera, axis=1, keepdims=True)
    s = np.arange(clear_m, float(length.min()), step_m)
    samples = q[:, None, :] + (to_camera / length)[:, None, :] * s[None, :, None]
    d, _ = cKDTree(obj_T).query(samples.reshape(-1, 3), distance_upper_bound=radius_m)
    blocked = np.isfinite(d).reshape(len(q), len(s)).any(axis=1)
    return float(blocked.mean())
