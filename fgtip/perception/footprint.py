"""The footprint where the object meets the table, in the table frame {T} (x_T, y_T in the
plane): the pivot for tipping towards the robot and the width along the tipping direction."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.models.tilt import fit_circle
from fgtip.perception.boundary import contact_line, front_samples, merged_front, upper_hull_line
from fgtip.perception.errors import PerceptionError
from fgtip.perception.face import FaceSeen, rot
from fgtip.perception.settings import PerceptionSettings


@dataclass(frozen=True)
class Pivot2D:
    """Pivot in {T}: a point on the table and the edge direction y_O; x_O = y_O x z."""

    point: np.ndarray  # shape=(2,) [m]
    x_O: np.ndarray  # shape=(2,) unit, out of the footprint over the pivot
    round: bool  # a curved footprint: the point nearest the robot and the tangent there


def band_top(top_height: float, s: PerceptionSettings) -> float:
    """Upper bound of the footprint band [m]: band_high_m, or half a low object's height."""
    return min(s.band_high_m, 0.5 * top_height)


def band(obj_T: np.ndarray, top_height: float, s: PerceptionSettings) -> np.ndarray:
    """xy of the points in the footprint band (just above the table). shape=(N, 2)."""
    z = obj_T[:, 2]
    return obj_T[(z > s.band_low_m) & (z < band_top(top_height, s)), :2]


def pivot_towards(band_xy: np.ndarray, face: FaceSeen, towards_xy: np.ndarray, s: PerceptionSettings) -> Pivot2D:
    """The pivot facing the point towards_xy (the robot base). band_xy: the walls just above the
    table (the low camera); face: the footprint face from above (face.footprint_face; may be
    empty). Seen from the robot, the boundary's upper hull: its long edge whose normal is
    nearest the robot is the pivot edge, refined on its own samples; without one, a support line
    of the front samples (_support_line_slope); without that, a round footprint: a circle
    through the front samples and its point nearest the robot."""
    if len(face.xy) == 0 and len(band_xy) == 0:
        raise PerceptionError("neither the walls near the table nor a footprint face are seen: no pivot")
    centre = np.median(face.xy if len(face.xy) else band_xy, axis=0)
    d0 = towards_xy - centre
    d0 /= np.linalg.norm(d0)
    v, u = _front(band_xy, face, d0, s)
    # an edge is long against long_edge_m, or against a narrow object's whole front (a plank's
    # end); a circle's hull edges are a bin or two
    line = upper_hull_line(v, u, min(s.long_edge_m, 0.6 * float(np.ptp(v))) if len(v) else s.long_edge_m)
    if line is not None and abs(line[1]) < math.tan(math.radians(50)):
        b = line[1]  # the edge's normal, in the robot-direction frame
        return _edge(band_xy, face, rot(d0).T @ np.array([1.0, -b]) / math.hypot(1.0, b), s)
    slope = _support_line_slope(v, u, s) if len(v) else None
    if slope is not None:
        try:
            return _edge(band_xy, face, rot(d0).T @ np.array([1.0, -slope]) / math.hypot(1.0, slope), s)
        except PerceptionError:  # too few samples on its support line: judge it as before
            pass
    # no long edge: round - unless the circle through the front is far wider than the front (a
    # short straight face, a plank's end): then that face is the edge
    return _round(band_xy, face, d0, s) or _edge(band_xy, face, d0, s)


def _support_line_slope(v: np.ndarray, u: np.ndarray, s: PerceptionSettings, tol_m: float = 1.2e-3) -> float | None:
    """du/dv of a line that no boundary sample lies more than tol_m in front of and that holds
    samples within 2 tol_m over at least long_edge_m, within 50 deg of facing the robot; None
    when there is none. A
    straight edge whose upper hull broke into short pieces (wall samples step by ~1 mm, a
    prism's sides recede from its corners) has one; a round footprint's front curves back by
    r (1 - cos): a 28 mm radius leaves a 2.4 mm band after 23 mm."""
    best = None
    for i in range(len(v)):
        for j in range(i + 1, len(v)):
            if v[j] - v[i] < s.long_edge_m:
                continue
            b = (u[j] - u[i]) / (v[j] - v[i])
            if abs(b) > math.tan(math.radians(50)):
                continue
            off = u - (u[i] + b * (v - v[i]))  # sample minus line
            lift = off.max()
            if lift > tol_m:  # a sample in front of it: move the line out to it
                off = off - lift
            near = np.abs(off) <= 2 * tol_m
            if near.sum() < 3 or np.ptp(v[near]) < s.long_edge_m:
                continue
            if best is None or near.sum() > best[0]:
                best = (int(near.sum()), b)
    return None if best is None else best[1]


