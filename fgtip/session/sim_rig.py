"""The pybullet cell as a session rig: the world, the IRB120, its wrist F/T sensor, the two depth
cameras and the object placed at a pose. Its truth (the object's parameters and pose) is for the
report's comparison; the session never reads it to estimate."""
from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Future

import numpy as np

from core.noise import NoiseModel
from drivers.sim.ft_sensor import SimForceTorque
from drivers.sim.robot import SimRobot
from drivers.sim.world import SimWorld, WorldSettings
from fgtip.session.rig import Rig, ToolCalibration
from fgtip.session.tool_id import identify_tool
from scenes.cameras import PARK, cell_cameras
from scenes.cell import object_pose, place, yaw_of
from scenes.objects import load_spec


class SimRig(Rig):
    driver = "sim"
    # vision's pivot stood 0.061 mm above the table top (SD 0.026, at most 0.14 mm) over 370
    # tipping trials of the policy sweep (docs/decisions/inset-edge.md)
    table_plane_sd_m = 1e-4

    def __init__(self, obj: str, pose: tuple[float, float, float], seed: int = 0, noise: bool = True,
                 world: WorldSettings = WorldSettings()):
        """obj: a paper object's name or a URDF path; pose: {P} at (x [m], y [m], yaw [rad]);
        world: the cell's settings (a sweep's finger friction). ObjectError when the object cannot
        be loaded or the pose is off the table or out of reach."""
        spec = load_spec(obj)  # before the world: a bad URDF opens nothing
        self.world = w = SimWorld(world)
        try:
            ft = SimForceTorque(w, NoiseModel() if noise else NoiseModel.off(), seed=seed)
            robot = SimRobot(w, ft, q0=PARK)
            self.placed = place(w, spec, *pose)
            w.step(300)  # settle on the table
            tool = w.settings.tool
            tip_q_sensor = np.array([0.0, 0.0, 0.0, 1.0])
            # the tool's weight from the sensor itself, as a real cell identifies it (not pybullet's masses)
            weight = identify_tool(robot, ft, PARK, tip_q_sensor, w.settings.gravity)
            calib = ToolCalibration(
                flange_T_tip=robot.flange_T_tip, tip_t_sensor=np.array([-tool.finger_length, 0.0, 0.0]),
                tip_q_sensor=tip_q_sensor, fingertip_radius=tool.tip_radius,
                mass=weight.mass, com=weight.com, pad_stiffness=tool.pad_stiffness)
            super().__init__(robot, ft, cell_cameras(w, seed=seed, noise=noise), calib, PARK, w.settings.gravity)
        except BaseException:
            w.close()
            raise
        self.spec = spec
        T0 = object_pose(w, self.placed)
        self._yaw0 = yaw_of(T0)
        # pybullet pads a mesh's collision shape by its contact margin: a mesh object stands that
        # far (0.99 mm) above the table, a box primitive on it (scenes.cell.CONTACT_MARGIN_M)
        self.rest_height_m = float(T0[2, 3] - w.settings.table_height)

    def hold_while(self, work: Future, hold: Callable[[], None]) -> None:
        """The sim's clock is the session's: the world waits, stopped, until the work is done, so
        the press stays exactly where it was and a run does not depend on how fast the look was.
        pybullet is not used from two threads: the look's capture runs while nothing steps."""
        work.result()

    def clocks(self) -> dict[str, float]:
        return {"sim_s": self.world.time, "physics_wall_s": self.world.physics_wall_s}

    def object_name(self) -> str:
        return self.spec.name

    def report_extras(self) -> dict:
        return {"yaw_drift_deg": self.yaw_drift_deg(), "sim_time_s": self.world.time}

    def ground_truth(self) -> dict:
        """The object's parameters, heights taken above the table it stands on (what the method
        measures: the CoM over the tipping edge): the URDF's z_c and top plus the rest height."""
        gt = dict(self.spec.truth())
        gt["rest_height_m"] = self.rest_height_m
        for k in ("z_c", "top_height"):
            if k in gt:
                gt[k] += self.rest_height_m
        return gt

    def object_yaw(self) -> float:
        return yaw_of(object_pose(self.world, self.placed))

    def yaw_drift_deg(self) -> float:
        d = self.object_yaw() - self._yaw0
        return math.degrees((d + math.pi) % (2 * math.pi) - math.pi)

    def close(self) -> None:
        self.world.close()
