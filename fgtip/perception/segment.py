"""The object in front of the robot: DBSCAN over the voxel grid above the table, the cluster
nearest the robot base, then every full-resolution point of it."""
from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from fgtip.perception.cloud import voxel_grid
from fgtip.perception.errors import NoObjectError, ObjectsTouchingError, PartlyOutOfViewError
from fgtip.perception.settings import PerceptionSettings
from fgtip.perception.table import heights


def object_points(points: np.ndarray, plane: np.ndarray, s: PerceptionSettings, check_view: bool = True,
                  expected: np.ndarray | None = None) -> np.ndarray:
    """Indices into points of the object (full resolution). points: every point in the
    workspace; plane: the table. Clusters are seeded well above the table, where depth noise
    cannot reach (seed_height_m), then grown down towards it. The object is the cluster nearest
    the robot base with the parts of it the cameras see apart - or, given expected (shape=(K,
    3), where the object should be now: its rest cloud moved by a guess of its motion), every
    cluster that lies there (an arm in front splits a tipping object's view). check_view:
    refuse an object that reaches the workspace's side (PartlyOutOfViewError)."""
    import open3d as o3d  # lazy: 0.7 s to import, and a refused command needs none of it
    h_all = heights(points, plane)
    above = h_all > s.above_table_m
    grid = voxel_grid(points[above], s.voxel_m)
    grid_h = heights(grid, plane)
    seeds = grid[grid_h > s.seed_height_m]
    if len(seeds) < s.object_min_points:
        raise NoObjectError(f"nothing stands on the table in the workspace ({len(seeds)} voxels higher than "
                            f"{1e3 * s.seed_height_m:.0f} mm above it)")
    # DBSCAN on a coarser grid than the geometry's: the clusters only need to be told apart
    seeds = voxel_grid(seeds, s.cluster_voxel_m)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(seeds))
    labels = np.asarray(pc.cluster_dbscan(s.cluster_eps_m, s.cluster_min_points))
    order = np.argsort(labels, kind="stable")
    bounds = np.searchsorted(labels[order], np.arange(labels.max() + 2))
    parts = [seeds[order[bounds[k]:bounds[k + 1]]] for k in range(labels.max() + 1)]
    parts = [c for c in parts if len(c) >= s.cluster_min_points]
    if expected is not None:
        cluster = _parts_where_expected(parts, expected, s)
    else:
        cluster = _nearest_with_its_parts(parts, points[np.abs(h_all) < s.table_distance_m, :2], s)
    # grow down: the voxels clear of the table's noise within a neighbourhood of the cluster,
    # twice (the full-resolution points below them join within 1.5 voxels)
    clear = grid[grid_h > s.grow_height_m]
    lo, hi = cluster.min(axis=0) - 3 * s.cluster_eps_m, cluster.max(axis=0) + 3 * s.cluster_eps_m
    clear = clear[((clear >= lo) & (clear <= hi)).all(axis=1)]  # two growth steps cannot reach further
    for _ in range(2):
        dist, _ = cKDTree(cluster).query(clear, distance_upper_bound=s.cluster_eps_m)
        cluster = clear[np.isfinite(dist)]
    if check_view:
        check_in_view(cluster, s)
    lo, hi = cluster.min(axis=0) - s.voxel_m, cluster.max(axis=0) + s.voxel_m
    idx = np.flatnonzero(above & ((points >= lo) & (points <= hi)).all(axis=1))
    dist, _ = cKDTree(cluster).query(points[idx], distance_upper_bound=s.voxel_m * 1.5)
    return idx[np.isfinite(dist)]


def _parts_where_expected(parts: list[np.ndarray], expected: np.ndarray, s: PerceptionSettings) -> np.ndarray:
    """Every cluster with a tenth of its voxels within expected_m of the expected cloud."""
    tree = cKDTree(expected)
    there = [c for c in parts if np.isfinite(tree.query(c, distance_upper_bound=s.expected_m)[0]).mean() >= 0.1]
    if not there:
        raise NoObjectError(f"nothing above the table within {1e3 * s.expected_m:.0f} mm of where the object should be")
    return np.vstack(there)


