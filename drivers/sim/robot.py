"""The IRB120 of the sim cell: joint position servos driven through core.models.irb120 IK,
Cartesian moves checked end to end before they start, and a 250 Hz servo step with an
force regulation of drivers/servo_law.py (shared with the real cell's EgmArm)."""
from __future__ import annotations

import math

import numpy as np
import pybullet as pb
from scipy.spatial.transform import Rotation, Slerp

from core.interfaces import ForceTorqueSensor, JointState, Pose, Robot, ServoCommand, matrix_to_pose, pose_to_matrix  # noqa: F401 - re-exported
from core.models import irb120 as K
from drivers.errors import JointLimitError, SafetyLimitError, UnreachableError
from drivers.joint_move import checked_joint_move
from drivers.retreat import RETREAT_M, RETREAT_SPEED_M_S, retreat_direction
from drivers.servo_law import ServoLaw
from drivers.sim.world import SimWorld

HOME = np.array([0.0, 0.35, 0.35, 0.0, 0.87, 0.0])  # finger pointing down over the table


class SimRobot(Robot):
    def __init__(self, world: SimWorld, sensor: ForceTorqueSensor | None = None, q0: np.ndarray = HOME,
                 max_force_N: float = 60.0):
        self.world, self.sensor = world, sensor
        self.flange_T_tip = world.settings.tool.flange_T_tip()
        self.max_force_N = max_force_N
        self._q_cmd = np.asarray(q0, float).copy()
        for i in range(6):
            pb.resetJointState(world.robot, i, self._q_cmd[i], physicsClientId=world.client)
        self._command()
        self._law = ServoLaw()
        self._last_wrench = np.zeros(6)
        self._steps_per_servo = max(1, int(round(1 / (self.servo_rate_hz * world.settings.timestep_s))))

    # ---- state ---------------------------------------------------------------------------
    def joint_state(self) -> JointState:
        s = pb.getJointStates(self.world.robot, list(range(6)), physicsClientId=self.world.client)
        return JointState(t=self.world.time, q=np.array([x[0] for x in s]), qd=np.array([x[1] for x in s]))

    def tool_pose(self) -> Pose:
        s = pb.getLinkState(self.world.robot, self.world.tool_link, computeForwardKinematics=True,
                            physicsClientId=self.world.client)
        return Pose(t=np.array(s[4]), q_xyzw=np.array(s[5]))

    # ---- motion --------------------------------------------------------------------------
    _JOINTS, _FORCES, _GAINS, _ZERO = list(range(6)), [400.0] * 6, [0.2] * 6, [0.0] * 6

    def _command(self, qd: list | None = None) -> None:
        # plain lists: pybullet reads numpy arrays element by element, several times slower
        pb.setJointMotorControlArray(self.world.robot, self._JOINTS, pb.POSITION_CONTROL,
                                     targetPositions=self._q_cmd.tolist(),
                                     targetVelocities=self._ZERO if qd is None else qd, forces=self._FORCES,
                                     positionGains=self._GAINS, physicsClientId=self.world.client)

    def track(self, q_new: np.ndarray, steps: int) -> None:
        """Move the joint targets to q_new over `steps` physics steps (the emulated controller's
        way of following EGM targets)."""
        self._track(np.asarray(q_new, float), steps)

    def _track(self, q_new: np.ndarray, steps: int) -> None:
        """Move the joint targets to q_new linearly over `steps` physics steps, with the matching
        velocity feed-forward: a staircase of targets would shake the tool and the F/T sensor
        would read the inertia of every step."""
        q_old = self._q_cmd
        dq = q_new - q_old
        qd = (dq / (steps * self.world.settings.timestep_s)).tolist()
        targets = q_old + dq * (np.arange(1, steps + 1) / steps)[:, None]  # the same numbers as step by step
        c, robot, JOINTS, step = self.world.client, self.world.robot, self._JOINTS, self.world.step
        for q_cmd, q in zip(targets, targets.tolist()):
            self._q_cmd = q_cmd
            pb.setJointMotorControlArray(robot, JOINTS, pb.POSITION_CONTROL, targetPositions=q, targetVelocities=qd,
                                         forces=self._FORCES, positionGains=self._GAINS, physicsClientId=c)
            step(1)

    def ik(self, T: np.ndarray, seed: np.ndarray | None = None, servo: bool = False) -> np.ndarray:
        try:
            if servo:
                return K.servo_step(T, self.flange_T_tip, self._q_cmd, 1.0 / self.servo_rate_hz)
            return K.inverse(T, self.flange_T_tip, self._q_cmd if seed is None else seed)
        except K.OutOfReach as e:
            raise UnreachableError(str(e)) from None
        except K.OutOfLimits as e:
            raise JointLimitError(str(e)) from None
        except K.TooFast as e:
            self.stop()
            raise SafetyLimitError(str(e)) from None

    def plan_line(self, target: Pose, step_m: float = 0.002) -> list[np.ndarray]:
        """Joint waypoints of a straight Cartesian line from the current command to target, every
        one checked by IK before any motion."""
        T0 = K.tool_pose(self._q_cmd, self.flange_T_tip)
        T1 = pose_to_matrix(target)
        n = max(1, int(math.ceil(np.linalg.norm(T1[:3, 3] - T0[:3, 3]) / step_m)))
        rots = Slerp([0, 1], Rotation.from_matrix([T0[:3, :3], T1[:3, :3]]))
        qs, seed = [], self._q_cmd
        for s in np.linspace(0, 1, n + 1)[1:]:
            T = np.eye(4)
            T[:3, :3] = rots([s]).as_matrix()[0]
            T[:3, 3] = (1 - s) * T0[:3, 3] + s * T1[:3, 3]
            seed = self.ik(T, seed)
            qs.append(seed)
        return qs

    def move_to(self, target: Pose, speed: float) -> None:
        T0 = K.tool_pose(self._q_cmd, self.flange_T_tip)
        dist = float(np.linalg.norm(pose_to_matrix(target)[:3, 3] - T0[:3, 3]))
        qs = self.plan_line(target)
        steps = max(1, int(round(dist / max(speed, 1e-6) / self.world.settings.timestep_s / len(qs))))
        for q in qs:
            self._track(q, steps)
        self._command()
        self.world.step(200)  # settle

    def move_joints(self, q: np.ndarray, speed: float) -> None:
        q = checked_joint_move(q, speed)
        q0 = self._q_cmd.copy()
        steps = max(1, int(math.ceil(float(np.max(np.abs(q - q0))) / speed / self.world.settings.timestep_s)))
        legs = min(steps, 100)  # targets along the line, each tracked over its share of the steps
        for i in range(1, legs + 1):
            self._track(q0 + (q - q0) * (i / legs), steps // legs + (1 if i <= steps % legs else 0))
        self._q_cmd = q.copy()
        self._command()
        self.world.step(200)  # settle

    def _measured_force_B(self) -> np.ndarray:
        """The force the environment applies on the tool in {B} [N], from the last 8 ms of F/T
        samples (the previous estimate when none arrived)."""
        batch = self.sensor.latest(4)  # the last 8 ms at 500 Hz
        if len(batch.t):
            self._last_wrench = batch.wrench.mean(axis=0)
        q_sensor = pb.getLinkState(self.world.robot, self.world.ft_joint, computeForwardKinematics=True,
                                   physicsClientId=self.world.client)[5]
        return np.array(pb.getMatrixFromQuaternion(q_sensor)).reshape(3, 3) @ self._last_wrench[:3]

    def _tool_force_B(self) -> np.ndarray:
        """_measured_force_B, refused over the force limit."""
        f_tool_B = self._measured_force_B()
        if np.linalg.norm(f_tool_B) > self.max_force_N:
            self.stop()
            raise SafetyLimitError(f"wrist force {np.linalg.norm(f_tool_B):.1f} N over the {self.max_force_N:.0f} N limit")
        return f_tool_B

    def servo(self, command: ServoCommand) -> Pose:
        T = pose_to_matrix(command.target)
        if self.sensor is None:
            self._law.reset()
        else:
            dt = self._steps_per_servo * self.world.settings.timestep_s
            f_tool_B = []  # measured once a period, on the law's first question

            def force_along(direction: np.ndarray) -> float:
                """Force the finger applies on the environment along direction [N]."""
                if not f_tool_B:
                    f_tool_B.append(self._tool_force_B())
                return float(-f_tool_B[0] @ direction)
            T = self._law.base_T_tip(command, T, dt, force_along)
        self._track(self.ik(T, servo=True), self._steps_per_servo)
        return self.tool_pose()

    @property
    def admittance_saturations(self) -> int:
        """Servo periods whose press offset hit its limit."""
        return self._law.saturations

    def stop(self) -> None:
        self._q_cmd = self.joint_state().q
        self._command()

    def retreat(self, reason: str) -> str:
        """As the real cell's arm does after a fault (drivers/retreat.py): off the work along the
        contact's load, or up, under position control."""
        # the last servo period's wrench, not a new read: an interrupt may have torn the sim
        # sensor's pending samples mid-append
        q_sensor = pb.getLinkState(self.world.robot, self.world.ft_joint, computeForwardKinematics=True,
                                   physicsClientId=self.world.client)[5]
        f_env = np.array(pb.getMatrixFromQuaternion(q_sensor)).reshape(3, 3) @ self._last_wrench[:3]
        T = K.tool_pose(self._q_cmd, self.flange_T_tip)
        T[:3, 3] += RETREAT_M * retreat_direction(f_env)
        try:
            self.move_to(matrix_to_pose(T), RETREAT_SPEED_M_S)
        except (UnreachableError, JointLimitError) as e:
            self.stop()
            return f"no retreat: {e}"
        return f"retreated {1e3 * RETREAT_M:.0f} mm"
