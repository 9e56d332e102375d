import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core.models.frames import base_pose_sensor, pivot_R_base_from_axis, wrench_on_object

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("yaw", [0.0, 0.4, -2.5, np.pi])
def test_pivot_frame_is_right_handed_with_z_up(yaw):
    axis = np.array([np.cos(yaw), np.sin(yaw), 0.01])
    R = pivot_R_base_from_axis(axis)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[2], [0, 0, 1])
    np.testing.assert_allclose(R[0], np.cross(R[1], R[2]))  # x_O = y_O x z_O
    assert R[1] @ axis > 0


def test_force_through_pivot_has_no_moment():
    rng = np.random.default_rng(0)
    R = Rotation.random(random_state=1).as_matrix()
    p = rng.normal(size=(5, 3))
    f_obj_O = p * rng.uniform(-2, 2, size=(5, 1))  # along the line through O and the sensor origin
    f_S = -(f_obj_O @ R)  # load on the tool in {S}: pivot_R_sensor^T (-f)
    w = np.column_stack([f_S, np.zeros((5, 3))])
    f_O, tau_O = wrench_on_object(w, R, p)
    np.testing.assert_allclose(f_O, f_obj_O, atol=1e-12)
    np.testing.assert_allclose(tau_O, 0, atol=1e-12)


def test_lever_moment_sign():
    # Sensor 1 m above O, tool pushed towards -x by the object: the object is pushed +x at
    # height 1 m, a positive moment about y (tips over +x).
    w = np.array([[-1.0, 0, 0, 0, 0, 0]])
    f_O, tau_O = wrench_on_object(w, np.eye(3), np.array([[0, 0, 1.0]]))
    np.testing.assert_allclose(f_O[0], [1, 0, 0])
    np.testing.assert_allclose(tau_O[0], [0, 1, 0])


def test_sensor_pose_composes():
    R_tip = Rotation.from_euler("x", 180, degrees=True).as_matrix()[None]
    R_ts = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    R, t = base_pose_sensor(np.array([[1.0, 2.0, 3.0]]), R_tip, np.array([0, 0, -0.1]), R_ts)
    np.testing.assert_allclose(t[0], [1, 2, 3.1])  # tip z points down: -0.1 along it is up
    np.testing.assert_allclose(R[0], R_tip[0] @ R_ts)