def _nearest_with_its_parts(parts: list[np.ndarray], table_xy: np.ndarray, s: PerceptionSettings) -> np.ndarray:
    """The cluster nearest the robot base (at the origin), with the parts of it the cameras see
    apart (a monitor's screen over its base, its thin neck hidden): clusters standing over the
    same ground, seen from above - a tenth of either within reach of the other (a thin screen
    lies wholly over a broad base), or a long strip of it (the back of a base, seen apart from
    its front beyond the screen's shadow), or one whose gap to it is ground no camera sees (the
    shadow under a screen). table_xy: where the table is seen, shape=(N, 2)."""
    big = [c for c in parts if len(c) >= s.object_min_points_coarse]
    if not big:
        raise NoObjectError(f"no cluster of >= {s.object_min_points_coarse} voxels above the table")
    cluster = min(big, key=lambda c: float(np.linalg.norm(np.median(c[:, :2], axis=0))))
    seen = TableSeen(table_xy, s.voxel_m)
    rest = [c for c in parts if c is not cluster]
    for _ in range(3):
        tree, joined = cKDTree(cluster[:, :2]), []
        for c in rest:
            d, j = tree.query(c[:, :2], distance_upper_bound=s.join_gap_m)
            near = d < s.cluster_eps_m
            near_back = np.isfinite(cKDTree(c[:, :2]).query(cluster[:, :2], distance_upper_bound=s.cluster_eps_m)[0])
            if max(near.mean(), near_back.mean()) > 0.1 or near.sum() >= s.join_strip_voxels:
                joined.append(c)
            elif np.isfinite(d).any():
                k = np.argsort(d)[:16]
                k = k[np.isfinite(d[k])]
                if seen.hidden_between(c[k, :2], cluster[j[k], :2]) >= 0.75:
                    joined.append(c)
        if not joined:
            break
        cluster = np.vstack([cluster, *joined])
        rest = [c for c in rest if not any(c is j for j in joined)]
    return cluster


def check_in_view(cluster: np.ndarray, s: PerceptionSettings) -> None:
    lo, hi = np.asarray(s.workspace_min), np.asarray(s.workspace_max)
    near_side = (cluster[:, :2].min(axis=0) < lo[:2] + s.edge_margin_m) | (cluster[:, :2].max(axis=0) > hi[:2] - s.edge_margin_m)
    if near_side.any() or cluster[:, 2].max() > hi[2] - s.edge_margin_m:
        raise PartlyOutOfViewError(
            f"the object in front of the robot reaches the edge of the cameras' workspace (x {lo[0]:.2f}..{hi[0]:.2f}, "
            f"y {lo[1]:.2f}..{hi[1]:.2f}, z up to {hi[2]:.2f} m): move it into view")


def check_single_object(points: np.ndarray, h: np.ndarray, s: PerceptionSettings, cell_m: float = 0.005) -> None:
    """Two objects touching make one cluster. Seen from above, a single object here has one
    broad top: two broad plateaus whose heights are separated by a gap of levels_gap_m with no
    top in between, each at least min_area and min_height up, mean two objects. Levels come from
    gaps in the distribution of the cells' top heights, so a noisy or sloped top stays one (a
    monitor's screen top is too small and its base too low to count; two touching objects of
    one height are not detected)."""
    min_area, min_height = 0.05 * 0.05, 0.05  # a top this broad and this high above the table
    ij = np.floor(points[:, :2] / cell_m).astype(int)
    ij -= ij.min(axis=0)
    top = np.full(ij.max(axis=0) + 1, -np.inf)
    np.maximum.at(top, (ij[:, 0], ij[:, 1]), h)
    occupied = np.isfinite(top) & (top >= min_height)
    z = np.sort(top[occupied])
    if len(z) == 0:
        return
    cuts = z[:-1][np.diff(z) > s.levels_gap_m]  # a level ends where the next top is a gap higher
    level = np.searchsorted(cuts, top, side="left")
    plateaus = []
    for lv in range(len(cuts) + 1):
        mask = occupied & (level == lv)
        lab, n = ndimage.label(mask)
        if n == 0:
            continue
        areas = np.bincount(lab.ravel())[1:] * cell_m ** 2
        if (areas >= min_area).any():
            plateaus.append(float(np.median(top[mask])))
    if len(plateaus) >= 2:
        raise ObjectsTouchingError(
            f"the object in front of the robot touches another: {len(plateaus)} separate top faces at "
            f"{', '.join(f'{z:.2f}' for z in sorted(plateaus))} m in one cluster; separate them")


class TableSeen:
    """Where the cameras see the table, on a grid of cell_m: xy shape=(N, 2) of table points."""

    def __init__(self, xy: np.ndarray, cell_m: float):
        self.cell = cell_m
        self.origin = xy.min(axis=0) if len(xy) else np.zeros(2)
        ij = np.floor((xy - self.origin) / cell_m).astype(int)
        self.seen = np.zeros(tuple(ij.max(axis=0) + 1) if len(ij) else (1, 1), bool)
        self.seen[ij[:, 0], ij[:, 1]] = True

    def hidden_between(self, a: np.ndarray, b: np.ndarray) -> float:
        """Share of the segments a[i]-b[i] (shape=(K, 2) each) along which the table is seen in at
        most a tenth of the cells (a cell in from either end)."""
        if len(a) == 0:
            return 0.0
        hidden = []
        for p, q in zip(a, b):
            n = int(np.linalg.norm(q - p) / (0.5 * self.cell))
            if n < 5:
                hidden.append(False)  # no room for unseen ground
                continue
            t = np.linspace(0.0, 1.0, n)[2:-2]
            ij = np.floor((p + t[:, None] * (q - p) - self.origin) / self.cell).astype(int)
            inside = (ij >= 0).all(axis=1) & (ij < self.seen.shape).all(axis=1)
            seen = np.zeros(len(t), bool)
            seen[inside] = self.seen[ij[inside, 0], ij[inside, 1]]
            hidden.append(seen.mean() <= 0.1)
        return float(np.mean(hidden))
