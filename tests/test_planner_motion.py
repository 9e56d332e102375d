"""The planner's motions (issue 5): the press-and-pull arc on its circle with the finger fixed in the
world and every waypoint inside the IRB120's limits, the eta stop rule, and the Mode 1 push plan."""
import math

import numpy as np
import pytest

from core.models.irb120 import LOWER, MAX_SPEED, SHOULDER, UPPER, WRIST_REACH, joint_frames, tool_pose
from drivers.sim.irb120_urdf import ToolGeometry
from planner.arc import ArcError, ArcSettings, EtaStop, plan_arc, plan_longest_arc, press_orientations, wrist_flipped
from planner.push_plan import PushSettings, plan_push, tip_away_force
from scenes.cameras import PARK

pytestmark = pytest.mark.sim

T_TIP = ToolGeometry().flange_T_tip()
X_O = np.array([-1.0, 0.0, 0.0])  # towards the robot from an object at +x
AXIS = np.cross([0.0, 0.0, 1.0], X_O)


def _box_arc(**kw):
    pivot = np.array([0.40, 0.0, 0.0])
    contact = pivot + [0.014, 0.0, 0.31]  # the ball centre 14 mm in, on a 0.30 m top
    return pivot, contact, plan_arc(pivot, AXIS, contact, T_TIP, PARK, press_orientations(X_O), **kw)


def test_arc_waypoints_lie_on_the_circle_with_the_finger_fixed():
    pivot, contact, arc = _box_arc(s=ArcSettings(turn_with_object=False))
    r = np.linalg.norm(arc.poses[:, :3, 3] - pivot, axis=1)
    np.testing.assert_allclose(r, np.linalg.norm(contact - pivot), atol=1e-12)
    np.testing.assert_allclose(arc.poses[:, :3, 3] @ AXIS, contact @ AXIS, atol=1e-12)  # in the tipping plane
    for T in arc.poses:
        np.testing.assert_allclose(T[:3, :3], arc.poses[0][:3, :3], atol=1e-12)
    # positive turns tip over the edge: the finger moves towards the robot and down
    assert arc.poses[-1][0, 3] < contact[0] and arc.poses[-1][2, 3] < contact[2]
    assert math.degrees(arc.thetas[-1]) == pytest.approx(30.0)
    # 5 mm/s along the arc
    assert arc.times_s[-1] == pytest.approx(arc.radius_m * arc.thetas[-1] / 0.005)


def test_the_finger_turns_with_the_object_about_the_pivot_axis():
    pivot, contact, arc = _box_arc()
    for theta, T in zip(arc.thetas, arc.poses):
        c, s = math.cos(theta), math.sin(theta)
        R = np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])  # about AXIS = -y_B
        np.testing.assert_allclose(T[:3, :3], R @ arc.poses[0][:3, :3], atol=1e-12)
        np.testing.assert_allclose(T[:3, 3] - pivot, R @ (contact - pivot), atol=1e-12)
    mid = 0.5 * (arc.thetas[3] + arc.thetas[4])  # between waypoints: still on the circle, turned
    np.testing.assert_allclose(np.linalg.norm(arc.pose_at(mid)[:3, 3] - pivot), np.linalg.norm(contact - pivot))


def test_the_longest_arc_stops_where_the_reach_ends():
    pivot = np.array([0.52, 0.0, 0.0])  # a far edge: the arc runs away from the robot
    axis = -AXIS
    contact = pivot + [-0.014, 0.0, 0.31]
    with pytest.raises(ArcError):
        plan_arc(pivot, axis, contact, T_TIP, PARK, press_orientations(X_O), theta_max_rad=math.radians(30))
    arc = plan_longest_arc(pivot, axis, contact, T_TIP, PARK, press_orientations(X_O))
    assert math.radians(4) <= arc.thetas[-1] < math.radians(30)
    assert arc.poses[-1][0, 3] > contact[0]  # away from the robot
    with pytest.raises(ArcError, match="not even"):
        plan_longest_arc(pivot + [0.4, 0, 0], axis, contact + [0.4, 0, 0], T_TIP, PARK, press_orientations(X_O))


def test_arc_joint_angles_reach_each_waypoint_inside_the_limits():
    _, _, arc = _box_arc()
    for q, T in zip(arc.q, arc.poses):
        assert np.all(q > LOWER) and np.all(q < UPPER)
        np.testing.assert_allclose(tool_pose(q, T_TIP), T, atol=1e-6)
    rates = np.abs(np.diff(arc.q, axis=0)) / np.diff(arc.times_s)[:, None]
    assert np.all(rates < 0.5 * MAX_SPEED)


