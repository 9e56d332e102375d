"""The session's parts that need no sim: the vision verdict, the live load about the pivot, the
far edge's geometry, the push-over plan, the near-face point, Mode 1's lower-bound belief, the
estimator's trial groups, the report's status and the HTML page."""
import math
from dataclasses import replace

import numpy as np
import pytest

from core.errors import FgtipError
from core.interfaces import Pose
from core.models import irb120 as K
from core.models.irb120 import tool_pose
from drivers.sim.irb120_urdf import ToolGeometry
from fgtip.perception.result import Perception, PressCandidate
from fgtip.perception.tilt import VisionTilt
from fgtip.session.live_load import LiveLoad
from fgtip.session.mode2 import raised
from fgtip.session.rig import ToolCalibration
from fgtip.session.runner import edge_geometry, footprint_area
from fgtip.session.slip_check import SlipCheckSettings, verdict
from planner.arc import press_orientations
from planner.belief import after_push
from planner.push_over import plan_push_over
from scenes.cameras import PARK

pytestmark = pytest.mark.sim

S = SlipCheckSettings()


def _vision(tilt_deg, shift_mm):
    return VisionTilt(math.radians(tilt_deg), np.array([0, 0, 1.0]), np.zeros(3), 1e-3 * shift_mm, 0.9, 0.0)


@pytest.mark.parametrize("cmd,tilt,shift,expected", [
    (1.5, 1.4, 0.3, "follows"), (10.0, 9.0, 1.0, "follows"),  # within 1.2 deg, or 20 % of the arc
    (1.5, 0.1, 0.2, "finger_slipped"), (10.0, 7.5, 0.0, "finger_slipped"),
    (1.5, 0.2, 9.0, "table_slid"), (6.0, 6.0, -5.0, "table_slid"),  # the pivot moved: whatever the tilt
])
def test_the_vision_verdict(cmd, tilt, shift, expected):
    name, why = verdict(math.radians(cmd), _vision(tilt, shift), S)
    assert name == expected
    assert (why == "") == (expected == "follows")


def _tool():
    return ToolCalibration(np.eye(4), np.array([-0.1, 0.0, 0.0]), np.array([0, 0, 0, 1.0]), 0.01)


def test_the_live_load_of_a_force_through_the_pivot_has_no_moment():
    down = Pose(np.array([0.40, 0.0, 0.30]), np.array([0.0, 0.7071068, 0.0, 0.7071068]))  # tool x down
    load = LiveLoad(_tool(), np.array([0.40, 0.0, 0.0]), np.array([0.0, -1.0, 0.0]), down, 9.81)
    # the environment pushes the tool up (+z_B) with 5 N: the finger presses the object down
    R = np.array([[0, 0, 1.0], [0, 1, 0], [-1.0, 0, 0]])  # base_R_tool for that quaternion
    f_S = R.T @ np.array([0.0, 0.0, 5.0])
    w = np.r_[f_S, np.cross(np.array([0.1, 0.0, 0.0]), f_S)]  # applied at the ball, 0.1 m along the finger
    got = load.at(w, down)
    assert got.press_N == pytest.approx(5.0) and abs(got.pull_N) < 1e-9
    assert abs(got.moment_Nm) < 1e-9  # the line of action passes through the pivot
    # the same press 20 mm into the footprint resists tipping over the edge: tau_O,y = -F a
    off = Pose(down.t + [0.02, 0.0, 0.0], down.q_xyzw)
    assert load.pivot_R_base[0] @ [-1.0, 0, 0] == pytest.approx(1.0)  # x_O towards the robot, over the edge
    assert load.at(w, off).moment_Nm == pytest.approx(-5.0 * 0.02, abs=1e-9)
    assert load.at(w, off).base_f == pytest.approx([0.0, 0.0, -5.0])


def _rest(width=0.1, round_=False):
    cands = tuple(PressCandidate(np.array([0.40 + a, 0.0, 0.3]), 0.3, a) for a in (0.015, 0.03, 0.085))
    return Perception(pivot_point=np.array([0.40, 0.0, 0.0]), pivot_axis=np.array([0.0, -1.0, 0.0]),
                      round_footprint=round_, width=width, top_height=0.3, top_normal=np.array([0, 0, 1.0]),
                      push_point=np.array([0.40, 0, 0.02]), push_direction=np.array([1.0, 0, 0]),
                      press_candidates=cands, com_xy_mean=np.array([0.45, 0.0]), com_xy_sd=np.array([0.03, 0.03]),
                      x_c_prior=(0.05, 0.029), table_plane=np.array([0, 0, 1.0, 0]),
                      footprint_hull=np.array([[0.4, -0.05, 0], [0.5, -0.05, 0], [0.5, 0.05, 0], [0.4, 0.05, 0]]),
                      width_sd=0.001)


def test_the_far_edge_lies_a_width_behind_with_its_axis_reversed():
    rest = _rest()
    assert rest.x_O @ [-1.0, 0, 0] == pytest.approx(1.0)  # towards the robot
    point, axis, cands = edge_geometry(rest, "far")
    np.testing.assert_allclose(point, [0.50, 0.0, 0.0])
    np.testing.assert_allclose(axis, [0.0, 1.0, 0.0])
    assert [round(a, 6) for _, a, _ in cands] == [0.015, 0.07, 0.085]  # W - a, nearest the far edge first
    np.testing.assert_allclose(cands[0][2], [0.485, 0.0, 0.3])
    near_point, near_axis, near = edge_geometry(rest, "near")
    assert near_point is rest.pivot_point and [a for _, a, _ in near] == [0.015, 0.03, 0.085]


