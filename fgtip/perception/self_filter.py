"""The robot cut out of a camera cloud: points inside capsules around its links and tool (from
the joint angles, core.models.irb120.body_capsules) are not the object's."""
from __future__ import annotations

import numpy as np

Capsule = tuple[np.ndarray, np.ndarray, float]  # (start, end, radius) in {B} [m]


def outside_capsules(points: np.ndarray, capsules: list[Capsule] | tuple[Capsule, ...]) -> np.ndarray:
    """Whether each point (shape=(N, 3)) lies outside every capsule. shape=(N,) bool."""
    keep = np.ones(len(points), bool)
    for a, b, r in capsules:
        a, b = np.asarray(a, float), np.asarray(b, float)
        lo, hi = np.minimum(a, b) - r, np.maximum(a, b) + r
        near = np.flatnonzero(keep & ((points >= lo) & (points <= hi)).all(axis=1))  # box test first: cheap
        if len(near) == 0:
            continue
        d = b - a
        t = np.clip((points[near] - a) @ d / max(float(d @ d), 1e-12), 0.0, 1.0)
        inside = np.linalg.norm(points[near] - (a + t[:, None] * d), axis=1) < r
        keep[near[inside]] = False
    return keep
