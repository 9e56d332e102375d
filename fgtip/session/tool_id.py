"""The tool's weight behind the sensor's gauges, identified from the F/T readings in free space:
tared at one wrist orientation, read at a few others. The change of the reading is the change of
the tool's gravity wrench seen in {S}: with u_k = sensor_R_base,k (0, 0, -g), f_k - f_0 = m (u_k - u_0)
(linear in the mass) and tau_k - tau_0 = c x (f_k - f_0) (linear in the CoM c in {S}). The
estimator needs both once the wrist turns after a tare (the arc turns the finger with the object)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import FgtipError
from core.interfaces import ForceTorqueSensor, Robot, ServoCommand
from core.models.frames import rotation_matrices

# wrist offsets from the park pose [rad] (joints 4, 5, 6): pitches and rolls that turn the
# tool's weight in {S} through different directions without moving the arm near the work
WRIST_OFFSETS = ((0.0, 0.0, 0.0), (0.0, 0.5, 0.0), (0.0, -0.5, 0.0), (0.8, 0.3, 0.0), (-0.8, 0.3, 1.2), (0.0, 0.4, -1.5))


@dataclass(frozen=True)
class ToolWeight:
    mass: float  # [kg]
    com: np.ndarray  # shape=(3,) in {S} [m]
    residual_N: float  # rms force misfit over the poses [N]
    residual_Nm: float  # rms torque misfit [N m]


def identify_tool(robot: Robot, ft: ForceTorqueSensor, q_park: np.ndarray, tip_q_sensor: np.ndarray,
                  gravity: float, joint_speed_rad_s: float = 0.8, hold_s: float = 0.3) -> ToolWeight:
    """Tare at the first of WRIST_OFFSETS about q_park, read the others (hold_s each, after the
    move settles). tip_q_sensor: the sensor's orientation in the tool frame (x, y, z, w)."""
    tip_R_sensor = rotation_matrices(tip_q_sensor)[0]
    u, w = [], []
    for k, off in enumerate(WRIST_OFFSETS):
        q = np.asarray(q_park, float).copy()
        q[3:6] += off
        robot.move_joints(q, joint_speed_rad_s)
        if k == 0:
            ft.tare()
        ft.start()
        ft.read()
        pose = robot.tool_pose()
        for _ in range(int(hold_s * robot.servo_rate_hz)):
            robot.servo(ServoCommand(pose))
        batch = ft.read()
        ft.stop()
        if len(batch.t) == 0:
            raise FgtipError("tool identification: the F/T sensor sent nothing")
        base_R_sensor = rotation_matrices(pose.q_xyzw)[0] @ tip_R_sensor
        u.append(base_R_sensor.T @ np.array([0.0, 0.0, -gravity]))
        w.append(batch.wrench.mean(axis=0))
    robot.move_joints(q_park, joint_speed_rad_s)
    du = np.array(u[1:]) - u[0]
    dw = np.array(w[1:])  # tared at the first pose: the first reads zero
    mass = float((du * dw[:, :3]).sum() / (du * du).sum())
    df = mass * du
    # tau = c x f = -[f]x c, stacked over the poses
    A = np.vstack([-np.array([[0, -f[2], f[1]], [f[2], 0, -f[0]], [-f[1], f[0], 0]]) for f in df])
    com, *_ = np.linalg.lstsq(A, dw[:, 3:].reshape(-1), rcond=None)
    r_f = dw[:, :3] - df
    r_t = dw[:, 3:].reshape(-1) - A @ com
    return ToolWeight(mass, com, float(np.sqrt(np.mean(r_f ** 2))), float(np.sqrt(np.mean(r_t ** 2))))
