"""perceive(): the two cameras' clouds -> the object's geometry before contact (Perception)."""
from __future__ import annotations

import math
import time

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from core.interfaces import PointCloud
from fgtip.perception import footprint as fp
from fgtip.perception.cloud import check_in_images, merged_in_workspace, overhead_camera, voxel_grid
from fgtip.perception.errors import PerceptionError
from fgtip.perception.face import FaceSeen, footprint_face, point_spacing, rot
from fgtip.perception.occlusion import RayOcclusion
from fgtip.perception.result import Perception, PressCandidate
from fgtip.perception.segment import check_single_object, object_points
from fgtip.perception.settings import PerceptionSettings
from fgtip.perception.table import table_frame, table_plane
from fgtip.perception.top_face import top_face


def perceive(clouds: list[PointCloud], s: PerceptionSettings = PerceptionSettings(),
             robot_xy: tuple[float, float] = (0.0, 0.0)) -> Perception:
    """The object nearest the robot (whose base is at robot_xy in {B}), tipped towards it."""
    t = {"start": time.perf_counter()}
    pts, cam = merged_in_workspace(clouds, s)
    t["merge"] = time.perf_counter()
    sample = np.random.default_rng(0).choice(len(pts), min(len(pts), s.table_sample), replace=False)
    plane = table_plane(pts[sample], s)
    t["table"] = time.perf_counter()
    idx = object_points(pts, plane, s)
    check_in_images(pts[idx], cam[idx], clouds)
    obj_B, from_above = pts[idx], cam[idx] == overhead_camera(clouds)
    base_T_table = table_frame(plane)
    table_T_base = np.linalg.inv(base_T_table)
    obj = obj_B @ table_T_base[:3, :3].T + table_T_base[:3, 3]  # {T}: z is the height
    check_single_object(obj, obj[:, 2], s)
    t["segment"] = time.perf_counter()

    top = top_face(obj[from_above] if from_above.sum() >= 100 else obj, s)  # seen square on, not edge-on
    towards = (table_T_base @ np.r_[robot_xy, 0.0, 1.0])[:2]
    # the overhead camera sees faces as areas with little lateral noise: their outline is the
    # footprint's for a prism; the low camera sees the walls just above the table (the band)
    walls = fp.band(obj[~from_above], top.height, s)
    overhead = obj[from_above & (obj[:, 2] > fp.band_top(top.height, s))]
    if len(overhead) < 10:
        raise PerceptionError(f"the overhead camera sees {len(overhead)} points of the object: no top view")
    face_xy, face_height = footprint_face(overhead, walls, s.top_band_m, s.base_plate_m)
    edge_loss = s.edge_loss_px * point_spacing(face_xy if len(face_xy) else overhead[:, :2])
    camera_T = table_T_base[:3, :3] @ clouds[overhead_camera(clouds)].base_T_camera[:3, 3] + table_T_base[:3, 3]
    rays = RayOcclusion(camera_T, voxel_grid(obj, s.voxel_m), top.height)
    face = FaceSeen(face_xy, edge_loss, lambda xy, out: rays.hidden(xy, out, face_height, 2 * edge_loss))
    pivot = fp.pivot_towards(walls, face, towards, s)
    if not (np.isfinite(pivot.point).all() and np.isfinite(pivot.x_O).all()):
        raise PerceptionError("the footprint's boundary is too sparse to place the pivot edge (walls and top unseen)")
    width, width_note = _width(face, pivot, s)
    t["geometry"] = time.perf_counter()

    R = base_T_table[:3, :3]
    to_B = lambda p: R @ p + base_T_table[:3, 3]  # noqa: E731 - {T} point -> {B}
    x_O = np.r_[pivot.x_O, 0.0]
    y_O = np.cross([0.0, 0.0, 1.0], x_O)
    pivot_T = np.r_[pivot.point, 0.0]
    candidates = _press_candidates(top, pivot_T, x_O, s)
    push_T = pivot_T + [0.0, 0.0, min(s.push_height_m, 0.4 * top.height)]
    # the CoM stands over the footprint: the footprint face's outline and the walls' when a face
    # is seen (table noise and overhangs, a monitor's screen, widen the whole top view's)
    support = np.vstack([face.xy, walls]) if len(face.xy) >= 10 else obj[:, :2]
    try:
        outline = support[ConvexHull(support).vertices]
    except QhullError:
        raise PerceptionError("the object's outline seen from above is degenerate (all on a line)") from None
    com_T, sd_uv = _com_prior(outline, x_O[:2])
    x_c_mean = float(x_O[:2] @ (pivot.point - com_T))
    sd_B = np.sqrt(np.diag(R[:2, :2] @ rot(x_O[:2]).T @ np.diag(sd_uv ** 2) @ rot(x_O[:2]) @ R[:2, :2].T))
    notes = [width_note] if width_note else []
    tilt = math.degrees(math.acos(min(1.0, top.normal[2])))
    if tilt > s.top_normal_tolerance_deg:
        notes.append(f"top face tilted {tilt:.1f} deg from the table normal: no press candidates")
    t["end"] = time.perf_counter()
    keys = list(t)
    timings = {k: 1e3 * (t[k] - t[p]) for p, k in zip(keys, keys[1:])}
    timings["total"] = 1e3 * (t["end"] - t["start"])
    return Perception(
        pivot_point=to_B(pivot_T), pivot_axis=R @ y_O, round_footprint=pivot.round, width=width,
        width_sd=None if width is None else face.edge_loss_m / s.edge_loss_px,
        top_height=top.height, top_normal=R @ top.normal, push_point=to_B(push_T), push_direction=-(R @ x_O),
        press_candidates=(tuple(PressCandidate(to_B(c.point), c.h, c.a) for c in candidates)
                          if tilt <= s.top_normal_tolerance_deg else ()),
        com_xy_mean=to_B(np.r_[com_T, 0.0])[:2], com_xy_sd=sd_B, x_c_prior=(x_c_mean, float(sd_uv[0])),
        table_plane=plane, footprint_hull=np.array([to_B(np.r_[p, 0.0]) for p in outline]),
        object_points=obj_B, timings_ms=timings, notes=tuple(notes))


