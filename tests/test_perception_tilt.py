"""Perception (issue 4): the tilt and pivot the cameras see while an object tips - within 1 deg of
the true tilt up to 20 deg, the pivot still - with the arm parked or pressing on the top, and a
slide seen as a pivot that moves."""
import math

import numpy as np
import pybullet as pb
import pytest
from scipy.spatial.transform import Rotation

from drivers.sim.robot import SimRobot
from drivers.sim.world import SimWorld
from fgtip.bench.perception import random_poses, truth_pivot
from fgtip.models.irb120 import body_capsules, inverse
from fgtip.perception.pipeline import perceive
from fgtip.perception.tilt import tilt_from_clouds
from scenes.cameras import PARK, cell_cameras
from scenes.cell import place
from scenes.objects import load_spec
from scenes.scripted import DOWN

DEGREES = (0, 5, 10, 15, 20)


def _tipped(w, obj, com_P, edge, axis, T0, deg):
    """Turn the object about its true pivot (rendered, not simulated: it would fall back)."""
    R_turn = Rotation.from_rotvec(axis * math.radians(deg)).as_matrix()
    R = R_turn @ T0[:3, :3]
    origin = edge + R_turn @ (T0[:3, 3] - edge)
    pb.resetBasePositionAndOrientation(obj.body, origin + R @ com_P, Rotation.from_matrix(R).as_quat(),
                                       physicsClientId=w.client)
    return R_turn


def _case(name, i, slow=False):
    return pytest.param(name, i, marks=[pytest.mark.slow] if slow else [], id=f"{name}-{i}")


def _run(name, i, arm):
    w = SimWorld()
    robot = SimRobot(w, q0=PARK)
    spec = load_spec(name)
    pose = random_poses(name, 3, 0)[i]
    obj = place(w, spec, *pose)
    w.step(300)
    cams = cell_cameras(w, seed=3 + i)
    rest = perceive([c.capture() for c in cams])
    edge, axis, _ = truth_pivot(spec, pose)  # a round base tips about its rim point nearest the robot
    T0 = obj.base_T_object.copy()
    com_P = np.array(pb.getDynamicsInfo(obj.body, -1, physicsClientId=w.client)[3])
    errors, shifts, q = [], [], PARK
    for deg in DEGREES:
        R_turn = _tipped(w, obj, com_P, edge, axis, T0, deg)
        robot_caps, guess = (), None
        if arm:  # the finger on the top at the first press point, as in a press-and-pull
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = DOWN, edge + R_turn @ (rest.press_candidates[0].point - edge) + [0, 0, 0.011]
            q = inverse(T, robot.flange_T_tool, q)
            for j in range(6):
                pb.resetJointState(w.robot, j, q[j], physicsClientId=w.client)
            robot_caps = tuple(body_capsules(q, robot.flange_T_tool))
            guess = math.radians(deg + 3.0)  # the arm's tilt, 3 deg off (a finger slip)
        t = tilt_from_clouds([c.capture() for c in cams], rest, robot=robot_caps, guess_tilt_rad=guess)
        errors.append(math.degrees(t.tilt_rad) - deg)
        shifts.append(t.pivot_shift_m)
    w.close()
    return np.array(errors), np.array(shifts)


@pytest.mark.parametrize("name,i", [_case("box", 0), _case("flashlight", 0), _case("heart", 1), _case("monitor", 2),
                                    _case("box", 1, True), _case("flashlight", 1, True), _case("heart", 0, True),
                                    _case("monitor", 0, True)])
def test_vision_tilt_follows_the_object_up_to_20_deg(name, i):
    errors, shifts = _run(name, i, arm=False)
    assert np.abs(errors).max() < 1.0, errors
    assert np.abs(shifts).max() < 2e-3, shifts  # it turned about its edge: the vision pivot stays


@pytest.mark.parametrize("name,i", [_case("box", 0), _case("flashlight", 2), _case("heart", 0, True)])
def test_vision_tilt_with_the_arm_pressing_on_the_top(name, i):
    errors, shifts = _run(name, i, arm=True)  # the arm hides part of the top from above
    assert np.abs(errors).max() < 1.0, errors
    assert np.abs(shifts).max() < 2e-3, shifts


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
