"""The footprint where the object meets the table, in the table frame {T} (x_T, y_T in the
plane): the pivot for tipping towards the robot and the width along the tipping direction."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fgtip.models.tilt import fit_circle
from fgtip.perception.boundary import contact_line, front_samples, merged_front, upper_hull_line
from fgtip.perception.errors import PerceptionError
from fgtip.perception.settings import PerceptionSettings


@dataclass(frozen=True)
class Pivot2D:
    """Pivot in {T}: a point on the table and the edge direction y_O; x_O = y_O x z."""

    point: np.ndarray  # shape=(2,) [m]
    x_O: np.ndarray  # shape=(2,) unit, out of the footprint over the pivot
    round: bool  # a curved footprint: the point nearest the robot and the tangent there


def footprint_face(above_T: np.ndarray, walls_xy: np.ndarray, band_m: float, min_points: int = 200,
                   min_share: float = 0.05) -> tuple[np.ndarray, float]:
    """The lowest broad level face the overhead camera sees that the walls stand on - a prism's
    top, or a monitor's base under its screen: the face whose outline is the footprint's - as
    (xy shape=(N, 2), its height [m]). Empty (and NaN) when none is (a monitor's screen top
    overhangs its base's walls). above_T: the overhead camera's object points above the band,
    in {T}, shape=(N, 3); walls_xy: the low camera's band points. Level faces show as sharp
    peaks in the height histogram (10 mm windows: the depth noise spreads a face over two 5 mm
    bins); walls seen obliquely spread over heights."""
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
            if walls_stand_on(walls_xy, face):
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
    from scipy.spatial import ConvexHull, QhullError
    try:
        eq = ConvexHull(face_xy).equations  # rows (n, offset): n . p + offset <= 0 inside
    except QhullError:  # all on a line: no face
        return False
    outside = (walls_xy @ eq[:, :2].T + eq[:, 2]).max(axis=1)
    return float((outside > margin_m).mean()) < max_outside


def rot(x_O: np.ndarray) -> np.ndarray:
    """Rows (x_O, y_O) in {T} coordinates: uv = rot @ xy. y_O = z x x_O."""
    return np.array([x_O, [-x_O[1], x_O[0]]])


def band_top(top_height: float, s: PerceptionSettings) -> float:
    """Upper bound of the footprint band [m]: band_high_m, or half a low object's height."""
    return min(s.band_high_m, 0.5 * top_height)


def band(obj_T: np.ndarray, top_height: float, s: PerceptionSettings) -> np.ndarray:
    """xy of the points in the footprint band (just above the table). shape=(N, 2)."""
    z = obj_T[:, 2]
    return obj_T[(z > s.band_low_m) & (z < band_top(top_height, s)), :2]


def pivot_towards(band_xy: np.ndarray, top_xy: np.ndarray, towards_xy: np.ndarray, s: PerceptionSettings,
                  edge_loss_m: float = 0.0) -> Pivot2D:
    """The pivot facing the point towards_xy (the robot base). band_xy: the walls just above the
    table (the low camera); top_xy: the face seen from above whose outline is the footprint's
    (footprint_face; may be empty). Seen from the robot, the boundary's upper hull: its long edge whose normal is
    nearest the robot is the pivot edge, refined on its own samples; without one, a round
    footprint: a circle through the front samples and its point nearest the robot."""
    if len(top_xy) == 0 and len(band_xy) == 0:
        raise PerceptionError("neither the walls near the table nor a footprint face are seen: no pivot")
    centre = np.median(top_xy if len(top_xy) else band_xy, axis=0)
    d0 = towards_xy - centre
    d0 /= np.linalg.norm(d0)
    v, u = _front(band_xy, top_xy, d0, s, edge_loss_m)
    line = upper_hull_line(v, u, s.long_edge_m)
    if line is not None and abs(line[1]) < math.tan(math.radians(50)):
        b = line[1]  # the edge's normal, in the robot-direction frame
        return _edge(band_xy, top_xy, rot(d0).T @ np.array([1.0, -b]) / math.hypot(1.0, b), s, edge_loss_m)
    return _round(band_xy, top_xy, d0, s, edge_loss_m)


def grown(v: np.ndarray, u: np.ndarray, edge_loss_m: float, k: int = 3) -> np.ndarray:
    """Boundary samples of a face seen from above moved out by the edge_loss_m the camera drops
    at a depth edge, along the boundary's normal: at fixed v, edge_loss / cos(slope). The slope
    is the flatter of the two one-sided ones over k bins (a bin beside a corner belongs to the
    edge, not to the side that turns away there), capped at 63 deg where a side is seen end-on."""
    if len(u) < k + 1:
        return u + edge_loss_m
    left, right = np.full(len(u), np.inf), np.full(len(u), np.inf)
    left[k:] = (u[k:] - u[:-k]) / (v[k:] - v[:-k])
    right[:-k] = (u[k:] - u[:-k]) / (v[k:] - v[:-k])
    slope = np.minimum(np.abs(left), np.abs(right))
    return u + edge_loss_m * np.sqrt(1.0 + np.minimum(slope ** 2, 4.0))


def _front(band_xy, top_xy, x_O, s, edge_loss_m: float = 0.0):
    """Boundary samples (v, u) towards x_O from the walls and the top face together."""
    R = rot(x_O)
    b, t = band_xy @ R.T, top_xy @ R.T
    walls = front_samples(b[:, 0], b[:, 1], s.bin_m)
    v, u = front_samples(t[:, 0], t[:, 1], s.bin_m, stat="area", min_points=2)
    areas = (v, grown(v, u, edge_loss_m))
    return merged_front(walls, areas, s.bin_m)


def _edge(band_xy, top_xy, x_O: np.ndarray, s: PerceptionSettings, edge_loss_m: float = 0.0) -> Pivot2D:
    for _ in range(2):  # the refined line's normal becomes the frame of the next pass
        v, u = _front(band_xy, top_xy, x_O, s, edge_loss_m)
        if len(v) < 3:
            raise PerceptionError(f"only {len(v)} boundary bins towards the robot: the pivot edge is not seen")
        a, b, use = contact_line(v, u, s.contact_band_m)
        if not use.any():
            use = np.ones_like(use)
        x_new = rot(x_O).T @ np.array([1.0, -b]) / math.hypot(1.0, b)
        v_mid = 0.5 * (v[use].min() + v[use].max())
        point = rot(x_O).T @ np.array([a + b * v_mid, v_mid])
        x_O = x_new
    return Pivot2D(point, x_O, False)


def _round(band_xy, top_xy, d0: np.ndarray, s: PerceptionSettings, edge_loss_m: float = 0.0) -> Pivot2D:
    v, u = _front(band_xy, top_xy, d0, s, edge_loss_m)
    if len(v) < 5:
        raise PerceptionError(f"only {len(v)} boundary bins towards the robot: the footprint's front is not seen")
    c, r = fit_circle(np.column_stack([u, v]))
    for _ in range(2):  # keep the samples on the circle (drop side-face or stray bins)
        keep = np.abs(np.hypot(u - c[0], v - c[1]) - r) < 3e-3
        if keep.sum() < 5:
            raise PerceptionError("the footprint's front is neither straight nor round: no pivot")
        c, r = fit_circle(np.column_stack([u[keep], v[keep]]))
    centre = rot(d0).T @ c
    return Pivot2D(centre + r * d0, d0, True)


def back_support(top_xy: np.ndarray, pivot: Pivot2D, s: PerceptionSettings, edge_loss_m: float = 0.0,
                 max_back_tilt_deg: float = 15.0) -> float:
    """How far behind the pivot line the footprint reaches, along -x_O [m]: the width, from the
    far boundary of what the overhead camera sees, grown back by the edge_loss_m the camera
    drops at a depth edge along the boundary's normal (at fixed v: edge_loss / cos(slope)).
    The far end is the support the object would tip over away from the robot: a straight edge
    across x_O (its contact line, where the middle of it lies - a maximum would take the corner
    that an axis error of a degree puts ~1 mm further out), else a corner between straight
    sides (their intersection: a corner loses more than its sides, the pixels at its tip), else
    a round end (the furthest reach)."""
    uv = top_xy @ rot(pivot.x_O).T
    u0 = pivot.x_O @ pivot.point
    v, u = front_samples(-uv[:, 0], uv[:, 1], s.bin_m, stat="area", min_points=2)
    if len(u) == 0:
        raise PerceptionError("the object's far side is not seen from above: no width")
    u = grown(v, u, edge_loss_m)
    if len(u) >= 9:
        v, u = v[3:-3], u[3:-3]  # the outermost bins (a side seen end-on) are not the reach
    reach = float(u.max())
    line = upper_hull_line(v, u, s.long_edge_m)
    if line is not None and abs(line[1]) < math.tan(math.radians(max_back_tilt_deg)):
        a, b, use = contact_line(v, u, s.contact_band_m)
        v_mid = 0.5 * (v[use].min() + v[use].max()) if use.any() else float(np.median(v))
        return float(u0 + a + b * v_mid)
    apex = corner_apex(v, u)
    if apex is not None and reach < apex <= reach + 3.0 * edge_loss_m:
        reach = apex
    return float(u0 + reach)


def corner_apex(v: np.ndarray, u: np.ndarray, near_m: tuple[float, float] = (0.004, 0.014),
                far_m: tuple[float, float] = (0.014, 0.028), max_turn_deg: float = 10.0,
                min_slope: float = 0.2) -> float | None:
    """u where the two sides of a pointed far end meet, from boundary samples (v, u) with the
    far end at the largest u; None unless both sides are straight (lines fitted 4-14 mm and
    14-28 mm behind the end turn by less than max_turn_deg: a round end of radius < 0.15 m turns
    by more) and converge. shape of v, u: (K,)."""
    i = int(np.argmax(u))
    end = u[i]
    lines = []
    for side in (v < v[i], v > v[i]):
        fits = []
        for lo, hi in (near_m, far_m, (near_m[0], far_m[1])):
            m = side & (u <= end - lo) & (u >= end - hi)
            if m.sum() < 4:
                return None
            fits.append(np.polyfit(v[m], u[m], 1))  # (slope, intercept)
        if abs(math.degrees(math.atan(fits[0][0]) - math.atan(fits[1][0]))) > max_turn_deg:
            return None
        lines.append(fits[2])
    (b_lo, a_lo), (b_hi, a_hi) = lines
    if not (b_lo > min_slope and b_hi < -min_slope):
        return None
    v_apex = (a_hi - a_lo) / (b_lo - b_hi)
    return float(a_lo + b_lo * v_apex)


def point_spacing(xy: np.ndarray, n: int = 4000) -> float:
    """Median distance between neighbouring points [m]: the camera's pixel footprint there."""
    from scipy.spatial import cKDTree
    q = xy[:: max(1, len(xy) // n)]
    d, _ = cKDTree(q).query(q, k=2)
    return float(np.median(d[:, 1]))
