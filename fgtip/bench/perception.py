"""Perception benchmark: the four paper objects at seeded random poses in the sim cell (depth
noise on), errors against the scene's truth, and the pipeline's time on the two clouds."""
from __future__ import annotations

import math
import statistics
import time

import numpy as np

from fgtip.perception.pipeline import perceive
from scenes.objects import PAPER, load_spec

# Poses of {P} inside both cameras' views (scenes/cameras.py): x, y [m], yaw [rad]
RANGES = {"default": ((0.40, 0.55), (-0.12, 0.12), (-math.radians(30), math.radians(30))),
          "monitor": ((0.47, 0.53), (-0.03, 0.03), (-math.radians(30), math.radians(30)))}
# The monitor's base behind its screen is seen from the overhead camera up to x ~ 0.53 m; further
# away the screen hides it and perception reports no width (tests/test_perception.py).


def random_poses(name: str, n: int, seed: int) -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(seed)
    (x0, x1), (y0, y1), (a0, a1) = RANGES.get(name, RANGES["default"])
    return [(float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)), float(rng.uniform(a0, a1))) for _ in range(n)]


def truth_pivot(spec, pose) -> tuple[np.ndarray, np.ndarray, bool]:
    """(point, axis, round) in {B}: the near edge; for a round base the rim point nearest the
    robot and the tangent there."""
    from scenes.cell import object_orientation
    x, y, yaw = pose
    x_P = object_orientation(yaw)[:, 0]
    if spec.name == "flashlight":
        c = np.array([x, y, 0.0])
        d = -c / np.linalg.norm(c)
        return c + spec.near_edge_x * d, np.cross([0, 0, 1.0], d), True
    return np.array([x, y, 0.0]) + spec.near_edge_x * x_P, np.cross([0, 0, 1.0], x_P), False


def _finite_or_inf(x: float) -> float:
    return x if np.isfinite(x) else float("inf")


def errors(p, spec, pose) -> dict:
    point, axis, _ = truth_pivot(spec, pose)
    d = p.pivot_point - point
    perp = d - (d @ axis) * axis  # a pivot point anywhere along the true edge is right
    e = {"pivot_mm": 1e3 * float(np.linalg.norm(perp)),
         "axis_deg": math.degrees(math.acos(min(1.0, abs(float(p.pivot_axis @ axis))))),
         "top_height_mm": 1e3 * (p.top_height - spec.top_height),
         "width_mm": math.nan if p.width is None else 1e3 * (p.width - spec.width),
         # the planar CoM prior, as the distance from the pivot edge: its error in prior SDs
         "x_c_prior_z": (p.x_c_prior[0] - spec.x_c) / p.x_c_prior[1]}
    return {k: _finite_or_inf(v) for k, v in e.items()}  # a NaN must not hide in a max: unseen is inf


def run(n_poses: int = 5, seed: int = 0, repeats: int = 3) -> dict:
    from scenes.show import capture_scene
    rows, times = [], []
    for name in sorted(PAPER):
        spec = load_spec(name)
        for i, pose in enumerate(random_poses(name, n_poses, seed)):
            clouds = [c for _, _, c in capture_scene(spec, pose, seed + i, True)]
            for _ in range(repeats):
                t0 = time.perf_counter()
                p = perceive(clouds)
                times.append(1e3 * (time.perf_counter() - t0))
            rows.append({"object": name, "pose": list(pose), **errors(p, spec, pose)})
    by = {}
    for name in sorted(PAPER):
        r = [x for x in rows if x["object"] == name]
        by[name] = {"pivot_mm_median": statistics.median(x["pivot_mm"] for x in r),
                    "pivot_mm_max": max(x["pivot_mm"] for x in r),
                    "axis_deg_max": max(x["axis_deg"] for x in r),
                    "top_height_mm_max_abs": max(abs(x["top_height_mm"]) for x in r),
                    "width_mm_max_abs": max(abs(x["width_mm"]) for x in r),
                    "x_c_prior_z_max_abs": max(abs(x["x_c_prior_z"]) for x in r)}
    return {"poses": rows, "objects": by, "pipeline_ms_median": statistics.median(times),
            "pipeline_ms_max": max(times), "clouds": "two 848x480 (sim-low, sim-top)"}


def report(r: dict) -> str:
    lines = ["perception in the sim cell, depth noise on, seeded random poses (yaw +-30 deg)",
             f"{'object':<11} {'pivot med':>10} {'pivot max':>10} {'axis max':>9} {'top max':>8} {'width max':>10} {'x_c prior':>10}",
             f"{'(limits)':<11} {'<=2 mm':>10} {'<=4 mm':>10} {'<=2 deg':>9} {'<=2 mm':>8} {'<=3 mm':>10} {'|err|/SD':>10}"]
    for name, o in r["objects"].items():
        lines.append(f"{name:<11} {o['pivot_mm_median']:>9.2f}  {o['pivot_mm_max']:>9.2f}  {o['axis_deg_max']:>8.2f} "
                     f"{o['top_height_mm_max_abs']:>8.2f} {o['width_mm_max_abs']:>10.2f} {o['x_c_prior_z_max_abs']:>10.2f}")
    lines.append(f"pipeline on two 848x480 clouds: {r['pipeline_ms_median']:.0f} ms median, "
                 f"{r['pipeline_ms_max']:.0f} ms max (limit 150 ms median)")
    return "\n".join(lines)
