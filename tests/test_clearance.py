"""planner/clearance.py: the arm's joint moves against the object's prism."""
import numpy as np
import pytest

from planner.clearance import capsules_hit_prism, distance_to_polygon, joint_path_hits
from scenes.cameras import PARK

pytestmark = pytest.mark.unit

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
FLANGE_T_TIP = np.eye(4)
FLANGE_T_TIP[0, 3] = 0.1333


def test_distance_to_a_convex_polygon_either_winding():
    p = np.array([[0.5, 0.5], [2.0, 0.5], [-1.0, -1.0], [0.5, 1.2], [1.0, 0.3]])
    for poly in (SQUARE, SQUARE[::-1]):
        np.testing.assert_allclose(distance_to_polygon(p, poly), [0.0, 1.0, np.sqrt(2), 0.2, 0.0], atol=1e-12)


def test_a_capsule_over_the_top_or_beside_clears_one_through_it_does_not():
    hull = 0.1 * SQUARE + [0.4, -0.05]  # a 0.1 m square footprint at x 0.4-0.5
    through = [(np.array([0.3, 0.0, 0.1]), np.array([0.6, 0.0, 0.1]), 0.02)]
    above = [(np.array([0.3, 0.0, 0.35]), np.array([0.6, 0.0, 0.35]), 0.02)]
    beside = [(np.array([0.3, 0.2, 0.1]), np.array([0.6, 0.2, 0.1]), 0.02)]
    assert capsules_hit_prism(through, hull, 0.3, 0.01)
    assert not capsules_hit_prism(above, hull, 0.3, 0.01)
    assert not capsules_hit_prism(beside, hull, 0.3, 0.01)
    assert capsules_hit_prism(above, hull, 0.325, 0.01)  # the margin counts: 0.35 - 0.02 < 0.325 + 0.01


def test_the_swing_from_park_into_a_box_in_its_way_is_seen():
    from core.models import irb120 as K
    down = np.eye(4)
    down[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # the finger (tool x) pointing down
    down[:3, 3] = [0.45, 0.0, 0.12]
    q1 = K.inverse(down, FLANGE_T_TIP, PARK)
    tall = 0.1 * SQUARE + [0.25, 0.10]  # a 0.5 m tall block between park (+y side) and the target
    assert joint_path_hits(PARK, q1, FLANGE_T_TIP, tall, 0.5)
    far = 0.1 * SQUARE + [0.3, -0.45]
    assert not joint_path_hits(PARK, q1, FLANGE_T_TIP, far, 0.5)
