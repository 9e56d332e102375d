"""Whether the arm's joint-space move sweeps through the object: the arm and tool as capsules
(core.models.irb120.body_capsules) against the object as perception sees it, a prism over its
footprint hull up to its top. Joint moves (RAPID's MoveAbsJ, the drivers' move_joints) check
nothing; the caller picks a path that clears the work."""
from __future__ import annotations

import numpy as np

from core.models import irb120 as K


def distance_to_polygon(xy: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance of points shape=(N, 2) to a convex polygon shape=(M, 2) (counter-clockwise or
    not): 0 inside. shape=(N,) [m]."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("nmk,mk->nm", xy[:, None, :] - a[None], ab) / np.einsum("mk,mk->m", ab, ab), 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    d = np.linalg.norm(xy[:, None, :] - closest, axis=2).min(axis=1)
    cross = ab[None, :, 0] * (xy[:, None, 1] - a[None, :, 1]) - ab[None, :, 1] * (xy[:, None, 0] - a[None, :, 0])
    inside = np.all(cross >= 0, axis=1) | np.all(cross <= 0, axis=1)
    return np.where(inside, 0.0, d)


def capsules_hit_prism(capsules, hull_xy: np.ndarray, top_z: float, margin_m: float, step_m: float = 0.01) -> bool:
    """Any capsule (start, end, radius) within margin_m of the prism over hull_xy from the
    table (z = 0) to top_z, sampled every step_m along each capsule's axis."""
    for a, b, r in capsules:
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / step_m)) + 1)
        p = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        gap = r + margin_m
        low = p[:, 2] < top_z + gap
        if np.any(low) and np.any(distance_to_polygon(p[low, :2], hull_xy) < gap):
            return True
    return False


def joint_path_hits(q0: np.ndarray, q1: np.ndarray, flange_T_tip: np.ndarray, hull_xy: np.ndarray, top_z: float,
                    margin_m: float = 0.02, steps: int = 40) -> bool:
    """A straight joint-space move q0 -> q1 (every joint arriving together) sweeps the arm or tool
    within margin_m of the object's prism."""
    return any(capsules_hit_prism(K.body_capsules(q0 + (q1 - q0) * k / steps, flange_T_tip), hull_xy, top_z, margin_m)
               for k in range(steps + 1))
