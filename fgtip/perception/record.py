"""Logging a perception to a rerun recording (.rrd): the clouds, the object, the footprint
outline, the pivot with its axis and tipping direction, the push and the press candidates,
all in {B}. Open it with the rerun viewer (`rerun FILE.rrd`)."""
from __future__ import annotations

import numpy as np
import rerun as rr

from core.interfaces import PointCloud
from fgtip.perception.result import Perception


def log_perception(rec: rr.RecordingStream, clouds: list[PointCloud], p: Perception, root: str = "world") -> None:
    for c in clouds:
        pts = np.asarray(c.points)[:: max(1, len(c.points) // 100_000)]  # a viewer, not an archive
        rec.log(f"{root}/clouds/{c.serial or 'camera'}", rr.Points3D(pts, radii=0.001, colors=(150, 150, 150)))
    rec.log(f"{root}/object", rr.Points3D(p.object_points, radii=0.0015, colors=(40, 120, 220)))
    outline = np.vstack([p.footprint_hull, p.footprint_hull[:1]])
    rec.log(f"{root}/footprint", rr.LineStrips3D([outline], colors=(250, 200, 0)))
    half = 0.5 * max(0.05, p.width or 0.0)
    edge = np.array([p.pivot_point - half * p.pivot_axis, p.pivot_point + half * p.pivot_axis])
    rec.log(f"{root}/pivot/edge", rr.LineStrips3D([edge], colors=(230, 40, 40), radii=0.002))
    rec.log(f"{root}/pivot/x_O", rr.Arrows3D(origins=[p.pivot_point], vectors=[0.05 * p.x_O], colors=(230, 40, 40)))
    rec.log(f"{root}/push", rr.Arrows3D(origins=[p.push_point], vectors=[0.04 * p.push_direction], colors=(40, 200, 80)))
    if p.press_candidates:
        rec.log(f"{root}/press_candidates", rr.Points3D([c.point for c in p.press_candidates], radii=0.003,
                                                         colors=(200, 60, 200),
                                                         labels=[f"a={1e3 * c.a:.0f} mm" for c in p.press_candidates]))


def save_perception(path: str, clouds: list[PointCloud], p: Perception) -> None:
    """One recording file with the perception in it."""
    rec = rr.RecordingStream("fgtip-perception")
    rec.save(path)
    log_perception(rec, clouds, p)
    rec.flush()
