"""Perception (issue 4): the tilt and pivot the cameras see while an object tips - within 1 deg of
the true tilt up to 20 deg, the pivot still - with the arm parked or pressing on the top, and a
slide seen as a pivot that moves."""
import math

import numpy as np
import pybullet as pb
import pytest

from fgtip.bench.perception import tilt_errors
from fgtip.perception.pipeline import perceive
from fgtip.perception.tilt import tilt_from_clouds
from scenes.objects import load_spec
from scenes.tipped import TippedScene

pytestmark = pytest.mark.sim


def _case(name, i, slow=False):
    return pytest.param(name, i, marks=[pytest.mark.slow] if slow else [], id=f"{name}-{i}")


@pytest.mark.parametrize("name,i", [_case("box", 0), _case("flashlight", 0), _case("heart", 1), _case("monitor", 2),
                                    _case("box", 1, True), _case("flashlight", 1, True), _case("heart", 0, True),
                                    _case("monitor", 0, True)])
def test_vision_tilt_follows_the_object_up_to_20_deg(name, i):
    r = tilt_errors(name, i, arm=False)
    assert np.abs(r["tilt_deg"]).max() < 1.0, r
    assert np.abs(r["shift_mm"]).max() < 2.0, r  # it turned about its edge: the vision pivot stays


@pytest.mark.parametrize("name,i", [_case("box", 0), _case("flashlight", 2), _case("heart", 0, True)])
def test_vision_tilt_with_the_arm_pressing_on_the_top(name, i):
    r = tilt_errors(name, i, arm=True)  # the arm hides part of the top from above; its tilt 3 deg off as the start
    assert np.abs(r["tilt_deg"]).max() < 1.0, r
    assert np.abs(r["shift_mm"]).max() < 2.0, r


def test_a_sliding_object_moves_the_vision_pivot():
    spec = load_spec("box")
    scene = TippedScene(spec, (0.45, 0.0, 0.0), seed=4)  # not tipped: slid
    try:
        rest = perceive(scene.clouds())
        pos, q = pb.getBasePositionAndOrientation(scene.obj.body, physicsClientId=scene.world.client)
        slid = np.asarray(pos) + 0.01 * rest.x_O  # 10 mm towards the robot, not tipped
        pb.resetBasePositionAndOrientation(scene.obj.body, slid, q, physicsClientId=scene.world.client)
        t = tilt_from_clouds(scene.clouds(), rest)
    finally:
        scene.close()
    assert abs(math.degrees(t.tilt_rad)) < 1.0
    assert t.pivot_shift_m == pytest.approx(0.010, abs=0.002)
