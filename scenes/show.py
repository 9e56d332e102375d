"""python -m scenes.show OBJECT [--pose X,Y,YAW] [--seed S] [--noise on|off] --out DIR

Place one object in the sim cell with the arm parked, let it settle and capture both depth cameras;
writes low.png and top.png (colour), low_depth.png and top_depth.png (16-bit depth in mm, 0 = hole,
the RealSense convention), cloud.ply (both clouds merged, in {B}) and truth.json (the object's
ground truth).

The low camera is mounted in portrait (scenes/cameras.py): in low.png world up is at the left.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from core.cli import OneLineParser, parse_pose, quiet_native_stderr
from core.errors import FgtipError
from scenes.objects import PAPER, ObjectSpec, load_spec

PROG = "scenes.show"
SETTLE_STEPS = 300  # 0.3 s at 1 kHz: the object drops onto the collision margin and stops


def parser() -> argparse.ArgumentParser:
    ap = OneLineParser(prog=f"python -m {PROG}", description=__doc__.split("\n\n")[1])
    ap.add_argument("object", metavar="OBJECT", help=f"{', '.join(PAPER)} or a path to a single-body .urdf")
    ap.add_argument("--pose", default="0.45,0,0", metavar="X,Y,YAW",
                    help="object frame {P} in {B}: x, y [m] and yaw [rad] (default 0.45,0,0)")
    ap.add_argument("--seed", type=int, default=0, help="camera noise seed (default 0)")
    ap.add_argument("--noise", choices=("on", "off"), default="on", help="depth noise and holes (default on)")
    ap.add_argument("--out", required=True, metavar="DIR", help="output directory (created)")
    return ap


def capture_scene(spec: ObjectSpec, pose: tuple[float, float, float], seed: int, noise: bool):
    """Build the cell, park the arm, place and settle the object, render both cameras.
    Returns [(camera, Frame, PointCloud)] for [low, top]."""
    with quiet_native_stderr():
        from drivers.sim.robot import SimRobot
        from drivers.sim.world import SimWorld
        from scenes.cameras import PARK, cell_cameras
        from scenes.cell import place

        world = SimWorld()
        try:
            SimRobot(world, q0=PARK)
            place(world, spec, *pose)
            world.step(SETTLE_STEPS)
            shots = []
            for cam in cell_cameras(world, seed=seed, noise=noise):
                frame = cam.render()
                shots.append((cam, frame, cam.cloud(frame)))
        finally:
            world.close()
    return shots


def write_outputs(out: str, spec: ObjectSpec, shots) -> None:
    import open3d as o3d

    names = ("low", "top")
    for name, (_, frame, _) in zip(names, shots):
        _write_image(o3d, os.path.join(out, f"{name}.png"), o3d.geometry.Image(np.ascontiguousarray(frame.rgb)))
        depth_mm = np.nan_to_num(np.round(frame.depth * 1000.0), nan=0.0).clip(0, 65535).astype(np.uint16)
        _write_image(o3d, os.path.join(out, f"{name}_depth.png"), o3d.geometry.Image(depth_mm))
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.vstack([c.points for _, _, c in shots])))
    path = os.path.join(out, "cloud.ply")
    if not o3d.io.write_point_cloud(path, cloud):
        raise FgtipError(f"{path}: open3d could not write the point cloud")
    with open(os.path.join(out, "truth.json"), "w") as f:
        json.dump(spec.truth(), f, indent=2)
        f.write("\n")


def _write_image(o3d, path: str, image) -> None:
    if not o3d.io.write_image(path, image):
        raise FgtipError(f"{path}: open3d could not write the image")


def run(args) -> None:
    pose = parse_pose(args.pose)
    spec = load_spec(args.object)
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as e:
        raise FgtipError(f"--out {args.out}: cannot create the directory ({e.strerror})") from None
    shots = capture_scene(spec, pose, args.seed, args.noise == "on")
    write_outputs(args.out, spec, shots)
    for (cam, _, cloud) in shots:
        print(f"{cam.serial}: {len(cloud.points)} points")
    print(f"wrote {args.out}/{{low,top}}.png, {{low,top}}_depth.png, cloud.ply, truth.json")


def main(argv: list[str] | None = None) -> int:
    try:
        run(parser().parse_args(argv))
    except FgtipError as e:
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
