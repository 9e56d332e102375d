"""Perception (issue 4): the tilt seen by the cameras while the box tips, within 1 deg up to 20."""
import math

import numpy as np
import pybullet as pb
import pytest
from scipy.spatial.transform import Rotation

from drivers.sim.robot import SimRobot
from drivers.sim.world import SimWorld
from fgtip.perception.pipeline import perceive
from fgtip.perception.tilt import tilt_from_clouds
from scenes.cameras import PARK, cell_cameras
from scenes.cell import place
from scenes.objects import load_spec


@pytest.mark.parametrize("name,pose", [("box", (0.45, 0.0, 0.0)), ("heart", (0.47, 0.05, 0.3))])
def test_vision_tilt_follows_the_object_up_to_20_deg(name, pose):
    w = SimWorld()
    SimRobot(w, q0=PARK)
    spec = load_spec(name)
    obj = place(w, spec, *pose)
    w.step(300)
    cams = cell_cameras(w, seed=3)
    rest = perceive([c.capture() for c in cams])
    edge, axis = obj.near_edge()
    com_P = np.array(pb.getDynamicsInfo(obj.body, -1, physicsClientId=w.client)[3])
    errors, shifts = [], []
    for deg in (0, 5, 10, 15, 20):
        # the object turned about its near edge (rendered, not simulated: it would fall back)
        R = Rotation.from_rotvec(axis * math.radians(deg)).as_matrix() @ obj.base_T_object[:3, :3]
        origin = edge + Rotation.from_rotvec(axis * math.radians(deg)).as_matrix() @ (obj.base_T_object[:3, 3] - edge)
        pb.resetBasePositionAndOrientation(obj.body, origin + R @ com_P, Rotation.from_matrix(R).as_quat(),
                                           physicsClientId=w.client)
        t = tilt_from_clouds([c.capture() for c in cams], rest)
        errors.append(math.degrees(t.tilt_rad) - deg)
        shifts.append(t.pivot_shift_m)
    w.close()
    assert np.abs(errors).max() < 1.0, errors
    assert np.abs(shifts).max() < 2e-3, shifts  # it turned about its edge: the vision pivot stays


def test_a_sliding_object_moves_the_vision_pivot():
    w = SimWorld()
    SimRobot(w, q0=PARK)
    spec = load_spec("box")
    obj = place(w, spec, 0.45, 0.0, 0.0)
    w.step(300)
    cams = cell_cameras(w, seed=4)
    rest = perceive([c.capture() for c in cams])
    pos, q = pb.getBasePositionAndOrientation(obj.body, physicsClientId=w.client)
    slid = np.asarray(pos) + 0.01 * rest.x_O  # 10 mm towards the robot, not tipped
    pb.resetBasePositionAndOrientation(obj.body, slid, q, physicsClientId=w.client)
    t = tilt_from_clouds([c.capture() for c in cams], rest)
    w.close()
    assert abs(math.degrees(t.tilt_rad)) < 1.0
    assert t.pivot_shift_m == pytest.approx(0.010, abs=0.002)