def _width(face: FaceSeen, pivot: fp.Pivot2D, s: PerceptionSettings) -> tuple[float | None, str | None]:
    """The footprint's width along x_O [m] and None, or None and why it is not known: no
    footprint face is seen from above, or its far side is hidden behind a taller part."""
    if len(face.xy) == 0:
        return None, ("no width: no level face seen from above that the walls stand on (a top that "
                      "overhangs its base, or a base hidden under it)")
    width, hidden = fp.back_support(face, pivot, s)
    if width is None:
        return None, (f"no width: the footprint's far side is hidden from the overhead camera at {hidden:.0%} "
                      "of its far end, behind a taller part; move the object nearer under that camera or turn it; "
                      "the x_c prior covers only what is seen")
    return width, None


def _press_candidates(top, pivot_T: np.ndarray, x_O: np.ndarray, s: PerceptionSettings) -> list[PressCandidate]:
    """Points on the top face along the line through the pivot's centre, from the pivot edge
    inwards every press_spacing_m, where the face extends a fingertip radius plus an inset
    around the point; ordered by a (distance from the pivot edge)."""
    y_O = np.cross([0.0, 0.0, 1.0], x_O)
    rel = top.points - pivot_T
    a_pts = -(rel @ x_O)  # into the footprint
    v_pts = rel @ y_O
    clearance = s.fingertip_radius_m + s.press_edge_inset_m
    on_line = np.abs(v_pts) < clearance
    if not on_line.any():
        return []
    a_lo, a_hi = a_pts[on_line].min() + clearance, a_pts[on_line].max() - clearance
    out = []
    n = top.normal
    for a in np.arange(max(a_lo, 0.0), a_hi + 1e-9, s.press_spacing_m):
        xy = pivot_T[:2] - a * x_O[:2]
        near = np.hypot(top.points[:, 0] - xy[0], top.points[:, 1] - xy[1]) < s.fingertip_radius_m
        if near.sum() < 5:
            continue
        z = top.centroid[2] - (n[0] * (xy[0] - top.centroid[0]) + n[1] * (xy[1] - top.centroid[1])) / n[2]
        out.append(PressCandidate(np.r_[xy, z], float(z), float(a)))
    return out


def _com_prior(outline: np.ndarray, x_O: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid of the footprint's convex outline (the face's and the walls'), and an SD per axis
    (x_O, y_O) of a CoM anywhere in it with equal chance: vision sees the shape, not the density,
    and a standing object's CoM lies over its footprint. extent / sqrt(12) each way."""
    x, y = outline[:, 0], outline[:, 1]
    cross = x * np.roll(y, -1) - np.roll(x, -1) * y
    area = cross.sum() / 2
    c = np.array([((x + np.roll(x, -1)) * cross).sum(), ((y + np.roll(y, -1)) * cross).sum()]) / (6 * area)
    uv = outline @ rot(x_O).T
    return c, np.ptp(uv, axis=0) / math.sqrt(12)
