"""An object turned about its true pivot in the sim cell, rendered but not simulated (it would
fall back), with the arm parked or its finger on the top as in a press-and-pull: what the
cameras see while an object tips, for testing and benchmarking the vision tilt."""
from __future__ import annotations

import math

import numpy as np
import pybullet as pb
from scipy.spatial.transform import Rotation

from core.models.irb120 import body_capsules, inverse
from drivers.sim.robot import SimRobot
from drivers.sim.world import SimWorld
from scenes.cameras import PARK, cell_cameras
from scenes.objects import ObjectSpec
from scenes.scripted import DOWN


class TippedScene:
    """The object at pose, at rest; tip(deg) turns it about pivot_point/pivot_axis (its near
    edge, or for a round base its rim point nearest the robot) and, with press_point, brings the
    finger (pointing down) onto that point of the top, turned with it."""

    def __init__(self, spec: ObjectSpec, pose: tuple[float, float, float], pivot_point: np.ndarray | None = None,
                 pivot_axis: np.ndarray | None = None, seed: int = 0):
        from scenes.cell import place
        self.world = SimWorld()
        self.robot = SimRobot(self.world, q0=PARK)
        self.obj = place(self.world, spec, *pose)
        self.world.step(300)
        self.cameras = cell_cameras(self.world, seed=seed)
        self.pivot_point, self.pivot_axis = pivot_point, pivot_axis  # needed by tip()
        self._T0 = self.obj.base_T_object.copy()
        self._com_P = np.array(pb.getDynamicsInfo(self.obj.body, -1, physicsClientId=self.world.client)[3])
        self.q = PARK.copy()

    def clouds(self):
        return [c.capture() for c in self.cameras]

    def tip(self, deg: float, press_point: np.ndarray | None = None) -> None:
        """Turn the object by deg about the pivot; press_point (on the top at rest, {B}): the
        finger's ball on it, turned with the object (raises the IK's errors if out of reach)."""
        if self.pivot_point is None or self.pivot_axis is None:
            raise ValueError("TippedScene.tip needs the pivot point and axis")
        R_turn = Rotation.from_rotvec(np.asarray(self.pivot_axis) * math.radians(deg)).as_matrix()
        R = R_turn @ self._T0[:3, :3]
        origin = self.pivot_point + R_turn @ (self._T0[:3, 3] - self.pivot_point)
        pb.resetBasePositionAndOrientation(self.obj.body, origin + R @ self._com_P, Rotation.from_matrix(R).as_quat(),
                                           physicsClientId=self.world.client)
        if press_point is not None:
            T = np.eye(4)
            T[:3, :3] = DOWN
            T[:3, 3] = self.pivot_point + R_turn @ (np.asarray(press_point) - self.pivot_point) \
                + [0, 0, self.world.settings.tool.tip_radius + 0.001]
            self.q = inverse(T, self.robot.flange_T_tip, self.q)
            for j in range(6):
                pb.resetJointState(self.world.robot, j, self.q[j], physicsClientId=self.world.client)

    def robot_capsules(self) -> tuple:
        return tuple(body_capsules(self.q, self.robot.flange_T_tip))

    def close(self) -> None:
        self.world.close()
