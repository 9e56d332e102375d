"""The cell a session runs on: the drivers (robot, F/T sensor, depth cameras), the tool's
calibration and the arm's park pose - the same for the pybullet cell and the real one. The sim
rig also holds the scene, whose truth goes into reports for comparison only."""
from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field

import numpy as np

from core.interfaces import DepthCamera, ForceTorqueSensor, PointCloud, Robot


@dataclass(frozen=True)
class ToolCalibration:
    """What the estimator and the live monitor need of the tool: the sensor in the fingertip
    frame, the weight behind the gauges (a tool identification), the fingertip pad."""

    flange_T_tip: np.ndarray  # shape=(4, 4) the fingertip ball centre at the flange
    tip_t_sensor: np.ndarray  # shape=(3,) [m]
    tip_q_sensor: np.ndarray  # shape=(4,) x, y, z, w
    fingertip_radius: float  # [m]
    mass: float = 0.0  # [kg] behind the sensor's gauges
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))  # in {S} [m]
    pad_stiffness: float | None = None  # [N/m]; None: a rigid fingertip


class Rig:
    """driver: "sim" | "hardware". close() releases the drivers."""

    driver: str = "hardware"
    # [m] how well the cameras place the table's plane, the vision pivot's height (the edge stands
    # on it): a cell's calibration figure, written to meta.json as pivot.sd_z_m; None: not declared
    table_plane_sd_m: float | None = None

    def __init__(self, robot: Robot, ft: ForceTorqueSensor, cameras: list[DepthCamera], tool: ToolCalibration,
                 park_q: np.ndarray, gravity: float = 9.81):
        self.robot, self.ft, self.cameras, self.tool = robot, ft, cameras, tool
        self.park_q = np.asarray(park_q, float)
        self.gravity = gravity

    def capture(self, region_B: np.ndarray | None = None) -> list[PointCloud]:
        """Every camera's cloud now; region_B: only the pixels around these points in {B}
        (DepthCamera.capture)."""
        return [c.capture(region_B) for c in self.cameras]

    def hold_while(self, work: Future, hold: Callable[[], None]) -> None:
        """Run hold() - one servo period at the hold target, recorded - until work, running on
        another thread (a vision look: 0.1-0.6 s), is done. The EGM arm answers the controller on
        its own thread either way; what the loop keeps going is the session's side: the F/T and
        pose streams recorded every period, the servo command current, the session responsive."""
        while not work.done():
            hold()

    def clocks(self) -> dict[str, float]:
        """Counters that only this rig has, read at the start and end of each session phase (the
        sim: its simulated time and the wall time its physics took, both [s]); none on hardware."""
        return {}

    def object_name(self) -> str | None:
        """The object's name where the rig knows it (the sim's scene); None: the caller's."""
        return None

    def report_extras(self) -> dict:
        """What only this rig knows, for the report's comparison (the sim: the object's yaw
        drift over the session, the simulated time); never read by the estimator."""
        return {}

    def ground_truth(self) -> dict | None:
        """The object's true parameters where the rig knows them (the sim): for reports only."""
        return None

    def object_yaw(self) -> float | None:
        """The object's true yaw [rad] where the rig knows it (the sim): for reports only."""
        return None

    def close(self) -> None:
        pass
