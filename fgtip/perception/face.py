"""The footprint face - the level face seen from above whose outline is the footprint's - and
its boundary as the overhead camera sees it, in the table frame {T}."""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError, cKDTree

from fgtip.perception.boundary import front_samples


def rot(x_O: np.ndarray) -> np.ndarray:
    """Rows (x_O, y_O) in {T} coordinates: uv = rot @ xy. y_O = z x x_O."""
    return np.array([x_O, [-x_O[1], x_O[0]]])


@dataclass(frozen=True)
class FaceSeen:
    """The footprint face's points from above, the pixels a depth edge costs the camera there,
    and which boundary points may hide more of the face (hidden(xy shape=(K, 2), outward
    shape=(2,)) -> shape=(K,) bool; None: every boundary is the face's end)."""

    xy: np.ndarray  # shape=(N, 2) [m]
    edge_loss_m: float = 0.0
    hidden: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None

    def boundary(self, direction: np.ndarray, bin_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(v, u, hidden) of the face's boundary towards direction (u along it, v along
        z x direction), grown by the edge loss; hidden marks the samples beyond which the face
        may go on unseen. shape=(K,) each."""
        R = rot(direction)
        t = self.xy @ R.T
        v, u = front_samples(t[:, 0], t[:, 1], bin_m, stat="area", min_points=2)
        u = grown(v, u, self.edge_loss_m)
        if self.hidden is None or len(u) == 0:
            return v, u, np.zeros(len(u), bool)
        return v, u, self.hidden(np.column_stack([u, v]) @ R, direction)


def footprint_face(above_T: np.ndarray, walls_xy: np.ndarray, band_m: float, base_plate_m: float,
                   min_points: int = 200, min_share: float = 0.05) -> tuple[np.ndarray, float]:
    """The lowest broad level face the overhead camera sees that the walls stand on - a prism's
    top, or a monitor's base under its screen: the face whose outline is the footprint's - as
    (xy shape=(N, 2), its height [m]). Empty (and NaN) when none is (a monitor's screen top
    overhangs its base's walls). above_T: the overhead camera's object points above the band,
    in {T}, shape=(N, 3); walls_xy: the low camera's band points. Level faces show as sharp
    peaks in the height histogram (10 mm windows: the depth noise spreads a face over two 5 mm
    bins); walls seen obliquely spread over heights. A face lower than base_plate_m is taken
    even where the walls reach past it: a base plate seen in part (a monitor's, its front or
    back under the screen), whose seen boundary joins the walls'."""
    z = above_T[:, 2]
    if len(z) < min_points:
        return above_T[:0, :2], math.nan
    counts, edges = np.histogram(z, bins=np.arange(z.min(), z.max() + 0.01, 0.005))
    window = counts + np.r_[counts[1:], 0]  # bins i and i + 1
    need = max(min_points, min_share * len(z))
    for i in range(len(window)):  # from the bottom up
        if window[i] >= need and window[i] >= window[max(i - 1, 0)] and window[i] >= window[min(i + 1, len(window) - 1)]:
            level = float(np.median(z[(z >= edges[i]) & (z < edges[min(i + 2, len(edges) - 1)])]))
            face = above_T[np.abs(z - level) < band_m, :2]
            if level < base_plate_m or walls_stand_on(walls_xy, face):
                return face, level
    return above_T[:0, :2], math.nan


def walls_stand_on(walls_xy: np.ndarray, face_xy: np.ndarray, margin_m: float = 0.010,
                   max_outside: float = 0.2) -> bool:
    """Whether the walls just above the table lie on or inside the face's convex outline (few
    further than margin_m outside): a face that overhangs or sits inside the walls is not the
    footprint's shape."""
    if len(face_xy) < 10:
        return False
    if len(walls_xy) == 0:
        return True
    try:
        eq = ConvexHull(face_xy).equations  # rows (n, offset): n . p + offset <= 0 inside
    except QhullError:  # all on a line: no face
        return False
    outside = (walls_xy @ eq[:, :2].T + eq[:, 2]).max(axis=1)
    return float((outside > margin_m).mean()) < max_outside


def grown(v: np.ndarray, u: np.ndarray, edge_loss_m: float, k: int = 3) -> np.ndarray:
    """Boundary samples of a face seen from above moved out by the edge_loss_m the camera drops
    at a depth edge, along the boundary's normal: at fixed v, edge_loss / cos(slope). The slope
    is the flatter of the two one-sided ones over k bins (a bin beside a corner belongs to the
    edge, not to the side that turns away there), capped at 63 deg where a side is seen end-on."""
    if len(u) < 2 * k:  # too short for one-sided slopes at every bin: a flat edge's growth
        return u + edge_loss_m
    left, right = np.full(len(u), np.inf), np.full(len(u), np.inf)
    left[k:] = (u[k:] - u[:-k]) / (v[k:] - v[:-k])
    right[:-k] = (u[k:] - u[:-k]) / (v[k:] - v[:-k])
    slope = np.minimum(np.abs(left), np.abs(right))
    return u + edge_loss_m * np.sqrt(1.0 + np.minimum(slope ** 2, 4.0))


def point_spacing(xy: np.ndarray, n: int = 4000) -> float:
    """Median distance between neighbouring points [m]: the camera's pixel footprint there."""
    q = xy[:: max(1, len(xy) // n)]
    d, _ = cKDTree(q).query(q, k=2)
    return float(np.median(d[:, 1]))
