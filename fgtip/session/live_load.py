"""The load on the object about the pivot, live: the newest wrench and tool pose turned into the
pull along x_O, the press along -z_O and the balancing moment about the pivot axis, as the
estimator sees them (tool weight re-tared, adjoint to {O}) - for the eta stop and the pull
limit while the arc runs."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.interfaces import Pose
from core.models.frames import base_pose_sensor, pivot_R_base_from_axis, rotation_matrices, wrench_on_object
from core.models.tool_gravity import untare_orientation_change
from fgtip.session.rig import ToolCalibration


@dataclass(frozen=True)
class PivotLoad:
    pull_N: float  # along x_O, on the object
    press_N: float  # along -z_O, on the object
    moment_Nm: float  # tau_O,y about the pivot axis, on the object
    base_f: np.ndarray  # shape=(3,) the force on the object in {B} [N]


class LiveLoad:
    """pivot_point, axis: {O} (y_O = axis); tare_pose: the tool pose at the tare (the tool's
    weight there is in the tare)."""

    def __init__(self, tool: ToolCalibration, pivot_point: np.ndarray, axis: np.ndarray, tare_pose: Pose,
                 gravity: float):
        self.tool, self.g = tool, gravity
        self.point = np.asarray(pivot_point, float)
        self.pivot_R_base = pivot_R_base_from_axis(axis)
        self._tip_R_sensor = rotation_matrices(tool.tip_q_sensor)[0]
        self._R_tare = self._sensor(tare_pose)[0]

    def _sensor(self, p: Pose) -> tuple[np.ndarray, np.ndarray]:
        R, t = base_pose_sensor(np.atleast_2d(p.t), rotation_matrices(p.q_xyzw), self.tool.tip_t_sensor,
                                self._tip_R_sensor)
        return R[0], t[0]

    def at(self, wrench_S: np.ndarray, pose: Pose) -> PivotLoad:
        """wrench_S: shape=(6,) the tared reading [N, N m]; pose: the tool pose it was read at."""
        base_R_sensor, base_p_sensor = self._sensor(pose)
        w = untare_orientation_change(np.vstack([np.zeros(6), wrench_S]), np.stack([self._R_tare, base_R_sensor]),
                                      self.tool.mass, self.tool.com, self.g)[1:]
        pivot_p_sensor = np.atleast_2d(self.pivot_R_base @ (base_p_sensor - self.point))
        f, tau = wrench_on_object(w, self.pivot_R_base @ base_R_sensor, pivot_p_sensor)
        return PivotLoad(float(f[0, 0]), float(-f[0, 2]), float(tau[0, 1]), self.pivot_R_base.T @ f[0])
