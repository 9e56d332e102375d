"""The pybullet world of the sim cell: physics at 1 kHz, the table, the IRB120 with its wrist
sensor and fingertip. One instance per cell; the sim drivers share it and advance it together."""
from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass

import numpy as np
import pybullet as pb

from drivers.sim.irb120_urdf import ToolGeometry, irb120_urdf

PAD_MAX_FORCE_N = 200.0  # the pad springs' force limit (their PD motors')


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
                                     velocityGains=[t.pad_damping] * 3, forces=[PAD_MAX_FORCE_N] * 3, physicsClientId=c)
        self._pad = pad
        self._tool_masses = np.array([pb.getDynamicsInfo(self.robot, i, physicsClientId=c)[0] for i in self._tool_links])
        m_pad = self._tool_masses[-3:]  # pad_x, pad_y, fingertip
        self._pad_mass_below = np.array([m_pad.sum(), m_pad[1:].sum(), m_pad[2]])
        self._pad_mass_below_list = self._pad_mass_below.tolist()
        self._g = np.array([0.0, 0.0, -settings.gravity])
        self._tool_weights = [tuple(w) for w in (self._tool_masses[:, None] * self._g).tolist()]  # [N] in {B}
        # without a friction anchor the sphere contact drags the object sideways (~2 N)
        pb.changeDynamics(self.robot, self.tip_link, frictionAnchor=1, contactStiffness=t.tip_contact_stiffness,
                          contactDamping=t.tip_contact_damping, physicsClientId=c)
        self.time = 0.0
        self.physics_wall_s = 0.0  # wall time spent inside stepSimulation: the cell's physics alone
        self._callbacks: list[tuple[int, callable]] = []
        self._step = 0

    def every(self, rate_hz: float, fn) -> None:
        """Call fn(world) after every physics step that completes a period of rate_hz."""
        self._callbacks.append((max(1, int(round(1.0 / (rate_hz * self.settings.timestep_s)))), fn))

    def step(self, n: int = 1) -> None:
        c, dt, callbacks = self.client, self.settings.timestep_s, self._callbacks
        for _ in range(n):
            t0 = time.perf_counter()
            pb.stepSimulation(physicsClientId=c)
            self.physics_wall_s += time.perf_counter() - t0
            self._step += 1
            self.time = self._step * dt
            for period, fn in callbacks:
                if self._step % period == 0:
                    fn(self)

    def tool_load(self) -> np.ndarray:
        """The quasi-static load the environment and gravity apply to the sensor's side of the
        tool (sensor body, finger, pad, tip), in {S} about its origin, shape=(6,) [N, N m]: what a
        real F/T's gauges carry, the tool's weight included (its inertia left out: the arm moves
        at mm/s while it touches).

        The contact load comes from the pad's springs, which carry it: each spring joint's force
        along its axis balances the contact force and the weight of the links below it (the pad
        taken as quasi-static: 40 g moving a few um), at the contact point on the ball. Not the fixed
        joint's reaction (getJointState): with cone friction (needed for an isotropic mu_t)
        Bullet's joint feedback misses part of the friction impulse - in a far-edge press it
        read up to 0.1 N and 14 mN m about the pivot off the contact forces that hold the object
        in equilibrium, which biased m g z_c by -24 % (docs/decisions/sim-ft-from-pad-springs.md)."""
        c, t = self.client, self.settings.tool
        states = pb.getJointStates(self.robot, self._pad, physicsClientId=c)
        links = pb.getLinkStates(self.robot, self._tool_links, computeForwardKinematics=True, physicsClientId=c)
        q_t = pb.getMatrixFromQuaternion(links[2][5])  # tool_point: the pad's axes, row by row
        G, lim = self.settings.gravity, PAD_MAX_FORCE_N
        # in floats where numpy's result is the plain left-to-right arithmetic (clip; R^T v with
        # g = (0, 0, -G); the weighted mean of the contact points); R v stays numpy's (its BLAS
        # sums otherwise): the same numbers to the last bit
        spring = [min(max(-t.pad_stiffness * q - t.pad_damping * v, -lim), lim) for q, v, *_ in states]
        mb = self._pad_mass_below_list
        u = np.array([-(spring[i] + mb[i] * (q_t[6 + i] * -G)) for i in range(3)])
        f_contact = np.array(q_t).reshape(3, 3) @ u  # on the tip, {B}
        cps = pb.getContactPoints(bodyA=self.robot, linkIndexA=self.tip_link, physicsClientId=c)
        n = sum(cp[9] for cp in cps)
        # on the ball's surface, where the tool is loaded (the soft contact puts the object's
        # point up to ~1 mm away; taking that one instead put light boxes' z_c 6-13 % high)
        if n > 0:
            p_contact = [sum(cp[9] * cp[5][k] for cp in cps) / n for k in range(3)]
        else:
            p_contact = links[-1][0]
        sx, sy, sz = links[0][4]  # {S}: the sensor link's frame
        fx, fy, fz = f_contact.tolist()
        # The cross products in plain floats: np.cross costs ~20-50 us on 3-vectors, most of a
        # sample. The same operations in the same order as np.cross and numpy's sums: the same
        # numbers to the last bit (the sim's runs are chaotic enough that an ulp moves a heart
        # estimate by a percent: docs/decisions/sim-speed.md).
        rx, ry, rz = p_contact[0] - sx, p_contact[1] - sy, p_contact[2] - sz
        mx, my, mz = ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx
        wx = wy = wz = Wx = Wy = Wz = 0.0
        for (cx, cy, cz), (gx, gy, gz) in zip((ls[0] for ls in links), self._tool_weights):
            rx, ry, rz = cx - sx, cy - sy, cz - sz
            wx, wy, wz = wx + (ry * gz - rz * gy), wy + (rz * gx - rx * gz), wz + (rx * gy - ry * gx)
            Wx, Wy, Wz = Wx + gx, Wy + gy, Wz + gz
        Fx, Fy, Fz = fx + Wx, fy + Wy, fz + Wz
        Mx, My, Mz = mx + wx, my + wy, mz + wz
        s00, s01, s02, s10, s11, s12, s20, s21, s22 = pb.getMatrixFromQuaternion(links[0][5])  # base_R_sensor
        return np.array((s00 * Fx + s10 * Fy + s20 * Fz, s01 * Fx + s11 * Fy + s21 * Fz, s02 * Fx + s12 * Fy + s22 * Fz,
                         s00 * Mx + s10 * My + s20 * Mz, s01 * Mx + s11 * My + s21 * Mz, s02 * Mx + s12 * My + s22 * Mz))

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
        S_inv = np.linalg.inv(self.link_pose(self.ft_joint))
        coms = []
        for i in self._tool_links:
            s = pb.getLinkState(self.robot, i, computeForwardKinematics=True, physicsClientId=c)
            coms.append((S_inv @ np.r_[s[0], 1.0])[:3])  # link CoM (inertial frame origin) in {S}
        m = float(self._tool_masses.sum())
        return {"mass": m, "com": (self._tool_masses @ np.array(coms) / m).tolist()}

    def close(self) -> None:
        if pb.isConnected(self.client):
            pb.disconnect(self.client)
