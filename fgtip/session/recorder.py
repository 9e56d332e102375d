"""The streams of one contact phase as they arrive: every F/T sample, and one pose row per servo
period with the controller state (the trial format's columns), on the drivers' common clock."""
from __future__ import annotations

import numpy as np

from core.errors import DataQualityError
from core.interfaces import ForceTorqueSensor, Robot
from core.trial.records import FtStream, PoseStream


class StreamRecorder:
    def __init__(self, robot: Robot, ft: ForceTorqueSensor):
        self.robot, self.ft = robot, ft
        self.t_ft, self.w_ft, self.t_pose, self.pose = [], [], [], []
        self.t0: float | None = None  # the first F/T sample's time: the streams' zero

    def sample(self, state: int) -> np.ndarray:
        """Read what the sensor sent since the last call and the tool pose now; returns the new
        wrenches, shape=(k, 6)."""
        b = self.ft.read()
        self.t_ft += list(b.t)
        self.w_ft += list(b.wrench)
        p = self.robot.tool_pose()
        self.t_pose.append(self.robot.joint_state().t)
        self.pose.append((*p.t, *p.q_xyzw, state))
        return b.wrench

    def rows(self, ft_from: int, pose_from: int) -> tuple[np.ndarray, np.ndarray]:
        """F/T rows (t, wrench) and pose rows (t, xyz, q, state) from those indices on, in the
        trial-file column order, time from the first F/T sample."""
        if self.t0 is None and self.t_ft:
            self.t0 = self.t_ft[0]
        t0 = self.t0 or 0.0
        ft = np.column_stack([np.asarray(self.t_ft[ft_from:]) - t0, np.asarray(self.w_ft[ft_from:]).reshape(-1, 6)])
        pose = np.column_stack([np.asarray(self.t_pose[pose_from:]) - t0, np.asarray(self.pose[pose_from:]).reshape(-1, 8)])
        return ft, pose

    def streams(self, source: str) -> tuple[FtStream, PoseStream]:
        if not self.t_ft or not self.pose:
            raise DataQualityError(f"{source}: the F/T sensor or the robot reported nothing")
        ft, pose = self.rows(0, 0)
        return (FtStream(ft[:, 0], ft[:, 1:7]),
                PoseStream(pose[:, 0], pose[:, 1:4], pose[:, 4:8], pose[:, 8].astype(int)))