def test_the_return_runs_the_same_arc_backwards():
    _, _, arc = _box_arc()
    back = arc.return_path(math.radians(12.5))
    np.testing.assert_allclose(back[0], arc.pose_at(math.radians(12.5)))
    np.testing.assert_allclose(back[-1], arc.poses[0], atol=1e-12)
    assert all(np.linalg.norm(back[i + 1][:3, 3] - back[i][:3, 3]) < 0.01 for i in range(len(back) - 1))


def test_a_tall_object_far_away_needs_the_tilted_finger():
    pivot = np.array([0.45, 0.0, 0.0])
    contact = pivot + [0.014, 0.0, 0.54]  # the monitor's top
    arc = plan_arc(pivot, AXIS, contact, T_TIP, PARK, press_orientations(X_O), theta_max_rad=math.radians(15))
    assert arc.poses[0][2, 0] > -0.99  # not straight down


def test_an_arc_out_of_reach_is_an_error_that_says_where():
    pivot = np.array([0.75, 0.0, 0.0])
    with pytest.raises(ArcError, match="no finger orientation reaches the whole arc.*beyond the arm"):
        plan_arc(pivot, AXIS, pivot + [0.014, 0.0, 0.31], T_TIP, PARK, press_orientations(X_O))


def test_eta_stop_waits_for_the_peak_then_for_a_tenth_of_it():
    stop = EtaStop(0.1)
    forces = [0.0, 0.5, 1.0, 1.2, 1.1, 0.6, 0.2, 0.13, 0.11]
    assert [stop.update(f) for f in forces] == [False] * 8 + [True]
    assert not EtaStop(0.1).update(0.0)  # no peak yet: not a stop


