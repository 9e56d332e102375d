"""Sim cell (issue 3): a scripted press-and-pull on the box yields a trial directory that
fgtip.estimate turns into m and z_c within 3 % (x_c given)."""
import os

import numpy as np
import pytest

from core.noise import NoiseModel
from drivers.sim.ft_sensor import SimForceTorque
from drivers.sim.robot import SimRobot
from drivers.sim.world import SimWorld
from scenes import scripted
from scenes.cell import object_pose, place, yaw_change
from scenes.objects import load_spec
from tests.helpers import estimate, write_scripted_trial

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def box_trial(tmp_path_factory):
    w = SimWorld()
    ft = SimForceTorque(w, NoiseModel(), seed=0)
    rob = SimRobot(w, ft)
    spec = load_spec("box")
    rob.move_to(scripted.tip_pose(np.array([0.40, 0.0, spec.top_height + 0.06])), 0.1)
    obj = place(w, spec, 0.40 + spec.near_edge_x, 0.0, 0.0)
    w.step(300)
    T0 = object_pose(w, obj)
    ft_s, pose_s, meta = scripted.run(w, rob, ft, obj)
    T1 = object_pose(w, obj)
    w.close()
    d = write_scripted_trial(str(tmp_path_factory.mktemp("box")), spec, ft_s, pose_s, meta)
    return d, spec, T0, T1


def test_the_trial_is_in_the_project_format_and_the_box_comes_back(box_trial):
    d, spec, T0, T1 = box_trial
    names = sorted(os.listdir(d))
    assert names == ["meta.json", "trial_01_ft.csv.gz", "trial_01_pose.csv.gz"]
    np.testing.assert_allclose(T1[:3, 3], T0[:3, 3], atol=2e-3)  # tipped and set down, not slid
    assert abs(yaw_change(T0, T1)) < np.radians(2)


def test_estimate_recovers_m_and_z_c_within_3_percent(box_trial):
    d, spec, _, _ = box_trial
    rep = estimate(d)
    for k in ("m", "z_c"):
        assert rep["estimates"][k]["mean"] == pytest.approx(spec.truth()[k], rel=0.03), k
