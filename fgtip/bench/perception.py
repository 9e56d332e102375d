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
          "monitor": ((0.48, 0.53), (-0.03, 0.03), (-math.radians(30), math.radians(30)))}
# The monitor's base behind its screen is seen from the overhead camera up to x ~ 0.53 m; further
# away the screen hides it and perception reports no width; nearer than ~0.47 m its screen's
# wing runs off the overhead image at yaw -30 deg (tests/test_perception.py).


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
         "width_z": math.nan if p.width is None else (p.width - spec.width) / p.width_sd,
         # the planar CoM prior, as the distance from the pivot edge: its error in prior SDs
         "x_c_prior_z": (p.x_c_prior[0] - spec.x_c) / p.x_c_prior[1]}
    return {k: _finite_or_inf(v) for k, v in e.items()}  # a NaN must not hide in a max: unseen is inf


TILTS_DEG = (0, 5, 10, 15, 20)
TILT_POSES = 3  # per object
ARM_OBJECTS = ("box", "flashlight", "heart")  # a vertical finger cannot reach the monitor's top


def tilt_errors(name: str, i: int, arm: bool, guess_off_deg: float = 3.0) -> dict:
    """Vision tilt and pivot shift minus the truth at TILTS_DEG for pose i of random_poses(name,
    TILT_POSES, 0), camera seed 3 + i; with arm, the finger on the first press point and the
    registration started guess_off_deg from the truth (the arm's tilt after a slip)."""
    from fgtip.perception.tilt import tilt_from_clouds
    from scenes.tipped import TippedScene
    spec = load_spec(name)
    pose = random_poses(name, TILT_POSES, 0)[i]
    point, axis, _ = truth_pivot(spec, pose)  # a round base tips about its rim point nearest the robot
    scene = TippedScene(spec, pose, point, axis, seed=3 + i)
    tilt, shift, ms = [], [], []
    try:
        rest = perceive(scene.clouds())
        for deg in TILTS_DEG:
            scene.tip(deg, rest.press_candidates[0].point if arm else None)
            clouds = scene.clouds()
            t0 = time.perf_counter()
            t = tilt_from_clouds(clouds, rest, robot=scene.robot_capsules() if arm else (),
                                 guess_tilt_rad=math.radians(deg + guess_off_deg) if arm else None)
            ms.append(1e3 * (time.perf_counter() - t0))
            tilt.append(math.degrees(t.tilt_rad) - deg)
            shift.append(1e3 * t.pivot_shift_m)
    finally:
        scene.close()
    return {"object": name, "pose": list(pose), "arm": arm, "tilt_deg": tilt, "shift_mm": shift, "ms": ms}


def run_tilt() -> dict:
    rows = [tilt_errors(name, i, arm) for name in sorted(PAPER) for arm in (False, True)
            if not arm or name in ARM_OBJECTS for i in range(TILT_POSES)]
    by = {}
    for name in sorted(PAPER):
        for arm in (False, True):
            r = [x for x in rows if x["object"] == name and x["arm"] == arm]
            if r:
                by[f"{name}{' +arm' if arm else ''}"] = {
                    "tilt_deg_max_abs": max(abs(e) for x in r for e in x["tilt_deg"]),
                    "shift_mm_max_abs": max(abs(e) for x in r for e in x["shift_mm"]),
                    "ms_median": statistics.median(m for x in r for m in x["ms"])}
    return {"cases": rows, "objects": by, "tilts_deg": list(TILTS_DEG)}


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
                    "width_z_max_abs": max(abs(x["width_z"]) for x in r),
                    "x_c_prior_z_max_abs": max(abs(x["x_c_prior_z"]) for x in r)}
    return {"poses": rows, "objects": by, "pipeline_ms_median": statistics.median(times),
            "pipeline_ms_max": max(times), "clouds": "two 848x480 (sim-low, sim-top)", "tilt": run_tilt()}


def report(r: dict) -> str:
    lines = ["perception in the sim cell, depth noise on, seeded random poses (yaw +-30 deg)",
             f"{'object':<11} {'pivot med':>10} {'pivot max':>10} {'axis max':>9} {'top max':>8} "
             f"{'width max':>10} {'width':>9} {'x_c prior':>10}",
             f"{'(limits)':<11} {'<=2 mm':>10} {'<=4 mm':>10} {'<=2 deg':>9} {'<=2 mm':>8} "
             f"{'<=3 mm':>10} {'|err|/SD':>9} {'|err|/SD':>10}"]
    for name, o in r["objects"].items():
        lines.append(f"{name:<11} {o['pivot_mm_median']:>9.2f}  {o['pivot_mm_max']:>9.2f}  {o['axis_deg_max']:>8.2f} "
                     f"{o['top_height_mm_max_abs']:>8.2f} {o['width_mm_max_abs']:>10.2f} {o['width_z_max_abs']:>9.2f} "
                     f"{o['x_c_prior_z_max_abs']:>10.2f}")
    lines.append(f"pipeline on two 848x480 clouds: {r['pipeline_ms_median']:.0f} ms median, "
                 f"{r['pipeline_ms_max']:.0f} ms max (limit 150 ms median)")
    t = r["tilt"]
    lines += ["", f"vision tilt while tipping {t['tilts_deg']} deg, {TILT_POSES} poses each (+arm: the finger on the "
              "top, registration started 3 deg off)",
              f"{'object':<16} {'tilt max':>9} {'pivot shift max':>16} {'time med':>9}",
              f"{'(limits)':<16} {'<1 deg':>9} {'(still: ~0)':>16} {'':>9}"]
    for name, o in t["objects"].items():
        lines.append(f"{name:<16} {o['tilt_deg_max_abs']:>8.2f}  {o['shift_mm_max_abs']:>13.1f} mm {o['ms_median']:>6.0f} ms")
    return "\n".join(lines)
