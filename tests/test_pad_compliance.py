"""The fingertip pad's compliance: the model, the sim pad it stands for, and meta.json's
tool.pad_stiffness."""
import os

import numpy as np
import pybullet as pb
import pytest
from scipy.spatial.transform import Rotation

from core.errors import TrialFormatError
from core.interfaces import ServoCommand
from core.models.pad_compliance import deflected_tip
from core.noise import NoiseModel
from core.trial.reader import read_trial_set
from drivers.sim.ft_sensor import SimForceTorque
from drivers.sim.robot import SimRobot
from drivers.sim.world import SimWorld
from scenes import scripted
from scenes.cell import place
from scenes.objects import load_spec
from tests.helpers import edit_json, make_dir

pytestmark = pytest.mark.sim


def test_deflection_is_the_load_over_the_stiffness_in_the_base_frame():
    p = np.array([[0.4, 0.0, 0.3], [0.4, 0.0, 0.3]])
    R = np.stack([np.eye(3), Rotation.from_euler("y", 90, degrees=True).as_matrix()])
    f_S = np.array([[2.0, 0.0, 0.0], [2.0, 0.0, 0.0]])  # 2 N along x_S
    np.testing.assert_array_equal(deflected_tip(p, R, f_S, 0.0), p)  # rigid: the reported point
    d = deflected_tip(p, R, f_S, 1e-4) - p
    np.testing.assert_allclose(d[0], [2e-4, 0, 0], atol=1e-15)
    np.testing.assert_allclose(d[1], [0, 0, -2e-4], atol=1e-15)  # x_S turned to -z_B


def test_the_sim_pad_deflects_as_the_model_says_under_a_press():
    w = SimWorld()
    ft = SimForceTorque(w, NoiseModel.off())
    rob = SimRobot(w, ft)
    spec = load_spec("box")
    top = np.array([0.43, 0.0, spec.top_height + w.settings.tool.tip_radius])
    rob.move_to(scripted.tip_pose(top + [0, 0, 0.02]), 0.1)
    place(w, spec, 0.40 + spec.near_edge_x, 0.0, 0.0)
    w.step(300)
    ft.tare()
    ft.start()
    down = np.array([0, 0, -1.0])
    touch = scripted.descend_until_contact(w, rob, ft, top + [0, 0, 0.02], 0.025)
    for _ in range(500):
        rob.servo(ServoCommand(scripted.tip_pose(touch), down, 10.0))
    f_S = ft.latest(10).wrench[:, :3].mean(axis=0)
    reported = rob.tool_pose().t
    ball = np.array(pb.getLinkState(w.robot, w.tip_link, physicsClientId=w.client)[4])
    base_R_sensor = w.link_pose(w.ft_joint)[:3, :3]
    model = deflected_tip(reported[None], base_R_sensor[None], f_S[None], 1 / w.settings.tool.pad_stiffness)[0]
    w.close()
    assert np.linalg.norm(ball - reported) > 5e-4  # 10 N on 1e4 N/m: the ball sits ~1 mm off
    np.testing.assert_allclose(ball, model, atol=5e-5)


def test_meta_tool_pad_stiffness(tmp_path):
    d = make_dir(tmp_path / "a")
    edit_json(os.path.join(d, "meta.json"), lambda m: m.update(tool={"mass": 0.3, "com": [0.01, 0, 0],
                                                                        "pad_stiffness": 2e4}))
    assert read_trial_set(d).meta.pad_compliance == pytest.approx(5e-5)
    edit_json(os.path.join(d, "meta.json"), lambda m: m.update(tool={"pad_stiffness": 1e4}))  # no weight given
    assert read_trial_set(d).meta.pad_compliance == pytest.approx(1e-4)
    for tool, match in (({"pad_stiffness": -1}, "tool.pad_stiffness"), ({"pad_stiffness": "soft"}, "tool.pad_stiffness"),
                        ({"mass": 0.3}, "com")):
        edit_json(os.path.join(d, "meta.json"), lambda m, tool=tool: m.update(tool=tool))
        with pytest.raises(TrialFormatError, match=match):
            read_trial_set(d)
