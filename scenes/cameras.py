"""The sim cell's two depth cameras as data, and the arm's park pose for perception.

Layout ({B}: robot base at the origin, objects at x 0.35-0.6 m, y +-0.2 m, near edges facing the
robot):

- LOW ("sim-low") stands on the table beside the robot on its -y side, 0.20 m up, and looks level
  across the pivot side at the objects' near faces (about 45 deg off their normals, so it sees a
  side face too and with it the footprint's width). It is mounted in portrait - the 87 deg axis
  vertical, world up at the image's left - because only then does the monitor (0.53 m tall, its
  screen 0.55 m wide) fit whole at 0.6-0.8 m; in landscape no pose beside the robot fits it.
- TOP ("sim-top") hangs 0.95 m above the table over the work area, tilted 9 deg away from the
  robot, image top towards +x_B: it sees the top faces square on.

Both see every paper object whole for {P} at x 0.35-0.6 m, y +-0.2 m, yaw +-0.3 rad (the monitor
at x 0.45-0.6 m, y 0, yaw 0), with no part of the robot in view when the arm is at PARK
(tests/test_sim_camera.py checks both)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.models.irb120 import LOWER, UPPER
from drivers.sim.camera import DepthNoise, SimDepthCamera, look_at
from drivers.sim.world import SimWorld

# Upper arm vertical, forearm 29 deg below horizontal, finger straight down, all turned 115 deg
# about the base axis: the arm folds behind the base on the +y side (fingertip near
# (-0.12, 0.27, 0.27) m), behind LOW's field and on the robot's side of TOP's (which starts
# at x ~ 0.1 m on the table).
PARK = np.array([2.0, 0.0, 0.5, 0.0, 1.07, 0.0])
assert np.all((LOWER < PARK) & (PARK < UPPER))


@dataclass(frozen=True)
class CameraMount:
    """A camera's pose in {B}: at eye [m] looking at target [m], image up towards up."""

    serial: str
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]

    def base_T_camera(self) -> np.ndarray:
        return look_at(self.eye, self.target, self.up)


_S = 1 / math.sqrt(2)
# Looking along (1, 1, 0)/sqrt2; image up along (1, -1, 0)/sqrt2 to its right: portrait.
LOW = CameraMount("sim-low", eye=(0.0, -0.5, 0.2), target=(0.5, 0.0, 0.2), up=(_S, -_S, 0.0))
TOP = CameraMount("sim-top", eye=(0.45, 0.0, 0.95), target=(0.6, 0.0, 0.0), up=(1.0, 0.0, 0.0))
MOUNTS = (LOW, TOP)


def cell_cameras(world: SimWorld, seed: int = 0, noise: bool | DepthNoise = True) -> list[SimDepthCamera]:
    """[low, top] over the world; each camera's noise stream is (seed, serial)."""
    return [SimDepthCamera(world, m.base_T_camera(), m.serial, seed=seed, noise=noise) for m in MOUNTS]
