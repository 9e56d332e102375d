"""The top face: a plane through the highest points of the object (fgtip.perception.plane)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fgtip.perception.errors import PerceptionError
from fgtip.perception.plane import ransac_plane, refit_face
from fgtip.perception.settings import PerceptionSettings


@dataclass(frozen=True)
class TopFace:
    height: float  # [m] above the table at the face's centroid
    normal: np.ndarray  # shape=(3,) unit, in the frame of the points given, pointing up
    points: np.ndarray  # shape=(N, 3) the face's inliers
    centroid: np.ndarray  # shape=(3,)


def top_face(obj: np.ndarray, s: PerceptionSettings, seed: int = 0) -> TopFace:
    """obj: the object's points in the table frame (z = height above the table)."""
    z = obj[:, 2]
    level = np.percentile(z, 99.5)
    cand = obj[z > level - 2 * s.top_band_m]
    if len(cand) < 30:
        raise PerceptionError(f"the object's top face is not visible ({len(cand)} points near its top)")
    n, c, q = refit_face(cand, ransac_plane(cand, 0.5 * s.top_band_m, 200, seed))
    n = n if n[2] > 0 else -n
    return TopFace(height=float(c[2]), normal=n, points=q, centroid=c)

