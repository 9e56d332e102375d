"""The footprint's boundary from noisy points, in the 2-D frame of a tipping direction: u along
x_O (out of the footprint towards the pivot), v along y_O. Each bin of v holds a surface seen
with depth noise; its boundary is the median of the points near the bin's extreme, then
re-centred on the fitted line, so that the noise is averaged, not maximised (a hull of raw
points sits ~2 sigma outside the true surface)."""
from __future__ import annotations

import numpy as np


def front_samples(u: np.ndarray, v: np.ndarray, bin_m: float, window_m: float = 0.006,
                  min_points: int = 5, stat: str = "wall") -> tuple[np.ndarray, np.ndarray]:
    """(v centres, u boundary) of the bins along v. stat "wall": a surface seen edge-on (a
    side wall), whose points pile up at the boundary with depth noise: the median u of the
    points within window_m of the bin's 90th percentile. stat "area": a face seen from above, whose
    points spread evenly up to the boundary: the bin's largest u. shape=(K,), (K,)."""
    k = np.floor(v / bin_m).astype(int)
    order = np.argsort(k, kind="stable")
    k, u_s = k[order], u[order]
    starts = np.flatnonzero(np.r_[True, np.diff(k) != 0])
    ends = np.r_[starts[1:], len(k)]
    vc, ub = [], []
    for a, b in zip(starts, ends):
        if b - a < min_points:
            continue
        x = u_s[a:b]
        if stat == "area":
            vc.append((k[a] + 0.5) * bin_m)
            ub.append(x.max())
            continue
        ref = np.percentile(x, 90)  # not the max: a few stray points (table noise) lie in front
        near = x[np.abs(x - ref) < window_m]
        if len(near) >= min_points // 2 + 1:
            vc.append((k[a] + 0.5) * bin_m)
            ub.append(np.median(near))
    return np.asarray(vc), np.asarray(ub)


def merged_front(walls: tuple[np.ndarray, np.ndarray], areas: tuple[np.ndarray, np.ndarray],
                 bin_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The footprint face's boundary seen from above (areas), and the walls' in the bins it
    leaves empty. The face is the footprint's outline (footprint.footprint_face checks that
    the walls stand on it), seen square on with less noise than walls seen edge-on; taking the
    further of two unbiased estimates per bin would bias the edge outwards. shape=(K,), (K,)."""
    best: dict[int, float] = {}
    for v, u in (walls, areas):  # areas last: they overwrite
        for vi, ui in zip(np.floor(np.asarray(v) / bin_m).astype(int), u):  # v: bin centres (k + 0.5) bin_m
            best[vi] = ui
    keys = np.array(sorted(best), dtype=int)
    return (keys + 0.5) * bin_m, np.array([best[k] for k in keys])


def upper_hull(v: np.ndarray, u: np.ndarray) -> list[tuple[float, float]]:
    """Vertices (v, u) of the samples' upper convex hull, by increasing v (monotone chain)."""
    hull: list[tuple[float, float]] = []
    for p in sorted(zip(v, u)):
        while len(hull) >= 2 and ((hull[-1][0] - hull[-2][0]) * (p[1] - hull[-2][1])
                                  - (hull[-1][1] - hull[-2][1]) * (p[0] - hull[-2][0])) >= 0:
            hull.pop()
        hull.append(p)
    return hull


def upper_hull_line(v: np.ndarray, u: np.ndarray, min_length_m: float = 0.0) -> tuple[float, float] | None:
    """The supporting line u = a + b v of the samples from above: among the upper hull's edges
    at least min_length_m long (along v), the one whose normal is nearest +u (|b| smallest),
    as (a, b); None if there is no such edge."""
    hull = upper_hull(v, u)
    if len(hull) == 1:
        return (hull[0][1], 0.0) if min_length_m == 0 else None
    edges = [(p, q) for p, q in zip(hull, hull[1:]) if q[0] - p[0] >= min_length_m]
    if not edges:
        return None
    (v0, u0), (v1, u1) = min(edges, key=lambda e: abs((e[1][1] - e[0][1]) / (e[1][0] - e[0][0])))
    b = (u1 - u0) / (v1 - v0)
    return u0 - b * v0, b


def contact_line(v: np.ndarray, u: np.ndarray, band_m: float) -> tuple[float, float, np.ndarray]:
    """Least-squares line u = a + b v through the samples within band_m of the supporting line
    (the edge's own samples: a flat face's whole length, a curved front's cap), iterated once.
    Returns (a, b, mask of the samples used)."""
    a, b = upper_hull_line(v, u)
    use = u > a + b * v - band_m
    for _ in range(2):
        if use.sum() >= 2:
            b, a = np.polyfit(v[use], u[use], 1)
        use = np.abs(u - (a + b * v)) < band_m
    return float(a), float(b), use
