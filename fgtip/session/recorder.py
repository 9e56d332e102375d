"""The streams of one contact phase as they arrive: every F/T sample, and one pose row per servo
period with the controller state (the trial format's columns), on the drivers' common clock;
with a journal, also on disk as they arrive (core.trial.journal)."""
from __future__ import annotations

import numpy as np

from core.errors import DataQualityError
from core.interfaces import ForceTorqueSensor, Robot
from core.trial.journal import StreamJournal
from core.trial.records import FtStream, PoseStream


class StreamRecorder:
    def __init__(self, robot: Robot, ft: ForceTorqueSensor, journal: StreamJournal | None = None):
        self.robot, self.ft = robot, ft
        self.t_ft, self.w_ft, self.t_pose, self.pose = [], [], [], []
        self.t0: float | None = None  # the first F/T sample's time: the streams' zero
        self._journaled = (0, 0)  # rows of each stream the journal took
        if journal is not None:
            journal.follow(self.take_new)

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

    def take_new(self) -> tuple[np.ndarray, np.ndarray]:
        """The rows recorded since the last call (the journal's thread calls it: the lists only
        grow, and rows() reads each up to a length taken once); none until the first F/T sample
        sets the streams' zero."""
        if not self.t_ft:
            return np.empty((0, 7)), np.empty((0, 9))
        ft, pose = self.rows(*self._journaled)
        self._journaled = (self._journaled[0] + len(ft), self._journaled[1] + len(pose))
        return ft, pose

    def rows(self, ft_from: int, pose_from: int) -> tuple[np.ndarray, np.ndarray]:
        """F/T rows (t, wrench) and pose rows (t, xyz, q, state) from those indices on, in the
        trial-file column order, time from the first F/T sample."""
        if self.t0 is None and self.t_ft:
            self.t0 = self.t_ft[0]
        t0 = self.t0 or 0.0
        # as long as the shorter list of each pair: an interrupt may land between two appends
        n, m = min(len(self.t_ft), len(self.w_ft)), min(len(self.t_pose), len(self.pose))
        ft = np.column_stack([np.asarray(self.t_ft[ft_from:n]) - t0, np.asarray(self.w_ft[ft_from:n]).reshape(-1, 6)])
        pose = np.column_stack([np.asarray(self.t_pose[pose_from:m]) - t0, np.asarray(self.pose[pose_from:m]).reshape(-1, 8)])
        return ft, pose

    def streams(self, source: str) -> tuple[FtStream, PoseStream]:
        if not self.t_ft or not self.pose:
            raise DataQualityError(f"{source}: the F/T sensor or the robot reported nothing")
        ft, pose = self.rows(0, 0)
        return (FtStream(ft[:, 0], ft[:, 1:7]),
                PoseStream(pose[:, 0], pose[:, 1:4], pose[:, 4:8], pose[:, 8].astype(int)))