def test_footprint_area_of_a_square():
    assert footprint_area(_rest().footprint_hull) == pytest.approx(0.01)


def test_raised_comes_down_where_the_arm_does_not_reach_as_high():
    tool = ToolGeometry().flange_T_tip()
    T = np.eye(4)
    T[:3, :3] = press_orientations(np.array([-1.0, 0.0, 0.0]), (30.0,))[0]
    T[:3, 3] = [0.47, 0.0, 0.45]  # 12 cm up is out of reach with the finger tilted 30 deg, 6 cm is not
    up, q = raised(T, tool, PARK, 0.12)
    assert 0.45 + 0.09 <= up[2, 3] < 0.45 + 0.12  # 9 cm up is in reach, 12 not: the line stops between (4 mm steps)
    np.testing.assert_allclose(tool_pose(q, tool), up, atol=1e-6)
    T[:3, 3] = [0.47, 0.0, 0.60]
    with pytest.raises(FgtipError, match="out of reach"):
        raised(T, tool, PARK, 0.12)


def test_raised_keeps_the_arm_in_the_wrist_branch_it_has_at_the_pose():
    # the press approach of the reach map's x 0.62, y 0.06 box, joint 5 at -10 deg
    tool = ToolGeometry().flange_T_tip()
    q_approach = np.radians([8.51, 31.45, 5.74, 48.11, -10.26, 136.78])
    T = tool_pose(q_approach, tool)
    up, q = raised(T, tool, q_approach, 0.12)
    assert up[2, 3] == pytest.approx(T[2, 3] + 0.12)
    np.testing.assert_allclose(tool_pose(q, tool), up, atol=1e-6)
    assert q[4] < 0  # joint 5 on q_approach's side of the wrist singularity
    assert K.inverse(up, tool, q_approach)[4] > 0  # where a fresh inverse from the same seed lands: the other branch


def _belief(mu_t_m_g, x_c, m_range, lower_bound=False, seed=0):
    return after_push(mu_t_m_g, 0.01 * mu_t_m_g, x_c, m_range, seed=seed, lower_bound=lower_bound)


def test_the_push_over_plan_counts_the_samples_that_tip_before_they_slide():
    b = _belief(31.8, (0.14, 0.01), (3.0, 8.0))  # a monitor seen from its far edge: mu_t ~ 0.4-1.1
    tall = plan_push_over(b, 0.48, 40.0)
    assert tall.feasible and tall.p_tip > 0.9  # mu_t > 0.14 / 0.48 = 0.29 for nearly all
    low = plan_push_over(b, 0.10, 40.0)  # x'/h = 1.4: slides first, and the push needs > 40 N
    assert not low.feasible and low.p_tip < 0.05 and "slides first" in low.reason
    expected = float(b.weights @ ((b.mu_t * 0.48 > b.x_c) & (b.m * b.g * b.x_c / 0.48 < 40.0)))
    assert tall.p_tip == pytest.approx(expected)


def test_a_push_that_did_not_slide_bounds_mu_t_m_g_from_below():
    b = _belief(20.0, (0.05, 0.02), (0.5, 20.0), lower_bound=True)
    assert np.all(b.mu_t * b.m * b.g >= 20.0)
    assert np.all(np.isfinite(b.prior.log_density(b.samples)))
    outside = b.samples.copy()
    outside[:, 2] = 19.0 / (outside[:, 0] * b.g)  # just below the bound
    assert np.all(np.isinf(b.prior.log_density(outside)))


def test_near_face_point_is_the_face_nearest_the_robot_at_that_height():
    rest = _rest()
    rng = np.random.default_rng(0)
    z = rng.uniform(0, 0.5, 40000)
    y = rng.uniform(-0.1, 0.1, 40000)
    x = np.where(z > 0.3, 0.43, 0.40)  # a screen 3 cm behind the base's front above 0.3 m
    pts = np.column_stack([x + rng.uniform(0, 0.05, 40000) * (rng.random(40000) < 0.5), y, z])
    rest = replace(rest, object_points=pts)
    from fgtip.perception.near_face import near_face_point
    p = near_face_point(rest, 0.45)
    assert p[0] == pytest.approx(0.43, abs=2e-3) and p[2] == pytest.approx(0.45)
    assert near_face_point(rest, 0.2)[0] == pytest.approx(0.40, abs=2e-3)
    assert near_face_point(rest, 0.9) is None  # nothing seen that high


def test_a_pivot_vision_saw_move_while_the_object_tipped_is_a_warning_in_the_report():
    from core.outcomes import EdgeStatus
    from fgtip.session.report import pivot_warnings
    from fgtip.session.runner import EdgeRun, SessionRecord

    def edge(i, shifts, status=EdgeStatus.TIPPED):
        looks = [{"theta_cmd_deg": 1.5 + 3 * k, "verdict": "follows", "tilt_deg": 1.5 + 3 * k, "pivot_shift_mm": v}
                 for k, v in enumerate(shifts)]
        return EdgeRun(i, 1, "near", status, attempts=[{"press_N": 29.0, "outcome": "tipped", "looks": looks}])
    # the 29 N slide of the policy sweep's heavy box, as its looks saw it; then a pivot that held
    rec = SessionRecord(edges=[edge(1, [-1.79, -2.67, -2.89, -2.64, -2.62, -2.72]), edge(2, [0.03, -0.08, -0.14, 0.0]),
                               edge(3, [-3.0, -3.0], EdgeStatus.NOT_TIPPED), edge(4, [-2.5, None, 0.1, 0.2])])
    w = pivot_warnings(rec)
    assert len(w) == 1 and w[0].startswith("trial 01: vision saw the pivot move -2.7 mm"), w
