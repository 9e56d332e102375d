"""The fast single-rotation conversions agree with scipy, at identity, near pi and in general; the
fast cross product with numpy's."""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core.models.so3 import matrix_from_quat_xyzw, quat_xyzw_from_matrix, rot_about_unit_axis, rotvec_from_matrix
from core.models.vec3 import cross

pytestmark = pytest.mark.unit

ROTVECS = [np.zeros(3), [1e-9, 0, 0], [0, 0, 0.3], [0.2, -0.5, 0.1], [math.pi - 1e-7, 0, 0],
           [0, math.pi, 0], np.array([1, 1, 1]) / math.sqrt(3) * (math.pi - 1e-4), [0, 0, -2.5]]


@pytest.mark.parametrize("rv", ROTVECS)
def test_rotvec_and_quaternion_match_scipy(rv):
    R = Rotation.from_rotvec(rv).as_matrix()
    q = quat_xyzw_from_matrix(R)
    q_ref = Rotation.from_matrix(R).as_quat()
    assert min(np.abs(q - q_ref).max(), np.abs(q + q_ref).max()) < 1e-9  # same rotation (q ~ -q)
    np.testing.assert_allclose(Rotation.from_rotvec(rotvec_from_matrix(R)).as_matrix(), R, atol=1e-9)
    assert np.linalg.norm(rotvec_from_matrix(R)) <= math.pi + 1e-12


def test_random_rotations_round_trip():
    for R in Rotation.random(200, random_state=1).as_matrix():
        np.testing.assert_allclose(matrix_from_quat_xyzw(quat_xyzw_from_matrix(R)), R, atol=1e-12)
        np.testing.assert_allclose(matrix_from_quat_xyzw(2.0 * Rotation.from_matrix(R).as_quat()), R, atol=1e-12)
        np.testing.assert_allclose(rotvec_from_matrix(R), Rotation.from_matrix(R).as_rotvec(), atol=1e-9)


@pytest.mark.parametrize("axis,angle", [((0, 0, 1), 0.0), ((0, 1, 0), 1.2), ((1, 0, 0), -3.0),
                                        ((0.6, 0.0, 0.8), 2 * math.pi + 0.1)])
def test_rodrigues_matches_scipy(axis, angle):
    a = np.asarray(axis, float)
    np.testing.assert_allclose(rot_about_unit_axis(a, angle), Rotation.from_rotvec(a * angle).as_matrix(), atol=1e-12)


@pytest.mark.parametrize("shapes", [((3,), (3,)), ((1, 3), (3,)), ((50, 3), (3,)), ((50, 3), (50, 3)), ((4, 1, 3), (5, 3))])
def test_vec3_cross_is_numpys_cross(shapes):
    """The per-sample paths' cross product: numpy's numbers, element for element, broadcast alike."""
    rng = np.random.default_rng(len(shapes[0]))
    a, b = rng.normal(size=shapes[0]), rng.normal(size=shapes[1])
    np.testing.assert_array_equal(cross(a, b), np.cross(a, b))
