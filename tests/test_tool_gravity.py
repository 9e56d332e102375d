import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core.models.tool_gravity import gravity_wrench_in_sensor, untare_orientation_change
from core.noise import NoiseModel
from drivers.sim.ft_sensor import SimForceTorque
from drivers.sim.robot import SimRobot, matrix_to_pose
from drivers.sim.world import SimWorld

pytestmark = pytest.mark.sim

DOWN = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])


def test_gravity_wrench_at_and_away_from_the_tare():
    R = np.stack([np.eye(3), Rotation.from_euler("y", 90, degrees=True).as_matrix()])
    G = gravity_wrench_in_sensor(R, 1.0, np.array([0.1, 0, 0]), 10.0)
    np.testing.assert_allclose(G[0], [0, 0, -10, 0, 1.0, 0], atol=1e-12)  # CoM 0.1 m along x, weight -z
    np.testing.assert_allclose(G[1, :3], [-10, 0, 0], atol=1e-12)  # turned: the weight along -x_S
    np.testing.assert_allclose(G[1, 3:], 0, atol=1e-12)  # now along the lever: no torque
    w = np.vstack([np.zeros(6), G[1] - G[0]])
    np.testing.assert_allclose(untare_orientation_change(w, np.transpose(R, (0, 2, 1)), 1.0, np.array([0.1, 0, 0]), 10.0),
                               0, atol=1e-12)


def test_pitching_the_sim_wrist_in_free_space_reads_zero_once_compensated():
    w = SimWorld()
    ft = SimForceTorque(w, NoiseModel.off())
    rob = SimRobot(w, ft)

    def at(th):
        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec([0, -th, 0]).as_matrix() @ DOWN
        T[:3, 3] = (0.40, 0, 0.35)
        return matrix_to_pose(T)
    rob.move_to(at(0), 0.05)
    ft.tare()
    ft.start()
    R0 = w.link_pose(w.ft_joint)[:3, :3]
    tool = w.tool_gravity()
    for th in np.radians([5, 17]):
        rob.move_to(at(th), 0.05)
        ft.read()
        w.step(50)
        raw = ft.read().wrench.mean(axis=0)
        assert np.abs(raw[:3]).max() > 0.2  # the weight shows ...
        R = np.stack([R0, w.link_pose(w.ft_joint)[:3, :3]])
        c = untare_orientation_change(np.vstack([np.zeros(6), raw]), R, tool["mass"], np.array(tool["com"]), 9.81)[1]
        assert np.abs(c[:3]).max() < 1e-3 and np.abs(c[3:]).max() < 1e-4  # ... and comes off
    w.close()