def test_push_plan_stops_below_the_tip_away_force_with_its_chance():
    m_range, lever = (0.15, 15.0), (0.05, 0.015)
    p = plan_push([0.40, 0.0, 0.013], [1.0, 0.0, 0.0], 0.010, m_range, lever, T_TIP, PARK)
    # 13 mm up and 50 mm from the far edge: it tips away first only for mu_t > 3.8 - never
    assert p.stop_force_N == 45.0  # the arm's push limit
    np.testing.assert_allclose(p.direction, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(p.base_R_tool[:, 0], [math.sqrt(0.5), 0.0, -math.sqrt(0.5)])  # 45 deg down
    assert p.contact[0] == pytest.approx(0.389)  # the ball's surface at the face
    np.testing.assert_allclose(tool_pose(p.q_end, T_TIP)[:3, 3], p.contact + 0.015 * p.direction, atol=1e-6)
    np.testing.assert_allclose(tool_pose(p.q_above, T_TIP)[:3, 3], p.start[:3, 3] + [0, 0, 0.15], atol=1e-6)
    # pushed 10 cm up, the CoM 30 mm from the far edge: mu_t > 0.3 tips it first; the stop is
    # the epsilon quantile of the tip-away force over those
    high = plan_push([0.40, 0.0, 0.10], [1.0, 0.0, 0.0], 0.010, (0.2, 2.0), (0.03, 0.005), T_TIP, PARK)
    rng = np.random.default_rng(9)
    m = np.exp(rng.uniform(math.log(0.2), math.log(2.0), 40000))
    first = rng.uniform(0.05, 1.2, m.size) * 0.10 > 0.03
    tips = tip_away_force(m[first], 0.03, 0.10)
    assert high.stop_force_N < 45.0
    assert np.mean(tips < high.stop_force_N) == pytest.approx(0.05, abs=0.01)  # its epsilon

def test_the_other_wrist_branch_reaches_the_same_pose():
    q = np.radians([-2.4, 42.1, -29.2, -160.0, -39.4, -30.5])
    q2 = wrist_flipped(q)
    assert abs(q2[3] - q[3]) == pytest.approx(math.pi) and q2[4] == pytest.approx(-q[4])
    np.testing.assert_allclose(tool_pose(q2, T_TIP), tool_pose(q, T_TIP), atol=1e-12)


def test_an_arc_planned_at_a_joint_limit_takes_the_other_wrist_branch():
    """A random box's far edge: the arm's nearest branch had joint 4 at its -160 deg limit, and the
    servo's first step past it flipped the wrist. The plan keeps every joint 3 deg inside."""
    q = np.radians([-2.4, 42.1, -29.2, -159.5, -39.4, -30.5])
    T = tool_pose(q, T_TIP)
    contact = T[:3, 3]
    pivot = contact - np.array([0.0, 0.0, contact[2]]) + 0.02 * np.array([1.0, 0.0, 0.0])
    axis = np.array([0.0, 1.0, 0.0])
    arc = plan_arc(pivot, axis, contact, T_TIP, q, [T[:3, :3]], theta_max_rad=math.radians(5))
    margin = math.radians(ArcSettings().limit_margin_deg)
    assert np.all(arc.q >= LOWER + margin) and np.all(arc.q <= UPPER - margin)
    assert abs(arc.q[0, 3] - q[3]) > 2.0  # the other branch, not a nudge


def test_a_push_whose_nearest_branch_is_at_a_joint_limit_takes_the_other():
    """A random prism at yaw -0.15 rad (issue 21's bench): from the park seed the inverse put joint
    4 at -159.4 deg at the push's start and the end on the other branch, and the servo's first
    step turned the wrist over. The plan keeps all three poses on one branch, 3 deg inside."""
    import core.models.irb120 as K
    from planner.push_plan import PushSettings
    seed = np.radians([114.6, 0.0, 28.6, 0.0, 61.3, 0.0])
    d = np.array([0.989, -0.148, 0.0])
    p = plan_push([0.4133, 0.0288, 0.0131], d, 0.010, (0.2, 3.0), (0.05, 0.01), T_TIP, seed)
    above_first = K.inverse(p.above, T_TIP, seed)
    q_start_first = K.inverse(p.start, T_TIP, above_first)
    assert q_start_first[3] < LOWER[3] + math.radians(PushSettings().limit_margin_deg)  # the situation
    qs = np.array([p.q_above, p.q_start, p.q_end])
    margin = math.radians(PushSettings().limit_margin_deg)
    assert np.all(qs >= LOWER + margin) and np.all(qs <= UPPER - margin)
    assert np.abs(p.q_end - p.q_start).max() < 0.2  # one branch along the push


def _finger_down_deg(p) -> float:
    return math.degrees(math.asin(-p.base_R_tool[2, 0]))


def test_a_push_near_the_robot_takes_a_steeper_finger_where_45_deg_is_out_of_reach():
    near = ([0.30, 0.0, 0.013], [1.0, 0.0, 0.0], 0.010, (0.2, 2.0), (0.05, 0.01), T_TIP, PARK)
    with pytest.raises(ArcError, match="the push cannot be reached"):
        plan_push(*near, s=PushSettings(finger_down_alternatives_deg=()))  # 45 deg alone: joint 3 past its limit
    p = plan_push(*near)
    assert _finger_down_deg(p) in (pytest.approx(60.0), pytest.approx(75.0))
    assert np.allclose(p.contact, [0.289, 0.0, 0.013])  # the same ball on the same face
    assert _finger_down_deg(plan_push([0.40, 0.0, 0.013], *near[1:])) == pytest.approx(45.0)  # 45 where it reaches


def test_a_push_out_of_reach_at_every_angle_names_them_all():
    with pytest.raises(ArcError, match=r"finger 45 deg down; nor at 60, 75 deg"):
        plan_push([0.12, 0.0, 0.013], [1.0, 0.0, 0.0], 0.010, (0.2, 2.0), (0.05, 0.01), T_TIP, PARK)


def test_a_steep_push_finger_whose_wrist_would_hit_the_object_is_refused():
    hull = np.array([[0.29, -0.05], [0.39, -0.05], [0.39, 0.05], [0.29, 0.05]])  # a 25 cm box centred at x 0.34
    args = ([0.29, 0.0, 0.013], [1.0, 0.0, 0.0], 0.010, (0.2, 2.0), (0.05, 0.01), T_TIP, PARK)
    steep = PushSettings(finger_down_deg=75.0, finger_down_alternatives_deg=())
    assert _finger_down_deg(plan_push(*args, s=steep)) == pytest.approx(75.0)  # IK alone: reachable
    with pytest.raises(ArcError, match="the wrist or the F/T sensor would hit the object"):
        plan_push(*args, s=steep, obstacle=(hull, 0.25))


def test_a_far_arc_stops_short_of_the_stretched_arm():
    # the far edge of a 26 cm box at x 0.60 m, tipped away: out there the arm straightens (the
    # elbow singularity) before its IK fails
    pivot = np.array([0.60, 0.06, 0.0])
    contact = pivot + [-0.015, 0.0, 0.26]
    args = (pivot, -AXIS, contact, T_TIP, PARK, press_orientations(X_O))

    def stretch(arc):
        return max(np.linalg.norm(frames[4][:3, 3] - SHOULDER) for frames in map(joint_frames, arc.q))
    bare = plan_longest_arc(*args, ArcSettings(reach_margin_m=0.0))
    held = plan_longest_arc(*args)
    assert stretch(bare) > WRIST_REACH - 0.005  # without the margin the arc runs into the stretch
    assert stretch(held) <= WRIST_REACH - ArcSettings().reach_margin_m and held.thetas[-1] < bare.thetas[-1]
