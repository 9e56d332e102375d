"""The pybullet world of the sim cell: physics at 1 kHz, the table, the IRB120 with its wrist
sensor and fingertip. One instance per cell; the sim drivers share it and advance it together."""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from drivers.sim.irb120_urdf import ToolGeometry, irb120_urdf


@dataclass(frozen=True)
class WorldSettings:
    timestep_s: float = 1e-3  # DESIGN: physics at >= 1 kHz
    gravity: float = 9.81
    solver_iterations: int = 100  # 50 saved 20 % of the physics time but moved the box estimate by 0.7 %
    table_height: float = 0.0  # the table top is the plane z = 0 of {B} (robot base on it)
    table_friction: float = 1.0  # pybullet multiplies frictions: the object's value is mu_t
    tip_friction: float = 6.0  # until an object is placed (against the table: 6.0)
    finger_friction: float = 0.9  # finger-object friction mu_f, whatever the object's mu_t
    tool: ToolGeometry = ToolGeometry()


class SimWorld:
    def __init__(self, settings: WorldSettings = WorldSettings()):
        self.settings = settings
        self.client = pb.connect(pb.DIRECT)
        c = self.client
        pb.setGravity(0, 0, -settings.gravity, physicsClientId=c)
        pb.setTimeStep(settings.timestep_s, physicsClientId=c)
        pb.setPhysicsEngineParameter(numSolverIterations=settings.solver_iterations, physicsClientId=c)
        half = [1.0, 1.0, 0.02]
        table = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
        self.table = pb.createMultiBody(0, table, basePosition=[0.4, 0, settings.table_height - half[2]],
                                        physicsClientId=c)
        pb.changeDynamics(self.table, -1, lateralFriction=settings.table_friction, physicsClientId=c)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "irb120.urdf")
            with open(path, "w") as f:
                f.write(irb120_urdf(settings.tool, settings.tip_friction))
            # The base stands beside the table's working area; its collision with the table
            # plane is irrelevant (fixed base).
            self.robot = pb.loadURDF(path, basePosition=[0, 0, 0], useFixedBase=True,
                                     flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        self.links = {pb.getJointInfo(self.robot, i, physicsClientId=c)[12].decode(): i
                      for i in range(pb.getNumJoints(self.robot, physicsClientId=c))}
        self.ft_joint = self.links["ft_sensor"]
        self.tip_link = self.links["fingertip"]  # the sphere that touches
        self.tool_link = self.links["tool_point"]  # the rigid tool point the kinematics report
        pad = [self.links["pad_x"], self.links["pad_y"], self.tip_link]  # a link's index is its joint's
        self._tool_links = [self.ft_joint, self.links["finger"], self.tool_link, *pad]
        t = settings.tool
        # the pad's springs: PD_CONTROL is an explicit spring-damper evaluated inside each step
        pb.setJointMotorControlArray(self.robot, pad, pb.VELOCITY_CONTROL, forces=[0.0] * 3, physicsClientId=c)
        pb.setJointMotorControlArray(self.robot, pad, pb.PD_CONTROL, targetPositions=[0.0] * 3,
                                     targetVelocities=[0.0] * 3, positionGains=[t.pad_stiffness] * 3,
                                     velocityGains=[t.pad_damping] * 3, forces=[200.0] * 3, physicsClientId=c)
        pb.enableJointForceTorqueSensor(self.robot, self.ft_joint, True, physicsClientId=c)
        # DESIGN: without a friction anchor the sphere contact drags the object sideways (~2 N)
        pb.changeDynamics(self.robot, self.tip_link, frictionAnchor=1, contactStiffness=2e4, contactDamping=200,
                          physicsClientId=c)
        self.time = 0.0
        self._callbacks: list[tuple[int, callable]] = []
        self._step = 0

    def every(self, rate_hz: float, fn) -> None:
        """Call fn(world) after every physics step that completes a period of rate_hz."""
        self._callbacks.append((max(1, int(round(1.0 / (rate_hz * self.settings.timestep_s)))), fn))

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            pb.stepSimulation(physicsClientId=self.client)
            self._step += 1
            self.time = self._step * self.settings.timestep_s
            for period, fn in self._callbacks:
                if self._step % period == 0:
                    fn(self)

    def reaction_wrench(self) -> np.ndarray:
        """Wrench the flange (parent) applies on the sensor and everything behind it, in {S},
        about its origin. shape=(6,)."""
        return np.array(pb.getJointState(self.robot, self.ft_joint, physicsClientId=self.client)[2])

    def link_pose(self, link: int) -> np.ndarray:
        s = pb.getLinkState(self.robot, link, computeForwardKinematics=True, physicsClientId=self.client)
        T = np.eye(4)
        T[:3, :3] = np.array(pb.getMatrixFromQuaternion(s[5])).reshape(3, 3)
        T[:3, 3] = s[4]
        return T

    def set_finger_friction_against(self, object_friction: float) -> None:
        """pybullet multiplies the two bodies' lateral frictions: give the fingertip
        mu_f / mu_object so that the finger-object pair has mu_f."""
        pb.changeDynamics(self.robot, self.tip_link, lateralFriction=self.settings.finger_friction / object_friction,
                          frictionAnchor=1, physicsClientId=self.client)

    def tool_gravity(self) -> dict:
        """{"mass", "com"} of everything the wrist sensor carries (sensor body, finger, pad, tip;
        the pad at rest), CoM in {S}: what a tool identification on the real cell would give."""
        c = self.client
        links = self._tool_links
        masses = [pb.getDynamicsInfo(self.robot, i, physicsClientId=c)[0] for i in links]
        S_inv = np.linalg.inv(self.link_pose(self.ft_joint))
        coms = []
        for i in links:
            s = pb.getLinkState(self.robot, i, computeForwardKinematics=True, physicsClientId=c)
            coms.append((S_inv @ np.r_[s[0], 1.0])[:3])  # link CoM (inertial frame origin) in {S}
        m = float(sum(masses))
        return {"mass": m, "com": (np.array(masses) @ np.array(coms) / m).tolist()}

    def close(self) -> None:
        if pb.isConnected(self.client):
            pb.disconnect(self.client)
