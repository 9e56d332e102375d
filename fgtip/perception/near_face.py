"""Where the object's face nearest the robot is at a given height: the contact for a push high on
it (tipping a tall object over its far edge). From the rest perception's object points, which
the low camera sees on the near faces."""
from __future__ import annotations

import numpy as np

from fgtip.perception.result import Perception


def near_face_point(rest: Perception, height: float, half_width_m: float = 0.015, band_m: float = 0.005,
                    min_points: int = 10) -> np.ndarray | None:
    """The face point in {B} at height [m] above the table on the tipping plane through the
    pivot (within half_width_m of it), nearest the robot (the 98th percentile along x_O, robust
    to a few noisy points); None when the cameras saw fewer than min_points there."""
    rel = rest.object_points - rest.pivot_point
    up = rest.table_plane[:3] / np.linalg.norm(rest.table_plane[:3])
    x, y, z = rel @ rest.x_O, rel @ rest.pivot_axis, rel @ up
    near = (np.abs(z - height) < band_m) & (np.abs(y) < half_width_m)
    if near.sum() < min_points:
        return None
    return (rest.pivot_point + float(np.percentile(x[near], 98)) * rest.x_O
            + float(np.median(y[near])) * rest.pivot_axis + height * up)
