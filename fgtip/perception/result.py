"""What perception hands the planner and the session, in {B}."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class PressCandidate:
    point: np.ndarray  # shape=(3,) on the top face, {B} [m]
    h: float  # top-face height above the table there [m]
    a: float  # horizontal distance from the pivot edge into the footprint [m]


@dataclass(frozen=True)
class Perception:
    pivot_point: np.ndarray  # shape=(3,) on the table, {B} [m]
    pivot_axis: np.ndarray  # shape=(3,) y_O, unit; x_O = y_O x z points from the footprint over the edge
    round_footprint: bool
    width: float | None  # footprint extent along x_O [m]; None when not seen (notes say why)
    top_height: float  # [m] above the table
    top_normal: np.ndarray  # shape=(3,) in {B}
    push_point: np.ndarray  # shape=(3,) low on the face over the pivot [m]
    push_direction: np.ndarray  # shape=(3,) horizontal, into the object (-x_O)
    press_candidates: tuple[PressCandidate, ...]
    com_xy_mean: np.ndarray  # shape=(2,) {B} [m]
    com_xy_sd: np.ndarray  # shape=(2,) [m] along x_B, y_B
    x_c_prior: tuple[float, float]  # (mean, sd) [m]: the planar prior as the distance from the pivot edge
    table_plane: np.ndarray  # shape=(4,) a x + b y + c z + d = 0 in {B}
    footprint_hull: np.ndarray  # shape=(K, 3) the footprint's convex outline (face and walls) on the table, {B}
    # the width's SD [m]: one pixel of the overhead camera at the face, the growth for its edge
    # loss being the correction with the least certain size
    width_sd: float | None = None
    object_points: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))
    timings_ms: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def x_O(self) -> np.ndarray:
        return np.cross(self.pivot_axis, [0.0, 0.0, 1.0])

    def to_json(self) -> dict:
        """The `fgtip.perceive --json` record (issue 4's schema), {B}, metres."""
        def r(v):
            return [round(float(x), 6) for x in v]
        return {"pivot": {"point": r(self.pivot_point), "axis": r(self.pivot_axis)},
                "width": None if self.width is None else round(self.width, 6),
                "width_sd": None if self.width_sd is None else round(self.width_sd, 6), "top_height": round(self.top_height, 6),
                "push": {"point": r(self.push_point), "direction": r(self.push_direction)},
                "press_candidates": [{"point": r(c.point), "h": round(c.h, 6), "a": round(c.a, 6)}
                                     for c in self.press_candidates],
                "com_xy_prior": {"mean": r(self.com_xy_mean), "sd": r(self.com_xy_sd),
                                 "note": "uniform over the footprint: vision cannot see the density"},
                "round_footprint": self.round_footprint, "notes": list(self.notes)}