def _front(band_xy: np.ndarray, face: FaceSeen, x_O: np.ndarray, s: PerceptionSettings):
    """Boundary samples (v, u) towards x_O: the face's where it visibly ends, the walls' elsewhere."""
    b = band_xy @ rot(x_O).T
    walls = front_samples(b[:, 0], b[:, 1], s.bin_m)
    v, u, hidden = face.boundary(x_O, s.bin_m)
    return merged_front(walls, (v[~hidden], u[~hidden]), s.bin_m)


def _edge(band_xy: np.ndarray, face: FaceSeen, x_O: np.ndarray, s: PerceptionSettings) -> Pivot2D:
    for _ in range(2):  # the refined line's normal becomes the frame of the next pass
        v, u = _front(band_xy, face, x_O, s)
        if len(v) < 3:
            raise PerceptionError(f"only {len(v)} boundary bins towards the robot: the pivot edge is not seen")
        a, b, use = contact_line(v, u, s.contact_band_m)
        if not use.any():
            use = np.ones_like(use)
        x_new = rot(x_O).T @ np.array([1.0, -b]) / math.hypot(1.0, b)
        v_mid = 0.5 * (v[use].min() + v[use].max())
        if use.sum() * s.bin_m < 0.5 * s.long_edge_m:  # a line through a few stray samples
            raise PerceptionError(f"the pivot edge is seen over only {1e3 * use.sum() * s.bin_m:.0f} mm (its wall at a "
                                  "grazing angle to the low camera, its top edge hidden from above): turn or move the object")
        point = rot(x_O).T @ np.array([a + b * v_mid, v_mid])
        x_O = x_new
    return Pivot2D(point, x_O, False)


def _round(band_xy: np.ndarray, face: FaceSeen, d0: np.ndarray, s: PerceptionSettings,
           max_radius_per_span: float = 1.5) -> Pivot2D | None:
    """The circle through the front samples and its point nearest the robot; None when the
    circle's radius exceeds max_radius_per_span x the samples' extent (a straight front)."""
    v, u = _front(band_xy, face, d0, s)
    if len(v) < 5:
        raise PerceptionError(f"only {len(v)} boundary bins towards the robot: the footprint's front is not seen")
    c, r = fit_circle(np.column_stack([u, v]))
    for _ in range(2):  # keep the samples on the circle (drop side-face or stray bins)
        keep = np.abs(np.hypot(u - c[0], v - c[1]) - r) < 3e-3
        if keep.sum() < 5:
            raise PerceptionError("the footprint's front is neither straight nor round: no pivot")
        c, r = fit_circle(np.column_stack([u[keep], v[keep]]))
    if not np.isfinite(r) or r > max_radius_per_span * np.ptp(v[keep]):
        return None
    centre = rot(d0).T @ c
    return Pivot2D(centre + r * d0, d0, True)


def back_support(face: FaceSeen, pivot: Pivot2D, s: PerceptionSettings, max_back_tilt_deg: float = 15.0,
                 end_m: float = 0.005) -> tuple[float | None, float]:
    """How far behind the pivot line the footprint reaches, along -x_O [m] - the width - and
    the share of the far end (the boundary within end_m of its furthest reach) hidden from the
    camera; the width is None when more than s.hidden_share_max of it is. From the face's far
    boundary, grown back by the camera's edge loss. The far end is the support the object would
    tip over away from the robot: a straight edge across x_O (its contact line, where the middle
    of it lies - a maximum would take the corner that an axis error of a degree puts ~1 mm
    further out), else a corner between straight sides (their intersection: a corner loses
    more than its sides, the pixels at its tip), else a round end (the furthest reach)."""
    v, u, hidden = face.boundary(-pivot.x_O, s.bin_m)
    if len(u) == 0:
        raise PerceptionError("the object's far side is not seen from above: no width")
    if len(u) >= 9:  # the outermost bins (a side seen end-on) are not the reach
        v, u, hidden = v[3:-3], u[3:-3], hidden[3:-3]
    share = float(hidden[u >= u.max() - end_m].mean())
    if share > s.hidden_share_max:
        return None, share
    v, u = v[~hidden], u[~hidden]
    u0 = pivot.x_O @ pivot.point
    reach = float(u.max())
    line = upper_hull_line(v, u, s.long_edge_m)
    if line is not None and abs(line[1]) < math.tan(math.radians(max_back_tilt_deg)):
        a, b, use = contact_line(v, u, s.contact_band_m)
        v_mid = 0.5 * (v[use].min() + v[use].max()) if use.any() else float(np.median(v))
        return float(u0 + a + b * v_mid), share
    apex = corner_apex(v, u)
    if apex is not None and reach < apex <= reach + 3.0 * face.edge_loss_m:
        reach = apex
    return float(u0 + reach), share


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
